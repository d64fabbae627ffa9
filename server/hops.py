"""Grasshopper Hops: the Morph component as a Hops function at ``/hops/morph``.

Include it with ``app.include_router(hops.router)``. Routes (no prefix):

- ``GET /hops`` - the list of components this server offers (one: ``/hops/morph``).
- ``GET /hops/morph`` - the component's metadata: ``Description``, ``Inputs`` and ``Outputs``
  (each ``Name``, ``Nickname``, ``Description``, ``ParamType``, ``ResultType``, ``AtLeast``,
  ``AtMost``; inputs also ``Default``), the shape ``ghhops_server`` emits.
- ``POST /hops/solve``, ``POST /solve`` and ``POST /hops/morph`` - a solve. Hops posts to the
  component's URL with its last segment replaced by ``solve`` (``.../hops/solve`` for
  ``.../hops/morph``); ``ghhops_server``'s legacy route is ``/solve`` at the root. The body's
  ``pointer`` names the component (``"morph"``, ``"hops/morph"``, ``"/hops/morph"`` or the
  full URL; missing means morph).

The wire format is Resthopper's (what Hops sends and reads): ``{"pointer", "values":
[{"ParamName", "InnerTree": {"{0}": [{"type", "data"}, ...]}}], "absolutetolerance",
"angletolerance", "modelunits", ...}``. ``data`` is always a string: JSON text of a number
or a string, ``{"X","Y","Z"}`` for points and vectors, or for geometry the rhino3dm /
RhinoCommon JSON encoding (``{"version", "archive3dm", "opennurbs", "data"}``). Item and list
inputs arrive in one branch (``"0"`` or ``"{0}"``), tree inputs with Grasshopper paths
(``"{0}"``, ``"{1;2}"``). The answer: ``{"values": [one tree per output], "errors":
[...], "warnings": [...]}``; Hops shows errors and warnings on the component.

Every answer to a solve is 200, also for bad input: the message is in ``errors`` (Hops shows
nothing for a non-200 answer it cannot read). The outputs are then empty except ``Status``,
which repeats the first error.

Inputs are turned into a scene by :func:`gh_client.scene.build_scene` (the Morph component's
rules: the Angles tree, per-ply lists, units), so the Hops function and the Morph component
read the same inputs the same way. Curves are sampled here with rhino3dm, within the
request's ``absolutetolerance``.

Units: the scene knows mm, cm and m; a document in inches or feet is sent in cm and the
result converted back, so outputs are in document units and curvatures in 1/document unit.

Time: Hops waits 100 s for an answer (.NET ``HttpClient``'s default timeout). A solve is
refused when the estimated vertex count (:func:`solver.meshing.estimate_vertices`) is over
the server's synchronous limit (``MORPH_SYNC_MAX_VERTICES``, as for ``POST /v1/simulate``) or
when the time predicted for it (:func:`predicted_seconds`: the solve plus rhino3dm's mesh
encoding, about 0.35 s per 10k vertices) is over the budget; the error points to the job API
(``POST /v1/jobs``). Close to either limit, a warning says so.

Solves run in the server's worker pool (:meth:`server.service.SolveService.solve`, so the
event loop never blocks and the server's limits apply); when the router is mounted on an app
without the service (tests, embedding), ``solver.simulate`` runs in a thread.
"""

from __future__ import annotations

import asyncio
import json
import math
import time

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

__all__ = [
    "COMPONENT",
    "HOPS_TIMEOUT_S",
    "INPUTS",
    "OUTPUTS",
    "component_metadata",
    "predicted_seconds",
    "router",
    "solve_payload",
]

router = APIRouter(tags=["hops"])

COMPONENT = "morph"
COMPONENT_URI = "/hops/morph"

#: How long Hops waits for an answer: .NET HttpClient's default ``Timeout`` (100 s).
HOPS_TIMEOUT_S = 100.0
#: Time of a solve with ``mesh.estimate_error`` relative to one without (measured 1.2-1.5x)
ERROR_ESTIMATE_COST = 1.4
#: Fraction of the timeout a predicted solve may use (the rest: queueing, transfer, Hops).
BUDGET_FRACTION = 0.8
#: Vertex limit when the app has no settings (the default of MORPH_SYNC_MAX_VERTICES).
DEFAULT_MAX_VERTICES = 5_000
#: Solve time model ``SOLVE_COEFF * n ** SOLVE_EXPONENT`` seconds for n vertices: a
#: two-ply plate measured on a 2-core machine (3k vertices 5 s, 9k 18 s, 20k 59 s).
SOLVE_COEFF = 5.1e-5
SOLVE_EXPONENT = 1.41
#: rhino3dm ``Mesh.Encode()``, seconds per vertex (0.35 s per 10k, 8 s at 200k), plus the
#: other outputs (K1, K2, Dir1 items), about as much again.
ENCODE_S_PER_VERTEX = 0.35 / 10_000
OUTPUT_S_PER_VERTEX = 0.35 / 10_000
#: Curves are sampled within the request's absolutetolerance, clamped to this range
#: relative to the curve's size (bounding-box diagonal); 1e-3 when no tolerance is given.
REL_TOLERANCE_DEFAULT = 1e-3
REL_TOLERANCE_MIN = 1e-7
REL_TOLERANCE_MAX = 1e-2
#: Most points one curve is sampled into; beyond it the tolerance is loosened (warning).
MAX_CURVE_POINTS = 20_000

