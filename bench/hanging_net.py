"""The generic solver on a large-deformation drape: ``solver.cases.hanging_net``.

A 45 x 45 spring net (structural and shear springs, rest length 0.97 of the spacing)
hanging from three corners under its weight, from the flat start: Newton (exact Hessian,
second-order corrected steps) against scipy's L-BFGS-B on the same energy and gradient,
to the same gradient norm, in one run; the ratio of wall times is the figure.

    python bench/hanging_net.py [--n 45] [--json FILE] [--lbfgs-max-time 300]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import scipy.optimize as opt

from solver import minimize
from solver.cases import hanging_net


def lbfgs(system, X0, fixed, target, max_time):
    """L-BFGS-B with the held DOFs as equal bounds, until |grad| (free DOFs) <= target."""
    shape, free = X0.shape, ~fixed.reshape(-1)
    x0 = X0.reshape(-1)
    bounds = [(v, v) if not f else (None, None) for v, f in zip(x0, free, strict=True)]
    state = dict(g=np.inf, reached=False)
    t0 = time.perf_counter()

    def fun(z):
        a = system.assemble(z.reshape(shape), order=1)
        g = a.gradient.reshape(-1)
        state["g"] = float(np.linalg.norm(g[free]))
        return a.energy, g

    def callback(_):
        if state["g"] <= target:
            state["reached"] = True
            raise StopIteration
        if time.perf_counter() - t0 > max_time:
            raise StopIteration

    res = opt.minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=bounds, callback=callback,
                       options=dict(maxiter=10**7, maxfun=10**8, gtol=0.0, ftol=0.0))
    return dict(nit=int(res.nit), time_s=time.perf_counter() - t0, reached=state["reached"],
                grad_norm=state["g"], energy=float(res.fun))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=45)
    ap.add_argument("--lbfgs-max-time", type=float, default=300.0)
    ap.add_argument("--json")
    args = ap.parse_args()
    system, X0, fixed = hanging_net(args.n)
    t0 = time.perf_counter()
    r = minimize(system, X0, fixed=fixed, tol=1e-8)
    t_newton = time.perf_counter() - t0
    g = system.gradient(r.x).reshape(-1)[~fixed.reshape(-1)]
    target = float(np.linalg.norm(g))
    lb = lbfgs(system, X0, fixed, target, args.lbfgs_max_time)
    ratio = lb["time_s"] / t_newton
    print(f"hanging net {args.n} x {args.n}: {system.n} vertices")
    print(f"Newton    {r.status:15s} {r.nit:6d} iterations ({r.n_corrected} corrected) "
          f"{t_newton:8.2f} s  energy {r.energy:.10g}  |grad| {target:.2e}")
    print(f"L-BFGS-B  {'reached' if lb['reached'] else 'not reached':15s} {lb['nit']:6d} "
          f"iterations {lb['time_s']:8.2f} s  energy {lb['energy']:.10g}  "
          f"|grad| {lb['grad_norm']:.2e}")
    print(f"L-BFGS-B / Newton wall time: {'>' if not lb['reached'] else ''}{ratio:.1f}x")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(
            n=args.n, newton=dict(status=r.status, nit=r.nit, corrected=r.n_corrected,
                                  time_s=t_newton, energy=r.energy),
            lbfgs=lb, ratio=ratio), indent=1))


if __name__ == "__main__":
    main()
