"""The scene, wire format v1 (see DESIGN.md), as pydantic v2 models; and its geometric checks.

One definition for the whole project: the HTTP service validates request bodies with
:class:`Scene`, ``python -m solver schema`` prints ``Scene.model_json_schema()``.

Parsing is in two steps:

1. ``Scene.model_validate(data)`` checks the schema: field names (unknown fields are
   rejected everywhere, so typos are caught), types, signs, finiteness of every number,
   preset names. It raises :class:`pydantic.ValidationError`; turn it into readable
   messages with :func:`solver.errors.validation_detail`.
2. :func:`validate_geometry` checks what a schema cannot: a closed, simple outline with
   area; holes inside it and apart; a rectangular pixel matrix; cutters that split the
   panel; label points inside the panel, at most one per region. It raises
   :class:`solver.errors.SceneError` with the path of the offending field.

:func:`parse_scene` does both.

Choices where DESIGN.md is silent (documented here, used everywhere):

- ``plate`` and ``ribbon`` are the same rectangle, centred at the origin, ``length`` along x
  and ``width`` along y; "ribbon" only says that it is long and narrow.
- A freeform outline (and each hole) may repeat its first point at the end or not; it may
  run either way round. It needs at least 3 distinct points, must not cross itself and must
  enclose area. Holes lie strictly inside the outline (not touching it) and apart from
  each other.
- Per ply, ``thickness``, ``material`` and ``fibers`` are required; ``shrinkage`` defaults to 0
  (a passive ply). A custom material needs E1, E2, G12, nu12 and density; alpha1 and alpha2
  default to 0. Its nu12 must keep the ply's stiffness positive definite (nu12^2 < E1/E2).
- ``fibers: {"kind": "isotropic"}`` needs an isotropic material (E1 = E2 and
  G12 = E/(2(1+nu)), e.g. ``"isotropic_resin"``) and, if shrinkage is given as an object,
  equal ``transverse`` and ``fiber`` values: without fibers there is no direction.
- ``shrinkage`` must be in (-1, 1): a shrinkage of 100 % or more is impossible; negative
  values swell. As an object, ``transverse`` and ``fiber`` default to 0.
- ``mesh`` takes either ``preset`` or ``size`` (not both; neither means preset "default"),
  plus ``pattern`` ("random" | "regular", default "random") and ``seed`` (integer >= 0,
  default 0). See :mod:`solver.meshing` for what they mean.
- ``effects`` names the optional effects (gravity, supports, thermal, ground; see
  :mod:`solver.effects.models`); an unknown name is an error.
- A region label may override the ply's ``thickness`` and ``material`` in its region.
- The panel's bounding-box diagonal must be at least :data:`MIN_PANEL_SIZE` (1e-6 scene
  units), and no ply may be thicker than the panel is across: both are units slips.
- A region thinner than :data:`SLIVER_WIDTH` of the panel's diagonal (a cutter drawn a hair
  off the outline or another cutter) is an error: it could not be meshed sensibly.
- Geometric messages about a ply start with "In ply p," (plies numbered from 0, bottom first).
- Open cutters are extended by a hair (1e-6 of the panel's size) at both ends so that a
  cutter drawn to end exactly on (or a hair short of) the outline still splits the panel.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Union

import numpy as np
import shapely
import shapely.validation
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    model_validator,
)
from pydantic_core import PydanticCustomError
from shapely.geometry import LinearRing, LineString, Point, Polygon
from shapely.geometry.polygon import orient

from .effects.models import Effects
from .errors import SceneError
from .materials import PRESETS, resolve_material

__all__ = [
    "CustomMaterial",
    "FreeformSurface",
    "IsotropicFibers",
    "MeshSpec",
    "PixelFibers",
    "PlateSurface",
    "Ply",
    "RegionFibers",
    "RegionLabel",
    "RibbonSurface",
    "Scene",
    "ShrinkageSplit",
    "SolverSpec",
    "UniformFibers",
    "cutter_lines",
    "panel_polygon",
    "parse_scene",
    "pixel_border_lines",
    "ply_faces",
    "polygon_faces",
    "validate_geometry",
]

MESH_PRESETS = ("preview", "default", "accurate")
#: Smallest supported panel (diagonal of its bounding box, scene units). Huge panels are
#: not refused here: their mesh is, by its vertex count (see solver.meshing).
MIN_PANEL_SIZE = 1e-6
#: A region thinner than this fraction of the panel's diagonal is a drawing error (a cutter
#: that nearly, but not exactly, follows the outline or another cutter).
SLIVER_WIDTH = 1e-5

# -- basic types -------------------------------------------------------------------------------


class _Model(BaseModel):
    """Base of every scene model: unknown fields are errors, numbers must be finite."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Point2 = Annotated[list[Finite], Field(min_length=2, max_length=2, description="[x, y]")]


