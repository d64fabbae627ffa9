"""``GET /healthz``: answers from memory (no disk, no solver), so it stays fast under load."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request

import solver

from ..common import ServiceDep

router = APIRouter(tags=["health"])


@router.get("/healthz", summary="Liveness and load")
async def healthz(request: Request, svc: ServiceDep) -> dict:
    return {
        "status": "stopping" if svc.closing else "ok",
        "version": solver.__version__,
        "workers": svc.settings.workers,
        "running": svc.running,
        "queued": svc.queued,
        "uptime_s": round(time.time() - svc.started_at, 3),
        "internal_errors": request.app.state.stats["internal_errors"],
        "solver_errors": svc.counters["solver_errors"],
        "warm_starts": svc.warm.stats(),
    }
