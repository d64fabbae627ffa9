"""Helpers shared by the routers (server/routers/*, server/hops)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Depends, HTTPException, Request
from fastapi.responses import Response

from .exports import MEDIA_TYPES
from .service import QueueFull, ShuttingDown, SolveService

Format = Literal["json", "obj", "ply", "glb", "3dm"]


def get_service(request: Request) -> SolveService:
    """The app's solve service (set by :func:`server.app.create_app`)."""
    return request.app.state.service


#: A route's parameter ``service: ServiceDep`` is the app's :class:`SolveService`.
ServiceDep = Annotated[SolveService, Depends(get_service)]


def busy_error(exc: QueueFull | ShuttingDown) -> HTTPException:
    if isinstance(exc, QueueFull):
        return HTTPException(
            503,
            "Every solve worker is busy and the queue is full; retry after "
            f"{exc.retry_after} s.",
            headers={"Retry-After": str(exc.retry_after)},
        )
    return HTTPException(503, "The server is shutting down; retry in a moment.",
                         headers={"Retry-After": "5"})


def download_name(name: str, fmt: str) -> str:
    """``morph-<id>.<ext>``; ``name`` is always a server-generated id."""
    return f"morph-{name}.{fmt}"


def file_headers(name: str, fmt: str) -> dict:
    if fmt == "json":
        return {}
    return {"Content-Disposition": f'attachment; filename="{download_name(name, fmt)}"'}


def payload_response(payload: bytes, fmt: str, name: str, extra: dict | None = None) -> Response:
    headers = file_headers(name, fmt)
    headers.update(extra or {})
    return Response(content=payload, media_type=MEDIA_TYPES[fmt], headers=headers)


async def client_gone(request: Request) -> None:
    """Completes when the client disconnects (the body has been read already)."""
    while True:
        msg = await request.receive()
        if msg["type"] == "http.disconnect":
            return