def _check_shrinkage(v: float) -> float:
    if not -1.0 < v < 1.0:
        raise PydanticCustomError(
            "scene_shrinkage",
            "must be greater than -1 and less than 1 (0.03 means 3 %); "
            "a shrinkage of 100 % or more is impossible, got {value}",
            {"value": v},
        )
    return v


Shrink = Annotated[
    Finite,
    AfterValidator(_check_shrinkage),
    Field(json_schema_extra={"exclusiveMinimum": -1, "exclusiveMaximum": 1}),
]


def _check_preset(v: str) -> str:
    if v not in PRESETS:
        raise PydanticCustomError(
            "scene_unknown_material",
            "is '{value}', which is not a material preset; use one of {names} "
            "or give a custom object with E1, E2, G12, nu12, density, alpha1 and alpha2",
            {"value": v, "names": ", ".join(sorted(PRESETS))},
        )
    return v


PresetName = Annotated[
    str, AfterValidator(_check_preset), Field(json_schema_extra={"enum": sorted(PRESETS)})
]


class CustomMaterial(_Model):
    """A ply material given by its constants (MPa, kg/m^3, 1/K); index 1 is along the fiber."""

    E1: Positive = Field(description="modulus along the fiber, MPa")
    E2: Positive = Field(description="modulus across the fiber, MPa")
    G12: Positive = Field(description="in-plane shear modulus, MPa")
    nu12: Finite = Field(description="major Poisson ratio")
    density: Positive = Field(description="kg/m^3")
    alpha1: Finite = Field(0.0, description="thermal expansion along the fiber, 1/K")
    alpha2: Finite = Field(0.0, description="thermal expansion across the fiber, 1/K")

    @model_validator(mode="after")
    def _positive_definite(self):
        limit = math.sqrt(self.E1 / self.E2)
        if not abs(self.nu12) < limit:
            raise PydanticCustomError(
                "scene_material",
                "has nu12 = {nu12}, which gives a stiffness that is not positive; "
                "nu12 must be between -{limit} and {limit} (the square root of E1/E2)",
                {"nu12": self.nu12, "limit": round(limit, 6)},
            )
        return self


def _material_tag(v: Any) -> str:
    return "preset" if isinstance(v, str) else "custom"


MaterialSpec = Annotated[
    Union[Annotated[PresetName, Tag("preset")], Annotated[CustomMaterial, Tag("custom")]],
    Discriminator(_material_tag),
]


class ShrinkageSplit(_Model):
    """Shrinkage across and along the fibers (positive shrinks; 0.03 = 3 %)."""

    transverse: Shrink = 0.0
    fiber: Shrink = 0.0


def _shrinkage_tag(v: Any) -> str:
    return "split" if isinstance(v, (Mapping, ShrinkageSplit)) else "scalar"


ShrinkageSpec = Annotated[
    Union[Annotated[Shrink, Tag("scalar")], Annotated[ShrinkageSplit, Tag("split")]],
    Discriminator(_shrinkage_tag),
]

# -- surfaces ----------------------------------------------------------------------------------


class PlateSurface(_Model):
    """A rectangle centred at the origin: ``length`` along x, ``width`` along y."""

    kind: Literal["plate"]
    length: Positive
    width: Positive


