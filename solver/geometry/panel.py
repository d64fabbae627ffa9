"""The flat panel as a polygon: the outline (plate, ribbon or free form) minus its holes.

Free-form rings are checked here (closed, simple, with area; holes inside and apart) when
``check`` is asked for; :func:`panel_polygon` builds the polygon of an already checked scene.
"""

from __future__ import annotations

import math
import re

import numpy as np
import shapely
import shapely.validation
from shapely.geometry import LinearRing, Polygon
from shapely.geometry.polygon import orient

from ..scene.errors import SceneError
from ..scene.schema import Scene

__all__ = ["DUPLICATE_TOL", "check_ring", "dedupe", "distinct_ring", "fmt_xy", "panel_polygon",
           "diagonal", "span_of", "surface_polygon"]


#: Points closer than this fraction of a curve's span (outline, hole) or of the panel's
#: diagonal (cutters) to the previous point are duplicates: CAD rounding noise, e.g. a
#: closing point that misses the first one by 1e-13.
DUPLICATE_TOL = 1e-9


def dedupe(points, tol: float) -> list[tuple[float, float]]:
    """Points without those within ``tol`` of the previously kept one."""
    out: list[tuple[float, float]] = []
    for p in points:
        q = (float(p[0]), float(p[1]))
        if not out or (q != out[-1] and math.hypot(q[0] - out[-1][0], q[1] - out[-1][1]) > tol):
            out.append(q)
    return out


def span_of(xy: np.ndarray) -> float:
    """The larger side of the bounding box of points (k, 2), as a finite number.

    max - min overflows to infinity for coordinates near +-1e308; the difference is taken
    at half scale, and where even that does not fit, the largest finite float is returned
    (tolerances derived from it stay finite).
    """
    if len(xy) == 0:
        return 0.0
    with np.errstate(all="ignore"):
        half = float(np.max(0.5 * xy.max(axis=0) - 0.5 * xy.min(axis=0)))
    return 2.0 * half if half < 0.5 * np.finfo(float).max else float(np.finfo(float).max)


def diagonal(bounds) -> float:
    """Diagonal of a bounding box (minx, miny, maxx, maxy), finite even for +-1e308 (then
    the largest float)."""
    minx, miny, maxx, maxy = bounds
    with np.errstate(all="ignore"):
        d = 2.0 * math.hypot(0.5 * maxx - 0.5 * minx, 0.5 * maxy - 0.5 * miny)
    return d if math.isfinite(d) else float(np.finfo(float).max)


def distinct_ring(points) -> list[tuple[float, float]]:
    """A ring's points without (near-)repeats of consecutive points, without the closing point."""
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    tol = DUPLICATE_TOL * span_of(xy)
    out = dedupe(points, tol)
    while len(out) > 1 and math.hypot(out[0][0] - out[-1][0], out[0][1] - out[-1][1]) <= tol:
        out.pop()
    return out


def fmt_xy(x: float, y: float) -> str:
    return f"({x:.6g}, {y:.6g})"


def check_ring(points, path, what: str) -> Polygon:
    """A valid counter-clockwise polygon from an outline, or a SceneError naming ``path``."""
    pts = distinct_ring(points)
    n_distinct = len(set(pts))
    if n_distinct < 3:
        raise SceneError(
            path,
            f"The {what} needs at least 3 distinct points to enclose an area; it has {n_distinct}.",
        )
    xy = np.asarray(pts)
    span = span_of(xy)
    with np.errstate(all="ignore"):  # area in units of span^2: no overflow for huge outlines
        hull = shapely.MultiPoint(xy / span - xy.min(axis=0) / span).convex_hull
    if not hull.area > 1e-12:
        raise SceneError(path, f"The {what} encloses no area: all its points lie on one line.")
    ring = LinearRing(xy)  # from the array: much faster than from tuples
    with np.errstate(all="ignore"):
        simple = ring.is_simple
    if not simple:
        poly = Polygon(xy)
        where = ""
        m = re.search(r"\[([-+0-9.eE]+) ([-+0-9.eE]+)\]", shapely.validation.explain_validity(poly))
        if m:
            where = " near " + fmt_xy(float(m.group(1)), float(m.group(2)))
        raise SceneError(
            path,
            f"The {what} crosses itself{where}; draw it as a simple closed curve "
            "(no bow-tie or loop).",
        )
    poly = orient(Polygon(xy), 1.0)
    if not poly.is_valid:
        raise SceneError(path, f"The {what} is not a valid polygon with a positive area.")
    return poly


def surface_polygon(surface, check: bool) -> Polygon:
    if surface.kind in ("plate", "ribbon"):
        a, b = 0.5 * surface.length, 0.5 * surface.width
        return shapely.box(-a, -b, a, b)
    if check:
        shell = check_ring(surface.boundary, ("surface", "boundary"), "outline")
        holes = [
            check_ring(h, ("surface", "holes", i), f"hole {i}")
            for i, h in enumerate(surface.holes)
        ]
        for i, h in enumerate(holes):
            if not shell.contains_properly(h):
                raise SceneError(
                    ("surface", "holes", i),
                    f"Hole {i} is not strictly inside the outline: it crosses, touches or lies "
                    "outside it.",
                )
        if len(holes) > 1:  # pairs that touch, through a tree: O(n log n), not O(n^2)
            a, b = shapely.STRtree(holes).query(holes, predicate="intersects")
            pairs = [(int(i), int(j)) for i, j in zip(a, b, strict=True) if j < i]
            if pairs:
                i, j = min(pairs)
                raise SceneError(
                    ("surface", "holes", i),
                    f"Hole {i} overlaps or touches hole {j}; holes must be apart.",
                )
        poly = Polygon(shell.exterior.coords, [h.exterior.coords for h in holes])
    else:
        poly = Polygon(distinct_ring(surface.boundary), [distinct_ring(h) for h in surface.holes])
    if check and not poly.is_valid:  # pragma: no cover - the checks above should catch it
        raise SceneError(("surface",), "The panel outline and holes do not form a valid polygon.")
    return orient(poly, 1.0)


def panel_polygon(scene: Scene) -> Polygon:
    """The flat panel (outline minus holes) as a counter-clockwise shapely Polygon."""
    return surface_polygon(scene.surface, check=False)
