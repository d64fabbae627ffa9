"""Cost of ``solver.fit``: time, iterations and forward solves of the round trips. Not a test.

Cases (``solver.fit.examples``; a known design is simulated, its surface or curvature is the
target, the fit starts elsewhere):

``design 4x4``        10 x 10 cm plate, passive 0-degree carbon ply under an active one with a
                      4 x 4 pixel matrix of random angles (uniform in [-90, 90], seeds 0..);
                      2 x 1 mm plies, preview mesh; the fit starts from uniform 45 degrees.
                      Target: shape error < 0.5 % in under 30 s.
``design 4x4 thin``   the same with 2 x 0.5 mm plies (L/t = 100): more nonlinear, more local
                      minima.
``regions``           three strips at 20 / 70 / -40 degrees, the fit from 45 / 45 / 45;
                      error = the largest angle error, degrees.
``calibration``       four 6 x 2 cm coupons (two stacks, two thicknesses); the carbon's E2 and
                      transverse shrinkage from (15000 MPa, 1 %) to (10300, 2 %) from their
                      summary curvatures; error = the largest relative error of the two.

Each case with both outer loops: ``least_squares`` (trust-region Gauss-Newton, Jacobian from
one tangent solve per parameter) and ``lbfgsb`` (L-BFGS-B, adjoint gradient: one solve per
scene). Wall-clock on a shared 2-core machine: compare within one run.

Usage::

    python bench/fit.py                # every case, both methods
    python bench/fit.py --quick        # least_squares only, one seed
    python bench/fit.py --json         # the rows as JSON on stdout (no table)
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from common import json_safe, print_table

import solver
from solver.fit.examples import calibration_problem, design_problem, regions_problem
from solver.fit.objective import angle_difference

DESIGN_LIMIT_S = 30.0


def _case(name: str, seed: int):
    if name == "design 4x4":
        return design_problem(4, seed=seed)
    if name == "design 4x4 thin":
        return design_problem(4, seed=seed, thickness=0.1)
    if name == "regions":
        return regions_problem()
    if name == "calibration":
        return calibration_problem()
    raise ValueError(name)


def _error(name: str, res, truth) -> float:
    if name.startswith("design"):
        return float(res.shape_error)
    if name == "regions":
        return max(abs(float(angle_difference(res.values[p], v))) for p, v in truth.items())
    return max(abs(res.values[p] / v - 1.0) for p, v in truth.items())


def _ok(name: str, err: float, t: float) -> str:
    if name.startswith("design"):
        good = err < 0.005
        if name == "design 4x4" and good and t > DESIGN_LIMIT_S:
            return "slow"
        return "ok" if good else "missed"
    if name == "regions":
        return "ok" if err < 2.0 else "missed"
    return "ok" if err < 0.01 else "missed"


def run(cases, methods, seeds) -> list[dict]:
    rows = []
    for name in cases:
        for seed in (seeds if name.startswith("design") else [0]):
            problem, truth = _case(name, seed)
            for method in methods:
                problem["options"] = {"method": method}
                t0 = time.perf_counter()
                res = solver.fit(problem)
                t = time.perf_counter() - t0
                err = _error(name, res, truth)
                rows.append(dict(case=name, seed=seed, method=method, status=res.status,
                                 iterations=res.iterations, forward_solves=res.forward_solves,
                                 tangent_solves=res.diagnostics["tangent_solves"],
                                 adjoint_solves=res.diagnostics["adjoint_solves"],
                                 rejected=res.diagnostics["rejected_steps"],
                                 vertices=res.results[0].diagnostics["vertices"],
                                 time_s=t, error=err, result=_ok(name, err, t)))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="least_squares only, one seed")
    ap.add_argument("--seeds", type=int, default=3, help="random designs per design case")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead")
    args = ap.parse_args()
    methods = ["least_squares"] if args.quick else ["least_squares", "lbfgsb"]
    seeds = [0] if args.quick else list(range(args.seeds))
    cases = ["design 4x4", "design 4x4 thin", "regions", "calibration"]
    rows = run(cases, methods, seeds)
    if args.json:
        print(json.dumps(json_safe({"load_average": os.getloadavg(), "rows": rows}), indent=1))
        return
    heads = ["case", "seed", "method", "status", "iters", "forward", "tangent", "adjoint",
             "rejected", "vertices", "time_s", "error", "result"]
    cells = [[r["case"], str(r["seed"]), r["method"], r["status"], str(r["iterations"]),
              str(r["forward_solves"]), str(r["tangent_solves"]), str(r["adjoint_solves"]),
              str(r["rejected"]), str(r["vertices"]), f"{r['time_s']:.1f}",
              f"{r['error']:.2g}", r["result"]] for r in rows]
    print(f"load average {os.getloadavg()[0]:.1f}")
    print_table(heads, cells)
    design = [r for r in rows if r["case"] == "design 4x4" and r["method"] == "least_squares"]
    if design:
        worst = max(r["time_s"] for r in design)
        missed = [r for r in design if r["result"] != "ok"]
        print(f"design 4x4 (least_squares): slowest {worst:.1f} s against the {DESIGN_LIMIT_S:g} s "
              f"target; {'target met' if not missed else f'{len(missed)} of {len(design)} missed'}"
              f"; median time {np.median([r['time_s'] for r in design]):.1f} s")


if __name__ == "__main__":
    main()
