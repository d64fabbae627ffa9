"""The fit problem (``FitProblem``, pydantic v2) and its checks against the scenes.

A problem names scenes, one target per scene, and the values to vary: RFC 6901 JSON
Pointers into the scenes as written, each to a number or an array of numbers that names the
same value in every scene (a shared material: calibration). Every problem is a
:class:`solver.SceneError` whose path starts at the problem's top level, e.g.
``("vary", 0, "path")`` or ``("scenes", 1, "plies", 0, "thickness")``: schema errors first,
then the checks against the scenes. docs/fit.md has the format.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    model_validator,
)

from .. import pointer
from ..scene.checks import parse_scene
from ..scene.errors import SceneError, validate_as
from ..scene.schema import Scene

__all__ = ["CurvatureTarget", "FitOptions", "FitProblem", "Parameter", "SurfaceTarget",
           "VaryRange", "load_problem"]

ERROR_TYPE = "value_error.fit"
#: the most target points of one problem (all scenes)
MAX_TARGET_POINTS = 200_000
#: the most scenes of one problem
MAX_SCENES = 64
#: the most varied numbers of one problem
MAX_PARAMETERS = 10_000

Finite = Annotated[float, Field(allow_inf_nan=False)]
Point3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class SurfaceTarget(_Model):
    """Points on the wanted shape (scene units, any placement in space)."""

    kind: Literal["surface"] = "surface"
    vertices: Annotated[list[Point3], Field(min_length=3)] = Field(
        description="points on the wanted mid-surface, [[x, y, z], ...], scene units; any "
        "number (at least 3) and any placement: the fit aligns them rigidly")


class CurvatureTarget(_Model):
    """Summary curvatures as measured on a coupon (any subset, at least one)."""

    kind: Literal["curvature"] = "curvature"
    k1: Finite | None = Field(default=None, description="summary k1, 1/unit")
    k2: Finite | None = Field(default=None, description="summary k2, 1/unit")
    dir1_angle: Finite | None = Field(default=None, description="summary dir1_angle, degrees "
                                      "(compared modulo 180)")

    @model_validator(mode="after")
    def _some(self):
        if self.k1 is None and self.k2 is None and self.dir1_angle is None:
            raise ValueError("a curvature target needs at least one of k1, k2, dir1_angle")
        return self


def _target_tag(v: Any) -> str | None:
    kind = v.get("kind") if isinstance(v, dict) else getattr(v, "kind", None)
    return kind if kind in ("surface", "curvature") else None


Target = Annotated[
    Annotated[SurfaceTarget, Tag("surface")] | Annotated[CurvatureTarget, Tag("curvature")],
    Discriminator(_target_tag, custom_error_type="fit_target_kind",
                  custom_error_message="must have kind \"surface\" or \"curvature\""),
]


class VaryRange(_Model):
    """One varied value: a pointer into every scene and optional bounds."""

    path: str = Field(description="RFC 6901 JSON Pointer into every scene as written, to a "
                      "number or an array of numbers: '/plies/1/fibers/angles', "
                      "'/plies/1/shrinkage/transverse', '/plies/0/material/E2', "
                      "'/plies/0/thickness'")
    lower: Finite | None = Field(default=None, description="lower bound of every number")
    upper: Finite | None = Field(default=None, description="upper bound of every number")


class FitOptions(_Model):
    """How the fit runs."""

    max_iterations: Annotated[int, Field(ge=1, le=10_000)] = Field(
        default=100, description="outer iterations (accepted steps)")
    tolerance: Annotated[float, Field(gt=0, lt=1)] = Field(
        default=1e-6, description="relative tolerance of the objective, the step and the "
        "gradient (scipy's ftol, xtol, gtol)")
    method: Literal["least_squares", "lbfgsb"] = Field(
        default="least_squares", description="'least_squares': bounded Gauss-Newton "
        "(scipy least_squares, trust region), its Jacobian from one tangent solve per "
        "parameter; 'lbfgsb': scipy L-BFGS-B on the objective with the adjoint gradient")
    max_forward_solves: Annotated[int, Field(ge=1, le=100_000)] = Field(
        default=500, description="the most forward solves (equilibria) of all scenes, "
        "counted per scene")


class FitProblem(_Model):
    """A fit: scenes, a target per scene, the values to vary (wire format v1)."""

    version: Literal[1] = 1
    scenes: Annotated[list[Scene], Field(min_length=1, max_length=MAX_SCENES)] = Field(
        description="the scenes (wire format v1) that share the varied values")
    targets: Annotated[list[Target], Field(min_length=1, max_length=MAX_SCENES)] = Field(
        description="one target per scene, in the same order")
    vary: Annotated[list[VaryRange], Field(min_length=1, max_length=256)]
    options: FitOptions = Field(default_factory=FitOptions)

    _raw_scenes: list = PrivateAttr(default_factory=list)

    @model_validator(mode="wrap")
    @classmethod
    def _keep_raw_scenes(cls, data: Any, handler):
        """Keep the scenes as written: pointers address them, not the filled-in defaults."""
        model = handler(data)
        raw = data.get("scenes") if isinstance(data, dict) else None
        if isinstance(data, FitProblem):
            model._raw_scenes = json.loads(json.dumps(data._raw_scenes))
        elif isinstance(raw, list) and all(isinstance(s, dict) for s in raw):
            model._raw_scenes = json.loads(json.dumps(raw))
        else:
            model._raw_scenes = [s.model_dump(mode="json") for s in model.scenes]
        return model

    @property
    def raw_scenes(self) -> list[dict]:
        """The scenes as written (JSON types); do not modify them."""
        return self._raw_scenes


# -- what a pointer may name ---------------------------------------------------------------

_CONST = r"(E1|E2|G12|nu12|density|alpha1|alpha2)"
_I = r"(0|[1-9][0-9]*)"
_PATTERNS = [
    (re.compile(rf"/plies/{_I}/thickness"), "thickness"),
    (re.compile(rf"/plies/{_I}/shrinkage(/(transverse|fiber))?"), "shrinkage"),
    (re.compile(rf"/plies/{_I}/material/{_CONST}"), "material"),
    (re.compile(rf"/plies/{_I}/fibers/(angle|default_angle)"), "angle"),
    (re.compile(rf"/plies/{_I}/fibers/angles(/{_I}(/{_I})?)?"), "angle"),
    (re.compile(rf"/plies/{_I}/fibers/regions/{_I}/angle"), "angle"),
    (re.compile(rf"/plies/{_I}/fibers/regions/{_I}/thickness"), "thickness"),
    (re.compile(rf"/plies/{_I}/fibers/regions/{_I}/material/{_CONST}"), "material"),
]
#: quantities that must stay positive: a lower bound of 0 by default
_POSITIVE = {"thickness"}


def _quantity(path: str) -> str | None:
    for pat, kind in _PATTERNS:
        if pat.fullmatch(path):
            if kind == "material" and path.rsplit("/", 1)[1] in ("E1", "E2", "G12", "density"):
                return "modulus"
            return kind
    return None


def _shape(v: Any) -> tuple[int, ...] | None:
    """The shape of a number (()) or a rectangular nested array of numbers; None otherwise."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return ()
    if isinstance(v, list) and v:
        shapes = {_shape(x) for x in v}
        if len(shapes) == 1:
            (s,) = shapes
            if s is not None:
                return (len(v), *s)
    return None


