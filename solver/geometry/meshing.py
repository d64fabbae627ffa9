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
  ``accurate`` (1/48) ~ 2900. A curved panel's mesh is finer where the area alone would
  miss the preset's accuracy: the curvature error is about :data:`ERROR_COEFF` (k h)^2, so
  h also keeps k h at most :data:`KH_BOUND` of the preset, k the curvature the plies are
  expected to take (the caller computes it: :func:`solver.mesh_size.expected_curvature`).
- ``{"target_error": e}``: the size the error model gives for e (k h at most
  sqrt(e / ERROR_COEFF)), at least the preview's resolution; ``simulate`` then refines it
  until the Richardson estimate is below e.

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

import hashlib
import json
import math
from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np
import shapely
import triangle
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Polygon

from ..scene.checks import parse_scene
from ..scene.errors import SceneError
from ..scene.limits import SceneTooLarge
from ..scene.schema import Scene
from .arrangement import arrangement, cutter_lines
from .panel import panel_polygon

__all__ = [
    "MIN_ANGLE",
    "ERROR_COEFF",
    "KH_BOUND",
    "MIN_ELEMENTS_ACROSS",
    "PRESET_FRACTIONS",
    "PanelMesh",
    "build_mesh",
    "estimate_vertices",
    "kh_bound",
    "size_choice",
    "target_size",
]

#: h = fraction * sqrt(panel area) for each ``mesh.preset`` (tuned later by a study).
PRESET_FRACTIONS = {"preview": 1.0 / 12.0, "default": 1.0 / 24.0, "accurate": 1.0 / 48.0}
#: The curvature error of the discretization is about ERROR_COEFF (k h)^2 (fitted on the
#: bilayer ribbons of bench/accuracy_vs_time.py, docs/validation.md: 0.65 (k h)^1.98).
ERROR_COEFF = 0.65
#: Presets keep the expected curvature times the edge length below these: by the error
#: model 4.1 %, 1.7 % and 0.42 %, inside the presets' 5 %, 2 % and 0.5 %.
KH_BOUND = {"preview": 0.25, "default": 0.16, "accurate": 0.08}
#: A curvature-bound size is h0 * 2^(-j / LADDER) (j the fewest steps that meet the bound).
LADDER = 4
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
#: :func:`estimate_vertices` stops counting here when it is given no limit.
COUNT_CAP = 200_000
#: The cheap count (area and curve lengths) is at most 1.25 times the real count on the
#: random scenes (it misses small features, so it can be far below): a scene whose cheap
#: count times this is over the limit is over it without building any geometry.
CHEAP_MARGIN = 0.8
#: Calibration of :func:`estimate_vertices` for Triangle's random meshes (the default
#: pattern): vertices per equilateral triangle of edge h in a feature-mesh triangle, and
#: per h of its boundary edges. Fitted as an upper bound on 270 random scenes of
#: tests/validation/random_scenes.py (the smallest factors never below the real count,
#: which put the median at 1.14), then checked on others.
K_AREA, K_EDGE = 1.3, 1.5
#: Lattice meshes lay out a lattice over the panel's bounding box (a square about its
#: centre for seeded ones) first: more than this many times the vertex limit is refused.
LATTICE_FACTOR = 20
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
    try:
        with np.errstate(all="ignore"):
            rect = shapely.minimum_rotated_rectangle(panel)
    except shapely.errors.GEOSException:  # coordinates near 1e308 overflow inside GEOS
        return 0.0
    if rect.geom_type != "Polygon":  # degenerate
        return 0.0
    c = np.asarray(rect.exterior.coords)
    sides = np.hypot(*(c[1:3] - c[0:2]).T)
    w = float(sides.min())
    return w if math.isfinite(w) else 0.0


def _diagonal(panel: Polygon) -> float:
    minx, miny, maxx, maxy = panel.bounds
    return math.hypot(maxx - minx, maxy - miny)


