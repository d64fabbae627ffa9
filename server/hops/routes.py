"""The Hops routes: the function list, the Morph and Fit functions' metadata, their solves.

A solve reads the request (:func:`server.hops.scene.prepare`), checks its size against the
server's synchronous limits (:mod:`server.hops.budget`), runs it in the server's worker pool
(:meth:`server.service.SolveService.solve`, as ``POST /v1/simulate`` does: the event loop
never blocks and the server's limits apply) and turns the result into the output trees
(:mod:`server.hops.outputs`).

HTTP status: Hops keeps every 200 answer in its memory cache, keyed by the request text,
and never asks the server again for the same inputs (RemoteDefinition.Solve and MemoryCache
in McNeel's Hops). So a 200 is only for answers the same request always gets: a result, or
an input error or size refusal in ``errors``. What may be different next time is not a 200,
and Hops shows its ``errors`` without keeping it:

- the service is busy (every worker taken, the queue full): 503 with ``Retry-After``;
- the server is shutting down, or could not start a worker: 503, ``Retry-After: 5``;
- the solve ran past the synchronous time limit: 504;
- the worker or the solver failed, or a bug in this package: 500.

Every one of them is a Resthopper schema (``values``, ``errors``, ``warnings``); the errors
the middleware and the framework answer on these paths (401, 413, 404, ...) are turned into
one by :class:`server.middleware.HopsErrors`.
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
from .fit import (
    FIT_COMPONENT,
    FIT_INPUT_NAMES,
    FIT_INPUTS,
    FIT_URI,
    FitRequest,
    budget_check,
    empty_fit_outputs,
    fit_metadata,
    prepare_fit,
    render_fit,
)
from .outputs import error_answer, render
from .params import COMPONENT_URI, FUNCTION_SOURCE, component_metadata
from .protocol import Reply, answer, collect, iteration_path, pointer_ok, read_payload
from .scene import HopsScene, prepare

__all__ = ["router", "solve_payload"]

router = APIRouter(tags=["hops"])

#: Retry-After (s) when the server is stopping or could not start a worker.
RETRY_SOON_S = 5


@router.get(FUNCTION_SOURCE, summary="Hops: the functions this server offers")
async def hops_list() -> list:
    """The Function Source for Hops: each function's ``Uri`` is relative to this path."""
    return [component_metadata(), fit_metadata()]


@router.get(COMPONENT_URI, summary="Hops: the Morph function's inputs and outputs")
async def hops_morph() -> dict:
    return component_metadata()


@router.get(FIT_URI, summary="Hops: the Fit function's inputs and outputs")
async def hops_fit() -> dict:
    return fit_metadata()


_SOLVE_DOC: dict[str, Any] = dict(
    summary="Hops: solve the Morph function",
    description="Resthopper request (`values`, `modelunits`, `absolutetolerance`) -> "
                "`{values, errors, warnings}`. 200 for a result and for bad input (in "
                "`errors`), which Hops may cache; 503 (busy, shutting down), 504 (over the "
                "time limit) and 500 (internal failure) carry their message in `errors` "
                "too. Hops posts to `/solve` at the server's root.",
)


@router.post(COMPONENT_URI, **_SOLVE_DOC)
async def hops_solve_direct(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=False)


@router.post(FIT_URI, summary="Hops: solve the Fit function",
             description="Resthopper request -> `{values, errors, warnings}`, as for "
                         "`/hops/morph`: the top ply's fiber angles fitted to the Target "
                         "within Hops' time budget (docs/grasshopper.md).")
async def hops_fit_direct(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=False, function="fit")


@router.post(FUNCTION_SOURCE + "/solve", **_SOLVE_DOC)
async def hops_solve(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=True)


@router.post("/solve", **_SOLVE_DOC)
async def hops_solve_root(request: Request, service: ServiceDep):
    return await _solve_endpoint(service, request, check_pointer=True)


