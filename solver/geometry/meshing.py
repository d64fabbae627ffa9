"""One conforming triangle mesh of the flat panel, and the per-ply, per-face material fields.

The panel is cut into *regions*: the faces of the arrangement of its outline, its holes,
every regions ply's cutter curves and every pixels ply's pixel borders (only the borders
between pixels of different angle: equal neighbours are one region). The faces come from
shapely (the linework is noded by ``unary_union`` and
``polygonize``-d; faces outside the panel are dropped). One mesh serves every ply: its
edges follow every region boundary of every ply, so each triangle lies in exactly one
region of each ply (:attr:`PanelMesh.face_region`).

Curves sampled far more densely than the mesh (an outline drawn with thousands of
points) are thinned first: each boundary chain between two nodes is Douglas-Peucker
simplified to :data:`SIMPLIFY` * h, keeping a subset of its points (straight edges, pixel
borders and the nodes where boundaries meet are kept exactly). ``PanelMesh.regions`` are
the faces actually meshed.

Triangles come from J. R. Shewchuk's Triangle (``triangle`` package): a constrained
quality Delaunay triangulation of the regions' boundary segments, minimum angle
:data:`MIN_ANGLE` degrees, maximum area from the target edge length ``h``.

Mesh size (``scene.mesh``), in scene units:

- ``{"size": h}``: target edge length h, used as given.
- ``{"preset": name}``: h = fraction * sqrt(panel area), fractions in
  :data:`PRESET_FRACTIONS` (about 1/fraction edges along the side of a square panel), and
  at most 1/:data:`MIN_ELEMENTS_ACROSS` of the panel's narrowest width (the short side of
  its minimum rotated rectangle), so a narrow ribbon still has that many elements across.
  For a square panel: ``preview`` (1/12) ~ 220 vertices, ``default`` (1/24) ~ 770,
  ``accurate`` (1/48) ~ 2900. These fractions are provisional; a convergence study tunes
  them.

Pattern (``scene.mesh.pattern``):

- ``"random"`` (default): Triangle's own unstructured quality mesh, which has no preferred
  direction. With ``mesh.seed`` = 0 this is Triangle's deterministic refinement; with a
  seed > 0 interior points are taken from a randomly rotated, shifted and jittered lattice
  (numpy generator seeded with ``mesh.seed``), so different seeds give different
  unstructured meshes of the same quality for mesh-sensitivity studies.
- ``"regular"``: an equilateral triangular lattice of spacing h anchored at the origin (rows
  along x), the points closer than :data:`REGULAR_CLEARANCE` * h to any region boundary
  removed, the boundaries divided into pieces no longer than h, then triangulated by Triangle
  conforming to the boundaries (quality switch on, so the band near the boundaries is fine).
  ``mesh.seed`` does not change it.

The same scene always gives the same mesh (Triangle and shapely are deterministic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import triangle
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Polygon

from ..scene.checks import parse_scene
from ..scene.errors import SceneError
from ..scene.schema import Scene
from .arrangement import arrangement, cutter_lines
from .panel import panel_polygon

__all__ = [
    "MIN_ANGLE",
    "MIN_ELEMENTS_ACROSS",
    "PRESET_FRACTIONS",
    "PanelMesh",
    "build_mesh",
    "estimate_vertices",
    "target_size",
]

#: h = fraction * sqrt(panel area) for each ``mesh.preset`` (tuned later by a study).
PRESET_FRACTIONS = {"preview": 1.0 / 12.0, "default": 1.0 / 24.0, "accurate": 1.0 / 48.0}
#: Presets give at least this many elements across the panel's narrowest width.
MIN_ELEMENTS_ACROSS = 3
#: Triangle's minimum angle (degrees) for the quality mesh.
MIN_ANGLE = 30
#: Maximum triangle area = AREA_FACTOR * (area of the equilateral triangle of side h).
#: Triangle's triangles are on average smaller than its bound; this factor makes the mean
#: vertex spacing of a "random" mesh about h (measured on squares and discs).
AREA_FACTOR = 1.45
#: "regular" pattern: lattice points closer than this * h to a region boundary are dropped.
REGULAR_CLEARANCE = 0.4
#: Outline, hole and cutter polylines sampled much more densely than h are thinned
#: (Douglas-Peucker, keeping a subset of their points) to this fraction of h, so that a curve
#: drawn with thousands of points does not force thousands of mesh vertices.
SIMPLIFY = 0.005
#: Drawings with features (segment lengths, vertex-to-edge gaps) below FEATURE_TOL times the
#: panel's diagonal are snap-rounded to a grid of SNAP_GRID times the diagonal before meshing;
#: exact otherwise.
FEATURE_TOL = 1e-9
SNAP_GRID = 1e-8
#: The vertex estimate of a panel too large to count (over any limit).
UNCOUNTABLE = 10**18
#: Jitter of the lattice used by "random" meshes with a seed > 0, as a fraction of h.
JITTER = 0.25

_EQ = math.sqrt(3.0) / 4.0  # area of the equilateral triangle of unit side


@dataclass
class PanelMesh:
    """A triangle mesh of the flat panel whose edges follow every ply's region boundaries."""

    vertices: np.ndarray  # (n, 2) rest positions, scene units
    faces: np.ndarray  # (m, 3) int, counter-clockwise
    face_region: np.ndarray  # (m,) int: index into ``regions`` of the face holding each triangle
    regions: list  # shapely Polygons: faces of the arrangement (index = region id)
    boundary_edges: np.ndarray  # (b, 2) int, on the outline or hole boundaries, panel on the left
    size: float = math.nan  # the target edge length h it was built for

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def face_areas(self) -> np.ndarray:
        """Signed areas (positive: counter-clockwise) of the triangles."""
        p = self.vertices[self.faces]
        d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])

    def centroids(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    def edges(self) -> np.ndarray:
        """Unique undirected edges (e, 2), each sorted (i < j)."""
        e = np.concatenate([self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]])
        return np.unique(np.sort(e, axis=1), axis=0)


