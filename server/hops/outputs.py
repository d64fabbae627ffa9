"""A solver result -> the Morph component's output trees (:data:`server.hops.params.OUTPUTS`,
in order), in document units; and the answer to a request that failed.

Every answer to a solve is 200, also for bad input: the message is in ``errors`` (Hops shows
nothing for a non-200 answer it cannot read). The outputs are then empty except ``Status``,
which repeats the first error.
"""

from __future__ import annotations

import json

import numpy as np
from fastapi.responses import JSONResponse

from gh_client.results import scale_result

from .. import exports
from .params import OUTPUT_NAMES, OUTPUTS
from .protocol import answer, ascii_text, number, tree

__all__ = ["empty_outputs", "error_answer", "outputs_from_result", "render", "rhino_mesh",
           "status_text"]


def rhino_mesh(result: dict):
    """The result's mid-surface as a rhino3dm Mesh (double-precision vertices), coloured by k1
    as in the 3DM export (white at 0, red +K, blue -K; K the 95th percentile of |k1|)."""
    V = np.asarray(result["mesh"]["vertices"], dtype=float).reshape(-1, 3)
    F = np.asarray(result["mesh"]["faces"], dtype=np.int64).reshape(-1, 3)
    k1 = np.nan_to_num(np.asarray(result["fields"]["k1"], dtype=float))
    return exports.rhino_mesh(V, F, exports.k1_colors(k1, exports.k1_scale(k1)))


def status_text(result: dict, unit: str) -> str:
    """The Status output: how the solve ended, the curvatures, residual, time and size."""
    s = result.get("summary") or {}
    parts = [f"{result.get('status', '?')}: {result.get('message', '')}".rstrip(": ")]
    if s:
        parts.append(f"k1 = {s.get('k1', float('nan')):.4g} 1/{unit}, "
                     f"k2 = {s.get('k2', float('nan')):.4g} 1/{unit}, "
                     f"dir1 = {s.get('dir1_angle', float('nan')):.1f} deg")
    t = (result.get("timing") or {}).get("total_s")
    parts.append(f"residual {float(result.get('residual', float('nan'))):.2e}, "
                 f"{result.get('iterations', 0)} iterations"
                 + (f", {t:.2f} s" if t is not None else "")
                 + f", {len(result['mesh']['vertices'])} vertices")
    est = result.get("error_estimate")
    if est:
        parts.append(f"estimated mesh error {100 * est['relative']:.3g} %"
                     + ("" if est.get("reliable", True) else f" ({est.get('message', '')})"))
    return ascii_text(" | ".join(parts))


def outputs_from_result(result: dict, unit: str) -> list[dict]:
    """The output trees (OUTPUTS, in order) for a (document-unit) result."""
    f = result["fields"]
    est = result.get("error_estimate")
    mesh = rhino_mesh(result)
    return [
        tree("Mesh", "Rhino.Geometry.Mesh", [json.dumps(mesh.Encode())]),
        tree("K1", "System.Double", [number(v) for v in f["k1"]]),
        tree("K2", "System.Double", [number(v) for v in f["k2"]]),
        tree("Dir1", "Rhino.Geometry.Vector3d",
             [json.dumps({"X": float(d[0]), "Y": float(d[1]), "Z": float(d[2])})
              for d in f["dir1"]]),
        tree("Status", "System.String", [json.dumps(status_text(result, unit))]),
        tree("Residual", "System.Double", [number(result.get("residual", float("nan")))]),
        tree("Error", "System.Double", [number(est["relative"])] if est else []),
    ]


def render(result: dict, unit: str, factor: float) -> tuple[list, list[str]]:
    """A result in scene units -> (output trees in document units, warnings)."""
    warnings = []
    if factor != 1.0:
        result = scale_result(result, factor)
    status = result.get("status")
    if status != "converged":
        warnings.append(f"The solver stopped without converging ({status}): "
                        f"{result.get('message', '')}")
    k = np.asarray(result["fields"]["k1"], dtype=float)
    if not np.all(np.isfinite(k)):
        warnings.append("Some curvatures are not finite (NaN).")
    return outputs_from_result(result, unit), warnings


def empty_outputs(status: str) -> list[dict]:
    """Every output empty but Status."""
    out = [tree(o["Name"], o["ResultType"], []) for o in OUTPUTS]
    out[OUTPUT_NAMES.index("Status")] = tree("Status", "System.String",
                                             [json.dumps(ascii_text(status))])
    return out


def error_answer(errors, warnings=()) -> JSONResponse:
    """The answer to a request that gives no result: the errors, Status the first one."""
    return answer(empty_outputs("error: " + errors[0]), list(errors), list(warnings))