class RibbonSurface(_Model):
    """Same geometry as a plate (``length`` along x); the name says it is long and narrow."""

    kind: Literal["ribbon"]
    length: Positive
    width: Positive


class FreeformSurface(_Model):
    """A polygon outline ``[[x, y], ...]`` (closed implicitly or explicitly) with optional holes."""

    kind: Literal["freeform"]
    boundary: Annotated[list[Point2], Field(min_length=3)]
    holes: list[Annotated[list[Point2], Field(min_length=3)]] = Field(default_factory=list)


Surface = Annotated[
    Union[PlateSurface, RibbonSurface, FreeformSurface], Field(discriminator="kind")
]

# -- fibers ------------------------------------------------------------------------------------


class UniformFibers(_Model):
    """One fiber angle for the whole ply (degrees, counter-clockwise from +x)."""

    kind: Literal["uniform"]
    angle: Finite


class PixelFibers(_Model):
    """A matrix of angles tiling the surface's bounding box: row 0 at min y, column 0 at min x."""

    kind: Literal["pixels"]
    angles: Annotated[list[Annotated[list[Finite], Field(min_length=1)]], Field(min_length=1)]


class RegionLabel(_Model):
    """The label of one region: a point inside it and its angle (and optional overrides)."""

    point: Point2
    angle: Finite
    thickness: Positive | None = None
    material: MaterialSpec | None = None


class RegionFibers(_Model):
    """Regions cut by open (crossing the outline) or closed cutter polylines, one label each."""

    kind: Literal["regions"]
    cutters: list[Annotated[list[Point2], Field(min_length=2)]] = Field(default_factory=list)
    regions: list[RegionLabel] = Field(default_factory=list)
    default_angle: Finite = 0.0


class IsotropicFibers(_Model):
    """No fibers: an isotropic ply (needs an isotropic material)."""

    kind: Literal["isotropic"]


Fibers = Annotated[
    Union[UniformFibers, PixelFibers, RegionFibers, IsotropicFibers], Field(discriminator="kind")
]

# -- plies, mesh, solver, scene ----------------------------------------------------------------


class Ply(_Model):
    """One ply of the laminate (plies are listed bottom first)."""

    thickness: Positive
    material: MaterialSpec
    fibers: Fibers
    shrinkage: ShrinkageSpec = 0.0

    @model_validator(mode="after")
    def _isotropic_consistency(self):
        if self.fibers.kind != "isotropic":
            return self
        mat = resolve_material(self.material)
        if not mat.isotropic:
            raise PydanticCustomError(
                "scene_isotropic_ply",
                "has fibers of kind 'isotropic' but an orthotropic material; give an isotropic "
                "material (E1 = E2 and G12 = E1/(2(1+nu12)), e.g. 'isotropic_resin') or a fiber "
                "angle",
            )
        s = self.shrinkage
        if isinstance(s, ShrinkageSplit) and s.transverse != s.fiber:
            raise PydanticCustomError(
                "scene_isotropic_ply",
                "is isotropic (no fibers), so its shrinkage has no direction; give shrinkage "
                "as a single number",
            )
        return self


class MeshSpec(_Model):
    """Mesh resolution: a ``preset`` relative to the panel, or an edge ``size`` in scene units."""

    preset: Literal["preview", "default", "accurate"] | None = None
    size: Positive | None = Field(None, description="target edge length, scene units")
    pattern: Literal["random", "regular"] = "random"
    seed: Annotated[int, Field(ge=0)] = 0
    estimate_error: bool = Field(
        False, description="also solve on a mesh twice as coarse and return a Richardson "
        "estimate of the discretization error of the curvature (result.error_estimate); "
        "costs about a quarter more time")

    @model_validator(mode="after")
    def _one_of(self):
        if self.preset is not None and self.size is not None:
            raise PydanticCustomError(
                "scene_mesh", "has both 'preset' and 'size'; give only one of them"
            )
        if self.preset is None and self.size is None:
            self.preset = "default"
        return self


class SolverSpec(_Model):
    tolerance: Positive = 1e-8
    max_iterations: Annotated[int, Field(ge=1)] = 200


