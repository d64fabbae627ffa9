"""Fits: ``POST /v1/fits`` (a fit problem, docs/fit.md) -> 202 and a job; progress, result and
cancel over the job routes (``/v1/jobs/{id}``, ``/events``, ``/result``, ``DELETE``)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from ..common import ServiceDep, busy_error
from ..fits import read_fit
from ..service import QueueFull, ShuttingDown
from .openapi import ERRORS, JOB_EXAMPLE

router = APIRouter(prefix="/v1/fits", tags=["fits"])

FIT_BODY = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {
            # the problem's full JSON Schema is served at /v1/schema/fit
            "schema": {"type": "object", "description": "A fit problem (docs/fit.md)",
                       "required": ["scenes", "targets", "vary"]},
            "example": {
                "version": 1,
                "scenes": [{"surface": {"kind": "plate", "length": 10, "width": 10},
                            "plies": [{"thickness": 0.1, "material": "carbon_epoxy",
                                       "fibers": {"kind": "uniform", "angle": 0}},
                                      {"thickness": 0.1, "material": "carbon_epoxy",
                                       "fibers": {"kind": "uniform", "angle": 30},
                                       "shrinkage": 0.01}],
                            "mesh": {"preset": "preview"}}],
                "targets": [{"kind": "curvature", "k1": 0.05, "dir1_angle": 120}],
                "vary": [{"path": "/plies/1/fibers/angle", "lower": -90, "upper": 90}],
            },
        }},
    }
}


@router.post("", status_code=202, summary="Submit a fit problem; returns at once",
             description="Checks the problem (422 naming the field; 413 for a scene over "
                         "the size limits; 422 at options.max_forward_solves for a fit whose "
                         "cost is over the server's limit), then runs the fit as a job: "
                         "follow it at /v1/jobs/{id} (and /events), fetch the FitResult at "
                         "/v1/jobs/{id}/result, cancel with DELETE /v1/jobs/{id}.",
             openapi_extra=FIT_BODY,
             responses={202: {"description": "Accepted", "content": {"application/json": {
                 "example": {"id": JOB_EXAMPLE, "kind": "fit",
                             "status_url": f"/v1/jobs/{JOB_EXAMPLE}"}}}}, **ERRORS})
async def submit(request: Request, svc: ServiceDep):
    parsed = await read_fit(request)
    try:
        task = svc.submit_job(parsed.data, units=parsed.units, estimate=parsed.estimate,
                              work="fit")
    except (QueueFull, ShuttingDown) as exc:
        raise busy_error(exc) from None
    rec = svc.record(task.id)
    assert rec is not None  # the job was just submitted
    return JSONResponse(rec, status_code=202, headers={"Location": rec["status_url"]})
