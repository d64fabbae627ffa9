"""Region boundaries and the arrangement they cut the panel into.

A regions ply's cutters (open ones extended by a hair so that they split the panel) and a
pixel ply's borders between cells of different angle are lines; the faces of the
arrangement of the outline, the holes and those lines are the regions.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from ..scene.schema import PixelFibers, RegionFibers, Scene
from .panel import DUPLICATE_TOL, dedupe, panel_polygon, span_of

__all__ = ["arrangement", "cutter_lines", "hair", "pixel_border_lines", "ply_faces",
           "polygon_faces"]


def hair(panel: Polygon) -> float:
    minx, miny, maxx, maxy = panel.bounds
    return 1e-6 * math.hypot(maxx - minx, maxy - miny)


def cutter_lines(fibers: RegionFibers, panel: Polygon) -> list[LineString | None]:
    """The cutters of a regions ply as LineStrings; open ones extended by a hair at both ends.
    None for a cutter with fewer than two distinct points."""
    eps = hair(panel)
    minx, miny, maxx, maxy = panel.bounds
    tol = DUPLICATE_TOL * span_of(np.array([[minx, miny], [maxx, maxy]]))  # no overflow
    lines: list[LineString | None] = []
    for c in fibers.cutters:
        pts = dedupe(c, tol)
        if len(pts) < 2:
            lines.append(None)
            continue
        if len(pts) > 2 and math.hypot(pts[0][0] - pts[-1][0], pts[0][1] - pts[-1][1]) <= tol:
            pts[-1] = pts[0]  # closed, up to rounding noise
        if pts[0] != pts[-1]:  # open: extend the ends
            for end, nxt in ((0, 1), (-1, -2)):
                x0, y0 = pts[end]
                x1, y1 = pts[nxt]
                d = math.hypot(x0 - x1, y0 - y1)
                pts[end] = (x0 + (x0 - x1) / d * eps, y0 + (y0 - y1) / d * eps)
        lines.append(LineString(pts))
    return lines


def pixel_border_lines(fibers: PixelFibers, panel: Polygon) -> list[LineString]:
    """Borders between neighbouring pixels of different angle, as straight lines.

    The pixels tile the panel's bounding box (row 0 at min y, column 0 at min x). Borders
    between equal angles are not region boundaries and are left out. Lines on the box's
    edge are extended by a hair beyond it.
    """
    a = np.asarray(fibers.angles, dtype=float)
    R, C = a.shape
    minx, miny, maxx, maxy = panel.bounds
    dx, dy = (maxx - minx) / C, (maxy - miny) / R
    eps = hair(panel)
    xs = minx + dx * np.arange(C + 1)
    ys = miny + dy * np.arange(R + 1)
    lines = []

    def runs(mask):
        """Start/stop index pairs of the True runs of a boolean vector."""
        m = np.concatenate([[False], mask, [False]]).astype(np.int8)
        d = np.diff(m)
        return zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True)

    # vertical borders x = xs[j], between columns j-1 and j, over rows where they differ
    for j in range(1, C):
        for r0, r1 in runs(a[:, j - 1] != a[:, j]):
            y0 = ys[r0] - (eps if r0 == 0 else 0.0)
            y1 = ys[r1] + (eps if r1 == R else 0.0)
            lines.append(LineString([(xs[j], y0), (xs[j], y1)]))
    for i in range(1, R):
        for c0, c1 in runs(a[i - 1, :] != a[i, :]):
            x0 = xs[c0] - (eps if c0 == 0 else 0.0)
            x1 = xs[c1] + (eps if c1 == C else 0.0)
            lines.append(LineString([(x0, ys[i]), (x1, ys[i])]))
    return lines


def _faces_from_edges(panel: Polygon, edges) -> list[Polygon]:
    polys = shapely.get_parts(shapely.polygonize(edges))
    if len(polys) == 0:
        return []
    reps = shapely.point_on_surface(polys)
    inside = shapely.contains(panel, reps)
    return [orient(p, 1.0) for p, keep in zip(polys, inside, strict=True) if keep]


def polygon_faces(panel: Polygon, lines, simplify: float = 0.0, grid: float = 0.0) -> list[Polygon]:
    """Faces of the arrangement of the panel's outline, its holes and ``lines``, inside the panel.

    The linework is noded (``unary_union``, floating point: the panel's own vertices are kept
    exactly) and polygonized; faces whose interior point lies outside the panel (in a hole,
    or outside the outline) are dropped. The faces are oriented counter-clockwise.

    ``simplify`` > 0 thins densely sampled curves (a circle drawn with thousands of points):
    each chain of the noded linework between two nodes is Douglas-Peucker simplified to
    that tolerance, keeping its end nodes, so the faces still share their edges. The result
    keeps a subset of the original points and lies within ``simplify`` of the exact faces.
    If simplifying would change the arrangement (a new crossing, a face lost or its area
    changed by more than 1 %), the exact faces are returned.

    ``grid`` > 0 snap-rounds the linework to that precision grid (moving points by up to
    half of it): a fallback for drawings with features far below any mesh size.
    """
    rings = [LineString(panel.exterior.coords)] + [LineString(r.coords) for r in panel.interiors]
    geoms = rings + [g for g in lines if g is not None and not g.is_empty]
    with np.errstate(all="ignore"):  # GEOS warns on extreme (subnormal) coordinates
        merged = shapely.unary_union(np.array(geoms, dtype=object), grid_size=grid or None)
    faces = _faces_from_edges(panel, shapely.get_parts(merged))
    if simplify <= 0 or not faces:
        return faces
    chains = shapely.get_parts(shapely.line_merge(merged))
    simple = shapely.simplify(chains, simplify, preserve_topology=True)
    if shapely.get_num_coordinates(simple).sum() == shapely.get_num_coordinates(chains).sum():
        return faces  # nothing to thin
    if len(shapely.get_parts(shapely.unary_union(simple))) != len(simple):
        return faces  # the simplified chains would cross
    thin = _faces_from_edges(panel, simple)
    if len(thin) != len(faces) or not all(f.is_valid for f in thin):
        return faces
    a0 = np.array([f.area for f in faces])
    a1 = np.array([f.area for f in thin])
    if not np.allclose(np.sort(a0), np.sort(a1), rtol=1e-2, atol=0.0):
        return faces
    return thin


def ply_faces(scene: Scene, p: int, panel: Polygon | None = None) -> list[Polygon]:
    """The faces a regions ply's own cutters cut the panel into (the whole panel otherwise)."""
    panel = panel_polygon(scene) if panel is None else panel
    fibers = scene.plies[p].fibers
    if fibers.kind != "regions":
        return polygon_faces(panel, [])
    return polygon_faces(panel, cutter_lines(fibers, panel))


def arrangement(scene: Scene, simplify: float = 0.0, grid: float = 0.0,
                panel: Polygon | None = None) -> tuple[Polygon, list[Polygon]]:
    """The panel polygon and the faces of the arrangement of every ply's region boundaries.

    ``simplify``: tolerance for thinning densely sampled curves
    (see :func:`polygon_faces`); 0 keeps every point. ``grid``: snap-rounding
    precision (0: exact floating-point noding). ``scene`` is a parsed :class:`Scene`;
    ``panel`` its :func:`panel_polygon` if the caller has it already.
    """
    panel = panel_polygon(scene) if panel is None else panel
    lines: list[LineString] = []
    for ply in scene.plies:
        fib = ply.fibers
        if fib.kind == "regions":
            lines += [ln for ln in cutter_lines(fib, panel) if ln is not None]
        elif fib.kind == "pixels":
            lines += pixel_border_lines(fib, panel)
    return panel, polygon_faces(panel, lines, simplify=simplify, grid=grid)