DEFAULT_MATERIAL = "carbon_epoxy"
DEFAULT_PRESET = "preview"
INT32_MAX = 2147483647

_UNIT_LABEL = {"millimeters": "mm", "centimeters": "cm", "meters": "m", "inches": "in",
               "feet": "ft", "mm": "mm", "cm": "cm", "m": "m", "in": "in", "ft": "ft",
               "inch": "in", "foot": "ft", "millimeter": "mm", "centimeter": "cm",
               "meter": "m"}


# -- the component ----------------------------------------------------------------------------


def _param(name, nickname, description, param_type, result_type, access, default=None,
           optional=False):
    at_least, at_most = {"item": (1, 1), "list": (1, INT32_MAX), "tree": (-1, -1)}[access]
    if optional and access == "list":
        at_least = 0  # Hops marks the input optional (and does not warn on an empty list)
    return {"Name": name, "Nickname": nickname, "Description": description,
            "ParamType": param_type, "ResultType": result_type,
            "AtLeast": at_least, "AtMost": at_most, "Default": default}


INPUTS = [
    _param("Outline", "O", "The flat panel: a closed planar curve drawn parallel to the XY "
           "plane, or a planar surface / Brep (its outer boundary is the outline, its inner "
           "boundaries are holes). Curves are sampled within the document tolerance.",
           "Geometry", "Rhino.Geometry.GeometryBase", "item"),
    _param("Cutters", "C", "Optional curves that split the panel into regions (open ones "
           "cross the outline from edge to edge; closed ones cut out an island).",
           "Curve", "Rhino.Geometry.Curve", "list", optional=True),
    _param("Labels", "L", "Optional label points, one inside each region, in the order of "
           "the angles given for the regions.", "Point", "Rhino.Geometry.Point3d", "list",
           optional=True),
    _param("Thickness", "T", "Each ply's thickness in document units, bottom ply first; one "
           "value for all plies.", "Number", "System.Double", "list"),
    _param("Shrinkage", "S", "Each ply's curing shrinkage across its fibers as a fraction "
           "(0.01 = 1 %, 0 = passive ply), bottom ply first; one value for all plies.",
           "Number", "System.Double", "list"),
    _param("Angles", "A", "Fiber angles in degrees from +x, one branch per ply ({0} = bottom): "
           "one value = uniform; one value per label point = regions; branches {p;0}, {p;1}, "
           "... = rows of a pixel matrix (row 0 at min y).", "Number", "System.Double", "tree"),
    _param("Material", "M", "Material preset (carbon_epoxy, glass_epoxy, aramid_epoxy, "
           "isotropic_resin) or a JSON object of constants.", "Text", "System.String", "item",
           default=DEFAULT_MATERIAL),
    _param("Preset", "P", "Mesh fineness: preview, default or accurate, or an edge length in "
           "document units.", "Text", "System.String", "item", default=DEFAULT_PRESET),
    _param("Estimate error", "E", "Optional: true also solves on a mesh twice as coarse and "
           "returns the estimated curvature error of this mesh in 'Error' (about 1.2-1.5x the "
           "time).", "Boolean", "System.Boolean", "item", default=False),
]

OUTPUTS = [
    {"Name": name, "Nickname": nick, "Description": desc, "ParamType": ptype,
     "ResultType": rtype, "AtLeast": 1, "AtMost": 1 if access == "item" else INT32_MAX}
    for name, nick, desc, ptype, rtype, access in [
        ("Mesh", "Mesh", "The cured shape (the laminate's mid-surface), vertex-coloured by k1: "
         "red bends toward the top ply, blue away, white is flat.", "Mesh",
         "Rhino.Geometry.Mesh", "item"),
        ("K1", "K1", "Larger principal curvature at each mesh vertex, 1/document unit.",
         "Number", "System.Double", "list"),
        ("K2", "K2", "Smaller principal curvature at each mesh vertex, 1/document unit.",
         "Number", "System.Double", "list"),
        ("Dir1", "Dir1", "Unit direction of K1 at each mesh vertex.", "Vector",
         "Rhino.Geometry.Vector3d", "list"),
        ("Status", "Status", "What the solver found (or what is wrong with an input).",
         "Text", "System.String", "item"),
        ("Residual", "Residual", "Remaining force imbalance, relative (about 1e-8 or less when "
         "converged).", "Number", "System.Double", "item"),
        ("Error", "Error", "Estimated relative error of the curvature from the mesh (0.01 = "
         "1 %), when 'Estimate error' is true; empty otherwise.", "Number", "System.Double",
         "item"),
    ]
]

INPUT_NAMES = [p["Name"] for p in INPUTS]
OUTPUT_NAMES = [p["Name"] for p in OUTPUTS]

DESCRIPTION = ("Morph: the cured shape of a self-morphing fiber-composite panel, with its "
               "principal curvatures. Small panels here; large ones belong in the job API "
               "(POST /v1/jobs).")


def component_metadata() -> dict:
    """The Hops description of ``/hops/morph``."""
    return {"Uri": COMPONENT_URI, "Name": COMPONENT, "Nickname": "Morph",
            "Description": DESCRIPTION, "Category": "Morph", "Subcategory": "Simulation",
            "Inputs": INPUTS, "Outputs": OUTPUTS}


