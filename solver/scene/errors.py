"""Errors a client can cause, in the shape the HTTP service returns them.

Two kinds of bad input reach the solver:

- schema errors (a missing field, a negative thickness, a typo in a field name), which
  pydantic finds while parsing a scene (:class:`pydantic.ValidationError`), and
- geometric errors (a bow-tie outline, a label point outside the panel, a cutter that splits
  nothing, a mesh that would be too large), which :class:`SceneError` reports.

Both are raised as one exception, :class:`SceneError` (schema errors through
:meth:`SceneError.from_validation`), whose :meth:`SceneError.to_detail` is FastAPI's 422
shape ``[{"loc": ["body", ...], "msg": "...", "type": "..."}]``. Every message is a plain
sentence naming the field, e.g. ``"plies[1].thickness must be greater than 0"``.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterable, Sequence

from pydantic import BaseModel, Tag

from ..laminate.materials import PRESETS

__all__ = ["SceneError", "format_path", "validate_as", "validation_detail"]

PathItem = str | int


def format_path(path: Sequence[PathItem]) -> str:
    """``("plies", 1, "fibers", "angles", 2)`` -> ``"plies[1].fibers.angles[2]"``."""
    out = ""
    for item in path:
        if isinstance(item, int) and not isinstance(item, bool):
            out += f"[{item}]"
        else:
            out += ("." if out else "") + str(item)
    return out or "the scene"


class SceneError(ValueError):
    """Any bad scene: the one exception :func:`solver.parse_scene` and :func:`solver.simulate`
    raise for input a client can fix, schema and geometric errors alike.

    ``detail`` is FastAPI's 422 shape ``[{"loc": ["body", *path], "msg": ..., "type": ...}]``
    (one entry per problem); ``path`` and ``message`` are those of the first entry. ``path``
    is a tuple of field names and list indices from the scene's top level, e.g.
    ``("plies", 1, "fibers", "regions", 0, "point")``; ``message`` is a complete sentence.
    """

    type = "value_error.scene"

    def __init__(self, path: Iterable[PathItem], message: str, *,
                 detail: list[dict] | None = None):
        self.path = tuple(path)
        self.message = str(message)
        self.detail = detail if detail is not None else [
            {"loc": ["body", *self.path], "msg": self.message, "type": self.type}]
        super().__init__(f"{format_path(self.path)}: {self.message}")

    @classmethod
    def from_validation(cls, exc, root) -> SceneError:
        """The pydantic errors of ``exc`` (a ``ValidationError``) as one SceneError."""
        detail = validation_detail(exc, root)
        first: dict = detail[0] if detail else {"loc": ["body"], "msg": str(exc)}
        return cls(first["loc"][1:], first["msg"], detail=detail)

    def to_detail(self) -> list[dict]:
        """FastAPI's error shape: ``[{"loc": ["body", *path], "msg": ..., "type": ...}]``."""
        return self.detail


# -- pydantic errors -> plain sentences ------------------------------------------------------