@dataclass
class Parameter:
    """One varied value, laid out in the flat parameter vector.

    Attributes
    ----------
    path : the pointer; index : position in ``FitProblem.vary``.
    quantity : ``angle``, ``thickness``, ``shrinkage``, ``modulus`` or ``material``.
    shape : () for a number, (R,) or (R, C) for an array.
    start : (size,) the start values (the first scene's, row-major).
    lower, upper : (size,) bounds (-inf / inf where none).
    periodic : an angle whose bounds span at least 180 degrees (or none): optimized
        unbounded, reported reduced into [lower, lower + 180).
    offset : first position in the flat vector.
    """

    path: str
    index: int
    quantity: str
    shape: tuple
    start: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    periodic: bool
    offset: int = 0

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.size)

    def value(self, flat: np.ndarray) -> float | list:
        """The JSON value of this parameter in the flat vector (angles reduced)."""
        v = np.asarray(flat[self.slice], dtype=float)
        if self.periodic:
            lo = float(self.lower[0]) if np.isfinite(self.lower[0]) else -90.0
            v = lo + np.mod(v - lo, 180.0)
        return float(v[0]) if not self.shape else v.reshape(self.shape).tolist()


def _err(out: list, path: tuple, msg: str) -> None:
    out.append({"loc": ["body", *path], "msg": msg, "type": ERROR_TYPE})


