"""The designs of a sweep: their order, their values, their ids and their scenes.

Order. Grid: ``itertools.product`` of the value lists in ``vary`` order, so the last path
varies fastest (design ``i`` of a grid with lists of lengths n0, n1, n2 takes value
``i // (n1 n2)`` of the first list, ``(i // n2) % n1`` of the second, ``i % n2`` of the
third). Random: design ``i`` draws from its own generator ``numpy.random.default_rng([seed,
i])``, one path after the other in ``vary`` order, the elements of an array in row-major
order: so design ``i`` is the same whatever N is, and a data set of N designs is the start of
one of 2N.

Id. ``f"{i:0{w}d}-{h}"``: the index, zero-padded to the width ``w`` of the largest index (at
least 4) so that ids sort as indices do, and ``h``, the first 10 hex digits of the SHA-256 of
the varied values as canonical JSON (integers written as floats, so 45 and 45.0 hash alike):
the same values give the same hash in any sweep.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import pointer
from .spec import SweepSpec, Vary, canonical, json_kind

__all__ = ["Design", "count", "designs", "id_width", "scene_of", "values_hash"]


@dataclass(frozen=True)
class Design:
    """One design: its position in the design list, id and varied values (``vary`` order)."""

    index: int
    id: str
    values: tuple[Any, ...]


def count(spec: SweepSpec) -> int:
    """The number of designs of ``spec``."""
    if spec.is_random:
        return spec.mode.random  # type: ignore[union-attr]
    n = 1
    for v in spec.vary:
        n *= len(v.values or ())
    return n


def id_width(total: int) -> int:
    return max(4, len(str(max(total - 1, 0))))


def _canon(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, (list, tuple)):
        return [_canon(x) for x in v]
    if isinstance(v, dict):
        return {k: _canon(x) for k, x in v.items()}
    return v


def values_hash(values: Any) -> str:
    """First 10 hex digits of the SHA-256 of the values as canonical JSON."""
    return hashlib.sha256(canonical(_canon(list(values))).encode()).hexdigest()[:10]


def _fill(template: Any, flat: list, pos: list[int]) -> Any:
    """``template``'s nested-list structure with its numbers replaced from ``flat``."""
    if isinstance(template, list):
        return [_fill(x, flat, pos) for x in template]
    out = flat[pos[0]]
    pos[0] += 1
    return out


def _leaves(v: Any) -> int:
    return sum(_leaves(x) for x in v) if isinstance(v, list) else 1


def _draw(v: Vary, base_value: Any, rng: np.random.Generator) -> Any:
    if v.values is not None:
        return copy.deepcopy(v.values[int(rng.integers(len(v.values)))])
    assert v.lower is not None and v.upper is not None
    n = _leaves(base_value)
    flat: list[Any]
    if v.integer:
        flat = [int(x) for x in rng.integers(int(v.lower), int(v.upper), size=n,
                                             endpoint=True)]
    else:
        flat = [float(x) for x in rng.uniform(v.lower, v.upper, size=n)]
    if json_kind(base_value) == "number":
        return flat[0]
    return _fill(base_value, flat, [0])


def designs(spec: SweepSpec) -> list[Design]:
    """Every design of ``spec``, in order (see the module docstring)."""
    total = count(spec)
    w = id_width(total)
    if spec.is_random:
        seed = spec.mode.seed  # type: ignore[union-attr]
        bases = [pointer.get(spec.base_scene, v.path) for v in spec.vary]
        combos: Any = (
            tuple(_draw(v, b, rng) for v, b in zip(spec.vary, bases, strict=True))
            for rng in (np.random.default_rng([seed, i]) for i in range(total))
        )
    else:
        combos = itertools.product(*[v.values or () for v in spec.vary])
    return [Design(i, f"{i:0{w}d}-{values_hash(vals)}", tuple(vals))
            for i, vals in enumerate(combos)]


def scene_of(spec: SweepSpec, design: Design) -> dict:
    """The design's scene: a copy of the base scene with the varied fields replaced."""
    scene = copy.deepcopy(spec.base_scene)
    for v, value in zip(spec.vary, design.values, strict=True):
        pointer.set(scene, v.path, copy.deepcopy(value))
    return scene
