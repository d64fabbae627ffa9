"""The Hops routes: the component list, the Morph component's metadata, and its solve.

A solve reads the request (:func:`server.hops.scene.prepare`), checks its size against the
server's synchronous limits (:mod:`server.hops.budget`), runs it in the server's worker pool
(:meth:`server.service.SolveService.solve`, as ``POST /v1/simulate`` does: the event loop
never blocks and the server's limits apply) and turns the result into the output trees
(:mod:`server.hops.outputs`). Every answer is 200; a failure is in ``errors``.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any, Literal, Union

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

import solver
from gh_client.inputs import SceneInputError

from .. import logs
from ..common import ServiceDep, client_gone
from ..scenes import BodyTooLarge
from ..service import QueueFull, ShuttingDown, SolveService
from .budget import ERROR_ESTIMATE_COST, HOPS_TIMEOUT_S, limits, size_check
from .errors import HopsInputError, detail_messages, hops_advice, sentence
from .outputs import error_answer, render
from .params import COMPONENT_URI, component_metadata
from .protocol import answer
from .scene import HopsScene, prepare

__all__ = ["router", "solve_payload"]

router = APIRouter(tags=["hops"])


@router.get("/hops", summary="Hops: the components this server offers")
async def hops_list() -> list:
    return [component_metadata()]


@router.get(COMPONENT_URI, summary="Hops: the Morph component's inputs and outputs")
async def hops_morph() -> dict:
    return component_metadata()


_SOLVE_DOC: dict[str, Any] = dict(
    summary="Hops: solve the Morph component",
    description="Resthopper request (`values`, `modelunits`, `absolutetolerance`) -> "
                "`{values, errors, warnings}`. Always 200: bad input comes back in `errors`.",
)


@router.post(COMPONENT_URI, **_SOLVE_DOC)
async def hops_solve_direct(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=False)


@router.post("/hops/solve", **_SOLVE_DOC)
async def hops_solve(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=True)


@router.post("/solve", **_SOLVE_DOC)
async def hops_solve_root(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=True)


_RunOutcome = Union[tuple[Literal["done"], bytes], tuple[Literal["invalid"], list],
                    tuple[Literal["timeout", "error"], str]]


async def _run(service: SolveService, request: Request, hs: HopsScene) -> _RunOutcome:
    """Solve in the worker pool: ("done", result JSON bytes) | ("invalid", detail) |
    ("timeout", message) | ("error", message)."""
    try:
        out = await service.solve(hs.data, fmt="json", units=hs.scene.units,
                                  estimate=hs.estimate,
                                  disconnected=lambda: client_gone(request))
    except QueueFull as exc:
        return ("error", f"The server is busy (every solve worker is taken and the queue is "
                         f"full); try again in {exc.retry_after} s.")
    except ShuttingDown:
        return ("error", "The server is shutting down; try again in a moment.")
    if out.kind == "done":
        assert out.payload is not None  # "done" carries the result
        return ("done", out.payload)
    if out.kind == "invalid":
        assert out.detail is not None  # "invalid" carries the detail list
        return ("invalid", out.detail)
    if out.kind == "timeout":
        return ("timeout", out.message)
    return ("error", out.message or f"The solve did not finish ({out.kind}).")


def _render_payload(payload: bytes, unit: str, factor: float) -> tuple[list, list[str]]:
    return render(json.loads(payload), unit, factor)


async def solve_payload(service: SolveService, request: Request, body: bytes,
                        check_pointer: bool = True) -> JSONResponse:
    """One Hops solve (the body already read)."""
    try:
        hs = await asyncio.to_thread(prepare, body, check_pointer)
    except (HopsInputError, SceneInputError) as exc:
        return error_answer([hops_advice(sentence(str(exc)))])
    except solver.SceneError as exc:
        return error_answer(detail_messages(exc.to_detail()))
    warnings = list(hs.warnings)
    limit, budget = limits(service.settings)
    errors, w = size_check(hs.estimate, limit, budget,
                           cost=ERROR_ESTIMATE_COST if hs.scene.mesh.estimate_error else 1.0)
    warnings += w
    if errors:
        return error_answer(errors, warnings)
    ran = await _run(service, request, hs)
    if ran[0] == "invalid":
        return error_answer(detail_messages(ran[1]), warnings)
    if ran[0] == "timeout":
        return error_answer([f"{sentence(ran[1])} A Hops solve must finish within "
                             f"{HOPS_TIMEOUT_S:.0f} s: choose a coarser Preset, or submit "
                             "the scene to the job API (POST /v1/jobs)."], warnings)
    if ran[0] != "done":
        return error_answer([sentence(ran[1])], warnings)
    values, w = await asyncio.to_thread(_render_payload, ran[1], hs.unit, hs.factor)
    return answer(values, [], warnings + w)


async def _solve_endpoint(service: SolveService, request: Request, check_pointer: bool):
    try:
        body = await request.body()
    except BodyTooLarge:  # the server's body limit: its 413
        raise
    except Exception as exc:
        return error_answer([f"Request: the body could not be read ({type(exc).__name__})."])
    try:
        return await solve_payload(service, request, body, check_pointer)
    except Exception as exc:  # never a 500 for Hops: it would show nothing
        try:
            logs.event("hops_failed", level=40, exc_info=True, path=request.url.path)
        except Exception:  # pragma: no cover
            pass
        return error_answer([f"The server failed on this request ({type(exc).__name__}: "
                             f"{str(exc)[:300]}); the error has been logged."])