def _check(problem: FitProblem) -> tuple[list[dict], list[Parameter]]:
    """Problems of a schema-valid problem against its scenes, in FastAPI's detail shape."""
    out: list[dict] = []
    scenes = problem.raw_scenes
    if len(problem.targets) != len(scenes):
        _err(out, ("targets",), f"There are {len(problem.targets)} targets for "
             f"{len(scenes)} scenes; give one target per scene, in the same order.")
    n_points = sum(len(t.vertices) for t in problem.targets if isinstance(t, SurfaceTarget))
    if n_points > MAX_TARGET_POINTS:
        _err(out, ("targets",), f"The targets have {n_points:,} points in all; a fit takes at "
             f"most {MAX_TARGET_POINTS:,} (a few hundred per scene are plenty).")
    for k, sc in enumerate(problem.scenes):
        fx = sc.effects
        if fx.ground is not None:
            _err(out, ("scenes", k, "effects", "ground"), f"scenes[{k}] has a ground; fits do "
                 "not support effects.ground (its contact depends on the start shape). "
                 "Remove it, or hold the panel with supports.")
    params: list[Parameter] = []
    seen: list[tuple[int, list[str]]] = []
    offset = 0
    for i, v in enumerate(problem.vary):
        where = ("vary", i)
        try:
            tokens = pointer.parse(v.path)
        except pointer.PointerError as exc:
            _err(out, (*where, "path"), f"vary[{i}].path: {exc.message}")
            continue
        clash = next((j for j, t in seen if t[: len(tokens)] == tokens[: len(t)]), None)
        if clash is not None:
            same = seen[clash][1] == tokens
            _err(out, (*where, "path"), f"vary[{i}].path {v.path!r} "
                 + ("repeats" if same else "overlaps") + f" vary[{clash}].path "
                 f"{problem.vary[clash].path!r}; vary each value once.")
            continue
        seen.append((i, tokens))
        values, bad = [], False
        for k, raw in enumerate(scenes):
            try:
                val = pointer.get(raw, v.path)
            except pointer.PointerError as exc:
                _err(out, (*where, "path"), f"vary[{i}].path: in scenes[{k}], {exc.message} "
                     "A varied value must be written in every scene.")
                bad = True
                break
            shape = _shape(val)
            if shape is None:
                _err(out, (*where, "path"), f"vary[{i}].path {v.path!r} is "
                     f"{json.dumps(val)[:60]} in scenes[{k}]; it must name a number or an "
                     "array of numbers.")
                bad = True
                break
            values.append((val, shape))
        if bad:
            continue
        shapes = {s for _, s in values}
        if len(shapes) > 1:
            _err(out, (*where, "path"), f"vary[{i}].path {v.path!r} has different shapes in "
                 f"the scenes ({', '.join(str(list(s)) for s in sorted(shapes))}); a pointer "
                 "names the same value in every scene.")
            continue
        quantity = _quantity(v.path)
        if quantity is None:
            _err(out, (*where, "path"), f"vary[{i}].path {v.path!r} is not a value a fit can "
                 "vary: name a ply's thickness, shrinkage, a custom material's constant, a "
                 "fiber angle or pixel matrix, or a region label's angle or thickness (the "
                 "outline, the mesh and the effects stay as given).")
            continue
        shape = values[0][1]
        start = np.asarray(values[0][0], dtype=float).reshape(-1)
        if not np.all(np.isfinite(start)):
            _err(out, (*where, "path"), f"vary[{i}].path {v.path!r}: the start value must be "
                 "finite.")
            continue
        lo = -math.inf if v.lower is None else float(v.lower)
        hi = math.inf if v.upper is None else float(v.upper)
        if quantity in _POSITIVE and v.lower is None:
            lo = 0.0
        if lo >= hi:
            _err(out, (*where, "upper"), f"vary[{i}].upper ({hi:g}) must be above lower "
                 f"({lo:g}).")
            continue
        periodic = quantity == "angle" and hi - lo >= 180.0
        if not periodic:
            below, above = start < lo, start > hi
            if quantity in _POSITIVE and np.any(start <= 0):
                below = start <= lo
            if np.any(below) or np.any(above):
                name = "lower" if np.any(below) else "upper"
                _err(out, (*where, name), f"vary[{i}]: the start value "
                     f"{float(start[np.argmax(below | above)]):g} (scenes[0] at {v.path!r}) "
                     f"is outside [{lo:g}, {hi:g}]; start inside the bounds.")
                continue
        heavy = [k for k, sc in enumerate(problem.scenes)
                 if sc.effects.gravity is not None and sc.effects.gravity.g > 0]
        if heavy and (quantity == "thickness" or v.path.endswith("/density")):
            _err(out, (*where, "path"), f"vary[{i}].path {v.path!r}: scenes[{heavy[0]}] has "
                 "gravity, whose weight depends on this value; fits do not vary thicknesses "
                 "or densities under gravity.")
            continue
        size = start.size
        params.append(Parameter(v.path, i, quantity, shape, start, np.full(size, lo),
                                np.full(size, hi), periodic, offset))
        offset += size
    if offset > MAX_PARAMETERS:
        _err(out, ("vary",), f"The fit varies {offset:,} numbers; it takes at most "
             f"{MAX_PARAMETERS:,}.")
    return out, params


