"""Reading a scene from a request: body size, JSON, schema and geometry, size estimate.

Everything a client can get wrong ends here as an :class:`fastapi.HTTPException`:

- 413: body over ``max_body_bytes``; a scene over a size limit (``max_points``,
  ``max_holes``, ``max_plies``, ``max_pixels``, ``max_cutters``: counted on the raw JSON
  before any other check, :mod:`solver.scene.limits`); estimated vertices (an upper bound,
  :func:`solver.estimate_vertices`) over ``max_vertices`` (or over ``sync_max_vertices``
  for ``POST /v1/simulate``, with a pointer to ``/v1/jobs``).
- 400: not JSON (bad syntax, not UTF-8, numbers too long to read).
- 422: FastAPI's shape ``{"detail": [{"loc": ["body", ...], "msg", "type"}]}`` for
  schema and geometric errors (:class:`solver.SceneError`, ``to_detail()``) and bodies
  nested too deeply.

JSON ``NaN`` and ``Infinity`` literals are read (Python's json accepts them) so that the
schema rejects them with the path of the field. Parsing and validation run in a thread,
off the event loop.
"""

from __future__ import annotations

import asyncio
import json
from dataclasses import dataclass
from typing import cast

from fastapi import HTTPException, Request

import solver
from solver.geometry.meshing import UNCOUNTABLE
from solver.mesh_size import too_many_vertices
from solver.scene.limits import NO_LIMITS, SceneTooLarge, check_limits

from . import logs
from .config import ENV

#: deeper JSON than this is refused (a scene needs about 6 levels; free-form ``effects`` more)
MAX_DEPTH = 64


class BodyTooLarge(Exception):
    """Raised while reading a body that turns out longer than the limit."""

    def __init__(self, limit: int):
        super().__init__(f"body over {limit} bytes")
        self.limit = limit


def too_large_body(limit: int) -> dict:
    return {"detail": f"The request body is larger than the limit of {limit:,} bytes "
                      "(MORPH_MAX_BODY_BYTES)."}


async def read_body(request: Request, limit: int) -> bytes:
    declared = request.headers.get("content-length")
    if declared is not None:
        try:
            if int(declared) > limit:
                raise HTTPException(413, too_large_body(limit)["detail"])
        except ValueError:
            raise HTTPException(400, "The Content-Length header is not a number.") from None
    chunks, n = [], 0
    async for chunk in request.stream():
        n += len(chunk)
        if n > limit:
            raise HTTPException(413, too_large_body(limit)["detail"])
        chunks.append(chunk)
    return b"".join(chunks)


@dataclass
class ParsedScene:
    data: dict  # the scene as sent (JSON-compatible), for the worker
    scene: solver.Scene
    estimate: int

    @property
    def units(self) -> str:
        return self.scene.units


def _depth_ok(obj) -> bool:
    stack = [(obj, 1)] if isinstance(obj, (dict, list)) else []
    while stack:  # containers only: numbers and strings cannot nest
        o, d = stack.pop()
        if d > MAX_DEPTH:
            return False
        stack.extend((v, d + 1) for v in (o.values() if isinstance(o, dict) else o)
                     if isinstance(v, (dict, list)))
    return True


def _detail(loc, msg, typ):
    return [{"loc": ["body", *loc], "msg": msg, "type": typ}]


def json_object(body: bytes, what: str, outline: str) -> dict:
    """The body of a request that is not a scene (a sweep spec, a fit problem) as a JSON
    object: 400 when it is empty or not JSON, 422 when it is another value or nested over
    :data:`MAX_DEPTH` levels. ``what`` names it ("sweep spec"), ``outline`` shows its shape."""
    if not body.strip():
        raise HTTPException(400, f"The request body is empty; send a {what} as JSON.")
    try:
        data = json.loads(body)
    except RecursionError:
        raise HTTPException(400, "The request body is nested too deeply.") from None
    except ValueError as exc:
        raise HTTPException(400, f"The request body is not valid JSON: {exc}.") from None
    if not isinstance(data, dict):
        raise HTTPException(422, _detail((), f"The {what} must be a JSON object ({outline}).",
                                         "model_type"))
    if not _depth_ok(data):
        raise HTTPException(422, _detail((), f"The {what} is nested too deeply.",
                                         "value_error.depth"))
    return data