@router.get("/hops", summary="Hops: the components this server offers")
async def hops_list() -> list:
    return [component_metadata()]


@router.get(COMPONENT_URI, summary="Hops: the Morph component's inputs and outputs")
async def hops_morph() -> dict:
    return component_metadata()


_SOLVE_DOC = dict(
    summary="Hops: solve the Morph component",
    description="Resthopper request (`values`, `modelunits`, `absolutetolerance`) -> "
                "`{values, errors, warnings}`. Always 200: bad input comes back in `errors`.",
)


@router.post(COMPONENT_URI, **_SOLVE_DOC)
async def hops_solve_direct(request: Request):
    return await _solve_endpoint(request, check_pointer=False)


@router.post("/hops/solve", **_SOLVE_DOC)
async def hops_solve(request: Request):
    return await _solve_endpoint(request, check_pointer=True)


@router.post("/solve", **_SOLVE_DOC)
async def hops_solve_root(request: Request):
    return await _solve_endpoint(request, check_pointer=True)


# -- errors -----------------------------------------------------------------------------------


class HopsInputError(ValueError):
    """A bad input; the message starts with the input's name."""


def _sentence(text: str) -> str:
    text = " ".join(str(text).split())
    return text if text.endswith((".", "!", "?")) else text + "."


def _input_label(path) -> str:
    """A scene path -> the component input it came from, e.g. ``Thickness[1]``."""
    path = [p for p in path if p != "body"]
    if not path:
        return "Scene"
    head = path[0]
    if head == "surface":
        return "Outline"
    if head == "mesh":
        return "Preset"
    if head == "units":
        return "Units"
    if head == "plies" and len(path) >= 2 and isinstance(path[1], int):
        p = path[1]
        rest = path[2:]
        if not rest:
            return f"Ply {p}"
        key = rest[0]
        if key == "thickness":
            return f"Thickness[{p}]"
        if key == "shrinkage":
            return f"Shrinkage[{p}]"
        if key == "material":
            return "Material"
        if key == "fibers":
            if len(rest) >= 3 and rest[1] == "cutters" and isinstance(rest[2], int):
                return f"Cutters[{rest[2]}]"
            if len(rest) >= 3 and rest[1] == "regions" and isinstance(rest[2], int):
                if len(rest) >= 4 and rest[3] == "angle":
                    return f"Angles{{{p}}}"
                return f"Labels[{rest[2]}]"
            return f"Angles{{{p}}}"
        return f"Ply {p}"
    return str(head)


def _detail_messages(detail) -> list[str]:
    """FastAPI-style detail entries (schema and scene errors) -> "Input: sentence" texts."""
    from solver.errors import format_path

    out = []
    for d in detail or []:
        loc = [x for x in d.get("loc", []) if x != "body"]
        msg = str(d.get("msg", "")).strip()
        prefix = format_path(loc) if loc else ""
        if prefix and msg.startswith(prefix):
            msg = msg[len(prefix):].lstrip(" :")
        text = f"{_input_label(loc)}: {_sentence(msg or 'is not valid')}"
        if text not in out:  # the same preset error once, not once per ply
            out.append(text)
    return out


# -- reading the request ----------------------------------------------------------------------


def _parse_key(key):
    from gh_client.scene import SceneInputError, parse_path

    try:
        return parse_path(key)
    except SceneInputError:
        return None


def _branches(tree) -> list[tuple[str, list]]:
    """An ``InnerTree`` -> ``[(key, items)]`` in path order (unreadable keys last)."""
    if not isinstance(tree, dict):
        return []
    items = [(str(k), v if isinstance(v, list) else [v]) for k, v in tree.items()]
    return sorted(items, key=lambda kv: (_parse_key(kv[0]) is None, _parse_key(kv[0]) or ()))


def _decode_geometry(value, type_name, input_name):
    import rhino3dm

    try:
        obj = rhino3dm.CommonObject.Decode(value)
    except Exception:  # rhino3dm raises various types on bad archives
        obj = None
    if obj is None:
        raise HopsInputError(f"{input_name}: could not read the geometry sent as "
                             f"{type_name or 'geometry'}; send a curve, surface or Brep.")
    return obj


def _value(item, input_name):
    """One ``{"type", "data"}`` item -> a Python value (number, text, (x, y, z), geometry)."""
    if not isinstance(item, dict):
        return item
    type_name = str(item.get("type") or "")
    data = item.get("data")
    value = data
    if isinstance(data, str):
        try:
            value = json.loads(data)
        except ValueError:
            value = data
    if isinstance(value, dict):
        if {"X", "Y", "Z"} <= set(value):
            return (value["X"], value["Y"], value["Z"])
        if "archive3dm" in value or "opennurbs" in value:
            return _decode_geometry(value, type_name, input_name)
    return value


