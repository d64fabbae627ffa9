"""A slider drag: the paper's setup 1 at preview, the top ply's angle moving 0 -> 90 in
4.5-degree steps (21 solves: one to start, then 20 ticks), cold and warm.

Four ways, side by side in one run:

- ``simulate`` cold: every tick solved from scratch (the linear-theory start);
- ``simulate`` warm: ``simulate(scene, start=previous_result)``;
- Hops cold and warm: ``POST /hops/morph`` as Grasshopper's Hops sends it, on a live server
  on the loopback with its warm-start cache off (``MORPH_WARM_STARTS=0``) and on.

Prints per-tick latency (ms) and iterations, then medians over the 20 ticks against the
targets of issue 13 (setup 1 at preview under 50 ms headless, a warm tick under 30 ms
headless and 80 ms through Hops). ``--json``: the same as JSON. ``--case NAME``: a slender
panel of ``solver.cases.SLENDER_CASES`` instead of setup 1 (its top ply swept by +-45
degrees about its own angle), where the Newton paths are long and warm starts pay most.

    .venv/bin/python bench/interactive.py [--json] [--no-hops] [--case plate20_0_45]
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import time
from pathlib import Path

from common import json_safe, print_table

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import solver  # noqa: E402
from solver import cases  # noqa: E402

TARGETS_MS = {"simulate cold": 50.0, "simulate warm": 30.0, "hops warm": 80.0}


def scenes(case: str | None) -> list[dict]:
    if case is None:
        base, angles = cases.setup1(), [4.5 * i for i in range(21)]
    else:
        base = cases.slender_panel(case)
        a0 = float(base["plies"][-1]["fibers"]["angle"])
        angles = [a0 - 45.0 + 4.5 * i for i in range(21)]
    out = []
    for a in angles:
        s = copy.deepcopy(base)
        s["plies"][-1]["fibers"]["angle"] = a
        out.append(s)
    return out


def drag_headless(seq: list[dict], warm: bool) -> list[dict]:
    prev, rows = None, []
    for s in seq:
        t = time.perf_counter()
        r = solver.simulate(s, start=prev if warm else None)
        ms = 1e3 * (time.perf_counter() - t)
        rows.append(dict(angle=s["plies"][-1]["fibers"]["angle"], ms=ms, iterations=r.iterations,
                         status=r.status, start=r.diagnostics["start"],
                         predictor=(r.diagnostics["warm_start"] or {}).get("predictor"),
                         k1=r.summary.k1))
        prev = r
    return rows


def hops_body(scene: dict) -> dict:
    """The /hops/morph request Hops sends for a uniform-angle scene of ``scene``'s plies
    on a rectangle (``ribbon``/``plate`` surfaces)."""
    import rhino3dm

    L, W = scene["surface"]["length"], scene["surface"]["width"]
    pl = rhino3dm.Polyline()
    for x, y in ((-L / 2, -W / 2), (L / 2, -W / 2), (L / 2, W / 2), (-L / 2, W / 2),
                 (-L / 2, -W / 2)):
        pl.Add(x, y, 0.0)
    crv = pl.ToPolylineCurve()
    geo = {"type": "Rhino.Geometry.PolylineCurve", "data": json.dumps(crv.Encode())}

    def num(x):
        return {"type": "System.Double", "data": json.dumps(float(x))}

    plies = scene["plies"]
    shrink = [p["shrinkage"] if isinstance(p["shrinkage"], (int, float))
              else p["shrinkage"]["transverse"] for p in plies]
    values = [
        {"ParamName": "Outline", "InnerTree": {"{0}": [geo]}},
        {"ParamName": "Thickness", "InnerTree": {"0": [num(p["thickness"]) for p in plies]}},
        {"ParamName": "Shrinkage", "InnerTree": {"0": [num(x) for x in shrink]}},
        {"ParamName": "Angles", "InnerTree": {f"{{{i}}}": [num(p["fibers"]["angle"])]
                                              for i, p in enumerate(plies)}},
        {"ParamName": "Material", "InnerTree": {"0": [{"type": "System.String",
                                                       "data": json.dumps(plies[0]["material"])}]}},
        {"ParamName": "Preset", "InnerTree": {"0": [{"type": "System.String",
                                                     "data": json.dumps("preview")}]}},
    ]
    return {"pointer": "hops/morph", "values": values, "absolutetolerance": 0.001,
            "angletolerance": 1.0, "modelunits": "Centimeters", "dataversion": 8,
            "cachesolve": False}


def drag_hops(seq: list[dict], warm: bool) -> list[dict]:
    import httpx
    from service import Server

    srv = Server(workers=1, env={"MORPH_WARM_STARTS": "32" if warm else "0"})
    try:
        srv.wait()
        rows = []
        with httpx.Client(base_url=srv.url, timeout=120) as c:
            c.post("/hops/morph", json=hops_body(seq[0]))  # the fork server's first fork
            c.post("/hops/morph", json=hops_body(seq[-1]))  # ... and a different mesh state
            for s in seq:
                t = time.perf_counter()
                r = c.post("/hops/morph", json=hops_body(s))
                ms = 1e3 * (time.perf_counter() - t)
                errors = r.json().get("errors") if r.status_code == 200 else r.text[:200]
                rows.append(dict(angle=s["plies"][-1]["fibers"]["angle"], ms=ms,
                                 status=r.status_code, errors=errors or None))
            stats = c.get("/healthz").json()["warm_starts"]
        rows[-1]["cache"] = stats
        return rows
    finally:
        srv.stop()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-hops", action="store_true", help="headless only")
    ap.add_argument("--case", default=None, help="a slender case (solver.cases.SLENDER_CASES)")
    args = ap.parse_args(argv)

    seq = scenes(args.case)
    solver.simulate(seq[0])  # imports and first-call costs out of the measurement
    runs = {"simulate cold": drag_headless(seq, warm=False),
            "simulate warm": drag_headless(seq, warm=True)}
    if not args.no_hops and args.case is None:
        runs["hops cold"] = drag_hops(seq, warm=False)
        runs["hops warm"] = drag_hops(seq, warm=True)

    summary = {}
    for name, rows in runs.items():
        ticks = rows[1:]  # the 20 slider ticks (the first solve has nothing to start from)
        med = statistics.median(r["ms"] for r in ticks)
        its = [r.get("iterations") for r in ticks]
        summary[name] = dict(median_ms=med, max_ms=max(r["ms"] for r in ticks),
                             iterations=None if None in its else sum(its),
                             target_ms=TARGETS_MS.get(name),
                             met=None if name not in TARGETS_MS else med < TARGETS_MS[name])
    if args.json:
        print(json.dumps(json_safe(dict(case=args.case or "setup1", runs=runs, summary=summary)),
                         indent=1))
        return 0

    print(f"slider drag: {args.case or 'setup 1'} at preview, top ply angle "
          f"{seq[0]['plies'][-1]['fibers']['angle']:g} -> {seq[-1]['plies'][-1]['fibers']['angle']:g}")
    heads = ["angle"] + [f"{n} ms" for n in runs] + [f"{n} it" for n in runs if "simulate" in n]
    cells = []
    for i in range(len(seq)):
        row = [f"{runs['simulate cold'][i]['angle']:g}"]
        row += [f"{runs[n][i]['ms']:.1f}" for n in runs]
        row += [f"{runs[n][i]['iterations']}" for n in runs if "simulate" in n]
        cells.append(row)
    print_table(heads, cells)
    print()
    print_table(["run", "median ms (20 ticks)", "max ms", "iterations", "target ms", "met"],
                [[n, f"{s['median_ms']:.1f}", f"{s['max_ms']:.1f}", str(s["iterations"] or "-"),
                  "-" if s["target_ms"] is None else f"{s['target_ms']:g}",
                  "-" if s["met"] is None else ("yes" if s["met"] else "NO")]
                 for n, s in summary.items()])
    if "hops warm" in runs:
        print(f"\nwarm-start cache of the Hops server: {runs['hops warm'][-1].get('cache')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