def _nonfinite_path(obj, path=""):
    """The first path inside a JSON-like value holding a non-finite number, or None."""
    if isinstance(obj, bool):
        return None
    if isinstance(obj, (int, float)):
        return None if math.isfinite(obj) else (path or "effects")
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            p = _nonfinite_path(v, f"{path}.{k}" if path else str(k))
            if p is not None:
                return p
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            p = _nonfinite_path(v, f"{path}[{i}]")
            if p is not None:
                return p
    return None


class Scene(_Model):
    """A panel and its laminate: wire format v1."""

    version: Literal[1] = 1
    units: Literal["mm", "cm", "m"] = "cm"
    surface: Surface
    plies: Annotated[list[Ply], Field(min_length=1, description="bottom ply first")]
    effects: Effects = Field(default_factory=Effects,
                             description="only the effects named here are simulated")
    mesh: MeshSpec = Field(default_factory=MeshSpec)
    solver: SolverSpec = Field(default_factory=SolverSpec)


def parse_scene(data) -> Scene:
    """Validate a scene dict (or :class:`Scene`) completely: schema, then geometry.

    Raises :class:`pydantic.ValidationError` or :class:`solver.errors.SceneError`.
    """
    scene = data if isinstance(data, Scene) else Scene.model_validate(data)
    validate_geometry(scene)
    return scene


# -- geometry ----------------------------------------------------------------------------------


#: Points closer than this fraction of a curve's span (outline, hole) or of the panel's
#: diagonal (cutters) to the previous point are duplicates: CAD rounding noise, e.g. a
#: closing point that misses the first one by 1e-13.
DUPLICATE_TOL = 1e-9


def _dedupe(points, tol: float) -> list[tuple[float, float]]:
    """Points without those within ``tol`` of the previously kept one."""
    out: list[tuple[float, float]] = []
    for p in points:
        q = (float(p[0]), float(p[1]))
        if not out or (q != out[-1] and math.hypot(q[0] - out[-1][0], q[1] - out[-1][1]) > tol):
            out.append(q)
    return out


def _distinct_ring(points) -> list[tuple[float, float]]:
    """A ring's points without (near-)repeats of consecutive points, without the closing point."""
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    span = float(np.ptp(xy, axis=0).max()) if len(xy) else 0.0
    tol = DUPLICATE_TOL * span
    out = _dedupe(points, tol)
    while len(out) > 1 and math.hypot(out[0][0] - out[-1][0], out[0][1] - out[-1][1]) <= tol:
        out.pop()
    return out


def _fmt_xy(x: float, y: float) -> str:
    return f"({x:.6g}, {y:.6g})"


def _check_ring(points, path, what: str) -> Polygon:
    """A valid counter-clockwise polygon from an outline, or a SceneError naming ``path``."""
    pts = _distinct_ring(points)
    n_distinct = len(set(pts))
    if n_distinct < 3:
        raise SceneError(
            path,
            f"The {what} needs at least 3 distinct points to enclose an area; it has {n_distinct}.",
        )
    xy = np.asarray(pts)
    span = float(np.ptp(xy, axis=0).max())
    with np.errstate(all="ignore"):  # area in units of span^2: no overflow for huge outlines
        hull = shapely.MultiPoint((xy - xy.min(axis=0)) / span).convex_hull
    if not hull.area > 1e-12:
        raise SceneError(path, f"The {what} encloses no area: all its points lie on one line.")
    ring = LinearRing(pts)
    with np.errstate(all="ignore"):
        simple = ring.is_simple
    if not simple:
        poly = Polygon(pts)
        where = ""
        m = re.search(r"\[([-+0-9.eE]+) ([-+0-9.eE]+)\]", shapely.validation.explain_validity(poly))
        if m:
            where = " near " + _fmt_xy(float(m.group(1)), float(m.group(2)))
        raise SceneError(
            path,
            f"The {what} crosses itself{where}; draw it as a simple closed curve "
            "(no bow-tie or loop).",
        )
    poly = orient(Polygon(pts), 1.0)
    if not poly.is_valid:
        raise SceneError(path, f"The {what} is not a valid polygon with a positive area.")
    return poly