def _collect(values) -> tuple[dict, list[str]]:
    """``values`` -> ({input name: [(key, [python values])]}, warnings)."""
    if not isinstance(values, list):
        raise HopsInputError("Request: 'values' must be a list of inputs "
                             "({\"ParamName\", \"InnerTree\"}).")
    out: dict = {}
    warnings = []
    for entry in values:
        if not isinstance(entry, dict):
            continue
        name = str(entry.get("ParamName") or "")
        if name.startswith("RH_IN:"):
            name = name.split(":")[-1]
        if name not in INPUT_NAMES:
            warnings.append(f"Input '{name}' is not an input of Morph; it was ignored.")
            continue
        out[name] = [(k, [_value(v, name) for v in items])
                     for k, items in _branches(entry.get("InnerTree"))]
    return out, warnings


def _flat(inputs, name) -> list:
    return [v for _, items in inputs.get(name, []) for v in items if v is not None]


def _item(inputs, name, warnings, default=None):
    vals = _flat(inputs, name)
    if not vals:
        return default
    if len(vals) > 1:
        warnings.append(f"{name}: takes one value; the first of {len(vals)} was used.")
    return vals[0]


# -- curves and Breps -> points ---------------------------------------------------------------


def _xyz(p) -> tuple[float, float, float]:
    return (float(p.X), float(p.Y), float(p.Z))


def _size(geom) -> float:
    try:
        bb = geom.GetBoundingBox()
        a, b = _xyz(bb.Min), _xyz(bb.Max)
        d = math.dist(a, b)
        return d if math.isfinite(d) else 0.0
    except Exception:
        return 0.0


def _chord_distance(p, a, b) -> float:
    """Distance from point ``p`` to the segment ``a``-``b`` (3D tuples)."""
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ap = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    den = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]
    t = 0.0 if den <= 0.0 else min(1.0, max(0.0, (ap[0] * ab[0] + ap[1] * ab[1]
                                                  + ap[2] * ab[2]) / den))
    return math.dist(p, (a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]))


class _TooManyPoints(Exception):
    pass


def _breakpoints(curve) -> list[float]:
    t0, t1 = float(curve.Domain.T0), float(curve.Domain.T1)
    ts = [t0, t1]
    knots = getattr(curve, "Knots", None)
    if knots is not None:
        try:
            ts += [float(knots[i]) for i in range(len(knots))]
        except Exception:
            pass
    ts = sorted(t for t in set(ts) if t0 <= t <= t1)
    out = [ts[0]]
    for t in ts[1:]:
        if t - out[-1] > 1e-12 * max(1.0, abs(t1 - t0)):
            out.append(t)
    if len(out) < 2:
        out = [t0, t1]
    return out


def _sample_smooth(curve, tol, budget) -> list[tuple]:
    """Adaptive chord sampling: split a span until the points at 1/4, 1/2, 3/4 lie within
    ``tol`` of the chord. Spans start at the curve's knots (corners land on points)."""
    nurbs = None
    try:
        nurbs = curve.ToNurbsCurve()
    except Exception:
        nurbs = None
    c = nurbs if nurbs is not None else curve
    ts = _breakpoints(c)
    if (nurbs is None or c.Degree > 1) and len(ts) < 5:
        t0, t1 = ts[0], ts[-1]
        ts = [t0 + (t1 - t0) * i / 4 for i in range(5)]
    at = c.PointAt
    pts = [_xyz(at(ts[0]))]
    for a, b in zip(ts[:-1], ts[1:], strict=True):
        pa, pb = _xyz(at(a)), _xyz(at(b))
        if c.Degree == 1:
            pts.append(pb)
            continue
        stack = [(a, pa, b, pb, 0)]
        while stack:
            a0, p0, b0, p1, depth = stack.pop()
            m = 0.5 * (a0 + b0)
            pm = _xyz(at(m))
            dev = max(_chord_distance(pm, p0, p1),
                      _chord_distance(_xyz(at(a0 + 0.25 * (b0 - a0))), p0, p1),
                      _chord_distance(_xyz(at(a0 + 0.75 * (b0 - a0))), p0, p1))
            if dev <= tol or depth >= 30:
                pts.append(p1)
                if len(pts) > budget:
                    raise _TooManyPoints()
            else:  # right half last on the stack: the left half is emitted first
                stack.append((m, pm, b0, p1, depth + 1))
                stack.append((a0, p0, m, pm, depth + 1))
    return pts


def _sample(curve, tol, budget=MAX_CURVE_POINTS) -> list[tuple]:
    """The curve as points from its start to its end (a closed curve ends at its start)."""
    import rhino3dm

    if isinstance(curve, rhino3dm.PolyCurve):
        segs = []
        try:
            segs = [s for s in curve.Explode() if s is not None]
        except Exception:
            segs = []
        if segs:
            pts: list[tuple] = []
            for s in segs:
                sp = _sample(s, tol, budget)
                pts.extend(sp[1:] if pts and math.dist(pts[-1], sp[0]) <= tol else sp)
                if len(pts) > budget:
                    raise _TooManyPoints()
            return pts
    try:
        pl = curve.TryGetPolyline()
    except Exception:
        pl = None
    if pl is not None and pl.Count >= 2:
        return [_xyz(pl[i]) for i in range(pl.Count)]
    return _sample_smooth(curve, tol, budget)


def _tolerance(request_tol, size) -> float:
    size = size if size > 0 else 1.0
    tol = request_tol if request_tol and request_tol > 0 else REL_TOLERANCE_DEFAULT * size
    return min(max(tol, REL_TOLERANCE_MIN * size), REL_TOLERANCE_MAX * size)


