"""Discretization error of a result's summary curvatures, by Richardson extrapolation.

A solve of the same scene on a mesh coarser by the ratio r (size r h) gives S_rh; with
S_h = S + C h^p the fine solve's error is about (S_h - S_rh) / (r^p - 1). The companion of
``mesh.estimate_error`` is at r = 2; ``mesh.target_error`` pairs successive refinements
(:mod:`solver.target_error`).
"""

from __future__ import annotations

import time

from .scene.schema import Scene

__all__ = ["RICHARDSON_ORDER", "richardson", "richardson_estimate"]


#: observed order of the curvature error in h (docs/validation.md: 2.2 and 2.1 on the
#: two bilayer ribbons, 2.1 on setup 3, 1.4 on setup 4)
RICHARDSON_ORDER = 2.0


def richardson(summary: dict, coarse, *, size: float, coarse_size: float,
               time_s: float) -> dict:
    """The Richardson estimate (the ``error_estimate`` fields) of a solve of mesh size
    ``size`` and summary ``summary`` (``k1``, ``k2``) from the result ``coarse`` of the
    same scene at ``coarse_size`` > ``size``."""
    r = coarse_size / size
    f = 1.0 / (r**RICHARDSON_ORDER - 1.0)
    d1 = summary["k1"] - coarse.summary.k1
    d2 = summary["k2"] - coarse.summary.k2
    kmax = max(abs(summary["k1"]), abs(summary["k2"]))
    diff = max(abs(d1), abs(d2))
    rel = f * diff / kmax if kmax > 0.0 else 0.0
    n_coarse = int(coarse.diagnostics["vertices"])
    why = []
    if coarse.status != "converged":
        why.append(f"the companion solve ended '{coarse.status}'")
    if n_coarse < 40:
        why.append(f"the companion mesh has only {n_coarse} vertices")
    if diff > 0.5 * kmax:
        why.append(f"the two solves differ by {100 * diff / kmax:.0f} % (not in the asymptotic "
                   "range, or on different branches of a bistable panel)")
    msg = (f"Richardson (order {RICHARDSON_ORDER:g}) from a companion solve at mesh size "
           f"{coarse_size:.4g}: estimated relative curvature error {100 * rel:.3g} %")
    msg += ("; unreliable: " + "; ".join(why)) if why else "."
    return dict(relative=rel, k1=summary["k1"] + f * d1, k2=summary["k2"] + f * d2,
                coarse_k1=coarse.summary.k1, coarse_k2=coarse.summary.k2, size=size,
                coarse_size=coarse_size, coarse_vertices=n_coarse,
                coarse_status=coarse.status, order=RICHARDSON_ORDER, reliable=not why,
                time_s=time_s, message=msg)


def richardson_estimate(sc: Scene, h: float, summary: dict, simulate, **kw) -> dict:
    """Richardson estimate from a companion solve of the same scene at mesh size 2 h.

    Measured against the known errors of the accuracy study, the estimate is within
    0.9-1.2x on the bilayer ribbons (the mesh-independent finite-strain offset of a small
    plate is not a discretization error and is not estimated). ``simulate`` runs the
    companion solve with the keywords ``kw``.
    """
    t0 = time.perf_counter()
    coarse_mesh = sc.mesh.model_copy(update=dict(preset=None, size=2.0 * h, estimate_error=False,
                                                 target_error=None))
    rc = simulate(sc.model_copy(update=dict(mesh=coarse_mesh)), **kw)
    return richardson(summary, rc, size=h, coarse_size=2.0 * h,
                      time_s=time.perf_counter() - t0)