def _surface_polygon(surface, check: bool) -> Polygon:
    if surface.kind in ("plate", "ribbon"):
        a, b = 0.5 * surface.length, 0.5 * surface.width
        return shapely.box(-a, -b, a, b)
    if check:
        shell = _check_ring(surface.boundary, ("surface", "boundary"), "outline")
        holes = [
            _check_ring(h, ("surface", "holes", i), f"hole {i}")
            for i, h in enumerate(surface.holes)
        ]
        for i, h in enumerate(holes):
            if not shell.contains_properly(h):
                raise SceneError(
                    ("surface", "holes", i),
                    f"Hole {i} is not strictly inside the outline: it crosses, touches or lies "
                    "outside it.",
                )
            for j in range(i):
                if h.intersects(holes[j]):
                    raise SceneError(
                        ("surface", "holes", i),
                        f"Hole {i} overlaps or touches hole {j}; holes must be apart.",
                    )
        poly = Polygon(shell.exterior.coords, [h.exterior.coords for h in holes])
    else:
        poly = Polygon(_distinct_ring(surface.boundary), [_distinct_ring(h) for h in surface.holes])
    if check and not poly.is_valid:  # pragma: no cover - the checks above should catch it
        raise SceneError(("surface",), "The panel outline and holes do not form a valid polygon.")
    return orient(poly, 1.0)


def panel_polygon(scene: Scene) -> Polygon:
    """The flat panel (outline minus holes) as a counter-clockwise shapely Polygon."""
    return _surface_polygon(scene.surface, check=False)


def _hair(panel: Polygon) -> float:
    minx, miny, maxx, maxy = panel.bounds
    return 1e-6 * math.hypot(maxx - minx, maxy - miny)


def cutter_lines(fibers: RegionFibers, panel: Polygon) -> list[LineString]:
    """The cutters of a regions ply as LineStrings; open ones extended by a hair at both ends."""
    eps = _hair(panel)
    minx, miny, maxx, maxy = panel.bounds
    tol = DUPLICATE_TOL * math.hypot(maxx - minx, maxy - miny)
    lines = []
    for c in fibers.cutters:
        pts = _dedupe(c, tol)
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
    eps = _hair(panel)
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


def validate_geometry(scene) -> None:
    """Check what the schema cannot; raise :class:`SceneError` with the offending field's path.

    ``scene`` is a :class:`Scene` (a dict is parsed first). Checks, in order: the freeform
    outline and holes (see :func:`_check_ring`); per ply, finite angles, a rectangular
    non-empty pixel matrix, cutters that each split the panel (cross the outline or close a
    loop inside it), label points strictly inside the panel and off the cutters, at most one
    label per region.
    """
    if not isinstance(scene, Scene):
        scene = Scene.model_validate(scene)
    panel = _surface_polygon(scene.surface, check=True)
    minx, miny, maxx, maxy = panel.bounds
    diag = math.hypot(maxx - minx, maxy - miny)
    if not diag >= MIN_PANEL_SIZE:
        raise SceneError(
            ("surface",),
            f"The panel is only {diag:.3g} {scene.units} across; panels must be at least "
            f"{MIN_PANEL_SIZE:g} {scene.units} across (check the units).",
        )
    for p, ply in enumerate(scene.plies):
        if ply.thickness >= diag:
            raise SceneError(
                ("plies", p, "thickness"),
                f"Ply {p} is {ply.thickness:g} {scene.units} thick, more than the panel is "
                "across; check the units.",
            )
    for p, ply in enumerate(scene.plies):
        fib = ply.fibers
        base = ("plies", p, "fibers")
        try:
            if fib.kind == "uniform":
                if not math.isfinite(fib.angle):
                    raise SceneError((*base, "angle"), "The fiber angle must be a finite number.")
            elif fib.kind == "pixels":
                _check_pixels(fib, base)
            elif fib.kind == "regions":
                _check_regions(scene, p, fib, panel, base)
        except SceneError as exc:  # say which ply (plies are numbered from 0, bottom first)
            msg = exc.message
            raise SceneError(exc.path, f"In ply {p}, {msg[:1].lower()}{msg[1:]}") from None


