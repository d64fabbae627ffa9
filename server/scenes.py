"""Reading a scene from a request: body size, JSON, schema and geometry, size estimate.

Everything a client can get wrong ends here as an :class:`fastapi.HTTPException`:

- 413: body over ``max_body_bytes``; estimated vertices over ``max_vertices`` (or over
  ``sync_max_vertices`` for ``POST /v1/simulate``, with a pointer to ``/v1/jobs``).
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

from fastapi import HTTPException, Request

import solver
from solver.geometry.meshing import UNCOUNTABLE

from . import logs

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
    stack = [(obj, 1)]
    while stack:
        o, d = stack.pop()
        if d > MAX_DEPTH:
            return False
        if isinstance(o, dict):
            stack.extend((v, d + 1) for v in o.values())
        elif isinstance(o, list):
            stack.extend((v, d + 1) for v in o)
    return True


def _detail(loc, msg, typ):
    return [{"loc": ["body", *loc], "msg": msg, "type": typ}]


def _parse(body: bytes, stats) -> tuple[dict, solver.Scene, int]:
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
    if not _depth_ok(data):
        raise HTTPException(422, _detail((), f"The scene is nested more than {MAX_DEPTH} "
                                             "levels deep.", "value_error.depth"))
    try:
        scene = solver.parse_scene(data)
    except solver.SceneError as exc:
        raise HTTPException(422, exc.to_detail()) from None
    except Exception as exc:  # a solver bug: still the client's scene, so not a 500
        stats["solver_errors"] += 1
        logs.event("scene_check_failed", level=40, exc_info=True)
        raise HTTPException(422, _detail((), f"The scene could not be checked ({type(exc).__name__}: "
                                             f"{exc}); the error has been logged.",
                                         "value_error.scene_check")) from None
    return data, scene, solver.estimate_vertices(scene)


def _too_many(est: int, limit: int, sync: bool) -> HTTPException:
    about = "an uncountable number of" if est >= UNCOUNTABLE else f"about {est:,}"
    if sync:
        msg = (f"The mesh would have {about} vertices, more than the limit of {limit:,} for "
               "synchronous solves; submit the scene to /v1/jobs instead (POST /v1/jobs), or "
               "choose a coarser mesh.")
    else:
        msg = (f"The mesh would have {about} vertices, more than the limit of {limit:,}; "
               "choose a coarser mesh (a larger mesh.size, or the preset 'preview' or "
               "'default') or fewer pixels.")
    ctx: dict[str, object] = {"estimated_vertices": est, "limit": limit}
    if sync:
        ctx["jobs_url"] = "/v1/jobs"
    detail = [{"loc": ["body", "mesh"], "msg": msg, "type": "value_error.too_large",
               "ctx": ctx}]
    return HTTPException(413, detail)


async def read_scene(request: Request, *, sync: bool) -> ParsedScene:
    settings = request.app.state.settings
    body = await read_body(request, settings.max_body_bytes)
    data, scene, est = await asyncio.to_thread(_parse, body, request.app.state.service.counters)
    if est > settings.max_vertices:
        raise _too_many(est, settings.max_vertices, sync=False)
    if sync and est > settings.sync_max_vertices:
        raise _too_many(est, settings.sync_max_vertices, sync=True)
    return ParsedScene(data=data, scene=scene, estimate=est)
