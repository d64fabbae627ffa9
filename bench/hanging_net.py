"""The generic solver on a large-deformation drape: ``solver.cases.hanging_net``.

A 45 x 45 spring net (structural and shear springs, rest length 0.97 of the spacing)
hanging from three corners under its weight, from the flat start: Newton (exact Hessian,
second-order corrected steps) against scipy's L-BFGS-B on the same energy and gradient,
in one run; the ratio of wall times is the figure.

The target is the gradient norm (free DOFs) where Newton stops. L-BFGS-B (``ftol=0``,
``gtol=0``) cannot always get there: once its steps change the energy by less than the
energy's round-off (|E| ~ 15 summed over ~8k springs: ~1e-15 relative) it stops with
"RELATIVE REDUCTION OF F <= FACTR*EPSMCH" (measured: at |grad| ~ 9e-8 against Newton's
~3e-8 or less; not a line-search failure). Then the comparison is made at the gradient norm
L-BFGS-B did reach (its smallest), the time Newton needed to reach the same norm (from its
per-iteration times) against the time L-BFGS-B needed: a target both reach.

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
    state = dict(g=np.inf, reached=False, best=np.inf, t_best=0.0)
    t0 = time.perf_counter()

    def fun(z):
        a = system.assemble(z.reshape(shape), order=1)
        g = a.gradient.reshape(-1)
        state["g"] = float(np.linalg.norm(g[free]))
        if state["g"] < state["best"]:  # the smallest norm reached, and when
            state["best"], state["t_best"] = state["g"], time.perf_counter() - t0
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
                grad_norm=state["g"], energy=float(res.fun), message=str(res.message),
                best_grad_norm=state["best"], best_time_s=state["t_best"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=45)
    ap.add_argument("--lbfgs-max-time", type=float, default=300.0)
    ap.add_argument("--json")
    args = ap.parse_args()
    system, X0, fixed = hanging_net(args.n)
    free = ~fixed.reshape(-1)
    trace = []  # (wall time, scaled residual) after each Newton iteration
    t0 = time.perf_counter()

    def record(info):  # the residual is |grad| of the free DOFs over the force scale
        trace.append((time.perf_counter() - t0, info["residual"]))

    r = minimize(system, X0, fixed=fixed, tol=1e-8, callback=record)
    t_newton = time.perf_counter() - t0
    g = system.gradient(r.x).reshape(-1)[free]
    target = float(np.linalg.norm(g))
    lb = lbfgs(system, X0, fixed, target, args.lbfgs_max_time)
    if lb["reached"]:
        common, t_lb, t_nt = target, lb["time_s"], t_newton
    else:  # the norm L-BFGS-B reached: Newton's time to it, against L-BFGS-B's
        common, t_lb = lb["best_grad_norm"], lb["best_time_s"]
        t_nt = next((t for t, res in trace if res * r.force_scale <= common), t_newton)
    ratio = t_lb / t_nt
    print(f"hanging net {args.n} x {args.n}: {system.n} vertices")
    print(f"Newton    {r.status:15s} {r.nit:6d} iterations ({r.n_corrected} corrected, "
          f"{r.n_factorizations} factorizations, {r.n_certified} models certified "
          f"indefinite) {t_newton:8.2f} s  energy {r.energy:.10g}  |grad| {target:.2e}")
    print(f"L-BFGS-B  {'reached' if lb['reached'] else 'not reached':15s} {lb['nit']:6d} "
          f"iterations {lb['time_s']:8.2f} s  energy {lb['energy']:.10g}  "
          f"|grad| {lb['best_grad_norm']:.2e} (smallest; stop: {lb['message']})")
    print(f"common target |grad| <= {common:.2e}: Newton {t_nt:.2f} s, L-BFGS-B {t_lb:.2f} s")
    print(f"L-BFGS-B / Newton wall time: {ratio:.1f}x")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(
            n=args.n, newton=dict(status=r.status, nit=r.nit, corrected=r.n_corrected,
                                  factorizations=r.n_factorizations,
                                  certified=r.n_certified,
                                  time_s=t_newton, energy=r.energy, grad_norm=target,
                                  time_to_common_s=t_nt),
            lbfgs=lb, common_grad_norm=common, ratio=ratio), indent=1))


if __name__ == "__main__":
    main()