def _check_pixels(fib: PixelFibers, base) -> None:
    rows = fib.angles
    if len(rows) == 0:
        raise SceneError((*base, "angles"), "The pixel matrix is empty; give at least one row.")
    n0 = len(rows[0])
    for r, row in enumerate(rows):
        if len(row) == 0:
            raise SceneError((*base, "angles", r), f"Row {r} of the pixel matrix is empty.")
        if len(row) != n0:
            raise SceneError(
                (*base, "angles", r),
                f"Row {r} of the pixel matrix has {len(row)} angle{'s' if len(row) != 1 else ''} "
                f"but row 0 has {n0}; "
                "every row needs the same number of columns.",
            )
    bad = np.argwhere(~np.isfinite(np.asarray(rows, dtype=float)))
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise SceneError((*base, "angles", r, c), "Every angle must be a finite number.")


def _check_regions(scene: Scene, p: int, fib: RegionFibers, panel: Polygon, base) -> None:
    if not math.isfinite(fib.default_angle):
        raise SceneError((*base, "default_angle"), "default_angle must be a finite number.")
    lines = cutter_lines(fib, panel)
    for k, line in enumerate(lines):
        if line is None:
            raise SceneError((*base, "cutters", k), f"Cutter {k} needs at least 2 distinct points.")
    faces = polygon_faces(panel, lines)
    n_all = len(faces)
    minx, miny, maxx, maxy = panel.bounds
    thin = SLIVER_WIDTH * math.hypot(maxx - minx, maxy - miny)
    for f in faces:
        width = 2.0 * f.area / f.length  # about the width of a long thin face
        if width < thin:
            rep = f.representative_point()
            k = int(np.argmin([ln.distance(rep) for ln in lines]))
            raise SceneError(
                (*base, "cutters", k),
                f"Cutter {k} runs within about {width:.2g} of the outline or of another cutter "
                f"near {_fmt_xy(rep.x, rep.y)}, leaving a sliver of a region too thin to mesh; "
                "make the curves meet exactly or keep them apart.",
            )
    n_none = len(polygon_faces(panel, []))
    for k, line in enumerate(lines):
        if len(polygon_faces(panel, [line])) > n_none:
            continue  # splits the panel by itself
        others = lines[:k] + lines[k + 1 :]
        if len(polygon_faces(panel, others)) < n_all:
            continue  # splits it together with other cutters
        where = "lies outside the panel" if not line.intersects(panel) else "splits nothing"
        raise SceneError(
            (*base, "cutters", k),
            f"Cutter {k} {where}: a cutter must cross the panel from edge to edge, "
            "close a loop inside it, or meet other cutters so that it cuts off a region.",
        )
    faces = polygon_faces(panel, lines)
    owner: dict[int, int] = {}
    for k, lab in enumerate(fib.regions):
        path = (*base, "regions", k, "point")
        if not math.isfinite(lab.angle):
            raise SceneError((*base, "regions", k, "angle"), "The angle must be a finite number.")
        x, y = float(lab.point[0]), float(lab.point[1])
        pt = Point(x, y)
        if not panel.contains(pt):
            where = "on the outline of" if panel.boundary.distance(pt) == 0 else "outside"
            raise SceneError(
                path,
                f"Label point {_fmt_xy(x, y)} lies {where} the panel; put it inside the region "
                "it labels.",
            )
        hits = [i for i, f in enumerate(faces) if f.contains(pt)]
        if len(hits) != 1:
            raise SceneError(
                path,
                f"Label point {_fmt_xy(x, y)} lies on a cutter; move it inside the region it "
                "labels.",
            )
        i = hits[0]
        if i in owner:
            raise SceneError(
                path,
                f"Label {k} is in the same region as label {owner[i]}; each region takes at "
                "most one label.",
            )
        owner[i] = k


__all__ += ["MESH_PRESETS"]
