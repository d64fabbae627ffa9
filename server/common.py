"""Helpers shared by the routers (server/routers/*, server/hops)."""

from __future__ import annotations

import json
from typing import Annotated, Literal

from fastapi import Depends, HTTPException, Query, Request
from fastapi.responses import Response

from solver.result import Result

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


#: the result's top-level fields, in wire order (what ``?fields=`` may name)
RESULT_FIELDS: tuple[str, ...] = tuple(Result.model_fields)
_FIELD_NAME = "(" + "|".join(RESULT_FIELDS) + ")"

#: the ``fields`` query parameter of the routes that return a result
FieldsQuery = Annotated[str | None, Query(
    description="Only these top-level fields of the result, comma-separated (e.g. "
                "`status,summary`: a few hundred bytes instead of the whole mesh); JSON "
                "only. An unknown name is a 422 naming it. Fields: "
                + ", ".join(f"`{f}`" for f in RESULT_FIELDS) + ".",
    # the schema states the grammar; the route checks it itself, to name the bad field
    json_schema_extra={"pattern": f"^{_FIELD_NAME}(,{_FIELD_NAME})*$",
                       "examples": ["status,summary"]},
)]


def _fields_error(msg: str, typ: str, ctx: dict | None = None) -> HTTPException:
    detail: dict = {"loc": ["query", "fields"], "msg": msg, "type": typ}
    if ctx:
        detail["ctx"] = ctx
    return HTTPException(422, [detail])


def parse_fields(raw: str | None, fmt: str, *, allowed: tuple[str, ...] = RESULT_FIELDS,
                 what: str = "the result", example: str = "status,summary"
                 ) -> tuple[str, ...] | None:
    """The names in ``?fields=`` (None when it is absent); 422 for an unknown name (not in
    ``allowed``, the top-level fields of ``what``), an empty list, or a format other than
    JSON."""
    if raw is None:
        return None
    names = [n.strip() for n in raw.split(",")]
    names = [n for n in names if n]
    if not names:
        raise _fields_error(f"fields names no field; give top-level fields of {what}, "
                            f"comma-separated (e.g. fields={example}).", "value_error.fields")
    for n in names:
        if n not in allowed:
            shown = n if len(n) <= 40 else n[:40] + "..."
            raise _fields_error(
                f"fields names '{shown}', which is not a field of {what}; the fields "
                f"are {', '.join(allowed)}.", "value_error.unknown_field",
                {"field": shown, "allowed": list(allowed)})
    if fmt != "json":
        raise _fields_error(f"fields applies to format=json only, not format={fmt}; leave "
                            "one of them out.", "value_error.fields_format")
    return tuple(dict.fromkeys(names))


def result_ready(rec: dict, what: str = "job") -> None:
    """409 unless the job of record ``rec`` is done (``Retry-After: 1`` while it is queued
    or running); ``what`` names it in the message ("job", "fit")."""
    state = rec["state"]
    if state in ("queued", "running"):
        raise HTTPException(409, f"The {what} is {state}; its result is not ready. Poll "
                                 f"{rec['status_url']} or follow {rec['events_url']}.",
                            headers={"Retry-After": "1"})
    if state != "done":
        raise HTTPException(409, f"The {what} is {state} and has no result: {rec['message']}")


def select_fields(payload: bytes, names: tuple[str, ...]) -> bytes:
    """The result JSON ``payload`` cut down to ``names`` (in the result's order)."""
    data = json.loads(payload)
    keep = set(names)
    return json.dumps({k: v for k, v in data.items() if k in keep}, allow_nan=False,
                      separators=(",", ":")).encode()
