"""``POST /v1/simulate``: a synchronous solve, for scenes under the synchronous size limit."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request

from ..common import (
    FieldsQuery,
    Format,
    ServiceDep,
    busy_error,
    client_gone,
    parse_fields,
    payload_response,
    select_fields,
)
from ..scenes import read_scene
from ..service import QueueFull, ShuttingDown
from .openapi import ERRORS, RESULT_RESPONSE, SCENE_BODY

router = APIRouter(prefix="/v1", tags=["simulate"])


@router.post(
    "/simulate",
    summary="Simulate a scene and wait for the result",
    description=(
        "Runs `solver.simulate` on the scene in a worker process and returns the result "
        "(wire format v1), or the mid-surface as OBJ / PLY / GLB / 3DM with `format`. "
        "Scenes whose estimated vertex count is over the synchronous limit get 413: "
        "submit them to `POST /v1/jobs`. `fields` returns only the named top-level "
        "fields of the result (`?fields=status,summary`)."
    ),
    openapi_extra=SCENE_BODY,
    responses={200: RESULT_RESPONSE, **ERRORS},
)
async def simulate(request: Request, svc: ServiceDep,
                   fmt: Annotated[Format, Query(alias="format")] = "json",
                   fields: FieldsQuery = None):
    names = parse_fields(fields, fmt)  # before the body: a bad query costs no solve
    parsed = await read_scene(request, sync=True)
    try:
        out = await svc.solve(parsed.data, fmt=fmt, units=parsed.units, estimate=parsed.estimate,
                              disconnected=lambda: client_gone(request))
    except (QueueFull, ShuttingDown) as exc:
        raise busy_error(exc) from None
    if out.kind == "done":
        assert out.payload is not None and out.meta is not None  # "done" carries both
        payload = out.payload
        if names is not None:
            payload = await asyncio.to_thread(select_fields, payload, names)
        return payload_response(payload, fmt, request.state.request_id,
                                {"X-Solver-Status": out.meta["status"]})
    if out.kind == "invalid":
        assert out.detail is not None  # "invalid" carries the detail list
        # the mesher's own vertex cap (past the estimate) is "too large" too
        too_big = all(d.get("loc") == ["body", "mesh"] and "vertices" in d.get("msg", "")
                      for d in out.detail)
        raise HTTPException(413 if too_big else 422, out.detail)
    if out.kind == "timeout":
        raise HTTPException(413, [{"loc": ["body"], "msg": out.message + " Long solves belong "
                                   "in /v1/jobs (POST /v1/jobs).", "type": "value_error.too_slow",
                                   "ctx": {"jobs_url": "/v1/jobs"}}])
    if out.kind in ("cancelled", "unavailable"):
        raise HTTPException(503, out.message, headers={"Retry-After": "5"})
    raise HTTPException(422, [{"loc": ["body"], "msg": out.message, "type": "solver_error"}])