_Kind = Literal["busy", "unavailable", "timeout", "error"]
_RunOutcome = Union[tuple[Literal["done"], bytes], tuple[Literal["invalid"], list],
                    tuple[_Kind, str, int]]


async def _run(service: SolveService, request: Request, hs: HopsScene) -> _RunOutcome:
    """Solve in the worker pool: ("done", result JSON bytes) | ("invalid", detail) |
    (kind, message, retry after s) for busy, unavailable, timeout, error."""
    try:
        out = await service.solve(hs.data, fmt="json", units=hs.scene.units,
                                  estimate=hs.estimate,
                                  disconnected=lambda: client_gone(request))
    except QueueFull as exc:
        return ("busy", f"The server is busy (every solve worker is taken and the queue is "
                        f"full); recompute in {exc.retry_after} s.", exc.retry_after)
    except ShuttingDown:
        return ("unavailable", "The server is shutting down; recompute once it is back.",
                RETRY_SOON_S)
    if out.kind == "done":
        assert out.payload is not None  # "done" carries the result
        return ("done", out.payload)
    if out.kind == "invalid":
        assert out.detail is not None  # "invalid" carries the detail list
        return ("invalid", out.detail)
    if out.kind == "timeout":
        return ("timeout", out.message, 0)
    if out.kind in ("cancelled", "unavailable"):  # the server is stopping, or no worker
        return ("unavailable", out.message or "The solve was stopped; recompute.",
                RETRY_SOON_S)
    return ("error", out.message or f"The solve did not finish ({out.kind}).", 0)


def _render_payload(payload: bytes, unit: str, factor: float, path: str
                    ) -> tuple[list, list[str]]:
    return render(json.loads(payload), unit, factor, path)


_STATUS = {"busy": 503, "unavailable": 503, "timeout": 504, "error": 500}


async def solve_payload(service: SolveService, request: Request, body: bytes,
                        check_pointer: bool = True, reply: Reply | None = None
                        ) -> JSONResponse:
    """One Hops solve (the body already read). ``reply`` collects the warnings and the
    outputs' branch as the request is read (the caller's, to answer with them if this
    raises)."""
    reply = reply if reply is not None else Reply()
    try:
        hs = await asyncio.to_thread(prepare, body, check_pointer, reply)
    except (HopsInputError, SceneInputError) as exc:
        return error_answer([hops_advice(sentence(str(exc)))], reply.warnings, reply.path)
    except solver.SceneError as exc:
        return error_answer(detail_messages(exc.to_detail()), reply.warnings, reply.path)
    warnings = reply.warnings
    limit, budget = limits(service.settings)
    errors, w = size_check(hs.estimate, limit, budget,
                           cost=ERROR_ESTIMATE_COST if (hs.scene.mesh.estimate_error or
                                                        hs.scene.mesh.target_error) else 1.0)
    warnings += w
    if errors:
        return error_answer(errors, warnings, reply.path)
    ran = await _run(service, request, hs)
    if ran[0] == "invalid":
        return error_answer(detail_messages(ran[1]), warnings, reply.path)
    if ran[0] == "done":
        values, w = await asyncio.to_thread(_render_payload, ran[1], hs.unit, hs.factor,
                                            reply.path)
        return answer(values, [], warnings + w)
    kind, message, retry = ran
    if kind == "timeout":
        message = (f"{sentence(message)} A Hops solve must finish within the server's "
                   f"synchronous limit ({service.settings.sync_timeout_s:g} s) and Hops' "
                   f"timeout ({HOPS_TIMEOUT_S:.0f} s by default): choose a coarser Preset, "
                   "or submit the scene to the job API (POST /v1/jobs).")
    return error_answer([sentence(message)], warnings, reply.path, status=_STATUS[kind],
                        headers={"Retry-After": str(retry)} if retry else None)


def _names_fit(body: bytes) -> bool:
    """Whether a solve request's ``pointer`` names the Fit function."""
    try:
        payload = json.loads(body)
    except (ValueError, RecursionError):
        return False
    return isinstance(payload, dict) and pointer_ok(payload.get("pointer"), FIT_COMPONENT)