def _curve_points(curve, request_tol, input_name, what, warnings) -> list[tuple]:
    tol = _tolerance(request_tol, _size(curve))
    for _ in range(4):
        try:
            return _sample(curve, tol)
        except _TooManyPoints:
            tol *= 10.0
    warnings.append(f"{input_name}: {what} needs more than {MAX_CURVE_POINTS:,} points at the "
                    f"document tolerance; it was sampled at {tol:g} instead.")
    return _sample(curve, tol, budget=10 * MAX_CURVE_POINTS)


def _closed_ring(pts, curve, tol, input_name, what) -> list[tuple]:
    gap = math.dist(pts[0], pts[-1])
    if not bool(getattr(curve, "IsClosed", False)) and gap > tol:
        raise HopsInputError(
            f"{input_name}: {what} is not closed (its ends are {gap:.4g} apart); the outline "
            "must be a closed planar curve (Join its pieces or close it).")
    return pts[:-1] if gap <= tol and len(pts) > 1 else pts


def _chain(polylines, tol) -> list[list[tuple]]:
    """Edge polylines -> closed rings, joined end to end."""
    left = [list(p) for p in polylines if len(p) >= 2]
    rings = []
    while left:
        ring = left.pop(0)
        while math.dist(ring[0], ring[-1]) > tol:
            i = next((i for i, p in enumerate(left)
                      if min(math.dist(ring[-1], p[0]), math.dist(ring[-1], p[-1])) <= tol),
                     None)
            if i is None:
                raise HopsInputError("Outline: the Brep's boundary edges do not form closed "
                                     "loops; give a closed planar curve or a planar surface.")
            p = left.pop(i)
            ring.extend(p[1:] if math.dist(ring[-1], p[0]) <= tol else p[-2::-1])
        rings.append(ring[:-1])
    return rings


def _brep_rings(brep, request_tol, warnings) -> list[list[tuple]]:
    size = _size(brep)
    tol = _tolerance(request_tol, size)
    uses: dict[int, int] = {}
    faces = brep.Faces
    for fi in range(len(faces)):
        face = faces[fi]
        try:
            planar = face.IsPlanar(max(tol, 1e-9 * size))
        except Exception:
            planar = True
        if not planar:
            raise HopsInputError("Outline: the surface is not planar; the panel must be flat "
                                 "(a planar surface or curve parallel to the XY plane).")
        loops = face.Loops
        for li in range(len(loops)):
            loop = loops[li]
            for ti in range(loop.TrimCount):
                ei = loop.Trims[ti].EdgeIndex
                if ei >= 0:
                    uses[ei] = uses.get(ei, 0) + 1
    naked = sorted(ei for ei, n in uses.items() if n == 1)
    if not naked:
        raise HopsInputError("Outline: the Brep has no boundary edges (a closed solid?); give "
                             "a planar surface or a closed planar curve.")
    edges = brep.Edges
    polylines = [_curve_points(edges[ei], request_tol, "Outline", f"edge {ei}", warnings)
                 for ei in naked]
    return _chain(polylines, max(tol, 1e-9 * size))


def _outline_rings(geom, request_tol, warnings) -> list[list[tuple]]:
    import rhino3dm

    if isinstance(geom, rhino3dm.Curve):
        pts = _curve_points(geom, request_tol, "Outline", "the curve", warnings)
        tol = _tolerance(request_tol, _size(geom))
        return [_closed_ring(pts, geom, tol, "Outline", "the curve")]
    if isinstance(geom, rhino3dm.Extrusion):
        geom = geom.ToBrep(False)
    elif isinstance(geom, rhino3dm.Surface):
        geom = rhino3dm.Brep.CreateFromSurface(geom)
    if isinstance(geom, rhino3dm.Brep):
        return _brep_rings(geom, request_tol, warnings)
    kind = ("point" if isinstance(geom, (tuple, list)) else
            "number" if isinstance(geom, (int, float)) else
            "text" if isinstance(geom, str) else type(geom).__name__)
    raise HopsInputError(f"Outline: a {kind} cannot be a panel outline; give a closed planar "
                         "curve or a planar surface.")


def _cutters(items, request_tol, warnings) -> list[list[tuple]]:
    import rhino3dm

    out = []
    for i, c in enumerate(items):
        if not isinstance(c, rhino3dm.Curve):
            raise HopsInputError(f"Cutters[{i}]: is not a curve.")
        pts = _curve_points(c, request_tol, f"Cutters[{i}]", "the curve", warnings)
        if c.IsClosed and math.dist(pts[0], pts[-1]) > 0:
            pts.append(pts[0])
        out.append(pts)
    return out


def _labels(items) -> list[tuple]:
    import rhino3dm

    out = []
    for i, p in enumerate(items):
        if isinstance(p, rhino3dm.Point):
            p = _xyz(p.Location)
        elif isinstance(p, rhino3dm.Point3d):
            p = _xyz(p)
        if not (isinstance(p, (tuple, list)) and len(p) in (2, 3)):
            raise HopsInputError(f"Labels[{i}]: is not a point.")
        out.append(tuple(p))
    return out


# -- request -> scene ---------------------------------------------------------------------------


