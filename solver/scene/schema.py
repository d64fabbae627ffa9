"""The scene, wire format v1 (docs/wire-format.md), as pydantic v2 models.

One definition for the whole project: the HTTP service validates request bodies with
:class:`Scene`, ``python -m solver schema`` prints ``Scene.model_json_schema()``.

Parsing is in two steps:

1. ``Scene.model_validate(data)`` checks the schema: field names (unknown fields are
   rejected everywhere, so typos are caught), types, signs, finiteness of every number,
   preset names (this module).
2. :func:`solver.scene.checks.validate_geometry` checks what a schema cannot: a closed,
   simple outline with area; holes inside it and apart; a rectangular pixel matrix;
   cutters that split the panel; label points inside the panel, at most one per region.

:func:`solver.scene.checks.parse_scene` does both and raises only
:class:`solver.scene.errors.SceneError`.

Choices the wire format leaves open (documented here and in docs/wire-format.md):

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
- ``mesh`` takes one of ``preset``, ``size`` or ``target_error`` (a fraction in (0, 0.5];
  neither means preset "default"),
  plus ``pattern`` ("random" | "regular", default "random") and ``seed`` (integer >= 0,
  default 0). See :mod:`solver.geometry.meshing` for what they mean.
- ``effects`` names the optional effects (gravity, supports, thermal, ground; see
  :mod:`solver.effects.models`); an unknown name is an error.
- A region label may override the ply's ``thickness`` and ``material`` in its region.
- The panel's bounding-box diagonal must be at least :data:`MIN_PANEL_SIZE` (1e-6 scene
  units). Every ply (and region thickness override) must be at least
  :data:`MIN_THICKNESS_RATIO` (1e-6) of that diagonal and thinner than it; the whole
  laminate (each ply at its thickest) at least :data:`MIN_LAMINATE_RATIO` (1e-5) of it
  and thinner than it: units slips, and shells thinner than that are beyond the solver.
- Numbers are strict: a JSON number (an integer is fine where a float is asked for), never
  a string or a Boolean; whole numbers (``mesh.seed``, ``solver.max_iterations``) may be
  given as 3 or 3.0, not 3.5. Booleans are ``true`` / ``false`` only.
- Fiber angles may be any finite number of degrees; they are reduced exactly modulo 180
  (``math.fmod``; a fiber at 280 degrees is the one at 100), so 1e20 means 100 degrees.
- A region thinner than :data:`SLIVER_WIDTH` of the panel's diagonal (a cutter drawn a hair
  off the outline or another cutter) is an error: it could not be meshed sensibly.
- Geometric messages about a ply start with "In ply p," (plies numbered from 0, bottom first).
- Open cutters are extended by a hair (1e-6 of the panel's size) at both ends so that a
  cutter drawn to end exactly on (or a hair short of) the outline still splits the panel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Union

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..effects.models import Effects
from ..laminate.materials import PRESETS, resolve_material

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
    "MESH_PRESETS",
]

MESH_PRESETS = ("preview", "default", "accurate")
#: Smallest supported panel (diagonal of its bounding box, scene units). Huge panels are
#: not refused here: their mesh is, by its vertex count (see solver.geometry.meshing).
MIN_PANEL_SIZE = 1e-6
#: A region thinner than this fraction of the panel's diagonal is a drawing error (a cutter
#: that nearly, but not exactly, follows the outline or another cutter).
SLIVER_WIDTH = 1e-5
#: Every ply is at least this fraction of the panel's diagonal thick (the laminate's CLT is
#: exact for any thickness ratio between its plies) ...
MIN_THICKNESS_RATIO = 1e-6
#: ... the whole laminate at least this fraction (a thinner shell is beyond Newton's
#: reach: its membrane is over 1e10 times stiffer than its bending; at 2e-6 the bilayer
#: ribbon does not converge in 64 load steps, at 2e-5 in 13 iterations) ...
MIN_LAMINATE_RATIO = 1e-5
#: ... and each ply, and the laminate, less than this fraction of it.
MAX_THICKNESS_RATIO = 1.0

# -- basic types -------------------------------------------------------------------------------


class _Model(BaseModel):
    """Base of every scene model: unknown fields are errors, numbers must be finite."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


# strict: a number (ints are fine), never a string or a Boolean
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)]
Point2 = Annotated[list[Finite], Field(min_length=2, max_length=2, description="[x, y]")]
StrictBool = Annotated[bool, Field(strict=True)]


def _no_text(v: Any) -> Any:
    """Whole numbers: a JSON number (3 or 3.0), not a string or a Boolean."""
    if isinstance(v, (str, bytes, bool)):
        raise PydanticCustomError("int_type", "must be a whole number")
    return v


Whole = Annotated[int, BeforeValidator(_no_text)]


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
    alpha1: Finite = Field(default=0.0, description="thermal expansion along the fiber, 1/K")
    alpha2: Finite = Field(default=0.0, description="thermal expansion across the fiber, 1/K")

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
    size: Positive | None = Field(default=None, description="target edge length, scene units")
    pattern: Literal["random", "regular"] = "random"
    seed: Annotated[Whole, Field(ge=0)] = 0
    target_error: Annotated[float, Field(strict=True, gt=0, le=0.5, allow_inf_nan=False)] | None = (
        Field(default=None, description="the relative curvature error to reach, a fraction "
              "(0.01 = 1 %): the mesh is chosen from the error model after a coarse solve "
              "and refined until the Richardson estimate (result.error_estimate) is below "
              "it; exclusive with preset and size"))
    estimate_error: StrictBool = Field(
        default=False, description="also solve on a mesh twice as coarse and return a "
        "Richardson estimate of the discretization error of the curvature "
        "(result.error_estimate); costs about a quarter more time")

    @model_validator(mode="after")
    def _one_of(self):
        given = [k for k in ("preset", "size", "target_error") if getattr(self, k) is not None]
        if len(given) > 1:
            names = " and ".join(f"'{k}'" for k in given)
            raise PydanticCustomError(
                "scene_mesh", "has {names}; give only one of them", {"names": names}
            )
        if not given:
            self.preset = "default"
        return self


class SolverSpec(_Model):
    tolerance: Positive = 1e-8
    max_iterations: Annotated[Whole, Field(ge=1)] = 200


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