async def _solve_endpoint(service: SolveService, request: Request, check_pointer: bool,
                          function: str = "morph"):
    try:
        body = await request.body()
    except BodyTooLarge:  # the server's body limit: its 413
        raise
    except Exception as exc:
        return error_answer([f"Request: the body could not be read ({type(exc).__name__})."],
                            status=400)
    reply = Reply()
    try:
        if function == "fit" or (check_pointer and await asyncio.to_thread(_names_fit, body)):
            return await fit_payload(service, request, body, reply)
        return await solve_payload(service, request, body, check_pointer, reply)
    except Exception as exc:  # a bug: 500, in the shape Hops shows, never cached
        try:
            request.app.state.stats["internal_errors"] += 1
        except Exception:  # pragma: no cover - an app without the counters
            pass
        try:
            logs.event("hops_failed", level=40, exc_info=True, path=request.url.path)
        except Exception:  # pragma: no cover
            pass
        return error_answer([f"The server failed on this request ({type(exc).__name__}: "
                             f"{str(exc)[:300]}); the error has been logged."],
                            reply.warnings, reply.path, status=500)


def _fit_error(errors, warnings, path, status: int = 200, headers=None) -> JSONResponse:
    return answer(empty_fit_outputs("error: " + errors[0], path), list(errors),
                  list(warnings), status=status, headers=headers)


def _prepare_fit(body: bytes, reply: Reply, settings) -> FitRequest:
    payload = read_payload(body, False)
    inputs, _ = collect(payload.get("values"), names=FIT_INPUT_NAMES, component="Fit")
    reply.path = iteration_path(inputs, FIT_INPUTS)
    return prepare_fit(payload, reply, settings)


async def fit_payload(service: SolveService, request: Request, body: bytes,
                      reply: Reply) -> JSONResponse:
    """One Hops fit (the body already read): read, check the budget, fit in the worker
    pool with the budget as its time limit, render."""
    try:
        req = await asyncio.to_thread(_prepare_fit, body, reply, service.settings)
    except (HopsInputError, SceneInputError) as exc:
        return _fit_error([hops_advice(sentence(str(exc)))], reply.warnings, reply.path)
    except solver.SceneError as exc:
        return _fit_error(detail_messages(exc.to_detail()), reply.warnings, reply.path)
    errors, budget, solves = budget_check(req, service.settings)
    if errors:
        return _fit_error(errors, reply.warnings, reply.path)
    req.problem["options"] = {"max_forward_solves": solves}
    try:
        out = await service.solve(req.problem, fmt="json", units=req.problem["scenes"][0]["units"],
                                  estimate=req.estimate, work="fit", time_limit_s=budget,
                                  disconnected=lambda: client_gone(request))
    except QueueFull as exc:
        return _fit_error([f"The server is busy (every solve worker is taken and the queue "
                           f"is full); recompute in {exc.retry_after} s."], reply.warnings,
                          reply.path, status=503,
                          headers={"Retry-After": str(exc.retry_after)})
    except ShuttingDown:
        return _fit_error(["The server is shutting down; recompute once it is back."],
                          reply.warnings, reply.path, status=503,
                          headers={"Retry-After": str(RETRY_SOON_S)})
    if out.kind == "invalid":
        assert out.detail is not None
        return _fit_error(detail_messages(out.detail), reply.warnings, reply.path)
    if out.kind != "done":
        status = {"timeout": 504, "cancelled": 503, "unavailable": 503}.get(out.kind, 500)
        return _fit_error([sentence(out.message or f"The fit did not finish ({out.kind}).")],
                          reply.warnings, reply.path, status=status,
                          headers={"Retry-After": str(RETRY_SOON_S)} if status == 503 else None)
    assert out.payload is not None
    values, w = await asyncio.to_thread(render_fit, req, json.loads(out.payload), reply.path)
    return answer(values, [], reply.warnings + w)