def _unwrap(tp):
    """Strip ``Annotated[...]`` wrappers."""
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _is_model(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _union_members(tp) -> list | None:
    """The members of ``Union[...]`` / ``X | Y``, or None for other types."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return list(typing.get_args(tp))
    return None


def _member_tag(member) -> str | None:
    """The tag of a union member: a ``pydantic.Tag`` annotation or a model's ``kind`` literal."""
    if typing.get_origin(member) is typing.Annotated:
        for meta in typing.get_args(member)[1:]:
            if isinstance(meta, Tag):
                return meta.tag
    inner = _unwrap(member)
    if _is_model(inner) and "kind" in inner.model_fields:
        args = typing.get_args(inner.model_fields["kind"].annotation)
        if args:
            return str(args[0])
    return None


def _clean_loc(loc: Sequence[PathItem], root) -> tuple[tuple, type | None]:
    """Drop pydantic's union tags from ``loc``; also return the model the last item names a field of.

    Walks the scene's type tree along ``loc``. Union members are recognized by their tag
    (``kind`` value or ``pydantic.Tag``) so a field that happens to share a tag's name (the
    ``regions`` list of a ``regions`` fiber layout) is kept. If the walk loses track, the rest of
    ``loc`` is kept as is.
    """
    clean: list = []
    tp = root
    parent = None
    items = list(loc)
    i = 0
    while i < len(items):
        item = items[i]
        if tp is None:
            clean.extend(items[i:])
            break
        tp = _unwrap(tp)
        members = _union_members(tp)
        if members is not None:
            non_none = [m for m in members if m is not type(None)]
            match = [m for m in non_none if _member_tag(m) is not None and _member_tag(m) == item]
            if match:  # a tag: skip it and descend into that member
                tp = match[0]
                i += 1
                continue
            if len(non_none) == 1:  # Optional[X]
                tp = non_none[0]
                continue
            tp = None
            continue
        if _is_model(tp):
            parent = tp
            field = tp.model_fields.get(item) if isinstance(item, str) else None
            clean.append(item)
            tp = field.annotation if field is not None else None
            i += 1
            continue
        origin = typing.get_origin(tp)
        args = typing.get_args(tp)
        clean.append(item)
        if origin in (list, tuple) and args:
            tp = args[0]
        elif origin is dict and len(args) == 2:
            tp = args[1]
        else:
            tp = None
        parent = None
        i += 1
    last_parent = parent if (clean and isinstance(clean[-1], str) and parent is not None) else None
    return tuple(clean), last_parent


def _plural(n, word):
    plural = {"ply": "plies"}.get(word, word + "s")
    return f"{n} {word}" if n == 1 else f"{n} {plural}"


def _num(v) -> str:
    """A bound from pydantic's ctx, written as a designer would (0, not 0.0)."""
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return str(v)


def _item_noun(clean: Sequence[PathItem]) -> str:
    """What the items of the list at ``clean`` are called."""
    last = clean[-1] if clean else None
    prev = clean[-2] if len(clean) > 1 else None
    if last in ("boundary",) or (isinstance(last, int) and prev in ("holes", "cutters")):
        return "point"
    if last == "plies":
        return "ply"
    if last == "angles":
        return "row"
    if isinstance(last, int) and prev == "angles":
        return "angle"
    if last in ("holes",):
        return "hole"
    if last in ("cutters",):
        return "cutter"
    return "item"


def _sentence(err: dict, subject: str, clean: Sequence[PathItem], parent) -> str:
    """A plain sentence (without the final period) for one pydantic error dict."""
    t = err.get("type", "")
    ctx = err.get("ctx") or {}
    msg = str(err.get("msg", ""))
    last = clean[-1] if clean else None
    if t == "json_invalid":
        return f"The request body is not valid JSON ({ctx.get('error', 'parse error')})"
    if t == "missing":
        return f"{subject} is required but was not given"
    if t == "extra_forbidden":
        known = ""
        if parent is not None:
            names = ", ".join(parent.model_fields)
            known = f" (the fields here are: {names})"
        parent_path = format_path(clean[:-1])
        return f"'{last}' is not a field of {parent_path}; check the spelling{known}"
    bounds = {
        "greater_than": ("greater than", "gt"),
        "greater_than_equal": ("at least", "ge"),
        "less_than": ("less than", "lt"),
        "less_than_equal": ("at most", "le"),
    }
    if t in bounds:
        word, key = bounds[t]
        return f"{subject} must be {word} {_num(ctx.get(key))}"
    if t == "finite_number":
        return f"{subject} must be a finite number, not NaN or infinity"
    if t in ("float_parsing", "float_type", "int_parsing_size"):
        return f"{subject} must be a number"
    if t in ("int_parsing", "int_type", "int_from_float"):
        return f"{subject} must be a whole number"
    if t in ("list_type", "tuple_type"):
        return f"{subject} must be a list"
    if t in ("dict_type", "model_type", "model_attributes_type"):
        if last == "material":
            return (
                f"{subject} must be a material preset name ({', '.join(sorted(PRESETS))}) or an "
                "object with E1, E2, G12, nu12, density, alpha1 and alpha2"
            )
        return f"{subject} must be an object"
    if t == "string_type":
        return f"{subject} must be a text string"
    if t in ("too_short", "too_long"):
        if last == "point":
            return f"{subject} must be a point [x, y] of 2 numbers, not {ctx.get('actual_length')}"
        n = ctx.get("min_length" if t == "too_short" else "max_length")
        word = "at least" if t == "too_short" else "at most"
        tail = f", not {ctx['actual_length']}" if "actual_length" in ctx else ""
        return f"{subject} must have {word} {_plural(n, _item_noun(clean))}{tail}"
    if t == "literal_error":
        expected = str(ctx.get("expected", ""))
        if " or " not in expected and "," not in expected:
            return f"{subject} must be {expected}"
        return f"{subject} must be one of {expected}"
    if t == "union_tag_invalid":
        disc = str(ctx.get("discriminator", "kind")).strip("'")
        return (
            f"{subject}.{disc} {ctx.get('tag')!r} is not known; use one of "
            f"{ctx.get('expected_tags')}"
        )
    if t == "union_tag_not_found":
        disc = str(ctx.get("discriminator", "kind")).strip("'")
        return f"{subject} needs a '{disc}' field"
    if t in ("bool_type", "bool_parsing"):
        return f"{subject} must be true or false"
    if t == "value_error":
        msg = msg.removeprefix("Value error, ")
        return f"{subject}: {msg}"
    if t.startswith("scene_"):  # our own PydanticCustomError: the message is a predicate
        return f"{subject} {msg}"
    if msg.startswith("Input should be"):  # generic: "Input should be ..." -> "... must be ..."
        return f"{subject} must be" + msg[len("Input should be") :]
    return f"{subject}: {msg}"


def validation_detail(exc, root) -> list[dict]:
    """Turn pydantic errors into FastAPI's shape with readable messages.

    ``exc`` is a :class:`pydantic.ValidationError`, FastAPI's ``RequestValidationError``
    (anything with ``.errors()``) or a list of pydantic error dicts. A leading ``"body"`` in
    a ``loc`` is accepted and kept. ``root`` is the model the locations start from (the
    :class:`solver.scene.schema.Scene` for a scene); pydantic's union tags (``"plate"``, ``"pixels"``, ...) are
    removed from the locations so they name the scene's own fields.
    """
    errors = exc.errors() if hasattr(exc, "errors") else list(exc)
    out = []
    seen = set()
    for err in errors:
        loc = list(err.get("loc", ()))
        if loc and loc[0] == "body":
            loc = loc[1:]
        if err.get("type") == "json_invalid":
            loc = []  # FastAPI puts the character offset here
        clean, parent = _clean_loc(loc, root)
        msg = _sentence(err, format_path(clean), clean, parent)
        msg = msg[:1].upper() + msg[1:] if msg.startswith("the scene") else msg
        if not msg.endswith((".", "?", "!")):
            msg += "."
        key = (tuple(clean), msg)
        if key in seen:
            continue
        seen.add(key)
        out.append({"loc": ["body", *clean], "msg": msg, "type": err.get("type", "value_error")})
    return out


def validate_as(model, data, what: str):
    """``model.model_validate(data)`` for a document that holds scenes (a sweep spec, a
    fit problem), its pydantic errors as one :class:`SceneError`: paths from the
    document's top level, and the top-level sentence naming ``what`` ("The sweep spec")
    instead of the scene."""
    from pydantic import ValidationError

    try:
        return model.model_validate(data)
    except ValidationError as exc:
        detail = validation_detail(exc, model)
        for d in detail:
            if d["loc"] == ["body"] and d["msg"].startswith("The scene "):
                d["msg"] = what + " " + d["msg"][len("The scene "):]
        raise SceneError(detail[0]["loc"][1:], detail[0]["msg"], detail=detail) from None
