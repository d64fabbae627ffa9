"""The sweep spec (``SweepSpec``, pydantic v2) and its checks against the base scene.

A spec names a base scene, the fields to vary (RFC 6901 JSON Pointers into the scene as
written) and how: ``"grid"`` (every combination of the value lists) or
``{"random": N, "seed": S}`` (N designs drawn with numpy's ``default_rng``). Every problem
is a :class:`solver.SceneError` whose path starts at the spec's top level, e.g.
``("vary", 0, "path")``: schema errors first (all of them), then the checks against the base
scene (all of them). docs/sweep.md has the format.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    field_validator,
    model_validator,
)

from .. import pointer
from ..scene.errors import SceneError, validate_as
from ..scene.schema import Scene

__all__ = ["MAX_DESIGNS", "RandomMode", "SweepSpec", "Vary", "json_kind", "load_spec",
           "normalized"]

#: the most designs one sweep may have (grid product or random N)
MAX_DESIGNS = 1_000_000
ERROR_TYPE = "value_error.sweep"

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Vary(_Model):
    """One varied field of the scene."""

    path: str = Field(description="RFC 6901 JSON Pointer into the base scene as written, e.g. "
                      "'/plies/1/fibers/angle' ('~1' for '/', '~0' for '~' in a key)")
    values: Annotated[list[Any], Field(min_length=1)] | None = Field(
        default=None, description="grid: the values to take, in order; random mode: values "
        "drawn from uniformly. Each of the base scene's kind (number, string, boolean, array, "
        "object)")
    lower: Finite | None = Field(default=None, description="random mode: lower bound of a "
                                 "uniform draw, for a number or every number of an array")
    upper: Finite | None = Field(default=None, description="random mode: upper bound")
    integer: bool = Field(default=False, description="random mode with lower/upper: draw "
                          "integers in [lower, upper] (both ends included)")

    @field_validator("values")
    @classmethod
    def _json_values(cls, v: list | None) -> list | None:
        """Plain JSON types (tuples become lists); anything else is an error."""
        if v is None:
            return v
        try:
            return json.loads(json.dumps(v, allow_nan=True))
        except (TypeError, ValueError):
            raise ValueError("must hold JSON values only (numbers, strings, booleans, null, "
                             "arrays, objects)") from None


class RandomMode(_Model):
    """The data-set mode: ``random`` designs drawn reproducibly from ``seed``."""

    random: Annotated[int, Field(ge=1, le=MAX_DESIGNS)] = Field(description="number of designs")
    seed: Annotated[int, Field(ge=0)] = Field(default=0, description="numpy default_rng seed")


def _mode_tag(v: Any) -> str | None:
    if v == "grid":
        return "grid"
    if isinstance(v, (dict, RandomMode)):
        return "random"
    return None


Mode = Annotated[
    Annotated[Literal["grid"], Tag("grid")] | Annotated[RandomMode, Tag("random")],
    Discriminator(_mode_tag, custom_error_type="scene_sweep_mode",
                  custom_error_message="must be \"grid\" or {\"random\": N, \"seed\": S}"),
]


class SweepSpec(_Model):
    """A sweep: the base scene, what to vary and how, what to keep (wire format v1)."""

    version: Literal[1] = 1
    scene: Scene = Field(description="the base scene (wire format v1); every design is this "
                         "scene with the varied fields replaced")
    vary: Annotated[list[Vary], Field(min_length=1)]
    mode: Mode = Field(default="grid", description="'grid': every combination of the value "
                       "lists, the last path varying fastest; {'random': N, 'seed': S}: N "
                       "designs drawn with numpy.random.default_rng")
    outputs: list[Literal["summary", "mesh"]] = Field(
        default=["summary"], description="'summary': one table row per "
        "design (always written); 'mesh': also meshes/<id>.npz per design")

    _raw_scene: dict = PrivateAttr(default_factory=dict)

    @model_validator(mode="wrap")
    @classmethod
    def _keep_raw_scene(cls, data: Any, handler):
        """Keep the base scene as written: pointers address it, not the defaults filled in."""
        model = handler(data)
        raw = data.get("scene") if isinstance(data, dict) else None
        if isinstance(raw, dict):
            model._raw_scene = json.loads(json.dumps(raw))
        elif isinstance(data, SweepSpec):
            model._raw_scene = copy.deepcopy(data._raw_scene)
        else:
            model._raw_scene = model.scene.model_dump(mode="json")
        return model

    @property
    def base_scene(self) -> dict:
        """The base scene as written (JSON types); do not modify it."""
        return self._raw_scene

    @property
    def is_random(self) -> bool:
        return isinstance(self.mode, RandomMode)

    @property
    def want_mesh(self) -> bool:
        return "mesh" in self.outputs


def json_kind(v: Any) -> str:
    """``number``, ``string``, ``boolean``, ``null``, ``array`` or ``object``."""
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if v is None:
        return "null"
    if isinstance(v, (list, tuple)):
        return "array"
    if isinstance(v, dict):
        return "object"
    return type(v).__name__


def _numeric_leaves(v: Any) -> bool:
    """A number, or a non-empty (nested) array whose leaves are all numbers."""
    if json_kind(v) == "number":
        return True
    return isinstance(v, list) and len(v) > 0 and all(_numeric_leaves(x) for x in v)


def _nonfinite(v: Any) -> bool:
    if isinstance(v, float):
        return not math.isfinite(v)
    if isinstance(v, list):
        return any(_nonfinite(x) for x in v)
    if isinstance(v, dict):
        return any(_nonfinite(x) for x in v.values())
    return False


def _short(v: Any, n: int = 60) -> str:
    s = json.dumps(v)
    return s if len(s) <= n else s[: n - 3] + "..."


def _check(spec: SweepSpec) -> list[dict]:
    """Problems of a schema-valid spec against its base scene, in FastAPI's detail shape."""
    out: list[dict] = []

    def err(path: tuple, msg: str) -> None:
        out.append({"loc": ["body", *path], "msg": msg, "type": ERROR_TYPE})

    base = spec.base_scene
    seen: list[tuple[int, list[str]]] = []
    n_designs = 1
    for i, v in enumerate(spec.vary):
        where = ("vary", i)
        try:
            tokens = pointer.parse(v.path)
        except pointer.PointerError as exc:
            err((*where, "path"), f"vary[{i}].path: {exc.message}")
            continue
        if not tokens:
            err((*where, "path"), f"vary[{i}].path is '', the whole scene; name a field of it "
                                  "(e.g. '/plies/0/thickness').")
            continue
        try:
            base_value = pointer.get(base, v.path)
        except pointer.PointerError as exc:
            err((*where, "path"), f"vary[{i}].path: in the base scene, {exc.message}")
            continue
        clash = next((j for j, t in seen if t[: len(tokens)] == tokens[: len(t)]), None)
        if clash is not None:
            same = seen[clash][1] == tokens
            err((*where, "path"), f"vary[{i}].path {v.path!r} "
                + ("repeats" if same else "overlaps") + f" vary[{clash}].path "
                f"{spec.vary[clash].path!r}; vary each field once.")
            continue
        seen.append((i, tokens))
        kind = json_kind(base_value)

        bounds = v.lower is not None or v.upper is not None
        if not spec.is_random:
            if bounds or v.integer:
                name = "lower" if v.lower is not None else "upper" if bounds else "integer"
                err((*where, name), f"vary[{i}].{name} is for random mode; a grid takes "
                                    "'values'.")
            if v.values is None:
                err((*where, "values"), f"vary[{i}].values is required in grid mode (the "
                                        "values to take at this path).")
        else:
            if v.values is not None and bounds:
                err((*where, "values"), f"vary[{i}] has both 'values' and 'lower'/'upper'; "
                                        "give one of them.")
            elif v.values is None and not bounds:
                err((*where, "lower"), f"vary[{i}] needs 'lower' and 'upper' (a uniform "
                                       "draw) or 'values' (a choice among them).")
            elif bounds:
                if v.lower is None or v.upper is None:
                    name = "lower" if v.lower is None else "upper"
                    err((*where, name), f"vary[{i}].{name} is required with "
                                        f"'{'upper' if name == 'lower' else 'lower'}'.")
                elif v.lower > v.upper:
                    err((*where, "upper"), f"vary[{i}].upper ({v.upper:g}) is below "
                                           f"lower ({v.lower:g}).")
                elif v.integer and not (float(v.lower).is_integer()
                                        and float(v.upper).is_integer()):
                    err((*where, "lower"), f"vary[{i}].lower and upper must be whole numbers "
                                           "with integer: true.")
                if not _numeric_leaves(base_value):
                    err((*where, "path"), f"vary[{i}].path {v.path!r}: lower/upper draw "
                                          f"numbers, but the base scene has {kind} "
                                          f"{_short(base_value)} there; use 'values'.")
            if v.integer and v.values is not None:
                err((*where, "integer"), f"vary[{i}].integer goes with lower/upper, not "
                                         "'values'.")
        for k, value in enumerate(v.values or ()):
            if _nonfinite(value):
                err((*where, "values", k), f"vary[{i}].values[{k}] must be finite, not NaN "
                                           "or infinity.")
            elif kind != "null" and json_kind(value) != kind:
                err((*where, "values", k), f"vary[{i}].values[{k}] is {json_kind(value)} "
                    f"{_short(value)}, but the base scene has {kind} {_short(base_value)} at "
                    f"{v.path!r}; give values of the same kind.")
        if not spec.is_random and v.values:
            n_designs *= len(v.values)
    if not spec.is_random and not out and n_designs > MAX_DESIGNS:
        err(("vary",), f"The grid has {n_designs:,} designs; a sweep may have at most "
                       f"{MAX_DESIGNS:,} (split it, or use random mode).")
    return out


