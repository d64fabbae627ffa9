"""The Fit function at ``/hops/fit``: the top ply's fiber angles that make a panel take a
target shape (:func:`solver.fit`), within Hops' time budget.

Inputs (:data:`FIT_INPUTS`): Outline, Target (a Mesh, whose vertices are the target points,
or points; document units, any placement: they are aligned rigidly), Thickness and Shrinkage
(one value for all plies or one per ply, bottom first; the laminate has as many plies as the
longer list, at least two), Rows and Columns of the top ply's pixel grid, or Cutters and
Labels for regions (one angle per label; Labels take precedence), Material, Preset. The
plies under the top one have fibers at 0 degrees; the top ply's angles start at 45 degrees
and are fitted in [-90, 90).

Outputs (:data:`FIT_OUTPUTS`): Angles (a tree shaped like the Angles input of
``/hops/morph``: ``{p}`` one angle for each lower ply; the top ply's pixel rows ``{top;r}``,
row 0 at min y, or its region angles in ``{top}`` in the order of the labels), Mesh (the
fitted shape, coloured by k1 as Morph's), Shape error (RMS distance of the target points
over the panel diagonal), Status.

Budget: a fit is many forward solves. The solve count it may take is what fits Hops' budget
at :func:`fit_seconds_per_solve` each; fewer than :data:`MIN_SOLVES` is refused (use
``POST /v1/fits``). The fit runs in the server's worker pool and stops at the budget with
the best angles so far (Status says so).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import rhino3dm

import solver
from gh_client.inputs import (
    DEFAULT_MATERIAL,
    MATERIAL_PRESETS,
    MESH_PRESETS,
    build_scene,
)
from gh_client.results import scale_result

from .budget import HOPS_TIMEOUT_S, limits, predicted_seconds
from .curves import cutter_polylines, label_points
from .errors import HopsInputError
from .outputs import rhino_mesh
from .params import FUNCTION_SOURCE, INT32_MAX, _param
from .protocol import ROOT_PATH, Reply, ascii_text, collect, flat, gh_text, item, number, tree
from .scene import units_and_outline

__all__ = ["FIT_COMPONENT", "FIT_INPUTS", "FIT_INPUT_NAMES", "FIT_OUTPUTS", "FIT_URI",
           "FitRequest", "budget_check", "empty_fit_outputs", "fit_metadata",
           "fit_seconds_per_solve", "prepare_fit", "render_fit"]

FIT_COMPONENT = "fit"
FIT_URI = FUNCTION_SOURCE + "/" + FIT_COMPONENT
#: the top ply's start angle, degrees
START_ANGLE = 45.0
DEFAULT_GRID = 4
#: a fit that cannot afford this many forward solves in the budget is refused
MIN_SOLVES = 20
#: at most this many forward solves in a Hops fit
MAX_SOLVES = 300
#: at most this many target points (more are thinned evenly)
MAX_TARGET_POINTS = 2000

FIT_DESCRIPTION = ("Fit: the top ply's fiber angles (a pixel grid, or one per region) that "
                   "make the panel take the Target shape. Small panels within Hops' time; "
                   "larger fits belong in the job API (POST /v1/fits).")

FIT_INPUTS = [
    _param("Outline", "O", "The flat panel: a closed planar curve parallel to the XY plane, "
           "or a planar surface / Brep (inner boundaries are holes).", "Geometry",
           "Rhino.Geometry.GeometryBase", "item"),
    _param("Target", "Tg", "The wanted shape: a Mesh (its vertices are the target points) or "
           "points on it, in document units and any placement (the fit aligns them).",
           "Geometry", "Rhino.Geometry.GeometryBase", "list"),
    _param("Thickness", "T", "Each ply's thickness in document units, bottom ply first; one "
           "value for all plies.", "Number", "System.Double", "list"),
    _param("Shrinkage", "S", "Each ply's curing shrinkage across its fibers as a fraction "
           "(0.01 = 1 %), bottom first; one value for all plies. The laminate has as many "
           "plies as the longer of Thickness and Shrinkage, at least two.", "Number",
           "System.Double", "list"),
    _param("Rows", "R", "Rows of the top ply's pixel grid (along y).", "Integer",
           "System.Int32", "item", default=DEFAULT_GRID),
    _param("Columns", "Co", "Columns of the top ply's pixel grid (along x).", "Integer",
           "System.Int32", "item", default=DEFAULT_GRID),
    _param("Cutters", "C", "Optional curves that split the top ply into regions (with "
           "Labels instead of the pixel grid).", "Curve", "Rhino.Geometry.Curve", "list",
           optional=True),
    _param("Labels", "L", "Optional label points, one inside each region: the top ply gets "
           "one fitted angle per label instead of the pixel grid.", "Point",
           "Rhino.Geometry.Point3d", "list", optional=True),
    _param("Material", "M", f"Material preset ({', '.join(MATERIAL_PRESETS)}) or a JSON "
           "object of constants.", "Text", "System.String", "item", default=DEFAULT_MATERIAL),
    _param("Preset", "P", f"Mesh fineness: {', '.join(MESH_PRESETS)}, or an edge length in "
           "document units. A fit solves the panel many times: keep it coarse.", "Text",
           "System.String", "item", default=MESH_PRESETS[0]),
]

FIT_OUTPUTS = [
    {"Name": name, "Nickname": nick, "Description": desc, "ParamType": ptype,
     "ResultType": rtype, "AtLeast": 1, "AtMost": 1 if access == "item" else INT32_MAX}
    for name, nick, desc, ptype, rtype, access in [
        ("Angles", "A", "The fitted fiber angles, a tree for Morph's Angles input: {p} for "
         "each lower ply (0 degrees), the top ply's pixel rows {top;r} (row 0 at min y) or "
         "its region angles {top} in the order of the labels.", "Number", "System.Double",
         "tree"),
        ("Mesh", "Mesh", "The fitted panel's shape, vertex-coloured by k1 as Morph's.",
         "Mesh", "Rhino.Geometry.Mesh", "item"),
        ("Shape error", "E", "RMS distance of the target points to the fitted shape, over "
         "the panel's diagonal (0.01 = 1 %).", "Number", "System.Double", "item"),
        ("Status", "Status", "How the fit ended (or what is wrong with an input).", "Text",
         "System.String", "item"),
    ]
]

FIT_INPUT_NAMES = [p["Name"] for p in FIT_INPUTS]
FIT_OUTPUT_NAMES = [p["Name"] for p in FIT_OUTPUTS]


def fit_metadata() -> dict:
    """The Hops description of ``/hops/fit``; ``Uri`` relative to :data:`FUNCTION_SOURCE`."""
    return {"Uri": FIT_URI[len(FUNCTION_SOURCE):], "Name": FIT_COMPONENT, "Nickname": "Fit",
            "Description": FIT_DESCRIPTION, "Category": "Morph", "Subcategory": "Design",
            "Inputs": FIT_INPUTS, "Outputs": FIT_OUTPUTS}


def fit_seconds_per_solve(n_vertices: float) -> float:
    """Predicted seconds per forward solve of a fit (the warm solve, the derivatives and the
    alignment; measured: about three cold solves' time on the budget's model, plus 0.05 s)."""
    return 3.0 * predicted_seconds(n_vertices) + 0.05


@dataclass
class FitRequest:
    """A checked Hops fit request."""

    problem: dict
    unit: str
    factor: float  # scene length = factor * document length
    estimate: int
    top: int  # the top ply's index
    n_plies: int
    mode: str  # "pixels" | "regions"
    warnings: list[str]


def _target_points(items, warnings) -> np.ndarray:
    pts: list = []
    for i, g in enumerate(items):
        if isinstance(g, rhino3dm.Mesh):
            verts = g.Vertices
            n = len(verts)  # type: ignore[arg-type]  # the stubs miss __len__
            pts += [(p.X, p.Y, p.Z) for p in (verts.Point3dAt(j) for j in range(n))]
        elif isinstance(g, rhino3dm.Point):
            pts.append((g.Location.X, g.Location.Y, g.Location.Z))
        elif isinstance(g, (tuple, list)) and len(g) == 3:
            pts.append(tuple(g))
        else:
            raise HopsInputError(f"Target[{i}]: is not a mesh or a point; give the wanted "
                                 "shape as a Mesh or as points.")
    P = np.asarray(pts, dtype=float).reshape(-1, 3)
    if len(P) < 3:
        raise HopsInputError("Target: needs at least 3 points (a Mesh, or points on the "
                             "wanted shape).")
    if not np.all(np.isfinite(P)):
        raise HopsInputError("Target: has points that are not finite numbers.")
    if len(P) > MAX_TARGET_POINTS:
        keep = np.linspace(0, len(P) - 1, MAX_TARGET_POINTS).round().astype(int)
        warnings.append(f"Target: {len(P):,} points; {MAX_TARGET_POINTS:,} of them, evenly "
                        "spread over the list, were used.")
        P = P[np.unique(keep)]
    return P


def _count(value, name) -> int:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise HopsInputError(f"{name}: must be a whole number, not {value!r}.") from None
    if not (math.isfinite(x) and x == int(x) and 1 <= x <= 64):
        raise HopsInputError(f"{name}: must be a whole number from 1 to 64, not {value!r}.")
    return int(x)


def prepare_fit(payload: dict, reply: Reply, settings) -> FitRequest:
    """A Hops request (the parsed body) -> the fit problem. Raises
    :class:`HopsInputError`, :class:`gh_client.inputs.SceneInputError` or
    :class:`solver.SceneError`."""
    warnings = reply.warnings
    inputs, w = collect(payload.get("values"), names=FIT_INPUT_NAMES, component="Fit")
    warnings += w
    fr = units_and_outline(payload, inputs, warnings)
    raw_units, label, factor, tol, rings = fr.units, fr.label, fr.factor, fr.tolerance, fr.rings
    target = _target_points(flat(inputs, "Target"), warnings)
    thickness, shrinkage = flat(inputs, "Thickness"), flat(inputs, "Shrinkage")
    if not thickness:
        raise HopsInputError("Thickness: no value; give each ply's thickness (one value for "
                             "all plies or one per ply, bottom first).")
    if not shrinkage:
        raise HopsInputError("Shrinkage: no value; give each ply's shrinkage as a fraction "
                             "(0.01 = 1 %; one value for all plies or one per ply).")
    n = max(2, len(thickness), len(shrinkage))
    top = n - 1
    cutters = cutter_polylines(flat(inputs, "Cutters"), tol, warnings)
    labels = label_points(flat(inputs, "Labels"))
    angles: dict = {f"{{{p}}}": [0.0] for p in range(top)}
    if labels:
        mode = "regions"
        angles[f"{{{top}}}"] = [START_ANGLE] * len(labels)
    else:
        mode = "pixels"
        if cutters:
            warnings.append("Cutters: without Labels the top ply is a pixel grid; the cutters "
                            "were not used.")
            cutters = []
        rows = _count(item(inputs, "Rows", warnings, DEFAULT_GRID), "Rows")
        cols = _count(item(inputs, "Columns", warnings, DEFAULT_GRID), "Columns")
        for r in range(rows):
            angles[f"{{{top};{r}}}"] = [START_ANGLE] * cols
    material = item(inputs, "Material", warnings, DEFAULT_MATERIAL)
    if isinstance(material, str) and not material.strip():
        material = DEFAULT_MATERIAL
    preset = item(inputs, "Preset", warnings, MESH_PRESETS[0])
    if isinstance(preset, str) and not preset.strip():
        preset = MESH_PRESETS[0]
    scene = build_scene(
        outline=[[list(p) for p in r] for r in rings], angles=angles,
        thickness=thickness, shrinkage=shrinkage, material=material,
        cutters=[[list(p) for p in c] for c in cutters] or None,
        labels=[list(p) for p in labels] or None, preset=preset, units=raw_units)
    parsed = solver.parse_scene(scene)
    est = solver.estimate_vertices(parsed)
    if mode == "pixels":
        vary = [{"path": f"/plies/{top}/fibers/angles", "lower": -90, "upper": 90}]
    else:
        vary = [{"path": f"/plies/{top}/fibers/regions/{k}/angle", "lower": -90, "upper": 90}
                for k in range(len(scene["plies"][top]["fibers"]["regions"]))]
    problem = {"version": 1, "scenes": [scene],
               "targets": [{"kind": "surface", "vertices": (target * factor).tolist()}],
               "vary": vary, "options": {}}
    return FitRequest(problem, label, factor, est, top, n, mode, warnings)


def budget_check(req: FitRequest, settings) -> tuple[list[str], float, int]:
    """(errors, time budget s, forward solves allowed) of a Hops fit."""
    limit, budget = limits(settings)
    if req.estimate > limit:
        return [f"Preset: the mesh would have about {req.estimate:,} vertices, more than the "
                f"limit of {limit:,} for a Hops solve; choose a coarser Preset or submit the "
                "fit to the job API (POST /v1/fits)."], budget, 0
    per = fit_seconds_per_solve(req.estimate)
    solves = int(budget // per)
    if solves < MIN_SOLVES:
        return [f"Preset: a fit on a mesh of about {req.estimate:,} vertices takes about "
                f"{per:.1f} s per solve, so only {solves} solves fit in the {budget:.0f} s a "
                f"Hops solve may take (Hops gives up after {HOPS_TIMEOUT_S:.0f} s; a fit "
                f"needs {MIN_SOLVES} or more); choose a coarser Preset or submit the fit to "
                "the job API (POST /v1/fits)."], budget, solves
    return [], budget, min(solves, MAX_SOLVES)


def _angle_tree(req: FitRequest, values: dict, path: str) -> dict:
    """The Angles output: branches {p} (lower plies), {top;r} or {top}."""
    base = path.strip("{}")
    prefix = "" if path == ROOT_PATH else base + ";"
    inner: dict = {}
    for p in range(req.top):
        inner["{" + prefix + str(p) + "}"] = [0.0]
    if req.mode == "pixels":
        for r, row in enumerate(values[f"/plies/{req.top}/fibers/angles"]):
            inner["{" + prefix + f"{req.top};{r}" + "}"] = [float(a) for a in row]
    else:
        keys = sorted((k for k in values if k.startswith(f"/plies/{req.top}/fibers/regions/")),
                      key=lambda k: int(k.split("/")[5]))
        inner["{" + prefix + str(req.top) + "}"] = [float(values[k]) for k in keys]
    return {"ParamName": "Angles", "InnerTree": {
        k: [{"type": "System.Double", "data": number(v)} for v in vals if number(v) is not None]
        for k, vals in inner.items()}}


def render_fit(req: FitRequest, fit: dict, path: str = ROOT_PATH) -> tuple[list, list[str]]:
    """A FitResult dict (scene units) -> (output trees in document units, warnings)."""
    warnings: list[str] = []
    res = fit["results"][0] if fit.get("results") else None
    if res is not None and req.factor != 1.0:
        res = scale_result(res, req.factor)
    err = fit.get("shape_error")
    if fit.get("status") != "converged":
        warnings.append(f"The fit stopped before converging ({fit.get('status')}): "
                        f"{fit.get('message', '')}")
    status = f"{fit.get('status')}: {fit.get('message', '')}"
    if fit.get("status") == "cancelled":
        status = ("stopped at the Hops time budget with the best angles so far: "
                  + fit.get("message", ""))
    out = [
        _angle_tree(req, fit["values"], path),
        tree("Mesh", "Rhino.Geometry.Mesh",
             [json.dumps(rhino_mesh(res).Encode())] if res is not None else [], path),
        tree("Shape error", "System.Double",
             [d for d in [number(err)] if d is not None] if err is not None else [], path),
        tree("Status", "System.String", [gh_text(ascii_text(status))], path),
    ]
    return out, warnings


def empty_fit_outputs(status: str, path: str = ROOT_PATH) -> list[dict]:
    """Every output empty but Status."""
    out = [tree(o["Name"], o["ResultType"], []) for o in FIT_OUTPUTS]
    out[FIT_OUTPUT_NAMES.index("Status")] = tree("Status", "System.String", [gh_text(status)],
                                                 path)
    return out