def load_problem(data: Any, *, limits=None) -> tuple[FitProblem, list[Parameter]]:
    """A validated :class:`FitProblem` and its parameter layout from a dict.

    Every scene is also parsed with :func:`solver.parse_scene` (geometry included, with
    ``limits``), its errors at ``("scenes", k, ...)``.

    Raises
    ------
    SceneError
        Every problem, with paths from the problem's top level.
    """
    if isinstance(data, FitProblem):
        problem = data
    else:
        problem = validate_as(FitProblem, data, "The fit problem")
    for k, raw in enumerate(problem.raw_scenes):
        try:
            parse_scene(raw, limits=limits)
        except SceneError as exc:
            detail = [dict(d, loc=["body", "scenes", k, *d["loc"][1:]]) for d in exc.detail]
            raise _prefixed(exc, k, detail) from None
    detail, params = _check(problem)
    if detail:
        first = detail[0]
        raise SceneError(first["loc"][1:], first["msg"], detail=detail)
    return problem, params


def _prefixed(exc: SceneError, k: int, detail: list[dict]) -> SceneError:
    """``exc`` with its paths under ``scenes[k]`` (same class: SceneTooLarge stays 413)."""
    new = SceneError(("scenes", k, *exc.path), f"scenes[{k}]: {exc.message}", detail=detail)
    new.__class__ = type(exc)
    for key, val in vars(exc).items():
        if key not in ("path", "message", "detail"):
            setattr(new, key, val)
    return new