# -- sizes -------------------------------------------------------------------------------------


def _as_scene(scene) -> Scene:
    return scene if isinstance(scene, Scene) else parse_scene(scene)


def narrowest_width(panel: Polygon) -> float:
    """Short side of the panel's minimum rotated rectangle."""
    with np.errstate(all="ignore"):
        rect = shapely.minimum_rotated_rectangle(panel)
    if rect.geom_type != "Polygon":  # degenerate
        return 0.0
    c = np.asarray(rect.exterior.coords)
    sides = np.hypot(*(c[1:3] - c[0:2]).T)
    w = float(sides.min())
    return w if math.isfinite(w) else 0.0


def _diagonal(panel: Polygon) -> float:
    minx, miny, maxx, maxy = panel.bounds
    return math.hypot(maxx - minx, maxy - miny)


def _target_size(scene: Scene, panel: Polygon) -> float:
    if scene.mesh.size is not None:  # as given (a size beyond the panel's is the panel's)
        return min(float(scene.mesh.size), _diagonal(panel))
    preset = scene.mesh.preset
    assert preset is not None  # MeshSpec sets the default preset when no size is given
    h = PRESET_FRACTIONS[preset] * math.sqrt(panel.area)
    w = narrowest_width(panel)
    if w > 0:
        h = min(h, w / MIN_ELEMENTS_ACROSS)
    return h


def target_size(scene) -> float:
    """Target edge length h (scene units) from ``mesh.size`` or the preset (see module doc)."""
    scene = _as_scene(scene)
    return _target_size(scene, panel_polygon(scene))