def _finite_or_none(x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _pixel_warning(angles) -> str | None:
    """Branches all ``{0;r}`` with one angle each: read as stripes, maybe meant as plies."""
    paths = [_parse_key(k) for k, _ in angles]
    if (len(paths) > 1 and all(p is not None and len(p) == 2 and p[0] == 0 for p in paths)
            and all(len(v) == 1 for _, v in angles)):
        return ("Angles: every branch is {0;r} with one angle, so ply 0 gets a pixel matrix "
                "of one column (stripes along x). If you meant one angle per ply, the branches "
                "must be {0}, {1}, ...: Simplify the tree after Graft.")
    return None


def build_hops_scene(payload: dict) -> tuple[dict, str, float, list[str]]:
    """A Hops request -> ``(scene dict, document unit label, unit factor, warnings)``.

    Raises :class:`HopsInputError` / :class:`gh_client.scene.SceneInputError`.
    """
    from gh_client.scene import build_scene, normalize_units, parse_flag

    warnings: list[str] = []
    inputs, w = _collect(payload.get("values"))
    warnings += w
    raw_units = payload.get("modelunits")
    if raw_units is None or (isinstance(raw_units, str) and not raw_units.strip()):
        raw_units = "Millimeters"  # Resthopper's default
        warnings.append("Units: the request has no modelunits; Millimeters assumed.")
    _, factor = normalize_units(raw_units)
    key = str(raw_units).strip().lower().replace("unitsystem.", "")
    unit_label = _UNIT_LABEL.get(key, key)
    tol = _finite_or_none(payload.get("absolutetolerance"))

    outline = _item(inputs, "Outline", warnings)
    if outline is None:
        raise HopsInputError("Outline: no outline given; connect a closed planar curve or a "
                             "planar surface.")
    rings = _outline_rings(outline, tol, warnings)
    cutters = _cutters(_flat(inputs, "Cutters"), tol, warnings)
    labels = _labels(_flat(inputs, "Labels"))
    angles = [(k, v) for k, v in inputs.get("Angles", [])]
    if not any(v for _, v in angles):
        raise HopsInputError("Angles: no fiber angles given; give one branch per ply "
                             "({0} = bottom ply), e.g. 0 and 90 in branches {0} and {1}.")
    pw = _pixel_warning(angles)
    if pw:
        warnings.append(pw)
    thickness = _flat(inputs, "Thickness")
    shrinkage = _flat(inputs, "Shrinkage")
    if not thickness:
        raise HopsInputError("Thickness: no value; give each ply's thickness (one value for "
                             "all plies or one per ply, bottom first).")
    if not shrinkage:
        raise HopsInputError("Shrinkage: no value; give each ply's shrinkage as a fraction "
                             "(0.01 = 1 %; one value for all plies or one per ply).")
    material = _item(inputs, "Material", warnings, DEFAULT_MATERIAL)
    if isinstance(material, str) and not material.strip():
        material = DEFAULT_MATERIAL
    preset = _item(inputs, "Preset", warnings, DEFAULT_PRESET)
    if isinstance(preset, str) and not preset.strip():
        preset = DEFAULT_PRESET
    estimate = parse_flag(_item(inputs, "Estimate error", warnings, False), "Estimate error")
    scene = build_scene(
        outline=[[list(p) for p in r] for r in rings], angles=dict(angles),
        thickness=thickness, shrinkage=shrinkage, material=material,
        cutters=[[list(p) for p in c] for c in cutters] or None,
        labels=[list(p) for p in labels] or None, preset=preset, units=raw_units)
    if estimate:
        scene["mesh"]["estimate_error"] = True
    return scene, unit_label, factor, warnings



# -- limits -----------------------------------------------------------------------------------


def predicted_seconds(n_vertices: float) -> float:
    """Predicted wall time of a Hops solve of ``n_vertices``: the solve and the outputs."""
    n = max(0.0, float(n_vertices))
    return SOLVE_COEFF * n ** SOLVE_EXPONENT + (ENCODE_S_PER_VERTEX + OUTPUT_S_PER_VERTEX) * n


def _limits(request: Request) -> tuple[int, float]:
    """(vertex limit, time budget in s) for this app."""
    settings = getattr(request.app.state, "settings", None)
    limit = int(getattr(settings, "sync_max_vertices", DEFAULT_MAX_VERTICES) or
                DEFAULT_MAX_VERTICES)
    timeout = HOPS_TIMEOUT_S
    if _service(request) is not None:
        timeout = min(timeout, float(getattr(settings, "sync_timeout_s", timeout)))
    return limit, BUDGET_FRACTION * timeout


def _size_check(est, limit, budget, cost=1.0) -> tuple[list[str], list[str]]:
    """(errors, warnings) about the size of the solve; ``cost`` multiplies the predicted
    time (1.3 with 'Estimate error': the companion solve on a mesh twice as coarse)."""
    jobs = ("submit the scene to the job API instead (POST /v1/jobs, see docs/service.md), "
            "which has no such time limit")
    if est is None:
        return [f"Preset: the mesh would have an uncountable number of vertices; choose a "
                f"coarser Preset or {jobs}."], []
    t = cost * predicted_seconds(est)
    if est > limit or t > budget:
        why = (f"more than the limit of {limit:,} for a Hops solve" if est > limit else
               f"which would take about {t:.0f} s, more than the {budget:.0f} s a Hops "
               f"solve may take")
        return [f"Preset: the mesh would have about {est:,} vertices, {why} (Hops gives up "
                f"after {HOPS_TIMEOUT_S:.0f} s); choose a coarser Preset ('preview', or a "
                f"larger edge length) or {jobs}."], []
    t_hi = cost * predicted_seconds(2 * est)  # the estimate is good to a factor of 2
    if est > 0.5 * limit or t_hi > budget:
        return [], [f"Preset: the mesh will have about {est:,} vertices (limit {limit:,}); the "
                    f"solve may take up to about {t_hi:.0f} s, close to what Hops waits "
                    f"({HOPS_TIMEOUT_S:.0f} s). If it times out, use a coarser Preset or the "
                    "job API (POST /v1/jobs)."]
    return [], []


# -- solving ----------------------------------------------------------------------------------


def _service(request: Request):
    """The app's running solve service, or None (router mounted on a bare app)."""
    svc = getattr(request.app.state, "service", None)
    if svc is None or getattr(svc, "_loop", None) is None:  # not started (no lifespan)
        return None
    return svc


def _simulate_here(scene: dict, max_vertices: int, time_limit: float):
    """Run ``solver.simulate`` in this thread: ("done", result) | ("invalid", detail) |
    ("timeout", message)."""
    from pydantic import ValidationError

    import solver
    from solver.errors import SceneError, validation_detail

    deadline = time.monotonic() + time_limit
    try:
        res = solver.simulate(scene, max_vertices=max_vertices,
                              cancel=lambda: time.monotonic() > deadline)
    except ValidationError as exc:
        return ("invalid", validation_detail(exc))
    except SceneError as exc:
        return ("invalid", exc.to_detail())
    if res.status == "cancelled":
        return ("timeout", f"The solve ran longer than {time_limit:.0f} s and was stopped.")
    return ("done", res.to_dict())


async def _run(request: Request, scene: dict, units: str, est: int, budget: float,
               limit: int):
    """Solve ``scene``; returns ``(kind, value)`` as :func:`_simulate_here`, or ("error", msg)."""
    svc = _service(request)
    if svc is None:
        t_out = predicted_seconds(est) - SOLVE_COEFF * est ** SOLVE_EXPONENT
        return await asyncio.to_thread(_simulate_here, scene, 2 * limit + 1000,
                                       max(5.0, budget - t_out))
    from .common import client_gone
    from .service import QueueFull, ShuttingDown

    try:
        out = await svc.solve(scene, fmt="json", units=units, estimate=est,
                              disconnected=lambda: client_gone(request))
    except QueueFull as exc:
        return ("error", f"The server is busy (every solve worker is taken and the queue is "
                         f"full); try again in {exc.retry_after} s.")
    except ShuttingDown:
        return ("error", "The server is shutting down; try again in a moment.")
    if out.kind == "done":
        return ("done", json.loads(out.payload))
    if out.kind == "invalid":
        return ("invalid", out.detail)
    if out.kind == "timeout":
        return ("timeout", out.message)
    return ("error", out.message or f"The solve did not finish ({out.kind}).")


# -- result -> Hops outputs -------------------------------------------------------------------


def _number(x) -> str:
    x = float(x)
    return json.dumps(x if math.isfinite(x) else float("nan"))


def _tree(name, rtype, datas) -> dict:
    return {"ParamName": name, "InnerTree": {"{0}": [{"type": rtype, "data": d}
                                                      for d in datas]} if datas else {}}


def _ascii(text: str) -> str:
    return " ".join(str(text).split()).encode("ascii", "replace").decode("ascii")


def rhino_mesh(result: dict):
    """The result's mid-surface as a rhino3dm Mesh (double-precision vertices), coloured by k1
    as in the 3DM export (white at 0, red +K, blue -K; K the 95th percentile of |k1|)."""
    from . import exports

    V = np.asarray(result["mesh"]["vertices"], dtype=float).reshape(-1, 3)
    F = np.asarray(result["mesh"]["faces"], dtype=np.int64).reshape(-1, 3)
    k1 = np.nan_to_num(np.asarray(result["fields"]["k1"], dtype=float))
    return exports.rhino_mesh(V, F, exports.k1_colors(k1, exports.k1_scale(k1)))


def status_text(result: dict, unit: str) -> str:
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
    return _ascii(" | ".join(parts))


def outputs_from_result(result: dict, unit: str) -> list[dict]:
    """The output trees (OUTPUTS, in order) for a (document-unit) result."""
    f = result["fields"]
    est = result.get("error_estimate")
    mesh = rhino_mesh(result)
    return [
        _tree("Mesh", "Rhino.Geometry.Mesh", [json.dumps(mesh.Encode())]),
        _tree("K1", "System.Double", [_number(v) for v in f["k1"]]),
        _tree("K2", "System.Double", [_number(v) for v in f["k2"]]),
        _tree("Dir1", "Rhino.Geometry.Vector3d",
              [json.dumps({"X": float(d[0]), "Y": float(d[1]), "Z": float(d[2])})
               for d in f["dir1"]]),
        _tree("Status", "System.String", [json.dumps(status_text(result, unit))]),
        _tree("Residual", "System.Double", [_number(result.get("residual", float("nan")))]),
        _tree("Error", "System.Double", [_number(est["relative"])] if est else []),
    ]


def empty_outputs(status: str) -> list[dict]:
    out = [_tree(o["Name"], o["ResultType"], []) for o in OUTPUTS]
    out[OUTPUT_NAMES.index("Status")] = _tree("Status", "System.String",
                                              [json.dumps(_ascii(status))])
    return out


def _answer(values, errors, warnings) -> JSONResponse:
    return JSONResponse({"values": values, "errors": [_ascii(e) for e in errors],
                         "warnings": [_ascii(w) for w in warnings]})


def _hops_advice(text: str) -> str:
    """Grafting a list at {0} gives {0;0}, {0;1}, ... (pixel rows), not one branch per ply:
    say how to get {0}, {1}, ... in Grasshopper."""
    return text.replace("put each in its own branch: Graft)",
                        "put each in its own branch {0}, {1}, ...: Graft, then Simplify Tree)")


def _error_answer(errors, warnings=()) -> JSONResponse:
    return _answer(empty_outputs("error: " + errors[0]), list(errors), list(warnings))


# -- the solve ----------------------------------------------------------------------------------


def _pointer_ok(pointer) -> bool:
    if pointer is None or (isinstance(pointer, str) and not pointer.strip()):
        return True
    p = str(pointer).strip()
    if "://" in p:
        p = p.split("://", 1)[1]
        p = p[p.find("/"):] if "/" in p else ""
    p = p.split("?", 1)[0].strip("/")
    return p in (COMPONENT, COMPONENT_URI.strip("/"))


def _prepare(body: bytes, check_pointer: bool):
    """Body -> (scene, parsed Scene, unit label, factor, estimate, warnings); raises
    HopsInputError / SceneInputError / pydantic ValidationError / SceneError."""
    from solver.meshing import estimate_vertices
    from solver.scene import parse_scene

    try:
        payload = json.loads(body) if body.strip() else None
    except (ValueError, RecursionError) as exc:
        raise HopsInputError(f"Request: the body is not valid JSON ({exc}).") from None
    if not isinstance(payload, dict):
        raise HopsInputError("Request: the body must be a Hops solve request, a JSON object "
                             "with 'values'.")
    if check_pointer and not _pointer_ok(payload.get("pointer")):
        raise HopsInputError(f"Request: this server has no Hops component "
                             f"'{payload.get('pointer')}'; use {COMPONENT_URI}.")
    scene, unit, factor, warnings = build_hops_scene(payload)
    parsed = parse_scene(scene)
    try:
        est = estimate_vertices(parsed)
    except (OverflowError, ZeroDivisionError, ValueError):
        est = None
    return scene, parsed, unit, factor, est, warnings


def _render(result: dict, unit: str, factor: float) -> tuple[list, list[str]]:
    from gh_client.results import scale_result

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


async def solve_payload(request: Request, body: bytes, check_pointer: bool = True
                        ) -> JSONResponse:
    """One Hops solve (the body already read)."""
    from pydantic import ValidationError

    from gh_client.scene import SceneInputError
    from solver.errors import SceneError, validation_detail

    try:
        scene, parsed, unit, factor, est, warnings = await asyncio.to_thread(
            _prepare, body, check_pointer)
    except (HopsInputError, SceneInputError) as exc:
        return _error_answer([_hops_advice(_sentence(str(exc)))])
    except ValidationError as exc:
        return _error_answer(_detail_messages(validation_detail(exc)))
    except SceneError as exc:
        return _error_answer(_detail_messages(exc.to_detail()))
    limit, budget = _limits(request)
    errors, w = _size_check(est, limit, budget,
                            cost=ERROR_ESTIMATE_COST if parsed.mesh.estimate_error else 1.0)
    warnings += w
    if errors:
        return _error_answer(errors, warnings)
    kind, value = await _run(request, scene, parsed.units, est, budget, limit)
    if kind == "invalid":
        return _error_answer(_detail_messages(value), warnings)
    if kind == "timeout":
        return _error_answer([f"{_sentence(value)} A Hops solve must finish within "
                              f"{HOPS_TIMEOUT_S:.0f} s: choose a coarser Preset, or submit "
                              "the scene to the job API (POST /v1/jobs)."], warnings)
    if kind != "done":
        return _error_answer([_sentence(value)], warnings)
    values, w = await asyncio.to_thread(_render, value, unit, factor)
    return _answer(values, [], warnings + w)


async def _solve_endpoint(request: Request, check_pointer: bool):
    try:
        body = await request.body()
    except Exception as exc:
        if type(exc).__name__ == "BodyTooLarge":  # the server's body limit: its 413
            raise
        return _error_answer([f"Request: the body could not be read ({type(exc).__name__})."])
    try:
        return await solve_payload(request, body, check_pointer)
    except Exception as exc:  # never a 500 for Hops: it would show nothing
        try:
            from . import logs

            logs.event("hops_failed", level=40, exc_info=True, path=request.url.path)
        except Exception:  # pragma: no cover
            pass
        return _error_answer([f"The server failed on this request ({type(exc).__name__}: "
                              f"{str(exc)[:300]}); the error has been logged."])

