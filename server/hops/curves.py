"""Rhino geometry (rhino3dm objects decoded from the request) -> point rings and polylines.

Curves are sampled within the request's ``absolutetolerance`` (:func:`tolerance`): a
polyline is taken as is, a smooth curve split adaptively until each chord is within the
tolerance, a PolyCurve segment by segment (corners stay points). A planar surface or Brep
gives its boundary loops: the outer one is the outline, the inner ones holes.
"""

from __future__ import annotations

import math

import rhino3dm

from .errors import HopsInputError

__all__ = ["MAX_CURVE_POINTS", "cutter_polylines", "label_points", "outline_rings", "tolerance"]

#: Curves are sampled within the request's absolutetolerance, clamped to this range
#: relative to the curve's size (bounding-box diagonal); 1e-3 when no tolerance is given.
REL_TOLERANCE_DEFAULT = 1e-3
REL_TOLERANCE_MIN = 1e-7
REL_TOLERANCE_MAX = 1e-2
#: Most points one curve is sampled into; beyond it the tolerance is loosened (warning).
MAX_CURVE_POINTS = 20_000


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


def tolerance(request_tol, size) -> float:
    """The sampling tolerance for a curve of ``size``: the request's, clamped."""
    size = size if size > 0 else 1.0
    tol = request_tol if request_tol and request_tol > 0 else REL_TOLERANCE_DEFAULT * size
    return min(max(tol, REL_TOLERANCE_MIN * size), REL_TOLERANCE_MAX * size)


def _curve_points(curve, request_tol, input_name, what, warnings) -> list[tuple]:
    tol = tolerance(request_tol, _size(curve))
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
    tol = tolerance(request_tol, size)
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


def outline_rings(geom, request_tol, warnings) -> list[list[tuple]]:
    """The Outline input (a curve, surface, extrusion or Brep) -> closed rings of points."""
    if isinstance(geom, rhino3dm.Curve):
        pts = _curve_points(geom, request_tol, "Outline", "the curve", warnings)
        tol = tolerance(request_tol, _size(geom))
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


def cutter_polylines(items, request_tol, warnings) -> list[list[tuple]]:
    """The Cutters input -> polylines (a closed curve repeats its first point at the end)."""
    out = []
    for i, c in enumerate(items):
        if not isinstance(c, rhino3dm.Curve):
            raise HopsInputError(f"Cutters[{i}]: is not a curve.")
        pts = _curve_points(c, request_tol, f"Cutters[{i}]", "the curve", warnings)
        if c.IsClosed and math.dist(pts[0], pts[-1]) > 0:
            pts.append(pts[0])
        out.append(pts)
    return out


def label_points(items) -> list[tuple]:
    """The Labels input (points) -> ``(x, y, z)`` tuples."""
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