def size_choice(scene: Scene, panel: Polygon, curvature: float = 0.0) -> tuple[float, str]:
    """Target edge length h (scene units) and the bound that set it (see the module doc):
    ``"given"`` (``mesh.size``), ``"area"`` (the preset's fraction of sqrt(area)),
    ``"width"`` (elements across the narrowest width) or ``"curvature"`` (k h bound).

    ``curvature`` is the curvature magnitude expected (1 / scene unit; 0 for none;
    :func:`solver.mesh_size.expected_curvature`): presets and ``mesh.target_error`` keep ``curvature * h`` at most
    :func:`kh_bound`, stepping h down a ladder of factors 2^(-1/4) from the area/width
    size, so that scenes whose curvature differs a little (a slider drag) share a mesh.
    """
    mesh = scene.mesh
    if mesh.size is not None:  # as given (a size beyond the panel's is the panel's)
        return min(float(mesh.size), _diagonal(panel)), "given"
    preset = mesh.preset or "preview"  # target_error: at least the preview's resolution
    h, bound = PRESET_FRACTIONS[preset] * math.sqrt(panel.area), "area"
    w = narrowest_width(panel)
    if w > 0 and w / MIN_ELEMENTS_ACROSS < h:
        h, bound = w / MIN_ELEMENTS_ACROSS, "width"
    kh = kh_bound(mesh)
    if curvature > 0 and math.isfinite(curvature) and curvature * h > kh:
        steps = math.ceil(LADDER * math.log2(curvature * h / kh) - 1e-9)
        h, bound = h * 2.0 ** (-steps / LADDER), "curvature"
    return h, bound


def kh_bound(mesh) -> float:
    """The largest curvature times edge length that a mesh spec allows: the preset's
    :data:`KH_BOUND`, or for ``target_error`` e the error model's sqrt(e / ERROR_COEFF)."""
    if mesh.target_error is not None:
        return math.sqrt(float(mesh.target_error) / ERROR_COEFF)
    return KH_BOUND[mesh.preset or "default"]


def _target_size(scene: Scene, panel: Polygon, curvature: float = 0.0) -> float:
    return size_choice(scene, panel, curvature)[0]


def target_size(scene, *, curvature: float = 0.0) -> float:
    """Target edge length h (scene units) from ``mesh.size`` or the preset (see module doc);
    ``curvature``: the largest curvature expected (:func:`size_choice`)."""
    scene = _as_scene(scene)
    return _target_size(scene, panel_polygon(scene), curvature)


def _pixel_borders(angles, panel: Polygon):
    """Length of the pixel borders between different angles, the grid nodes where they
    meet (three or more border segments, or a border and the box's edge: nodes that every
    mesh keeps), and the smaller pixel side."""
    a = np.asarray(angles, dtype=float)
    R, C = a.shape
    minx, miny, maxx, maxy = panel.bounds
    dx, dy = (maxx - minx) / C, (maxy - miny) / R
    v = a[:, 1:] != a[:, :-1]  # (R, C-1): vertical border segments
    hz = a[1:, :] != a[:-1, :]  # (R-1, C): horizontal ones
    length = v.sum() * dy + hz.sum() * dx
    degree = np.zeros((R + 1, C + 1), dtype=np.int64)
    r, c = np.nonzero(v)
    np.add.at(degree, (r, c + 1), 1)
    np.add.at(degree, (r + 1, c + 1), 1)
    r, c = np.nonzero(hz)
    np.add.at(degree, (r + 1, c), 1)
    np.add.at(degree, (r + 1, c + 1), 1)
    edge = np.zeros_like(degree, dtype=bool)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    nodes = (degree >= 3) | (edge & (degree >= 1))
    return float(length), int(nodes.sum()), min(dx, dy)