def _pixel_borders(angles, panel: Polygon):
    """Length of the pixel borders between different angles, and the grid nodes on them."""
    a = np.asarray(angles, dtype=float)
    R, C = a.shape
    minx, miny, maxx, maxy = panel.bounds
    dx, dy = (maxx - minx) / C, (maxy - miny) / R
    v = a[:, 1:] != a[:, :-1]  # (R, C-1): vertical border segments
    hz = a[1:, :] != a[:-1, :]  # (R-1, C): horizontal ones
    length = v.sum() * dy + hz.sum() * dx
    nodes = np.zeros((R + 1, C + 1), dtype=bool)
    r, c = np.nonzero(v)
    nodes[r, c + 1] = True
    nodes[r + 1, c + 1] = True
    r, c = np.nonzero(hz)
    nodes[r + 1, c] = True
    nodes[r + 1, c + 1] = True
    return float(length), int(nodes.sum()), min(dx, dy)


def estimate_vertices(scene) -> int:
    """Vertex count the mesh will have, roughly (within a factor 2), without meshing.

    Area term 2 A / (sqrt(3) h^2) (an equilateral mesh of edge h), plus the vertices on the
    outline, on cutters and on pixel borders (about one per h of their length); where pixels
    are smaller than h, at least one vertex per pixel-border grid node.

    Total: it never raises for a parsed scene. Sizes so extreme that the arithmetic fails
    (float overflow, or GEOS refusing coordinates near 1e308) count as :data:`UNCOUNTABLE`
    vertices, over any limit.
    """
    scene = _as_scene(scene)
    try:
        return _estimate_vertices(scene)
    except Exception:  # shapely.errors.GEOSException, OverflowError, ZeroDivisionError, ...
        return UNCOUNTABLE


def _estimate_vertices(scene: Scene) -> int:
    panel = panel_polygon(scene)
    h = _target_size(scene, panel)
    with np.errstate(all="ignore"):
        rel = math.sqrt(panel.area) / h if h > 0 else math.inf  # no overflow for tiny h
    n_area = 2.0 / math.sqrt(3.0) * rel * rel if rel < 1e9 else math.inf
    n_line = 0.5 * panel.length / h if h > 0 else math.inf
    n_nodes = 0.0
    fill = panel.area / max(shapely.box(*panel.bounds).area, 1e-300)
    for ply in scene.plies:
        fib = ply.fibers
        if fib.kind == "regions":
            for line in cutter_lines(fib, panel):
                if line is not None:
                    n_line += 0.5 * line.intersection(panel).length / h
        elif fib.kind == "pixels":
            length, nodes, cell = _pixel_borders(fib.angles, panel)
            n_line += 0.5 * fill * length / h
            if cell < h:
                n_nodes += fill * nodes
    n = max(n_area + n_line, n_nodes + n_line) + 3
    return int(math.ceil(n)) if math.isfinite(n) and n < UNCOUNTABLE else UNCOUNTABLE


def _pslg(faces: list[Polygon]):
    """Unique vertices and segments of the faces' boundaries (shared edges once)."""
    segs = []
    for f in faces:
        for ring in (f.exterior, *f.interiors):
            c = np.asarray(ring.coords, dtype=float)
            segs.append(np.stack([c[:-1], c[1:]], axis=1))
    s = np.concatenate(segs)
    verts, inv = np.unique(s.reshape(-1, 2), axis=0, return_inverse=True)
    e = np.sort(inv.reshape(-1, 2), axis=1)
    e = np.unique(e[e[:, 0] != e[:, 1]], axis=0)
    return verts, e


def _has_tiny_features(verts: np.ndarray, segs: np.ndarray, tol: float) -> bool:
    """True if a segment is shorter than tol or passes within tol of a vertex not its own."""
    p, q = verts[segs[:, 0]], verts[segs[:, 1]]
    if (np.hypot(*(q - p).T) < tol).any():
        return True
    tree = shapely.STRtree(shapely.linestrings(np.stack([p, q], axis=1)))
    vi, sj = tree.query(shapely.points(verts), predicate="dwithin", distance=tol)
    own = (segs[sj, 0] == vi) | (segs[sj, 1] == vi)
    return bool((~own).any())