def load_spec(data: Any) -> SweepSpec:
    """A validated :class:`SweepSpec` from a dict (or a SweepSpec).

    Raises
    ------
    SceneError
        Every problem, with paths from the spec's top level (``("vary", 0, "path")``,
        ``("scene", "plies", 1, "thickness")``, ...).
    """
    if isinstance(data, SweepSpec):
        spec = data
    else:
        spec = validate_as(SweepSpec, data, "The sweep spec")
    detail = _check(spec)
    if detail:
        first = detail[0]
        raise SceneError(first["loc"][1:], first["msg"], detail=detail)
    return spec


def normalized(spec: SweepSpec) -> dict:
    """The spec as stored in ``spec.json``: the base scene as written, defaults of the sweep
    fields filled in, unset fields left out. Two specs give the same sweep iff these are
    equal as canonical JSON."""
    d = spec.model_dump(mode="json", exclude_none=True, exclude={"scene"})
    d["vary"] = [{k: x for k, x in v.items() if not (k == "integer" and x is False)}
                 for v in d["vary"]]
    return {"version": d["version"], "scene": spec.base_scene, "vary": d["vary"],
            "mode": d["mode"], "outputs": d["outputs"]}


def canonical(obj: Any) -> str:
    """Canonical JSON text (sorted keys, no spaces) for hashing and comparing."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