def estimate_vertices(scene, *, limit: int | None = None, curvature: float = 0.0) -> int:
    """An upper bound of the mesh's vertex count, without meshing it.

    The mesh's size follows its size field: h in the open, finer near small features
    (short segments, points or curves close together, tiny holes, narrow necks, sharp
    angles between cutters). The bound integrates it in two steps:

    1. a cheap count from the panel's area and the lengths of its curves alone (the area
       term 2 A / (sqrt(3) h^2) of an equilateral mesh of edge h, plus the curves and the
       pixel-border nodes finer than h): if even :data:`CHEAP_MARGIN` times it is over
       ``limit``, it is returned at once (no geometry is built);
    2. else, for Triangle's random meshes (the default pattern, seed 0), the *feature
       mesh*: Triangle's quality mesh of the same conforming input as :func:`build_mesh`
       (the arrangement of every region border, thinned the same way, and the supports)
       with no area bound, whose triangles are as small as the features make them and no
       smaller. Each of its triangles counts as :data:`K_AREA` times the vertices an
       equilateral mesh of edge h puts in it, or half a vertex if it is smaller (a
       triangulation has about half a vertex per triangle), each boundary edge as
       :data:`K_EDGE` times its length in h: the size field min(h, feature size)
       integrated. Lattice meshes ("regular", or a seed > 0), whose quality refinement
       around the cut lattice varies too much for a formula, are counted exactly: the
       mesher's own Triangle run, capped at ``limit`` added points (cheap for small
       meshes; the cost of meshing for big ones).

    Measured on random scenes (plates, ribbons, freeform outlines with holes, many tiny
    holes, pixels, cutters, supports; sizes from fine to far beyond the panel): never below
    the real count; for random meshes a median of about 1.15 times it and rarely over 2x
    (tests/validation/test_vertex_estimate.py).

    ``curvature``: the largest curvature expected, which bounds a preset's size
    (:func:`size_choice`); :func:`solver.estimate_vertices` computes it from the plies.

    ``limit`` (default :data:`COUNT_CAP`) is where counting stops: a scene over it gets a
    number over it (the cheap count, or ``limit`` + 1 when the feature mesh alone needs
    more), which is all a limit check needs. Supports are taken from
    ``scene.effects.supports``.

    Total: it never raises for a parsed scene. Sizes so extreme that the arithmetic fails
    (float overflow, or GEOS refusing coordinates near 1e308) count as :data:`UNCOUNTABLE`
    vertices, over any limit.
    """
    scene = _as_scene(scene)
    cap = COUNT_CAP if limit is None else max(1, int(limit))
    try:
        return _estimate_vertices(scene, cap, curvature=curvature)
    except Exception:  # shapely.errors.GEOSException, OverflowError, ZeroDivisionError, ...
        return UNCOUNTABLE


def _supports(scene: Scene) -> tuple[np.ndarray, list]:
    """Support points (k, 2) and segments of a scene (what the supports effect meshes)."""
    pts: list = []
    segs: list = []
    for sup in scene.effects.supports or []:
        if sup.points is not None:
            pts += [tuple(p) for p in sup.points]
        elif sup.segment is not None:
            segs.append((tuple(sup.segment[0]), tuple(sup.segment[1])))
    return np.asarray(pts, dtype=float).reshape(-1, 2), segs


def _estimate_vertices(scene: Scene, cap: int, inp: _MeshInput | None = None,
                       extra=None, cheap_only: bool = False, curvature: float = 0.0) -> int:
    panel = panel_polygon(scene) if inp is None else inp.panel
    h = _target_size(scene, panel, curvature)
    points, segments = _supports(scene) if extra is None else extra
    cheap = _cheap_count(scene, panel, h, points, segments)
    if not math.isfinite(cheap) or cheap >= UNCOUNTABLE:
        return UNCOUNTABLE
    if CHEAP_MARGIN * cheap > cap:  # surely over: the cheap count is never that far above
        return int(math.ceil(cheap))
    if cheap_only:
        return 0  # inconclusive
    if inp is None:
        inp = _mesh_input(scene, h, points, segments, panel=panel)
    if scene.mesh.pattern == "regular" or scene.mesh.seed > 0:
        n = _lattice_count(scene, inp, h, cap)  # exact
    else:
        n = _feature_count(inp, h, cap)
        n = None if n is None else max(n, cheap)
    if n is None:
        return cap + 1
    return int(math.ceil(n)) if math.isfinite(n) and n < UNCOUNTABLE else UNCOUNTABLE


