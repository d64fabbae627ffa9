"""A solver result -> the Morph component's output trees (:data:`server.hops.params.OUTPUTS`,
in order), in document units; and the answer to a request that failed.

Every output of an answer is in one branch, the request's iteration path
(:func:`server.hops.protocol.iteration_path`). Numbers are written by
:func:`server.hops.protocol.number`: a value that is not finite (NaN, infinite) is left out
of its list, with a warning naming the output and the vertices.

A request that fails gets the errors in ``errors`` and every output empty except ``Status``,
which repeats the first error. Its HTTP status says whether Hops may keep the answer: 200
for what the same request would always get (bad input, a scene over the size limits),
another status for what may go away (busy, shutting down, a timeout, an internal failure);
Hops caches 200 answers only.
"""

from __future__ import annotations

import json
import math

import numpy as np
from fastapi.responses import JSONResponse

from gh_client.results import scale_result

from .. import exports
from .params import OUTPUT_NAMES, OUTPUTS
from .protocol import ROOT_PATH, answer, ascii_text, gh_text, number, tree

__all__ = ["empty_outputs", "error_answer", "outputs_from_result", "render", "rhino_mesh",
           "status_text"]

#: How many vertex indices a warning about non-finite values lists.
SHOWN_INDICES = 8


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


def _numbers(name: str, values, warnings: list[str], what: str = "vertices") -> list[str]:
    """Finite values as Hops text; a warning for those left out."""
    datas, bad = [], []
    for i, v in enumerate(values):
        d = number(v)
        if d is None:
            bad.append(i)
        else:
            datas.append(d)
    if bad:
        _not_finite(name, bad, len(values), warnings, what)
    return datas


def _vectors(name: str, values, warnings: list[str]) -> list[str]:
    """Finite 3-vectors as Vector3d JSON (``{"X":..,"Y":..,"Z":..}``, shortest round-trip
    digits, as ``json.dumps`` writes them); a warning for those left out."""
    rows = [[float(c) for c in v] for v in values]
    datas, bad = [], []
    for i, (x, y, z) in enumerate(rows):
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            datas.append(f'{{"X":{x!r},"Y":{y!r},"Z":{z!r}}}')
        else:
            bad.append(i)
    if bad:
        _not_finite(name, bad, len(values), warnings, "vertices")
    return datas


def _not_finite(name, bad, total, warnings, what) -> None:
    if total == 1:
        warnings.append(f"{name}: the value is not a finite number (NaN or infinite), so the "
                        "output is empty.")
        return
    shown = ", ".join(str(i) for i in bad[:SHOWN_INDICES]) + (", ..." if len(bad) >
                                                                SHOWN_INDICES else "")
    warnings.append(f"{name}: {len(bad)} of {total} values are not finite numbers (NaN or "
                    f"infinite) and were left out ({what} {shown}), so the list is shorter "
                    "than the mesh's vertex list.")


def outputs_from_result(result: dict, unit: str, path: str = ROOT_PATH,
                        warnings: list[str] | None = None) -> list[dict]:
    """The output trees (OUTPUTS, in order) for a (document-unit) result, in branch
    ``path``; what had to be left out is said in ``warnings``."""
    warnings = warnings if warnings is not None else []
    f = result["fields"]
    est = result.get("error_estimate")
    mesh = rhino_mesh(result)
    return [
        tree("Mesh", "Rhino.Geometry.Mesh", [json.dumps(mesh.Encode())], path),
        tree("K1", "System.Double", _numbers("K1", f["k1"], warnings), path),
        tree("K2", "System.Double", _numbers("K2", f["k2"], warnings), path),
        tree("Dir1", "Rhino.Geometry.Vector3d", _vectors("Dir1", f["dir1"], warnings), path),
        tree("Status", "System.String", [gh_text(status_text(result, unit))], path),
        tree("Residual", "System.Double",
             _numbers("Residual", [result.get("residual", float("nan"))], warnings), path),
        tree("Error", "System.Double",
             _numbers("Error", [est["relative"]], warnings) if est else [], path),
    ]


def render(result: dict, unit: str, factor: float, path: str = ROOT_PATH
           ) -> tuple[list, list[str]]:
    """A result in scene units -> (output trees in document units, in branch ``path``;
    warnings)."""
    warnings: list[str] = []
    if factor != 1.0:
        result = scale_result(result, factor)
    status = result.get("status")
    if status != "converged":
        warnings.append(f"The solver stopped without converging ({status}): "
                        f"{result.get('message', '')}")
    warnings += [str(w) for w in result.get("warnings") or []]
    return outputs_from_result(result, unit, path, warnings), warnings


def empty_outputs(status: str, path: str = ROOT_PATH) -> list[dict]:
    """Every output empty but Status."""
    out = [tree(o["Name"], o["ResultType"], []) for o in OUTPUTS]
    out[OUTPUT_NAMES.index("Status")] = tree("Status", "System.String", [gh_text(status)],
                                             path)
    return out


def error_answer(errors, warnings=(), path: str = ROOT_PATH, status: int = 200,
                 headers=None) -> JSONResponse:
    """The answer to a request that gives no result: the errors, Status the first one.
    ``status`` 200 (the default) for an answer Hops may cache: the same request always
    gets it."""
    return answer(empty_outputs("error: " + errors[0], path), list(errors), list(warnings),
                  status=status, headers=headers)
