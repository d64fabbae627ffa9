"""Size limits of a scene, counted on the raw JSON before anything expensive runs.

What a scene costs grows with a few counts, and each has a limit (:class:`Limits`):

- ``points``: every ``[x, y]`` pair of the scene (outline, holes, cutters, region label
  points, support points and segment ends). Geometric validation and meshing are
  O(points log points) at least.
- ``holes``: rings in ``surface.holes`` (each is checked against the outline and the
  others, and each forces a locally refined mesh).
- ``plies``: plies of the laminate (every per-face array of the laminate is plies x faces).
- ``pixels``: cells of every pixel matrix, summed over the plies.
- ``cutters``: cutter polylines, summed over the plies (each cutter is checked for
  whether it splits the panel, an arrangement computation of its own).

:func:`check_limits` counts them on the raw dict (or list) a client sent, before the
pydantic schema and long before the shapely checks, walking only the lists where the wire
format puts them; it ignores what has the wrong shape (the schema reports that). A count
over its limit raises :class:`SceneTooLarge` (a :class:`SceneError` of type
``value_error.too_large``, the HTTP service's 413), naming the field that holds the most.

The mesh's own cost, its vertex count, is bounded separately by
:func:`solver.geometry.meshing.estimate_vertices` (an upper bound of the real count) and
the ``max_vertices`` of :func:`solver.simulate`.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from pydantic import BaseModel

from .errors import SceneError, format_path

__all__ = ["DEFAULT_LIMITS", "NO_LIMITS", "Limits", "SceneTooLarge", "check_limits", "count_costs"]


@dataclass(frozen=True)
class Limits:
    """Largest accepted count of each cost driver (module docstring). Headless defaults."""

    points: int = 100_000
    holes: int = 2_000
    plies: int = 64
    pixels: int = 250_000
    cutters: int = 200

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


#: The limits :func:`solver.parse_scene` and :func:`solver.simulate` use unless told otherwise.
DEFAULT_LIMITS = Limits()
#: No limits (a caller that has counted already, e.g. the service's workers).
NO_LIMITS = Limits(*([sys.maxsize] * 5))

#: What each limit counts, for messages.
WHAT = {
    "points": "points ([x, y] pairs of the outline, holes, cutters, labels and supports)",
    "holes": "holes",
    "plies": "plies",
    "pixels": "pixels (cells of the pixel matrices)",
    "cutters": "cutter curves",
}
ADVICE = {
    "points": "thin the curves (a polyline needs no more points than its shape asks for; "
              "the mesh does not follow detail finer than the mesh anyway)",
    "holes": "merge small holes or leave out those smaller than the mesh",
    "plies": "merge neighbouring plies of the same material and angle into thicker ones",
    "pixels": "use a coarser pixel matrix (or regions with cutter curves)",
    "cutters": "join cutter curves into fewer polylines",
}


class SceneTooLarge(SceneError):
    """A scene over one of its size limits (the HTTP service answers 413).

    ``what`` is the limit's name (a field of :class:`Limits`, or ``"vertices"``), ``count``
    the scene's count, ``limit`` the limit; the detail's ``ctx`` carries all three.
    """

    type = "value_error.too_large"

    def __init__(self, path, message: str, *, what: str, count: int, limit: int):
        self.what, self.count, self.limit = what, int(count), int(limit)
        path = tuple(path)
        detail = [{"loc": ["body", *path], "msg": message, "type": self.type,
                   "ctx": {"what": what, "count": self.count, "limit": self.limit}}]
        super().__init__(path, message, detail=detail)


def _items(obj: Any, key: str):
    """``obj[key]`` if obj is a mapping (or a model with that attribute), else None."""
    if isinstance(obj, Mapping):
        return obj.get(key)
    return getattr(obj, key, None) if isinstance(obj, BaseModel) else None


def _seq(v) -> list | tuple:
    return v if isinstance(v, (list, tuple)) else ()


def count_costs(data) -> dict[str, tuple[int, tuple, int]]:
    """Per limit name: (total count, path of the biggest contributor, its count).

    ``data`` is a raw scene (dict from JSON) or a :class:`solver.scene.schema.Scene`. Only
    lists where the wire format puts them are counted; anything else is skipped. O(number
    of lists), not of numbers.
    """
    out: dict[str, list] = {k: [0, (), -1] for k in WHAT}

    def add(name: str, n: int, path: tuple) -> None:
        rec = out[name]
        rec[0] += n
        if n > rec[2]:
            rec[1], rec[2] = path, n

    surface = _items(data, "surface")
    if surface is not None:
        add("points", len(_seq(_items(surface, "boundary"))), ("surface", "boundary"))
        holes = _seq(_items(surface, "holes"))
        add("holes", len(holes), ("surface", "holes"))
        for i, ring in enumerate(holes):
            add("points", len(_seq(ring)), ("surface", "holes", i))
    plies = _seq(_items(data, "plies"))
    add("plies", len(plies), ("plies",))
    for p, ply in enumerate(plies):
        fib = _items(ply, "fibers")
        if fib is None:
            continue
        base = ("plies", p, "fibers")
        rows = _seq(_items(fib, "angles"))
        if rows:
            add("pixels", sum(len(_seq(r)) for r in rows), (*base, "angles"))
        cutters = _seq(_items(fib, "cutters"))
        add("cutters", len(cutters), (*base, "cutters"))
        for k, c in enumerate(cutters):
            add("points", len(_seq(c)), (*base, "cutters", k))
        add("points", len(_seq(_items(fib, "regions"))), (*base, "regions"))
    effects = _items(data, "effects")
    supports = _seq(_items(effects, "supports")) if effects is not None else ()
    for i, sup in enumerate(supports):
        n = len(_seq(_items(sup, "points"))) + len(_seq(_items(sup, "segment")))
        add("points", n, ("effects", "supports", i))
    return {k: (v[0], v[1], max(v[2], 0)) for k, v in out.items()}


def check_limits(data, limits: Limits | None = None) -> None:
    """Raise :class:`SceneTooLarge` if a count of :func:`count_costs` is over ``limits``
    (default :data:`DEFAULT_LIMITS`). Cheap: run it before anything else."""
    limits = DEFAULT_LIMITS if limits is None else limits
    if limits == NO_LIMITS:
        return
    for name, (total, path, biggest) in count_costs(data).items():
        limit = getattr(limits, name)
        if total <= limit:
            continue
        where = ""
        if total != biggest and path:
            where = f"; {format_path(path)} alone has {biggest:,}"
        raise SceneTooLarge(
            path or (),
            f"The scene has {total:,} {WHAT[name]}, more than the limit of {limit:,}{where}; "
            f"{ADVICE[name]}.",
            what=name, count=total, limit=limit)