def _cheap_count(scene: Scene, panel: Polygon, h: float, points, segments) -> float:
    """Vertices from the area and the curves' lengths alone (no geometry built): about the
    real count of a panel without small features, and below the count of one with them."""
    if not h > 0:
        return math.inf
    with np.errstate(all="ignore"):
        rel = math.sqrt(panel.area) / h  # no overflow for tiny h
    n_area = 2.0 / math.sqrt(3.0) * rel * rel if rel < 1e9 else math.inf
    n_line = 0.5 * panel.length / h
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
    n_line += len(points) + sum(math.dist(a, b) for a, b in segments) / h
    return max(n_area + n_line, n_nodes + n_line) + 3


def _feature_count(inp: _MeshInput, h: float, cap: int) -> float | None:
    """The size-field integral of :func:`estimate_vertices` (step 2); None if the feature
    mesh needs more than ``cap`` vertices."""
    verts, segs = _flush(inp.verts / h, inp.segs)  # in units of h, as build_mesh does
    tri_in: dict = {"vertices": verts, "segments": segs}
    holes = _hole_points(inp)
    if len(holes):
        tri_in["holes"] = holes / h
    out = triangle.triangulate(tri_in, f"pq{MIN_ANGLE}S{cap}Q")
    V = np.asarray(out["vertices"], dtype=float)
    if len(V) >= len(verts) + cap:
        return None
    T = np.asarray(out["triangles"], dtype=np.int64)
    p = V[T]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])  # in h^2
    n_tri = np.maximum(0.5, K_AREA * area / (2.0 * _EQ)).sum()
    e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    key, cnt = np.unique(e[:, 0] * len(V) + e[:, 1], return_counts=True)  # 1-D: fast
    b = key[cnt == 1]
    ell = np.hypot(*(V[b // len(V)] - V[b % len(V)]).T)
    n_bnd = 0.5 * np.maximum(1.0, K_EDGE * ell).sum()
    return float(n_tri + n_bnd + 3)


def _lattice_count(scene: Scene, inp: _MeshInput, h: float, cap: int) -> float | None:
    """The exact vertex count of a lattice mesh (the mesher's own Triangle run, with at
    most ``cap`` added points); None if it is over ``cap``."""
    try:
        _check_lattice(inp.panel, h, scene, cap)
    except SceneTooLarge:
        return None
    verts, segs = _lattice_input(inp, h, scene)
    if len(verts) > cap:
        return None
    out, _ = _triangulate(inp, verts, segs, h, steiner=cap)
    if len(out["vertices"]) >= len(verts) + cap:
        return None
    return float(len(np.unique(out["triangles"])))  # the used ones, as build_mesh keeps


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


def _triangulate(inp: _MeshInput, verts: np.ndarray, segs: np.ndarray, h: float,
                 steiner: int) -> tuple[dict, float]:
    """Triangle's quality mesh of the PSLG (verts, segs) of ``inp``'s faces, target size h,
    at most ``steiner`` added points; its output (in units of the returned scale)."""
    max_area = AREA_FACTOR * _EQ * h * h
    # Triangle works on coordinates in units of the target edge size h, so the same panel
    # drawn in mm or in m gives Triangle the same numbers and switches, hence the same
    # mesh in proportion (unit invariance; outline points come back to within an ulp).
    # Magnitudes below 2^-100 are flushed to 0: Triangle's exact predicates assume no
    # underflow, and subnormal input can crash it.
    scale = float(h) if h > 0 else 2.0 ** math.ceil(
        math.log2(max(float(np.abs(verts).max()), 1e-300)))
    verts, segs = _flush(verts / scale, segs)
    seeds = np.array(
        [[*f.representative_point().coords[0], i, max_area] for i, f in enumerate(inp.faces)],
        dtype=float,
    )
    seeds[:, :2] /= scale
    seeds[:, 3] /= scale * scale
    tri_in = {"vertices": verts, "segments": segs, "regions": seeds}
    holes = _hole_points(inp)
    if len(holes):
        tri_in["holes"] = holes / scale
    switches = f"pq{MIN_ANGLE}Aa{_fmt(max_area / (scale * scale))}S{steiner}Q"
    return triangle.triangulate(tri_in, switches), scale


def _check_lattice(panel: Polygon, h: float, scene: Scene, max_vertices: int) -> None:
    """Refuse a lattice mesh whose lattice (laid out over the bounding box) is far over the
    limit: its memory, not its vertices, would be the problem."""
    random = scene.mesh.pattern == "random"
    n_lattice = _lattice_size(panel, h, random)
    if n_lattice > LATTICE_FACTOR * max_vertices:
        what = "a seeded random mesh (mesh.seed > 0)" if random else "a regular mesh"
        raise SceneTooLarge(
            ("mesh",),
            f"For {what} of this panel the mesher would lay out a lattice of about "
            f"{n_lattice:,.0f} points over its bounding box, far more than the "
            f"{max_vertices:,} vertices allowed (the panel fills little of that box); use "
            "mesh.seed 0 and the pattern 'random', or a coarser mesh.",
            what="vertices", count=int(min(n_lattice, UNCOUNTABLE)), limit=max_vertices)


def _lattice_input(inp: _MeshInput, h: float, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The PSLG of a lattice mesh: boundaries subdivided at h, the lattice inside."""
    verts, segs = _subdivide(inp.verts, inp.segs, h)
    rng = np.random.default_rng(scene.mesh.seed) if scene.mesh.pattern == "random" else None
    inner = _interior_points(inp.panel, verts, segs, h, rng)
    return (np.concatenate([verts, inner]) if len(inner) else verts), segs


def _lattice_size(panel: Polygon, h: float, rotated: bool) -> float:
    """Points :func:`_lattice` lays out (before keeping those in the panel)."""
    minx, miny, maxx, maxy = panel.bounds
    if rotated:
        r = 0.5 * math.hypot(maxx - minx, maxy - miny) + h
        minx, maxx, miny, maxy = -r, r, -r, r
    dy = h * math.sqrt(3.0) / 2.0
    return ((maxx - minx) / h + 4.0) * ((maxy - miny) / dy + 4.0)


@dataclass
class _MeshInput:
    """What Triangle meshes: the arrangement's faces and their PSLG (plus constraints)."""

    panel: Polygon
    faces: list
    verts: np.ndarray  # (k, 2)
    segs: np.ndarray  # (s, 2) int
    has_extra: bool
    n_points: int = 0  # isolated constraint points (supports)


def _mesh_input(scene: Scene, h: float, extra_points=None, extra_segments=None,
                panel: Polygon | None = None) -> _MeshInput:
    """The conforming input of the mesh of target size h (see the module doc)."""
    panel, faces = arrangement(scene, simplify=SIMPLIFY * h, panel=panel)
    if not faces:  # pragma: no cover - validate_geometry rejects such panels
        raise SceneError(("surface",), "The panel has no area to mesh.")
    verts, segs = _pslg(faces)
    diag = _diagonal(panel)
    if _has_tiny_features(verts, segs, FEATURE_TOL * diag):
        # points or curves a hair apart (a closing point off by rounding noise, a vertex
        # nearly on another edge): snap-round the drawing to a fine grid, which merges them
        grid = 2.0 ** math.ceil(math.log2(SNAP_GRID * diag))
        panel, faces = arrangement(scene, simplify=SIMPLIFY * h, grid=grid, panel=panel)
        verts, segs = _pslg(faces)
    has_extra = bool((extra_points is not None and len(extra_points)) or extra_segments)
    if has_extra:
        verts, segs = _with_constraints(faces, panel, extra_points if extra_points is not None
                                        else [], extra_segments or [])
        tol = FEATURE_TOL * diag
        if (len(cKDTree(verts).query_pairs(tol, output_type="ndarray"))
                or _has_tiny_features(verts, segs, tol)):
            # support points a hair apart, or a hair off a segment (of the drawing or of a
            # support): snap them together. Triangle crashes on a vertex 1e-26 off a
            # segment (a drawn scene of tests/validation/test_vertex_estimate.py)
            grid = 2.0 ** math.ceil(math.log2(SNAP_GRID * diag))
            verts, inv = np.unique(np.round(verts / grid) * grid, axis=0, return_inverse=True)
            segs = np.sort(inv.reshape(-1)[segs], axis=1)
            segs = np.unique(segs[segs[:, 0] != segs[:, 1]], axis=0)
    n_points = len(extra_points) if extra_points is not None else 0
    return _MeshInput(panel, faces, verts, segs, has_extra, n_points)


def _hole_points(inp: _MeshInput) -> np.ndarray:
    """One point inside each hole of the meshed faces (thinned holes included), (k, 2)."""
    holes = []
    if len(inp.panel.interiors):
        covered = shapely.union_all(np.array(inp.faces, dtype=object))
        for part in shapely.get_parts(covered):
            holes += [Polygon(r).representative_point().coords[0] for r in part.interiors]
    return np.asarray(holes, dtype=float).reshape(-1, 2)


def too_many_vertices(scene, est: int, limit: int, *, sync: bool = False,
                      curvature: float = 0.0) -> str:
    """The sentence refusing a mesh of ``est`` estimated vertices over ``limit``: it says
    what is actually too large, and which coarser mesh (if any) would fit (``curvature``
    as for :func:`size_choice`)."""
    scene = _as_scene(scene)
    about = ("an uncountable number of" if est >= UNCOUNTABLE else
             f"over {limit:,}" if est == limit + 1 else f"about {est:,}")
    head = f"The mesh would have {about} vertices, more than the limit of {limit:,}"
    if sync:
        return (f"{head} for synchronous solves; submit the scene to /v1/jobs instead "
                "(POST /v1/jobs), or choose a coarser mesh.")
    coarsest = _coarsest(scene, limit, curvature)
    if coarsest is None:
        return (f"{head}, and no mesh of this panel fits: even the coarsest one would have "
                f"more. {_what_is_large(scene)}")
    spec, n = coarsest
    why = ""
    h, bound = size_choice(scene, panel_polygon(scene), curvature)
    if bound == "curvature":
        why = (f" (the mesh size {h:.3g} keeps curvature x size <= "
               f"{kh_bound(scene.mesh):.3g} with the expected "
               f"curvature {curvature:.3g} per {scene.units}: a strongly curved panel needs "
               "a fine mesh for that accuracy)")
    return f"{head}{why}; choose a coarser mesh: {spec} gives about {n:,} vertices."


def _with_mesh(scene: Scene, **mesh) -> Scene:
    mesh = dict(target_error=None) | mesh  # a suggestion is a preset or a size
    return scene.model_copy(update={"mesh": scene.mesh.model_copy(update=mesh)})


def _coarsest(scene: Scene, limit: int, curvature: float = 0.0) -> tuple[str, int] | None:
    """A coarser mesh spec within ``limit`` (its description and estimate), or None."""
    tries = []
    for preset in ("default", "preview"):
        if scene.mesh.preset in (None, "accurate") or (scene.mesh.preset == "default"
                                                       and preset == "preview"):
            tries.append((f"the preset '{preset}'", _with_mesh(scene, preset=preset, size=None)))
    panel = panel_polygon(scene)
    h = _target_size(scene, panel, curvature)
    diag = _diagonal(panel)
    for f in (2.0, 4.0, 16.0, 256.0, math.inf):
        size = min(h * f, diag)
        if size > h and math.isfinite(size):
            tries.append((f"mesh.size {size:.3g}", _with_mesh(scene, preset=None, size=size)))
    for text, sc in tries:
        n = estimate_vertices(sc, limit=limit, curvature=curvature)
        if n <= limit:
            return text, n
    return None


def _what_is_large(scene: Scene) -> str:
    """Why even the coarsest mesh is too large: the panel's proportions, its size, or its
    small features."""
    panel = panel_polygon(scene)
    minx, miny, maxx, maxy = panel.bounds
    with np.errstate(all="ignore"):
        sides = sorted([0.5 * maxx - 0.5 * minx, 0.5 * maxy - 0.5 * miny])
        w = narrowest_width(panel)
        w = w if 0 < w <= 2 * sides[0] else 2 * sides[0]
        ratio = 2 * sides[1] / w if w > 0 else math.inf
    if ratio > 1e3:
        return (f"The panel is too large for any mesh at its size ratio: it is about "
                f"{ratio:.3g} times longer than it is wide, and every mesh needs a few "
                "elements across its width; check the dimensions and the units.")
    if not (math.isfinite(panel.area) and math.isfinite(_diagonal(panel))):
        return "The panel is too large to compute with; check the units and the coordinates."
    return ("Its small features force a fine mesh: tiny holes, short or nearly touching "
            "segments, cutters close together or at sharp angles, or fine pixels; "
            "simplify them or leave out those smaller than the mesh.")


def build_mesh(scene, *, max_vertices: int = 200_000, extra_points=None,
               extra_segments=None, curvature: float = 0.0) -> PanelMesh:
    """Mesh the panel (see the module doc). ``scene``: a :class:`Scene` or a scene dict.

    ``extra_points`` (k, 2) and ``extra_segments`` [((x0, y0), (x1, y1)), ...] become mesh
    vertices and chains of mesh edges (used for supports); they do not split regions.

    Raises :class:`SceneError` at ``("mesh",)`` if :func:`estimate_vertices` exceeds
    ``max_vertices`` (the cheap part before any geometry, the rest before Triangle runs),
    or if Triangle needs more than that anyway (it is capped through its Steiner-point
    limit). ``curvature``: the largest curvature expected (:func:`size_choice`).
    """
    scene = _as_scene(scene)
    h = _target_size(scene, panel_polygon(scene), curvature)
    key = _mesh_key(scene, h, max_vertices, extra_points, extra_segments)
    mesh = _MESH_CACHE.get(key)
    if mesh is None:
        mesh = _build_mesh(scene, h, max_vertices, extra_points, extra_segments, curvature)
        for a in (mesh.vertices, mesh.faces, mesh.face_region, mesh.boundary_edges):
            a.setflags(write=False)  # shared by every later solve of this mesh
        if mesh.n_faces <= _MESH_CACHE_MAX_FACES:
            _MESH_CACHE[key] = mesh
            while len(_MESH_CACHE) > _MESH_CACHE_SIZE:
                _MESH_CACHE.popitem(last=False)
    else:
        _MESH_CACHE.move_to_end(key)
    return replace(mesh, regions=list(mesh.regions))


#: recent meshes by :func:`_mesh_key`: a re-solve of the same panel (a slider drag over
#: angles, thicknesses or shrinkages, warm or cold) gets its mesh without meshing again
#: (~3.5 ms of a preview solve of setup 1). Bounded: _MESH_CACHE_SIZE meshes of at most
#: _MESH_CACHE_MAX_FACES faces each (~10 MB at most); their arrays are read-only.
_MESH_CACHE: OrderedDict = OrderedDict()
_MESH_CACHE_SIZE = 8
_MESH_CACHE_MAX_FACES = 50_000


def _mesh_key(scene: Scene, h: float, max_vertices: int, extra_points, extra_segments) -> str:
    """A digest of everything :func:`build_mesh` reads: the scene's units, surface and mesh
    spec, each ply's region borders (its fibers' kind, cutters, pixel angles as given),
    the supports, the size h, the vertex limit and the extra points and segments. The ply
    thicknesses, materials, shrinkages and uniform or region angles, the other effects
    and the solver settings are left out: the mesh does not depend on them (the expected
    curvature only through h). Not :func:`solver.mesh_key`, which names the mesh before
    its size is computed and merges pixel matrices of one pattern: this key must be exact
    on the mesher's inputs, so it keeps the pixel angles as given."""
    full = scene.model_dump(mode="json")
    data = {k: full[k] for k in ("units", "surface", "mesh")}
    data["plies"] = [{k: v for k, v in p["fibers"].items() if k in ("kind", "cutters")}
                     | ({"angles": p["fibers"]["angles"]} if p["fibers"]["kind"] == "pixels"
                        else {})
                     for p in full["plies"]]
    data["supports"] = full["effects"].get("supports")
    data["h"], data["max_vertices"] = float(h).hex(), int(max_vertices)
    pts = np.asarray(extra_points if extra_points is not None else [], dtype=float)
    data["points"] = [float(v).hex() for v in pts.ravel()]
    data["segments"] = [[[float(c).hex() for c in q] for q in seg]
                        for seg in (extra_segments or [])]
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _build_mesh(scene: Scene, h: float, max_vertices: int, extra_points, extra_segments,
                curvature: float) -> PanelMesh:
    """:func:`build_mesh` without the cache."""
    extra = (np.asarray(extra_points if extra_points is not None else [], dtype=float)
             .reshape(-1, 2), list(extra_segments or []))

    def refuse(est):
        return SceneTooLarge(("mesh",), too_many_vertices(scene, est, max_vertices,
                                                          curvature=curvature),
                             what="vertices", count=est, limit=max_vertices)

    try:
        est = _estimate_vertices(scene, max_vertices, extra=extra, inp=None,
                                 cheap_only=True, curvature=curvature)
    except Exception:
        est = UNCOUNTABLE
    if est > max_vertices:
        raise refuse(est)
    inp = _mesh_input(scene, h, *extra)
    if scene.mesh.pattern == "random" and scene.mesh.seed == 0:
        # (a lattice mesh's count is exact only by meshing it: its Triangle run below has
        # the limit as its Steiner cap, which checks it as well)
        try:
            est = _estimate_vertices(scene, max_vertices, extra=extra, inp=inp,
                                     curvature=curvature)
        except Exception:
            est = UNCOUNTABLE
        if est > max_vertices:
            raise refuse(est)
    panel, faces, verts, segs, has_extra = (inp.panel, inp.faces, inp.verts, inp.segs,
                                            inp.has_extra)
    pattern, seed = scene.mesh.pattern, scene.mesh.seed
    if pattern == "regular" or seed > 0:
        _check_lattice(panel, h, scene, max_vertices)
        verts, segs = _lattice_input(inp, h, scene)
    if len(verts) > max_vertices:
        raise refuse(max_vertices + 1)
    # Triangle may add up to max_vertices points: if it needs all of them, the mesh is over
    # the limit (and Triangle stopped early); a mesh within the limit was never cut short.
    out, scale = _triangulate(inp, verts, segs, h, steiner=max_vertices)
    verts_in = verts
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
    if len(V) > max_vertices:  # Triangle stopped at its cap
        raise refuse(max_vertices + 1)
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