def _subdivide(verts: np.ndarray, segs: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Split segments longer than h into equal pieces no longer than h."""
    parts = [verts]
    n = len(verts)
    out = []
    p, q = verts[segs[:, 0]], verts[segs[:, 1]]
    k = np.maximum(1, np.ceil(np.hypot(*(q - p).T) / h * (1.0 - 1e-9)).astype(int))
    for (i, j), a, b, m in zip(segs, p, q, k, strict=True):
        if m == 1:
            out.append((i, j))
            continue
        t = np.arange(1, m)[:, None] / m
        pts = a + t * (b - a)
        ids = list(range(n, n + m - 1))
        n += m - 1
        parts.append(pts)
        chain = [i, *ids, j]
        out.extend(zip(chain[:-1], chain[1:], strict=True))
    return np.concatenate(parts), np.asarray(out, dtype=np.int64)


def _lattice(panel: Polygon, h: float, rng: np.random.Generator | None) -> np.ndarray:
    """Equilateral lattice points (spacing h) covering the panel's bounding box.

    Without ``rng``: rows along x at y = j h sqrt(3)/2, odd rows shifted by h/2, anchored at
    the origin. With ``rng``: rotated about the box centre by a random angle, shifted, and
    each point jittered by up to :data:`JITTER` * h.
    """
    minx, miny, maxx, maxy = panel.bounds
    dy = h * math.sqrt(3.0) / 2.0
    if rng is not None:
        cx, cy = 0.5 * (minx + maxx), 0.5 * (miny + maxy)
        r = 0.5 * math.hypot(maxx - minx, maxy - miny) + h
        minx, maxx, miny, maxy = cx - r, cx + r, cy - r, cy + r
    j = np.arange(math.floor(miny / dy) - 1, math.ceil(maxy / dy) + 2)
    i = np.arange(math.floor(minx / h) - 1, math.ceil(maxx / h) + 2)
    jj, ii = np.meshgrid(j, i, indexing="ij")
    x = ii * h + (jj % 2) * (0.5 * h)
    y = jj * dy
    pts = np.stack([x.ravel(), y.ravel()], axis=1).astype(float)
    if rng is not None:
        th = rng.uniform(0.0, math.pi / 3.0)
        c, s = math.cos(th), math.sin(th)
        centre = np.array([cx, cy])
        pts = (pts - centre) @ np.array([[c, s], [-s, c]]) + centre
        pts += rng.uniform(-0.5, 0.5, size=2) * h
        pts += rng.uniform(-JITTER, JITTER, size=pts.shape) * h
    return pts


def _interior_points(panel, verts, segs, h, rng) -> np.ndarray:
    pts = _lattice(panel, h, rng)
    pts = pts[shapely.contains_xy(panel, pts[:, 0], pts[:, 1])]
    if len(pts) == 0:
        return pts
    lines = shapely.linestrings(np.stack([verts[segs[:, 0]], verts[segs[:, 1]]], axis=1))
    tree = shapely.STRtree(lines)
    hit = tree.query(shapely.points(pts), predicate="dwithin", distance=REGULAR_CLEARANCE * h)
    keep = np.ones(len(pts), dtype=bool)
    keep[hit[0]] = False
    return pts[keep]


def _flush(verts: np.ndarray, segs: np.ndarray):
    """Flush tiny coordinates to 0, then merge the points that became equal."""
    verts = np.where(np.abs(verts) < 2.0**-100, 0.0, verts)
    verts, inv = np.unique(verts, axis=0, return_inverse=True)
    segs = np.sort(inv.reshape(-1)[segs], axis=1)
    segs = np.unique(segs[segs[:, 0] != segs[:, 1]], axis=0)
    return verts, segs


def _fmt(x: float) -> str:
    """A number as Triangle's switch parser reads it (digits and a point, no exponent)."""
    return np.format_float_positional(float(x), trim="-")


def _with_constraints(faces, panel, points, segments):
    """PSLG of the faces' boundaries plus extra constraint points and segments (supports).

    The segments are clipped to the panel and noded with the region boundaries (shapely),
    so overlaps and crossings become shared vertices; the points become vertices."""
    rings = []
    for f in faces:
        rings += [LineString(f.exterior.coords)] + [LineString(r.coords) for r in f.interiors]
    extra = []
    for a, b in segments:
        clipped = LineString([a, b]).intersection(panel)
        extra += [g for g in shapely.get_parts(clipped) if g.geom_type == "LineString"]
    merged = shapely.unary_union(np.array(rings + extra, dtype=object))
    segs = []
    for g in shapely.get_parts(merged):
        c = np.asarray(g.coords, dtype=float)
        segs.append(np.stack([c[:-1], c[1:]], axis=1))
    sarr = np.concatenate(segs)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts):
        pts = pts[shapely.contains_xy(panel, pts[:, 0], pts[:, 1]) |
                  shapely.intersects_xy(panel.boundary, pts[:, 0], pts[:, 1])]
    allp = np.concatenate([sarr.reshape(-1, 2), pts])
    verts, inv = np.unique(allp, axis=0, return_inverse=True)
    e = np.sort(inv[: 2 * len(sarr)].reshape(-1, 2), axis=1)
    e = np.unique(e[e[:, 0] != e[:, 1]], axis=0)
    return verts, e


