"""Pure ASGI middleware: request log, body size limit, API key. (Pure ASGI rather than
``BaseHTTPMiddleware`` so that streaming responses and client disconnects pass through.)"""

from __future__ import annotations

import hmac
import json
import time
import uuid

from . import logs
from .scenes import BodyTooLarge, too_large_body

#: paths served without an API key
OPEN_PATHS = frozenset({"/healthz", "/docs", "/docs/oauth2-redirect", "/redoc", "/openapi.json"})


async def _send_json(send, status: int, body: dict, headers=()) -> None:
    data = json.dumps(body).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(data)).encode()), *headers]})
    await send({"type": "http.response.body", "body": data})


class RequestLog:
    """One JSON log line per request (method, path, status, duration, bytes); sets
    ``request.state.request_id`` and the ``X-Request-ID`` response header."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        rid = uuid.uuid4().hex[:16]
        scope.setdefault("state", {})["request_id"] = rid
        t0 = time.perf_counter()
        status: int | None = None
        n_bytes = 0

        async def send_wrapper(msg):
            nonlocal status, n_bytes
            if msg["type"] == "http.response.start":
                status = msg["status"]
                msg = dict(msg)
                msg["headers"] = [*msg.get("headers", []), (b"x-request-id", rid.encode())]
            elif msg["type"] == "http.response.body":
                n_bytes += len(msg.get("body", b""))
            await send(msg)

        try:
            await self.app(scope, receive, send_wrapper)
        except BaseException:
            status = status or 500
            raise
        finally:
            client = scope.get("client")
            logs.event("request", method=scope.get("method"), path=scope.get("path"),
                       query=scope.get("query_string", b"").decode("latin-1") or None,
                       status=status, duration_s=round(time.perf_counter() - t0, 6),
                       bytes=n_bytes, client=client[0] if client else None,
                       request_id=rid)


class BodyLimit:
    """413 for bodies over ``limit`` bytes: at once from Content-Length, else while reading."""

    def __init__(self, app, limit: int):
        self.app = app
        self.limit = limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for k, v in scope.get("headers", []):
            if k == b"content-length":
                try:
                    n = int(v)
                except ValueError:
                    return await _send_json(send, 400, {
                        "detail": "The Content-Length header is not a number."})
                if n > self.limit:
                    return await _send_json(send, 413, too_large_body(self.limit))
        seen = {"n": 0, "started": False}

        async def counting_receive():
            msg = await receive()
            if msg["type"] == "http.request":
                seen["n"] += len(msg.get("body", b""))
                if seen["n"] > self.limit:
                    raise BodyTooLarge(self.limit)
            return msg

        async def send_wrapper(msg):
            if msg["type"] == "http.response.start":
                seen["started"] = True
            await send(msg)

        try:
            await self.app(scope, counting_receive, send_wrapper)
        except BodyTooLarge:
            if not seen["started"]:
                await _send_json(send, 413, too_large_body(self.limit))


class ApiKey:
    """401 unless the request carries the key (``X-API-Key: k`` or ``Authorization: Bearer k``);
    :data:`OPEN_PATHS` and CORS preflights pass."""

    def __init__(self, app, key: str):
        self.app = app
        self.key = key.encode()

    def _ok(self, headers) -> bool:
        for k, v in headers:
            if k == b"x-api-key" and hmac.compare_digest(v.strip(), self.key):
                return True
            if k == b"authorization":
                scheme, _, token = v.partition(b" ")
                if scheme.lower() == b"bearer" and hmac.compare_digest(token.strip(), self.key):
                    return True
        return False

    async def __call__(self, scope, receive, send):
        if (scope["type"] != "http" or scope.get("path") in OPEN_PATHS
                or scope.get("method") == "OPTIONS" or self._ok(scope.get("headers", []))):
            return await self.app(scope, receive, send)
        await _send_json(send, 401, {"detail": "An API key is required: send it in the "
                                               "X-API-Key header or as Authorization: Bearer."},
                         headers=[(b"www-authenticate", b"Bearer")])
