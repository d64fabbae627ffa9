"""Jobs: ``POST /v1/jobs``, ``GET /v1/jobs/{id}``, ``.../events`` (SSE), ``.../result``,
``DELETE /v1/jobs/{id}``."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse

from ..common import (
    FieldsQuery,
    Format,
    ServiceDep,
    busy_error,
    file_headers,
    parse_fields,
    result_ready,
    select_fields,
)
from ..exports import MEDIA_TYPES, render
from ..fits import fit_result
from ..scenes import read_scene
from ..service import QueueFull, ShuttingDown, SolveService
from ..store import JOB_ID, write_atomic
from .openapi import ERRORS, JOB_EXAMPLE, QUERY_ERROR, RESULT_RESPONSE, SCENE_BODY

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])


def _not_found(job_id: str) -> HTTPException:
    return HTTPException(404, "No job with this id; it may have expired (results are kept "
                              "for MORPH_RESULT_TTL_S seconds).")


def _record_or_404(svc: SolveService, job_id: str) -> dict:
    rec = svc.record(job_id) if JOB_ID.match(job_id) else None
    if rec is None:
        raise _not_found(job_id)
    return rec


@router.post("", status_code=202, summary="Submit a scene; returns at once",
             openapi_extra=SCENE_BODY,
             responses={202: {"description": "Accepted", "content": {"application/json": {
                 "example": {"id": JOB_EXAMPLE, "status_url": f"/v1/jobs/{JOB_EXAMPLE}"}}}},
                 **ERRORS})
async def submit(request: Request, svc: ServiceDep):
    parsed = await read_scene(request, sync=False)
    try:
        task = svc.submit_job(parsed.data, units=parsed.units, estimate=parsed.estimate)
    except (QueueFull, ShuttingDown) as exc:
        raise busy_error(exc) from None
    rec = svc.record(task.id)
    assert rec is not None  # the job was just submitted
    return JSONResponse(rec, status_code=202, headers={"Location": rec["status_url"]})


@router.get("/{job_id}", summary="State and progress of a job",
            responses={404: {"description": "Unknown or expired job"}})
async def status(svc: ServiceDep, job_id: str):
    return _record_or_404(svc, job_id)


def _sse(kind: str, data) -> bytes:
    if kind == "ping":
        return b": keep-alive\n\n"
    return f"event: {kind}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode()


@router.get("/{job_id}/events", summary="Server-sent events: progress and the final state",
            response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "`event: state` (the job record, first and at "
                                            "every change; the last one is final) and "
                                            "`event: progress` (iteration, residual, "
                                            "energy, elapsed_s)"},
                       404: {"description": "Unknown or expired job"}})
async def events(svc: ServiceDep, job_id: str):
    _record_or_404(svc, job_id)

    async def stream():
        yield b"retry: 2000\n\n"
        async for kind, data in svc.events(job_id):
            yield _sse(kind, data)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


@router.get("/{job_id}/result", summary="The result of a finished job",
            responses={200: RESULT_RESPONSE,
                       404: {"description": "Unknown or expired job"},
                       409: {"description": "The job has not finished, or has no result"},
                       422: QUERY_ERROR})
async def result(svc: ServiceDep, job_id: str,
                 fmt: Annotated[Format, Query(alias="format")] = "json",
                 fields: FieldsQuery = None):
    fit = svc.record(job_id) if JOB_ID.match(job_id) else None
    if fit is not None and fit.get("kind") == "fit":  # a FitResult: JSON only (server.fits)
        return await fit_result(svc, fit, fmt, fields)
    names = parse_fields(fields, fmt)
    rec = _record_or_404(svc, job_id)
    result_ready(rec)
    store = svc.store
    src = store.result_path(job_id)
    if not src.exists():  # expired between the lookup and now
        raise _not_found(job_id)
    headers = {"X-Solver-Status": str((rec.get("result") or {}).get("status", ""))}
    headers.update(file_headers(job_id, fmt))
    if fmt == "json" and names is not None:
        def pick() -> bytes:
            with open(src, "rb") as fh:
                return select_fields(fh.read(), names)

        try:
            data = await asyncio.to_thread(pick)
        except FileNotFoundError:  # expired just now
            raise _not_found(job_id) from None
        return Response(data, media_type=MEDIA_TYPES["json"], headers=headers)
    if fmt == "json":
        return FileResponse(src, media_type=MEDIA_TYPES["json"], headers=headers)
    dst = store.result_path(job_id, fmt)
    if not dst.exists():
        def build():
            with open(src, "rb") as fh:
                data = json.load(fh)
            write_atomic(dst, render(data, fmt, units=rec.get("units") or "cm"), store.tmp)

        await asyncio.to_thread(build)
    return FileResponse(dst, media_type=MEDIA_TYPES[fmt], headers=headers)


@router.delete("/{job_id}", summary="Cancel a job",
               description="Cancels a queued or running job and returns its record once "
                           "the worker process has stopped (within about a second). A "
                           "finished job is returned unchanged.",
               responses={404: {"description": "Unknown or expired job"}})
async def cancel(svc: ServiceDep, job_id: str):
    _record_or_404(svc, job_id)
    rec = await svc.cancel(job_id)
    if rec is None:
        raise _not_found(job_id)
    return rec
