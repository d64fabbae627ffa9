"""Slender panels (``solver.cases.SLENDER_CASES``): the realistic regime, not the paper's coupons.

Plies of 0.1-0.5 mm prepreg on panels of 10 cm to 1 m (L/t 300-3000), curvature times
length up to ~27 rad, fiber angles anywhere, plates, ribbons, a free-form outline with a
hole and cutters, a pixel matrix of mixed angles, 2-6 plies. Each at the presets asked for,
printing status, Newton iterations (all of them, load steps included), factorizations,
load steps, membrane-ramp stages (``memb``), the Newton iterations of the preview solve a
crawling finer mesh restarted from (``coarse``; not in ``it``), steps taken along the
second-order corrected curve, vertices, time, and the slenderness L/t and k L of the result. Target: converged
within 40 iterations.

    python bench/slender.py [--presets preview,default] [--cases a,b] [--reference]
                            [--family] [--json FILE]

``--family`` runs ``solver.cases.PIXEL_FAMILY`` instead: six 25 cm plates of random pixel
angles, the panels on which the Newton budgets of ``solver.core.continuation`` were measured.

``--reference`` also solves each panel's reference stack (:func:`reference_stack`: the same
outline, plies and mesh (the panel's own mesh size), laid 0/90 with only the top ply
shrinking) and prints the ratios;
the issue's target is no slower than 4x it.

Run it against another checkout of the project (e.g. ``git worktree add /tmp/base REV``) with
``PYTHONPATH=/tmp/base python bench/slender.py`` for the table of that revision.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from pathlib import Path

import solver
from solver.cases import PIXEL_FAMILY, SLENDER_CASES, slender_panel


def reference_stack(scene: dict) -> dict:
    """The same panel laid 0/90 (every ply 0 but the top one at 90, pixels and regions made
    uniform; isotropic plies stay so) with only the top ply shrinking, by the largest
    shrinkage of the original plies."""
    sc = copy.deepcopy(scene)
    plies = sc["plies"]

    def amount(s):
        return max(abs(s.get("transverse", 0.0)), abs(s.get("fiber", 0.0))) \
            if isinstance(s, dict) else abs(s)

    top = max(amount(p.get("shrinkage", 0.0)) for p in plies)
    for i, p in enumerate(plies):
        if p["fibers"]["kind"] != "isotropic":
            p["fibers"] = {"kind": "uniform", "angle": 90.0 if i == len(plies) - 1 else 0.0}
        p["shrinkage"] = top if i == len(plies) - 1 else 0.0
    return sc


def run(name: str, preset: str, scene: dict | None = None) -> dict:
    scene = slender_panel(name, mesh=preset) if scene is None else scene
    t0 = time.perf_counter()
    r = solver.simulate(scene)
    dt = time.perf_counter() - t0
    d = r.diagnostics
    V = r.mesh.rest
    span = float(max(V.max(axis=0) - V.min(axis=0)))
    thick = sum(p["thickness"] for p in scene["plies"])
    return dict(case=name, preset=preset, status=r.status, iterations=r.iterations,
                factorizations=d["factorizations"], load_steps=d["load_steps"],
                membrane_steps=d.get("membrane_steps", 0),
                coarse_iterations=(d.get("coarse_start") or {}).get("iterations", 0),
                corrected=d.get("corrected_steps"), vertices=d["vertices"], time_s=dt,
                size=d["mesh_size"]["size"], size_bound=d["mesh_size"]["bound"],
                L_over_t=span / thick, kL=max(abs(r.summary.k1), abs(r.summary.k2)) * span,
                k1=r.summary.k1, k2=r.summary.k2, solver=solver.__file__)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="preview,default")
    ap.add_argument("--cases", default=",".join(SLENDER_CASES))
    ap.add_argument("--json", help="write the rows to this file")
    ap.add_argument("--reference", action="store_true",
                    help="also solve each panel's 0/90 top-shrinking reference stack")
    ap.add_argument("--family", action="store_true",
                    help="the mixed-angle pixel plates of solver.cases.PIXEL_FAMILY")
    args = ap.parse_args()
    if args.family:
        args.cases = ",".join(PIXEL_FAMILY)
    rows = []
    print(f"solver: {solver.__file__}")
    print(f"{'case':22s} {'preset':8s} {'verts':>6s} {'status':15s} {'it':>5s} {'fact':>5s} "
          f"{'steps':>5s} {'memb':>5s} {'coarse':>6s} {'corr':>5s} {'time':>7s} {'L/t':>6s} {'kL':>6s} {'k1':>8s} {'k2':>8s}")
    for name in args.cases.split(","):
        for preset in args.presets.split(","):
            r = run(name, preset)
            rows.append(r)
            corr = "-" if r["corrected"] is None else str(r["corrected"])
            print(f"{name:22s} {preset:8s} {r['vertices']:6d} {r['status']:15s} "
                  f"{r['iterations']:5d} {r['factorizations']:5d} {r['load_steps']:5d} "
                  f"{r['membrane_steps']:5d} {r['coarse_iterations']:6d} {corr:>5s} "
                  f"{r['time_s']:6.2f}s "
                  f"{r['L_over_t']:6.0f} {r['kL']:6.1f} "
                  f"{r['k1']:8.4f} {r['k2']:8.4f}", flush=True)
            if args.reference:  # on the panel's own mesh (a preset's size follows curvature)
                ref_scene = reference_stack(slender_panel(name, mesh={"size": r["size"]}))
                ref = run(name, preset, ref_scene)
                r.update(ref_iterations=ref["iterations"], ref_time_s=ref["time_s"],
                         ref_vertices=ref["vertices"], ref_status=ref["status"],
                         time_vs_ref=r["time_s"] / ref["time_s"])
                print(f"{'  0/90 top-only':22s} {preset:8s} {ref['vertices']:6d} "
                      f"{ref['status']:15s} {ref['iterations']:5d} {'':5s} {'':5s} {'':5s} {'':6s} {'':5s} "
                      f"{ref['time_s']:6.2f}s   panel / reference time: "
                      f"{r['time_vs_ref']:.2f}x", flush=True)
    # the target counts a coarse solve's iterations too
    ok = [r for r in rows if r["status"] == "converged"
          and r["iterations"] + r["coarse_iterations"] <= 40]
    print(f"converged within 40 iterations: {len(ok)} of {len(rows)}; "
          f"median iterations {sorted(r['iterations'] for r in rows)[len(rows) // 2]}; "
          f"total time {sum(r['time_s'] for r in rows):.1f} s")
    if args.reference:
        worst = max(rows, key=lambda r: r["time_vs_ref"])
        print(f"panel / reference time: at most {worst['time_vs_ref']:.2f}x "
              f"({worst['case']}, {worst['preset']}); within 4x: "
              f"{sum(r['time_vs_ref'] <= 4.0 for r in rows)} of {len(rows)}")
    if args.json:
        Path(args.json).write_text(json.dumps(
            [{k: (v if not isinstance(v, float) or math.isfinite(v) else None)
              for k, v in r.items()} for r in rows], indent=1))


if __name__ == "__main__":
    main()
