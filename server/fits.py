"""Fits as jobs: reading a fit problem from a request, and the fit's run in a worker.

- :func:`read_fit` (the route, ``POST /v1/fits``): body size, JSON, each scene's size limits
  (413 at ``["body", "scenes", k, ...]``), the problem's schema and checks
  (:func:`solver.fit.load_problem`, 422 naming the field), each scene's estimated vertices
  against ``max_vertices`` (413), and the fit's cost: ``max_forward_solves`` times the
  scenes' estimated vertices, at most :func:`max_work` (422 at
  ``["body", "options", "max_forward_solves"]``, type ``value_error.too_large``).
- :func:`fit_result` (``GET /v1/jobs/{id}/result`` of a fit job): the FitResult JSON, or
  the top-level fields ``?fields=`` names; other formats are a 422 (a fit has no one mesh).

The fit itself runs in a solve worker: :func:`server.fit_worker.run_fit`.
"""

from __future__ import annotations

from dataclasses import dataclass

from fastapi import HTTPException, Request

import solver
from solver.fit import load_problem
from solver.scene.limits import NO_LIMITS, SceneTooLarge, check_limits

from .scenes import _too_many, json_object, moved_under, read_body, too_large_scene

__all__ = ["FIT_FIELDS", "WORK_FACTOR", "ParsedFit", "fit_result", "max_work", "read_fit"]

#: the FitResult's top-level fields, in wire order (what ``?fields=`` may name for a fit)
FIT_FIELDS = ("version", "status", "message", "iterations", "forward_solves", "objective",
              "shape_error", "shape_errors", "values", "scenes", "results", "history",
              "method", "elapsed_s", "diagnostics")

#: a fit may cost (forward solves x estimated vertices, all scenes) this many times the
#: server's vertex limit: 100 solves of the largest scene a job may have
WORK_FACTOR = 100


def max_work(settings) -> int:
    """The most vertex-solves (forward solves x vertices) one fit may cost."""
    return WORK_FACTOR * int(settings.max_vertices)


@dataclass
class ParsedFit:
    data: dict  # the problem as sent (JSON-compatible), for the worker
    units: str  # the first scene's
    estimate: int  # estimated vertices, all scenes


def _parse(body: bytes, settings) -> ParsedFit:
    data = json_object(body, "fit problem", '{"scenes": [...], "targets": [...], "vary": [...]}')
    scenes = data.get("scenes")
    if isinstance(scenes, list):  # each scene: the service's size limits, before anything
        for k, sc in enumerate(scenes):
            if isinstance(sc, dict):
                try:
                    check_limits(sc, settings.limits)
                except SceneTooLarge as exc:
                    raise moved_under(too_large_scene(exc), "scenes", k) from None
    try:
        problem, _ = load_problem(data, limits=NO_LIMITS)
    except SceneTooLarge as exc:  # pragma: no cover - counted above
        raise HTTPException(413, exc.to_detail()) from None
    except solver.SceneError as exc:
        raise HTTPException(422, exc.to_detail()) from None
    total = 0
    for k, sc in enumerate(problem.scenes):
        est = solver.estimate_vertices(sc, limit=settings.max_vertices)
        if est > settings.max_vertices:
            raise moved_under(_too_many(sc, est, settings.max_vertices, False), "scenes", k)
        total += est
    work = problem.options.max_forward_solves * total
    limit = max_work(settings)
    if work > limit:
        most = max(1, limit // max(total, 1))
        raise HTTPException(422, [{
            "loc": ["body", "options", "max_forward_solves"],
            "msg": f"options.max_forward_solves is {problem.options.max_forward_solves:,} for "
                   f"scenes of about {total:,} mesh vertices in all: {work:,} vertex-solves, "
                   f"over this server's limit of {limit:,} ({WORK_FACTOR} x MORPH_MAX_VERTICES)"
                   f"; allow at most {most:,} forward solves, or use coarser meshes.",
            "type": "value_error.too_large",
            "ctx": {"work": work, "limit": limit, "estimated_vertices": total}}])
    return ParsedFit(data, problem.scenes[0].units, total)


async def read_fit(request: Request) -> ParsedFit:
    """The checked fit problem of a request (the checks run in a thread)."""
    import asyncio

    settings = request.app.state.settings
    body = await read_body(request, settings.max_body_bytes)
    return await asyncio.to_thread(_parse, body, settings)


def _query_error(name: str, msg: str, typ: str) -> HTTPException:
    return HTTPException(422, [{"loc": ["query", name], "msg": msg, "type": typ}])


async def fit_result(svc, rec: dict, fmt: str, fields: str | None):
    """The answer of ``GET /v1/jobs/{id}/result`` for a fit job (its record ``rec``)."""
    import asyncio

    from fastapi.responses import FileResponse, Response

    from .common import parse_fields, result_ready, select_fields

    if fmt != "json":
        raise _query_error("format", f"format={fmt}: a fit's result is JSON only (the fitted "
                           "panels' meshes are in its 'results'); leave format out.",
                           "value_error.format")
    names = parse_fields(fields, fmt, allowed=FIT_FIELDS, what="a fit result",
                         example="status,values")
    result_ready(rec, "fit")
    src = svc.store.result_path(rec["id"])
    if not src.exists():
        raise HTTPException(404, "No job with this id; it may have expired.")
    headers = {"X-Solver-Status": str((rec.get("result") or {}).get("status", ""))}
    if names is None:
        return FileResponse(src, media_type="application/json", headers=headers)

    def pick() -> bytes:
        with open(src, "rb") as fh:
            return select_fields(fh.read(), names)

    return Response(await asyncio.to_thread(pick), media_type="application/json",
                    headers=headers)
