"""Slender panels (``solver.cases.SLENDER_CASES``): the realistic regime, not the paper's coupons.

Plies of 0.1-0.5 mm prepreg on panels of 10 cm to 1 m (L/t 300-3000), curvature times
length up to ~27 rad, fiber angles anywhere, plates, ribbons, a free-form outline with a
hole and cutters, a pixel matrix of mixed angles, 2-6 plies. Each at the presets asked for,
printing status, Newton iterations (all of them, load steps included), factorizations,
load steps, steps taken along the second-order corrected curve, vertices, time, and the
slenderness L/t and k L of the result. Target: converged within 40 iterations.

    python bench/slender.py [--presets preview,default] [--cases a,b] [--json FILE]

Run it against another checkout of the project (e.g. ``git worktree add /tmp/base REV``) with
``PYTHONPATH=/tmp/base python bench/slender.py`` for the table of that revision.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import solver
from solver.cases import SLENDER_CASES, slender_panel


def run(name: str, preset: str) -> dict:
    scene = slender_panel(name, mesh=preset)
    t0 = time.perf_counter()
    r = solver.simulate(scene)
    dt = time.perf_counter() - t0
    d = r.diagnostics
    V = r.mesh.rest
    span = float(max(V.max(axis=0) - V.min(axis=0)))
    thick = sum(p["thickness"] for p in scene["plies"])
    return dict(case=name, preset=preset, status=r.status, iterations=r.iterations,
                factorizations=d["factorizations"], load_steps=d["load_steps"],
                corrected=d.get("corrected_steps"), vertices=d["vertices"], time_s=dt,
                L_over_t=span / thick, kL=max(abs(r.summary.k1), abs(r.summary.k2)) * span,
                k1=r.summary.k1, k2=r.summary.k2, solver=solver.__file__)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="preview,default")
    ap.add_argument("--cases", default=",".join(SLENDER_CASES))
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    rows = []
    print(f"solver: {solver.__file__}")
    print(f"{'case':22s} {'preset':8s} {'verts':>6s} {'status':15s} {'it':>5s} {'fact':>5s} "
          f"{'steps':>5s} {'corr':>5s} {'time':>7s} {'L/t':>6s} {'kL':>6s} {'k1':>8s} {'k2':>8s}")
    for name in args.cases.split(","):
        for preset in args.presets.split(","):
            r = run(name, preset)
            rows.append(r)
            corr = "-" if r["corrected"] is None else str(r["corrected"])
            print(f"{name:22s} {preset:8s} {r['vertices']:6d} {r['status']:15s} "
                  f"{r['iterations']:5d} {r['factorizations']:5d} {r['load_steps']:5d} "
                  f"{corr:>5s} {r['time_s']:6.2f}s {r['L_over_t']:6.0f} {r['kL']:6.1f} "
                  f"{r['k1']:8.4f} {r['k2']:8.4f}", flush=True)
    ok = [r for r in rows if r["status"] == "converged" and r["iterations"] <= 40]
    print(f"converged within 40 iterations: {len(ok)} of {len(rows)}; "
          f"median iterations {sorted(r['iterations'] for r in rows)[len(rows) // 2]}; "
          f"total time {sum(r['time_s'] for r in rows):.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(
            [{k: (v if not isinstance(v, float) or math.isfinite(v) else None)
              for k, v in r.items()} for r in rows], indent=1))


if __name__ == "__main__":
    main()
