"""Hard cases (``solver.cases.HARD_CASES``): status, Newton iterations, load steps and time.

Runs every case twice in one process: with plain Newton only (``continuation=False``)
and with the automatic load stepping (the default), so the two tables are side by side.
``--start flat`` starts from the flat panel instead of the linear-theory shape.

    python bench/hard_cases.py [--json FILE] [--cases a,b,...] [--start flat]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import solver
from solver.cases import HARD_CASES


def run(name, cont, start="linear"):
    t0 = time.perf_counter()
    try:
        r = solver.simulate(HARD_CASES[name](), continuation=cont, initial_guess=start)
    except Exception as exc:  # report, never crash the table
        return dict(case=name, continuation=cont, start=start,
                    status=f"error: {type(exc).__name__}",
                    iterations=0, load_steps=0, vertices=0, time_s=time.perf_counter() - t0,
                    k1=float("nan"), finite=False)
    k = np.asarray(r.fields.k1)
    return dict(case=name, continuation=cont, start=start, status=r.status,
                iterations=r.iterations,
                load_steps=r.diagnostics["load_steps"], vertices=r.diagnostics["vertices"],
                time_s=time.perf_counter() - t0, k1=r.summary.k1,
                finite=bool(np.all(np.isfinite(k))))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    ap.add_argument("--cases", help="comma-separated subset")
    ap.add_argument("--start", default="linear", choices=["linear", "flat"],
                    help="initial guess: the linear-theory shape (default) or the flat panel, "
                         "a harder start that exercises the load stepping")
    args = ap.parse_args()
    names = args.cases.split(",") if args.cases else list(HARD_CASES)
    rows = []
    for cont in (False, True):
        print(f"\n== {'with' if cont else 'without'} continuation, start: {args.start}")
        print(f"{'case':26s} {'status':14s} {'iter':>5s} {'steps':>5s} {'verts':>6s} "
              f"{'time_s':>8s} {'k1':>11s} finite")
        for n in names:
            row = run(n, cont, args.start)
            rows.append(row)
            print(f"{n:26s} {row['status']:14s} {row['iterations']:5d} {row['load_steps']:5d} "
                  f"{row['vertices']:6d} {row['time_s']:8.2f} {row['k1']:11.4g} {row['finite']}",
                  flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