def moved_under(exc: HTTPException, *prefix) -> HTTPException:
    """A scene error's 4xx with its detail's paths moved under ``prefix`` (``"scene"`` of a
    sweep spec, ``"scenes", k`` of a fit problem)."""
    items = cast(list[dict], exc.detail)  # the detail list of a scene error
    detail = [{**d, "loc": ["body", *prefix, *d["loc"][1:]]} for d in items]
    return HTTPException(exc.status_code, detail)


#: the setting behind each scene size limit (solver.scene.limits.Limits field -> env name)
LIMIT_SETTING = {"points": ENV["max_points"], "holes": ENV["max_holes"],
                 "plies": ENV["max_plies"], "pixels": ENV["max_pixels"],
                 "cutters": ENV["max_cutters"]}


def too_large_scene(exc: SceneTooLarge) -> HTTPException:
    """413 for a scene over a size limit: the solver's detail, naming the setting."""
    detail = [dict(d) for d in exc.to_detail()]
    env = LIMIT_SETTING.get(exc.what)
    if env:
        detail[0]["msg"] = detail[0]["msg"].rstrip(".") + f" ({env})."
        detail[0]["ctx"] = {**detail[0].get("ctx", {}), "setting": env}
    return HTTPException(413, detail)


def _parse(body: bytes, stats, settings, vertex_limit: int) -> tuple[dict, solver.Scene, int]:
    if not body.strip():
        raise HTTPException(400, "The request body is empty; send a scene as JSON.")
    try:
        data = json.loads(body)
    except RecursionError:
        raise HTTPException(400, "The request body is nested too deeply to be a scene.") from None
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, too-long integers
        raise HTTPException(400, f"The request body is not valid JSON: {exc}.") from None
    if not isinstance(data, dict):
        raise HTTPException(422, _detail((), "The scene must be a JSON object "
                                             "({\"surface\": ..., \"plies\": [...]}).",
                                         "model_type"))
    try:  # the size limits first: counting the raw JSON's lists is cheap, walking it is not
        check_limits(data, settings.limits)
    except SceneTooLarge as exc:
        raise too_large_scene(exc) from None
    if not _depth_ok(data):
        raise HTTPException(422, _detail((), f"The scene is nested more than {MAX_DEPTH} "
                                             "levels deep.", "value_error.depth"))
    try:
        scene = solver.parse_scene(data, limits=NO_LIMITS)
    except SceneTooLarge as exc:  # pragma: no cover - counted above
        raise too_large_scene(exc) from None
    except solver.SceneError as exc:
        raise HTTPException(422, exc.to_detail()) from None
    except Exception as exc:  # a solver bug: still the client's scene, so not a 500
        stats["solver_errors"] += 1
        logs.event("scene_check_failed", level=40, exc_info=True)
        raise HTTPException(422, _detail((), f"The scene could not be checked ({type(exc).__name__}: "
                                             f"{exc}); the error has been logged.",
                                         "value_error.scene_check")) from None
    # counted up to the limit that applies (the estimate stops there: cheap for big scenes)
    return data, scene, solver.estimate_vertices(scene, limit=vertex_limit)


def _too_many(scene, est: int, limit: int, sync: bool) -> HTTPException:
    env = ENV["sync_max_vertices" if sync else "max_vertices"]
    msg = too_many_vertices(scene, est, limit, sync=sync).rstrip(".")
    msg = msg.replace(f"the limit of {limit:,}", f"the limit of {limit:,} ({env})", 1) + "."
    ctx: dict[str, object] = {"estimated_vertices": min(est, UNCOUNTABLE), "limit": limit}
    if sync:
        ctx["jobs_url"] = "/v1/jobs"
    detail = [{"loc": ["body", "mesh"], "msg": msg, "type": "value_error.too_large",
               "ctx": ctx}]
    return HTTPException(413, detail)


async def read_scene(request: Request, *, sync: bool) -> ParsedScene:
    settings = request.app.state.settings
    body = await read_body(request, settings.max_body_bytes)
    limit = min(settings.max_vertices, settings.sync_max_vertices) if sync else \
        settings.max_vertices
    data, scene, est = await asyncio.to_thread(_parse, body, request.app.state.service.counters,
                                               settings, limit)
    if est > settings.max_vertices:
        detail = await asyncio.to_thread(_too_many, scene, est, settings.max_vertices, False)
        raise detail
    if sync and est > settings.sync_max_vertices:
        raise _too_many(scene, est, settings.sync_max_vertices, sync=True)
    return ParsedScene(data=data, scene=scene, estimate=est)
