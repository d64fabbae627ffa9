"""How long a Hops solve may take, and whether a scene fits.

Hops waits for an answer as long as the user's Hops setting "Timeout (sec)" says
(HopsAppSettings.HTTPTimeout, 100 s unless changed, set on the HttpClient of each solve
POST); the server cannot see that setting and assumes the default. A solve is refused
when the estimated vertex count (:func:`solver.estimate_vertices`) is over the server's
synchronous limit (``MORPH_SYNC_MAX_VERTICES``, as for ``POST /v1/simulate``) or when the
time predicted for it (:func:`predicted_seconds`: the solve plus rhino3dm's mesh encoding)
is over the budget (:func:`limits`); the error points to the job API (``POST /v1/jobs``).
Close to either limit, a warning says so.
"""

from __future__ import annotations

from gh_client.inputs import MESH_PRESETS
from solver.geometry.meshing import UNCOUNTABLE

from ..config import Settings

__all__ = ["BUDGET_FRACTION", "ERROR_ESTIMATE_COST", "HOPS_TIMEOUT_S", "limits",
           "predicted_seconds", "size_check"]

#: How long Hops waits for an answer by default: its "Timeout (sec)" setting
#: (HopsAppSettings.HTTPTimeout), 100 s unless the user changed it.
HOPS_TIMEOUT_S = 100.0
#: Time of a solve with ``mesh.estimate_error`` relative to one without (1.2-1.5x); also
#: used for ``mesh.target_error`` (a coarse solve before the estimated mesh, about as much).
ERROR_ESTIMATE_COST = 1.4
#: Fraction of the timeout a predicted solve may use (the rest: queueing, transfer, Hops).
BUDGET_FRACTION = 0.8
#: Solve time model ``SOLVE_COEFF * n ** SOLVE_EXPONENT`` seconds for n vertices: a
#: two-ply plate on a 2-core machine (3k vertices 5 s, 9k 18 s, 20k 59 s).
SOLVE_COEFF = 5.1e-5
SOLVE_EXPONENT = 1.41
#: rhino3dm ``Mesh.Encode()``, seconds per vertex (0.35 s per 10k, 8 s at 200k), plus the
#: other outputs (K1, K2, Dir1 items), about as much again.
ENCODE_S_PER_VERTEX = 0.35 / 10_000
OUTPUT_S_PER_VERTEX = 0.35 / 10_000

_JOBS = ("submit the scene to the job API instead (POST /v1/jobs, see docs/service.md), "
         "which has no such time limit")


def predicted_seconds(n_vertices: float) -> float:
    """Predicted wall time of a Hops solve of ``n_vertices``: the solve and the outputs."""
    n = max(0.0, float(n_vertices))
    return SOLVE_COEFF * n ** SOLVE_EXPONENT + (ENCODE_S_PER_VERTEX + OUTPUT_S_PER_VERTEX) * n


def limits(settings: Settings) -> tuple[int, float]:
    """(vertex limit, time budget in s) of a Hops solve on a server with ``settings``: the
    synchronous limits, and the budget within both Hops' timeout and the server's."""
    timeout = min(HOPS_TIMEOUT_S, float(settings.sync_timeout_s))
    return int(settings.sync_max_vertices), BUDGET_FRACTION * timeout


def size_check(est, limit, budget, cost=1.0) -> tuple[list[str], list[str]]:
    """(errors, warnings) about the size of the solve; ``cost`` multiplies the predicted
    time (:data:`ERROR_ESTIMATE_COST` with 'Estimate error': the companion solve on a mesh
    twice as coarse)."""
    if est >= UNCOUNTABLE:
        return [f"Preset: the mesh would have an uncountable number of vertices; choose a "
                f"coarser Preset or {_JOBS}."], []
    t = cost * predicted_seconds(est)
    if est > limit or t > budget:
        why = (f"more than the limit of {limit:,} for a Hops solve" if est > limit else
               f"which would take about {t:.0f} s, more than the {budget:.0f} s a Hops "
               f"solve may take")
        return [f"Preset: the mesh would have about {est:,} vertices, {why} (Hops gives up "
                f"after {HOPS_TIMEOUT_S:.0f} s); choose a coarser Preset "
                f"('{MESH_PRESETS[0]}', or a larger edge length) or {_JOBS}."], []
    t_hi = cost * predicted_seconds(2 * est)  # the estimate is good to a factor of 2
    if est > 0.5 * limit or t_hi > budget:
        return [], [f"Preset: the mesh will have about {est:,} vertices (limit {limit:,}); the "
                    f"solve may take up to about {t_hi:.0f} s, close to what Hops waits "
                    f"({HOPS_TIMEOUT_S:.0f} s). If it times out, use a coarser Preset or the "
                    "job API (POST /v1/jobs)."]
    return [], []
