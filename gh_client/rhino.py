"""Rhino and Grasshopper types <-> plain lists. The only gh_client module that imports Rhino.

Everything else (scene building, the HTTP client, the job worker, colours) is plain Python
in the other modules; this one only converts.

Rhino -> plain:

- :func:`curve_points` - a curve sampled as a polyline: ``TryGetPolyline()`` when it is one
  already, else ``ToPolyline(tolerance, angle, min, max)``, else ``DivideByLength``.
- :func:`outline_rings` - closed planar curves -> rings (the largest is the outline, the
  others holes); :func:`cutter_polylines` - open or closed curves -> polylines.
- :func:`points_xyz` - points -> ``[[x, y, z], ...]``.
- :func:`tree_branches` - a Grasshopper data tree -> ``[((p,), [values]), ((p, r), ...)]``.
- :func:`to_list` - a Grasshopper list input (or one item, or None) -> a Python list.
- :func:`document_units`, :func:`document_tolerance` - of the active Rhino document.

plain -> Rhino:

- :func:`result_mesh` - the result's mid-surface as a ``Mesh`` with vertex colours by a
  field (k1, k2, mean, gaussian) on a legend (min, max; default symmetric about 0).
- :func:`direction_lines` - a ``Line`` through each vertex along dir1 (or dir2), scaled.
- :func:`fields_tree` - a ``DataTree`` with one branch {i} per field (k1, k2, mean, ...).
- :func:`ui_call`, :func:`expire_later`, :func:`show_message`, :func:`runtime_message` -
  talking to the component from the worker thread, on the UI thread.

RhinoCommon / Grasshopper calls used (the complete list):

- ``Curve.TryGetPolyline()``, ``Curve.ToPolyline(tol, angleTol, minLen, maxLen)``,
  ``Curve.DivideByLength(len, True)``, ``Curve.PointAt(t)``, ``Curve.PointAtEnd``,
  ``Curve.GetLength()``, ``Curve.IsClosed``; ``Polyline.Count`` and ``[i]``;
  ``PolylineCurve.PointCount``, ``PolylineCurve.Point(i)``; ``Point3d.X/.Y/.Z``.
- ``Mesh()``, ``Mesh.Vertices.Add(x, y, z)``, ``Mesh.Faces.AddFace(i, j, k)``,
  ``Mesh.VertexColors.Add(Color)``, ``Mesh.Normals.ComputeNormals()``;
  ``System.Drawing.Color.FromArgb(r, g, b)``; ``Point3d(x, y, z)``; ``Line(Point3d, Point3d)``.
- ``RhinoDoc.ActiveDoc.ModelUnitSystem``, ``RhinoDoc.ActiveDoc.ModelAbsoluteTolerance``.
- ``RhinoApp.InvokeOnUiThread(System.Action)``.
- Grasshopper: ``DataTree[object]()``, ``DataTree.Add(item, GH_Path)``, ``GH_Path(i)``,
  ``tree.Paths``, ``tree.Branches``, ``GH_Path.Indices``, ``IGH_Goo.Value``;
  ``GH_Component.Message``, ``.ExpireSolution(True)``, ``.OnDisplayExpired(True)``,
  ``.AddRuntimeMessage(GH_RuntimeMessageLevel, text)``, ``.InstanceGuid`` (read by
  :mod:`gh_client.component` to keep one worker per component).

Runs on IronPython 2.7 (Rhino 7 GhPython) and CPython 3 (Rhino 8 Script component).
"""

from __future__ import absolute_import, division, print_function

import Rhino
import Rhino.Geometry as rg
import System
from System.Drawing import Color

from . import results as _results
from .inputs import SceneInputError

__all__ = [
    "curve_points",
    "cutter_polylines",
    "direction_lines",
    "document_tolerance",
    "document_units",
    "expire_later",
    "fields_tree",
    "outline_rings",
    "points_xyz",
    "result_mesh",
    "runtime_message",
    "show_message",
    "to_list",
    "tree_branches",
    "ui_call",
]

_STRING_TYPES = (type(u""), type(""))

#: Relative chord tolerance used when no tolerance is given (fraction of the curve's length).
REL_TOLERANCE = 1e-3
#: Angle tolerance of ``Curve.ToPolyline``, radians (about 5 degrees).
ANGLE_TOLERANCE = 0.0873


# -- Rhino -> plain --------------------------------------------------------------------------


def _xyz(p):
    return [float(p.X), float(p.Y), float(p.Z)]


def to_list(value):
    """A Grasshopper list input (a .NET list, a Python list, one item or None) -> list."""
    if value is None:
        return []
    if isinstance(value, _STRING_TYPES) or hasattr(value, "X"):
        return [value]
    try:
        return [v for v in value]
    except TypeError:
        return [value]


def _unwrap(item):
    """A Grasshopper goo (GH_Number, GH_String, ...) -> its value; anything else as is."""
    if item is None or isinstance(item, (_STRING_TYPES, int, float, bool)):
        return item
    value = getattr(item, "Value", item)
    return value


