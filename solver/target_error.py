"""``mesh.target_error``: refine the mesh until the estimated curvature error is below a target.

The discretization's curvature error is about ERROR_COEFF (k h)^2 with k the curvature
(:mod:`solver.geometry.meshing`). For a target e:

1. a coarse solve at twice the size the error model gives for e with the plies' natural
   curvature (:func:`solver.mesh_size.mesh_size`);
2. the fine size from the error model with the curvature that coarse solve *measured*
   (a frustrated panel bends less than its plies want), with the margin :data:`SAFETY`
   on e, and at least :data:`MIN_RATIO` finer than the coarse one;
3. the Richardson estimate from the last two solves (ratio r = H / h,
   :func:`solver.error_estimate.richardson`); below e: done; else the next size from the
   estimate's own order, h (SAFETY e / estimate)^(1/p), at most :data:`MAX_SOLVES` solves
   in all and within the vertex limit.

The result is the finest solve's, with ``error_estimate`` from the last pair plus
``target``, ``met`` and ``refinements`` (one row per solve), and a warning when the target
was not reached. Its timing covers all the solves.
"""

from __future__ import annotations

import math
import time

from .error_estimate import RICHARDSON_ORDER, richardson
from .geometry import meshing
from .mesh_size import mesh_size
from .result import ErrorEstimate, Result
from .scene.checks import parse_scene
from .scene.limits import SceneTooLarge
from .scene.schema import Scene

__all__ = ["MAX_SOLVES", "MIN_RATIO", "SAFETY", "solve_to_target"]

#: aim at this fraction of the target (the error model and the estimate are +-20 %)
SAFETY = 0.7
#: successive sizes differ at least by this ratio (a Richardson pair closer than that
#: divides noise by a small r^p - 1)
MIN_RATIO = 1.5
#: solves in all, the coarse one included
MAX_SOLVES = 5


def _at_size(sc: Scene, h: float) -> Scene:
    mesh = sc.mesh.model_copy(update=dict(target_error=None, preset=None, size=h,
                                          estimate_error=False))
    return sc.model_copy(update=dict(mesh=mesh))


def solve_to_target(scene, simulate, *, max_vertices: int, limits=None, cancel=None, **kw):
    """Solve ``scene`` (its ``mesh.target_error`` set) on meshes refined until the
    Richardson estimate is below the target (module doc); ``simulate`` runs each solve
    with ``max_vertices`` (the vertex limit), ``limits``, ``cancel`` and ``kw``."""
    t0 = time.perf_counter()
    sc = parse_scene(scene, limits=limits)
    assert sc.mesh.target_error is not None  # the caller checked
    e = float(sc.mesh.target_error)
    limit = max_vertices
    ms = mesh_size(sc)  # the error model's mesh, as the service checks it
    est = meshing.estimate_vertices(sc, limit=limit, curvature=ms.curvature)
    if est > limit:
        raise SceneTooLarge(("mesh",), meshing.too_many_vertices(
            sc, est, limit, curvature=ms.curvature), what="vertices", count=est, limit=limit)
    h = 2.0 * ms.size
    rows: list[dict] = []
    results: list[Result] = []
    reason = None

    def run(h):
        sc_h = _at_size(sc, h)
        n = meshing.estimate_vertices(sc_h, limit=limit)
        if results and n > limit:
            return None
        r = simulate(sc_h, max_vertices=limit, limits=limits, cancel=cancel, **kw)
        results.append(r)
        rows.append(dict(size=h, vertices=int(r.diagnostics["vertices"]), status=r.status,
                         iterations=r.iterations, k1=r.summary.k1, k2=r.summary.k2,
                         relative=None, time_s=r.timing.total_s))
        return r

    coarse = run(h)
    assert coarse is not None
    estimate = None
    if coarse.status == "converged":
        k = max(abs(coarse.summary.k1), abs(coarse.summary.k2))
        kh = math.sqrt(SAFETY * e / meshing.ERROR_COEFF)
        h_next = min(kh / k if k > 0 else h, h / MIN_RATIO)
        while len(results) < MAX_SOLVES:
            if cancel is not None and cancel():
                reason = "the solve was cancelled"
                break
            fine = run(h_next)
            if fine is None:
                reason = (f"the next mesh (size {h_next:.3g}) would be over the vertex limit "
                          f"of {limit:,}")
                break
            if fine.status != "converged":
                reason = f"the solve at mesh size {h_next:.3g} ended '{fine.status}'"
                break
            prev = results[-2]
            estimate = richardson(fine.summary.model_dump(), prev, size=h_next,
                                  coarse_size=rows[-2]["size"],
                                  time_s=sum(r["time_s"] for r in rows[:-1]))
            rows[-1]["relative"] = estimate["relative"]
            if estimate["relative"] <= e and estimate["reliable"]:
                break
            h = h_next
            rel = max(estimate["relative"], 1e-300)
            h_next = min(h * (SAFETY * e / rel) ** (1.0 / RICHARDSON_ORDER), h / MIN_RATIO)
        else:
            reason = f"{MAX_SOLVES} solves did not reach it"
    else:
        reason = f"the coarse solve ended '{coarse.status}'"
    result = results[-1]
    met = estimate is not None and estimate["relative"] <= e and estimate["reliable"]
    if not met and reason is None:
        reason = "the last estimate is unreliable"
    if estimate is not None:
        estimate.update(target=e, met=met, refinements=rows)
        estimate["message"] += (f" Target {100 * e:.3g} % met after {len(rows)} solves."
                                if met else f" Target {100 * e:.3g} % not met: {reason}.")
    warnings = list(result.warnings)
    if not met:
        said = "no estimate" if estimate is None else (
            f"estimated error {100 * estimate['relative']:.3g} %")
        warnings.append(f"mesh.target_error {100 * e:.3g} % was not reached: {reason} ({said} "
                        f"on {rows[-1]['vertices']:,} vertices).")
    timing = result.timing.model_copy(update=dict(total_s=time.perf_counter() - t0))
    out = result.model_copy(update=dict(
        error_estimate=None if estimate is None else ErrorEstimate.model_validate(estimate),
        warnings=warnings, timing=timing))
    out.set_warm_start(result.warm_start())
    return out
