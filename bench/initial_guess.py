"""Initial guess study: Newton iterations and time of ``simulate`` from its default start.

Scenes where the start matters: free carbon plates of two active plies (saddle-type
natural curvature, partially relaxed by geometric nonlinearity), cross-ply squares across
the saddle-to-cylinder transition (Hyer 1981), +-45 strips across the twist-to-coil
transition, the bilayer ribbons and the examples. Prints a table (and JSON with
``--json``): iterations, load steps, time, the interior-median curvatures.

    python bench/initial_guess.py [--json FILE] [--start linear|flat]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import solver
from solver.cases import crossply_square, setup4, strip

ROOT = Path(__file__).resolve().parents[1]


def scenes():
    out = {}
    for top in (30, 45, 90):
        for t in (0.1, 0.2):
            out[f"carbon plate 0/{top} t={2 * t:g}"] = setup4(angle=top, thickness=2 * t,
                                                             mesh="default")
    for x in (2.0, 3.0, 4.0, 4.5, 5.0, 5.5, 6.0, 7.0, 8.0):
        out[f"cross-ply square L sqrt(k/t)={x:g}"] = crossply_square(x=x)
    for x in (2.0, 4.0, 6.0, 8.0):
        out[f"+-45 strip w sqrt(k/t)={x:g}"] = strip(x=x)
    for p in sorted((ROOT / "examples").glob("*.json")):
        out[f"example {p.stem}"] = json.loads(p.read_text())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--start", default="linear", choices=["linear", "flat"])
    args = ap.parse_args(argv)
    rows = []
    print(f"{'scene':40} {'verts':>6} {'it':>4} {'steps':>5} {'time_s':>7} {'k1':>10} "
          f"{'k2':>10}  status")
    for name, sc in scenes().items():
        t0 = time.perf_counter()
        r = solver.simulate(sc, initial_guess=args.start)
        dt = time.perf_counter() - t0
        row = dict(scene=name, vertices=r.diagnostics["vertices"], iterations=r.iterations,
                   load_steps=r.diagnostics["load_steps"], time_s=dt, k1=r.summary.k1,
                   k2=r.summary.k2, status=r.status)
        rows.append(row)
        print(f"{name:40} {row['vertices']:6d} {row['iterations']:4d} {row['load_steps']:5d} "
              f"{dt:7.2f} {r.summary.k1:10.5f} {r.summary.k2:10.5f}  {r.status}", flush=True)
    tot_it = sum(r["iterations"] for r in rows)
    tot_t = sum(r["time_s"] for r in rows)
    print(f"total: {tot_it} iterations, {tot_t:.1f} s over {len(rows)} scenes "
          f"(geometric mean iterations "
          f"{math.exp(sum(math.log(max(r['iterations'], 1)) for r in rows) / len(rows)):.2f})")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