def curve_points(curve, tolerance=None):
    """``(points, closed)``: the curve as ``[[x, y, z], ...]`` and whether it is closed.

    ``tolerance`` is the largest distance between curve and polyline (document units);
    default: 1/1000 of the curve's length. A closed curve's list repeats its first point at
    the end.
    """
    if curve is None:
        raise ValueError("no curve")
    closed = bool(curve.IsClosed)
    pts = None
    try:
        ok, pl = curve.TryGetPolyline()
    except (TypeError, ValueError, AttributeError):
        ok, pl = False, None
    if ok and pl is not None:
        pts = [_xyz(pl[i]) for i in range(pl.Count)]
    else:
        length = float(curve.GetLength())
        tol = float(tolerance) if tolerance else REL_TOLERANCE * length
        pc = curve.ToPolyline(tol, ANGLE_TOLERANCE, length / 2000.0, 0.0)
        if pc is not None and pc.PointCount >= 2:
            pts = [_xyz(pc.Point(i)) for i in range(pc.PointCount)]
        else:
            ts = curve.DivideByLength(length / 200.0, True)
            if not ts:
                raise ValueError("the curve cannot be sampled")
            pts = [_xyz(curve.PointAt(t)) for t in ts]
            end = _xyz(curve.PointAtEnd) if not closed else pts[0]
            if end != pts[-1]:
                pts.append(end)
    if closed and pts and pts[0] != pts[-1]:
        pts.append(list(pts[0]))
    return pts, closed


def outline_rings(curves, tolerance=None):
    """Closed curves -> rings ``[[x, y, z], ...]`` for :func:`gh_client.inputs.build_scene`
    (the largest becomes the outline, the others holes)."""
    rings = []
    for i, c in enumerate(to_list(curves)):
        c = _unwrap(c)
        if c is None:
            continue
        pts, closed = curve_points(c, tolerance)
        if not closed:
            raise SceneInputError(
                "Outline", "curve %d is not closed; the outline must be a closed planar curve "
                "(Join its pieces or close it)" % i)
        rings.append(pts)
    return rings


def cutter_polylines(curves, tolerance=None):
    """Open or closed curves -> polylines (closed ones repeat their first point)."""
    out = []
    for c in to_list(curves):
        c = _unwrap(c)
        if c is None:
            continue
        out.append(curve_points(c, tolerance)[0])
    return out


def points_xyz(points):
    """Points (Point3d or GH_Point) -> ``[[x, y, z], ...]``."""
    return [_xyz(_unwrap(p)) for p in to_list(points) if p is not None]


def tree_branches(tree):
    """A data tree (``DataTree``/``GH_Structure``), a list of lists or a flat list ->
    ``[(path tuple, [values]), ...]`` for :func:`gh_client.inputs.build_scene`."""
    if tree is None:
        return None
    if hasattr(tree, "Paths") and hasattr(tree, "Branches"):
        out = []
        for path, branch in zip(list(tree.Paths), list(tree.Branches)):
            indices = tuple(int(i) for i in path.Indices)
            out.append((indices, [_unwrap(v) for v in branch]))
        return out
    items = to_list(tree)
    if items and all(isinstance(v, (list, tuple)) for v in items):
        return [((i,), [_unwrap(x) for x in v]) for i, v in enumerate(items)]
    return [((0,), [_unwrap(v) for v in items])]


def document_units():
    """The active document's unit system name (e.g. "Millimeters"), or None."""
    doc = Rhino.RhinoDoc.ActiveDoc
    if doc is None:
        return None
    return str(doc.ModelUnitSystem)


def document_tolerance():
    doc = Rhino.RhinoDoc.ActiveDoc
    return float(doc.ModelAbsoluteTolerance) if doc is not None else None


# -- plain -> Rhino --------------------------------------------------------------------------


def result_mesh(result, field="k1", lo=None, hi=None):
    """``(mesh, (lo, hi))``: the result's mid-surface, coloured by ``field`` on a legend."""
    values = _results.field_values(result, field)
    lo, hi = _results.legend_range(values, lo, hi)
    m = result["mesh"]
    mesh = rg.Mesh()
    for v in m["vertices"]:
        mesh.Vertices.Add(float(v[0]), float(v[1]), float(v[2]))
    for f in m["faces"]:
        mesh.Faces.AddFace(int(f[0]), int(f[1]), int(f[2]))
    for r, g, b in _results.vertex_colours(values, lo, hi):
        mesh.VertexColors.Add(Color.FromArgb(r, g, b))
    mesh.Normals.ComputeNormals()
    return mesh, (lo, hi)


def direction_lines(result, field="dir1", length=None, proportional=False):
    """A ``Line`` centred on each vertex along ``field`` (dir1 or dir2)."""
    return [rg.Line(rg.Point3d(a[0], a[1], a[2]), rg.Point3d(b[0], b[1], b[2]))
            for a, b in _results.direction_segments(result, field, length, proportional)]


def fields_tree(result, names=("k1", "k2", "mean", "gaussian")):
    """A ``DataTree[object]`` with branch {i} holding field ``names[i]``, per vertex."""
    from Grasshopper import DataTree
    from Grasshopper.Kernel.Data import GH_Path

    tree = DataTree[object]()
    for i, name in enumerate(names):
        path = GH_Path(i)
        for v in result["fields"][name]:
            tree.Add(v, path)
    return tree


# -- the component, from any thread ----------------------------------------------------------


def ui_call(fn):
    """Run ``fn()`` on Rhino's UI thread (queued; returns at once)."""
    Rhino.RhinoApp.InvokeOnUiThread(System.Action(fn))


def expire_later(component):
    """Ask for a new solution of ``component`` from any thread."""
    ui_call(lambda: component.ExpireSolution(True))


def show_message(component, text):
    """Set the text under the component and redraw it (no new solution), from any thread."""
    def _show():
        component.Message = text
        component.OnDisplayExpired(True)
    ui_call(_show)


def runtime_message(component, level, text):
    """``level``: "remark", "warning" or "error"."""
    from Grasshopper.Kernel import GH_RuntimeMessageLevel as L

    lv = {"remark": L.Remark, "warning": L.Warning, "error": L.Error}[level]
    component.AddRuntimeMessage(lv, text)