def build_mesh(scene, *, max_vertices: int = 200_000, extra_points=None,
               extra_segments=None) -> PanelMesh:
    """Mesh the panel (see the module doc). ``scene``: a :class:`Scene` or a scene dict.

    ``extra_points`` (k, 2) and ``extra_segments`` [((x0, y0), (x1, y1)), ...] become mesh
    vertices and chains of mesh edges (used for supports); they do not split regions.

    Raises :class:`SceneError` at ``("mesh",)`` if :func:`estimate_vertices` exceeds
    ``max_vertices`` (before any meshing), or if Triangle needs more than that anyway (it
    is capped through its Steiner-point limit).
    """
    scene = _as_scene(scene)
    est = estimate_vertices(scene)
    if est > max_vertices:
        raise SceneError(
            ("mesh",),
            f"The mesh would have {'about ' + format(est, ',') if est < 10**18 else 'over 10^18'}"
            f" vertices, more than the limit of "
            f"{max_vertices:,}; choose a coarser mesh (a larger mesh.size, or the preset "
            "'preview' or 'default') or fewer pixels.",
        )
    h = target_size(scene)
    panel, faces = arrangement(scene, simplify=SIMPLIFY * h)
    if not faces:  # pragma: no cover - validate_geometry rejects such panels
        raise SceneError(("surface",), "The panel has no area to mesh.")
    verts, segs = _pslg(faces)
    diag = _diagonal(panel)
    if _has_tiny_features(verts, segs, FEATURE_TOL * diag):
        # points or curves a hair apart (a closing point off by rounding noise, a vertex
        # nearly on another edge): snap-round the drawing to a fine grid, which merges them
        grid = 2.0 ** math.ceil(math.log2(SNAP_GRID * diag))
        panel, faces = arrangement(scene, simplify=SIMPLIFY * h, grid=grid)
        verts, segs = _pslg(faces)
    has_extra = (extra_points is not None and len(extra_points)) or bool(extra_segments)
    if has_extra:
        verts, segs = _with_constraints(faces, panel, extra_points if extra_points is not None
                                        else [], extra_segments or [])
    max_area = AREA_FACTOR * _EQ * h * h
    pattern, seed = scene.mesh.pattern, scene.mesh.seed
    if pattern == "regular" or seed > 0:
        verts, segs = _subdivide(verts, segs, h)
        rng = np.random.default_rng(seed) if pattern == "random" else None
        inner = _interior_points(panel, verts, segs, h, rng)
        verts = np.concatenate([verts, inner]) if len(inner) else verts
    if len(verts) > max_vertices:
        raise SceneError(
            ("mesh",),
            f"The mesh needs more than {max_vertices:,} vertices; choose a coarser mesh.",
        )
    # Triangle may add up to max_vertices points: if it needs all of them, the mesh is over
    # the limit (and Triangle stopped early); a mesh within the limit was never cut short.
    steiner = max_vertices
    # Triangle works on coordinates in units of the target edge size h, so the same panel
    # drawn in mm or in m gives Triangle the same numbers and switches, hence the same
    # mesh in proportion (unit invariance; outline points come back to within an ulp).
    # Magnitudes below 2^-100 are flushed to 0: Triangle's exact predicates assume no
    # underflow, and subnormal input can crash it.
    scale = float(h) if h > 0 else 2.0 ** math.ceil(
        math.log2(max(float(np.abs(verts).max()), 1e-300)))
    verts_in = verts
    verts, segs = _flush(verts / scale, segs)
    seeds = np.array(
        [[*f.representative_point().coords[0], i, max_area] for i, f in enumerate(faces)],
        dtype=float,
    )
    seeds[:, :2] /= scale
    seeds[:, 3] /= scale * scale
    tri_in = {"vertices": verts, "segments": segs, "regions": seeds}
    # one point inside each hole of the meshed faces (thinned holes included)
    holes = []
    if len(panel.interiors):
        covered = shapely.union_all(np.array(faces, dtype=object))
        for part in shapely.get_parts(covered):
            holes += [Polygon(r).representative_point().coords[0] for r in part.interiors]
    if holes:
        tri_in["holes"] = np.asarray(holes, dtype=float) / scale
    switches = f"pq{MIN_ANGLE}Aa{_fmt(max_area / (scale * scale))}S{steiner}Q"
    out = triangle.triangulate(tri_in, switches)
    V = np.asarray(out["vertices"], dtype=float) * scale
    # put the input points back exactly (undo the ulp noise of the scaling)
    dist, near = cKDTree(verts_in).query(V, distance_upper_bound=1e-9 * scale)
    hit = np.isfinite(dist)
    V[hit] = verts_in[near[hit]]
    T = np.asarray(out["triangles"], dtype=np.int64)
    attr = np.rint(np.asarray(out["triangle_attributes"], dtype=float)[:, 0]).astype(np.int64)
    if has_extra:  # extra segments may cut a region's flood fill: assign by centroid
        cen = V[T].mean(axis=1)
        for i, f in enumerate(faces):
            attr[shapely.contains_xy(f, cen[:, 0], cen[:, 1])] = i
    if len(V) > max_vertices:
        raise SceneError(
            ("mesh",),
            f"The mesh needs more than {max_vertices:,} vertices (small features or sharp "
            "angles between cutters force a fine mesh); choose a coarser mesh or simplify "
            "the cutters.",
        )
    # drop unused vertices (none expected), keeping order
    used = np.zeros(len(V), dtype=bool)
    used[T.ravel()] = True
    if not used.all():
        remap = np.cumsum(used) - 1
        V, T = V[used], remap[T]
    # counter-clockwise
    p = V[T]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    flip = area < 0
    if flip.any():
        T[flip] = T[flip][:, [0, 2, 1]]
        area = np.abs(area)
    longest = np.max(np.hypot(*np.moveaxis(p - np.roll(p, 1, axis=1), -1, 0)), axis=1)
    if (area <= 1e-12 * longest**2).any():  # pragma: no cover - Triangle does not do this
        raise SceneError(
            ("mesh",),
            "Meshing produced a degenerate triangle: the drawing has features far smaller "
            "than the mesh; remove near-duplicate points and curves that almost touch.",
        )
    # boundary edges: used by one triangle only, in that triangle's (counter-clockwise) order
    e = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    _, idx, cnt = np.unique(np.sort(e, axis=1), axis=0, return_index=True, return_counts=True)
    boundary = e[np.sort(idx[cnt == 1])]
    return PanelMesh(
        vertices=V,
        faces=T,
        face_region=attr,
        regions=faces,
        boundary_edges=boundary,
        size=h,
    )
