"""Our side of the comparison with libshell on libshell's own case (issue 13).

The case (:func:`solver.cases.libshell_square`): a 1 x 1 m square, isotropic E = 1 Pa,
nu = 0.3, total thickness 0.01 m, plies at -45/+45 each shrinking 1 % across the fibers.
libshell (C++, Newton with Eigen's SimplicialLLT, MidedgeAngleTan bending) on N x N grids
took 1.9 s (441 vertices), 11.6 s (1,681), 55.6 s (5,041) and 249 s (10,201) on this
machine, with a mean dominant curvature of 1.0385 /m at 1,681 vertices; those figures are
given by the issue, because libshell is not installable here.

For each size the mesh size is chosen so that our (unstructured) mesh has about libshell's
vertex count. Prints vertices, DOFs (and the unknowns factored: one per director, see
``solver.core.gauge``), Newton iterations, factorizations, assembly and
factorization time, total, the mean dominant curvature (the mean over the vertices of k1,
the larger principal curvature: the panel rolls about one axis, k2 is near 0; this is the
measure of the issue's table, where ``simulate`` gave 1.036 at 538 vertices) and the
speed-up over libshell,
against the target of 10x. ``--scaling`` adds ~16k, ~32k and ~64k vertices and fits the
growth exponent of the total time from 1k vertices up (target: at most N^1.2).
``--json``: the same as JSON.

    .venv/bin/python bench/vs_libshell.py [--json] [--scaling] [--sizes 441,1681]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from common import json_safe, print_table

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import solver  # noqa: E402
from solver import cases  # noqa: E402
from solver.geometry.meshing import build_mesh  # noqa: E402

LIBSHELL_S = {441: 1.9, 1681: 11.6, 5041: 55.6, 10201: 249.0}
LIBSHELL_CURVATURE = 1.0385  # mean dominant curvature at 1,681 vertices
TARGET_SPEEDUP = 10.0
TARGET_EXPONENT = 1.2


def size_for(n_target: int) -> tuple[float, int]:
    """Mesh size h whose mesh has about ``n_target`` vertices (bisection in log h)."""
    def count(h):
        return len(build_mesh(cases.libshell_square(mesh={"size": h}),
                              max_vertices=10 * n_target + 1000).vertices)

    lo, hi = math.log(0.3 / math.sqrt(n_target)), math.log(3.0 / math.sqrt(n_target))
    best = None
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        n = count(math.exp(mid))
        if best is None or abs(n - n_target) < abs(best[1] - n_target):
            best = (math.exp(mid), n)
        if abs(n - n_target) <= 0.01 * n_target:
            break
        lo, hi = (lo, mid) if n < n_target else (mid, hi)
    assert best is not None
    return best


def mean_dominant(res) -> float:
    return float(np.mean(res.fields.k1))


def run(n_target: int) -> dict:
    h, n = size_for(n_target)
    t = time.perf_counter()
    res = solver.simulate(cases.libshell_square(mesh={"size": h}))
    total = time.perf_counter() - t
    st = res.diagnostics["solver_timing"]
    row = dict(target_vertices=n_target, size=h, vertices=res.diagnostics["vertices"],
               dofs=res.diagnostics["dofs"], factored=res.diagnostics["factored_dofs"],
               status=res.status, iterations=res.iterations,
               factorizations=res.diagnostics["factorizations"], assembly_s=st["assembly_s"],
               factor_s=st["factor_s"], solve_s=res.timing.solve_s, total_s=total,
               curvature=mean_dominant(res), libshell_s=LIBSHELL_S.get(n_target))
    row["assembly_share"] = st["assembly_s"] / max(st["total_s"], 1e-12)
    if row["libshell_s"]:
        row["speedup"] = row["libshell_s"] / total
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--scaling", action="store_true", help="add ~16k, 32k, 64k vertices")
    ap.add_argument("--sizes", default=None, help="comma-separated vertex counts")
    args = ap.parse_args(argv)
    sizes = ([int(s) for s in args.sizes.split(",")] if args.sizes else list(LIBSHELL_S))
    if args.scaling:
        sizes += [16_000, 32_000, 64_000]
    solver.simulate(cases.libshell_square(mesh="preview"))  # first-call costs out
    rows = []
    for n in sizes:
        rows.append(run(n))
        if not args.json:
            print(f"  {rows[-1]['vertices']} vertices: {rows[-1]['total_s']:.2f} s",
                  file=sys.stderr, flush=True)

    big = [r for r in rows if r["vertices"] >= 1000]
    exponent = None
    if len(big) >= 2:
        exponent = float(np.polyfit(np.log([r["vertices"] for r in big]),
                                    np.log([r["total_s"] for r in big]), 1)[0])
    at1681 = next((r for r in rows if r["target_vertices"] == 1681), None)
    curv_err = (None if at1681 is None
                else abs(at1681["curvature"] - LIBSHELL_CURVATURE) / LIBSHELL_CURVATURE)
    summary = dict(
        min_speedup=min((r["speedup"] for r in rows if "speedup" in r), default=None),
        target_speedup=TARGET_SPEEDUP, curvature_error_1681=curv_err,
        exponent=exponent, target_exponent=TARGET_EXPONENT)
    if args.json:
        print(json.dumps(json_safe(dict(rows=rows, summary=summary)), indent=1))
        return 0
    print_table(
        ["vertices", "DOFs", "factored", "status", "it", "fact", "assembly s", "factor s", "total s",
         "asm share", "mean |k|", "libshell s", "speed-up"],
        [[str(r["vertices"]), f"{r['dofs']:,}", f"{r['factored']:,}", r["status"], str(r["iterations"]),
          str(r["factorizations"]), f"{r['assembly_s']:.2f}", f"{r['factor_s']:.2f}",
          f"{r['total_s']:.2f}", f"{100 * r['assembly_share']:.0f} %", f"{r['curvature']:.4f}",
          "-" if r["libshell_s"] is None else f"{r['libshell_s']:g}",
          "-" if "speedup" not in r else f"{r['speedup']:.1f}x"] for r in rows])
    s = summary
    if s["min_speedup"] is not None:
        print(f"\nslowest speed-up over libshell: {s['min_speedup']:.1f}x (target "
              f"{TARGET_SPEEDUP:g}x: {'met' if s['min_speedup'] >= TARGET_SPEEDUP else 'MISSED'})")
    if curv_err is not None:
        print(f"mean dominant curvature at 1,681 vertices: {at1681['curvature']:.4f} against "
              f"libshell's {LIBSHELL_CURVATURE}: {100 * curv_err:.2f} % (target 1 %: "
              f"{'met' if curv_err <= 0.01 else 'MISSED'})")
    if exponent is not None:
        print(f"total time grows as N^{exponent:.2f} from {big[0]['vertices']} to "
              f"{big[-1]['vertices']} vertices (target N^{TARGET_EXPONENT}: "
              f"{'met' if exponent <= TARGET_EXPONENT else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
