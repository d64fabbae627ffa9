"""Sweeps: ``POST /v1/sweeps``, ``GET /v1/sweeps/{id}``, ``.../results.parquet``,
``DELETE /v1/sweeps/{id}`` (:mod:`server.sweeps`; the spec is docs/sweep.md)."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import FileResponse, JSONResponse

import solver
from solver.scene.limits import NO_LIMITS, SceneTooLarge, check_limits
from solver.sweep import SweepSpec, load_spec

from ..common import busy_error
from ..scenes import _too_many, json_object, moved_under, read_body, too_large_scene
from ..service import ShuttingDown
from ..sweeps import SweepBusy, SweepService
from .openapi import ERRORS, JOB_EXAMPLE, SCENE_EXAMPLE

router = APIRouter(prefix="/v1/sweeps", tags=["sweeps"])

PARQUET = "application/vnd.apache.parquet"


def get_sweeps(request: Request) -> SweepService:
    return request.app.state.sweeps


SweepsDep = Annotated[SweepService, Depends(get_sweeps)]

SPEC_BODY = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {
            "schema": {"$ref": "#/components/schemas/SweepSpec"},
            "example": {
                "version": 1,
                "scene": SCENE_EXAMPLE,
                "vary": [{"path": "/plies/1/fibers/angle", "values": [0, 45, 90]}],
                "mode": "grid",
            },
        }},
    }
}


def _parse_spec(body: bytes, settings) -> SweepSpec:
    data = json_object(body, "sweep spec", '{"scene": ..., "vary": [...]}')
    if isinstance(data.get("scene"), dict):  # the base scene: the service's size limits
        try:
            check_limits(data["scene"], settings.limits)
        except SceneTooLarge as exc:
            raise moved_under(too_large_scene(exc), "scene") from None
    try:
        spec = load_spec(data)
    except solver.SceneError as exc:
        raise HTTPException(422, exc.to_detail()) from None
    scene = solver.parse_scene(spec.base_scene, limits=NO_LIMITS)
    est = solver.estimate_vertices(scene, limit=settings.max_vertices)
    if est > settings.max_vertices:
        raise moved_under(_too_many(scene, est, settings.max_vertices, False), "scene")
    return spec


@router.post("", status_code=202, summary="Submit a sweep spec; returns at once",
             description="Validates the spec (422 naming the field), then runs the sweep in "
                         "the background into the server's data directory. One sweep at a "
                         "time: another one while it runs is a 503 with Retry-After.",
             openapi_extra=SPEC_BODY,
             responses={202: {"description": "Accepted", "content": {"application/json": {
                 "example": {"id": JOB_EXAMPLE, "status_url": f"/v1/sweeps/{JOB_EXAMPLE}"}}}},
                 **ERRORS, 503: {"description": "A sweep is running already, or the server "
                                                "is shutting down; see Retry-After"}})
async def submit(request: Request, sweeps: SweepsDep):
    settings = request.app.state.settings
    body = await read_body(request, settings.max_body_bytes)
    spec = await asyncio.to_thread(_parse_spec, body, settings)
    try:
        rec = sweeps.submit(spec)
    except SweepBusy as exc:
        raise HTTPException(503, f"A sweep is running already; one runs at a time. Retry "
                                 f"after {exc.retry_after} s.",
                            headers={"Retry-After": str(exc.retry_after)}) from None
    except ShuttingDown as exc:
        raise busy_error(exc) from None
    return JSONResponse(rec, status_code=202, headers={"Location": rec["status_url"]})


def _record_or_404(sweeps: SweepService, sweep_id: str) -> dict:
    rec = sweeps.record(sweep_id)
    if rec is None:
        raise HTTPException(404, "No sweep with this id.")
    return rec


@router.get("/{sweep_id}", summary="State and progress of a sweep",
            responses={404: {"description": "Unknown sweep"}})
async def status(sweeps: SweepsDep, sweep_id: str):
    return _record_or_404(sweeps, sweep_id)


@router.get("/{sweep_id}/results.parquet", summary="The results table of a sweep",
            response_class=FileResponse,
            responses={200: {"content": {PARQUET: {"schema": {"type": "string",
                                                              "format": "binary"}}},
                             "description": "One row per design (docs/sweep.md)"},
                       404: {"description": "Unknown sweep"},
                       409: {"description": "The sweep is running, or ended without a table"}})
async def results(sweeps: SweepsDep, sweep_id: str):
    rec = _record_or_404(sweeps, sweep_id)
    if rec["state"] == "running":
        raise HTTPException(409, f"The sweep is running; its table is not ready. Poll "
                                 f"{rec['status_url']}.", headers={"Retry-After": "1"})
    path = sweeps.results_path(sweep_id)
    if rec["results_url"] is None or not path.exists():
        raise HTTPException(409, f"The sweep is {rec['state']} and has no table: "
                                 f"{rec['message']}")
    return FileResponse(path, media_type=PARQUET, headers={
        "Content-Disposition": f'attachment; filename="sweep-{sweep_id}.parquet"'})


@router.delete("/{sweep_id}", summary="Cancel a sweep",
               description="Cancels a running sweep and returns its record once its worker "
                           "processes have ended; the designs finished so far are in its "
                           "table (state `cancelled`). A finished sweep is returned unchanged.",
               responses={404: {"description": "Unknown sweep"}})
async def cancel(sweeps: SweepsDep, sweep_id: str):
    _record_or_404(sweeps, sweep_id)
    rec = await sweeps.cancel(sweep_id)
    if rec is None:  # pragma: no cover - it was just there
        raise HTTPException(404, "No sweep with this id.")
    return rec
