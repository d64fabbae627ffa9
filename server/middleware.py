"""Pure ASGI middleware: request log, body size limit, API key, and the shape of error
answers on the Hops paths. (Pure ASGI rather than ``BaseHTTPMiddleware`` so that streaming
responses and client disconnects pass through.)

The Hops paths (:func:`is_hops_path`: ``/solve``, ``/hops``, ``/hops/...``) are read by
McNeel's Hops component, whose rules (src/hops/RemoteDefinition.cs) decide what these
middlewares answer there:

- Hops sends its API key as ``RhinoComputeKey: <key>``, on POSTs only: the description GETs
  (``GetPathType``, ``GetRemoteDescription``) and the Function Manager's list GET use a
  shared HttpClient without it. So :class:`ApiKey` accepts ``RhinoComputeKey`` on Hops
  POSTs and leaves GETs of ``/hops`` and ``/hops/...`` open: they return the static function
  list and descriptions, no data and no computation; a 401 there would be read as a
  description with no inputs and crash the component.
- Hops reads any JSON body of a solve answer as a Resthopper schema and shows its
  ``errors``; ``{"detail": ...}`` shows nothing. :class:`HopsErrors` therefore adds
  ``values``, ``errors`` and ``warnings`` to every 4xx/5xx answer of a Hops POST, and sends
  a 4xx/5xx answer to a Hops GET with an empty body (and a JSON content type), which Hops
  reports as "Path appears valid, but to something that is not Hops related" (as
  ``ghhops_server`` does for an unknown path) instead of parsing it as a description.
"""

from __future__ import annotations

import hmac
import json
import time
import uuid

from . import logs
from .scenes import BodyTooLarge, too_large_body

#: paths served without an API key
OPEN_PATHS = frozenset({"/healthz", "/docs", "/docs/oauth2-redirect", "/redoc", "/openapi.json",
                        "/"})
#: prefixes of paths served without an API key: the web page's static files
#: (server/routers/page.py; the page sends the key on its API calls)
OPEN_PREFIXES = ("/web/",)
#: the Hops function list (its Function Source); functions are below it
HOPS_PREFIX = "/hops"
#: where current Hops posts every solve: the server's root, whatever the function's path
HOPS_SOLVE = "/solve"
#: the header Hops sends its API key in (RemoteDefinition._apiKeyName)
HOPS_KEY_HEADER = b"rhinocomputekey"


def is_hops_path(path: str) -> bool:
    """``/solve``, ``/hops`` and every path below ``/hops/``."""
    return path in (HOPS_SOLVE, HOPS_PREFIX) or path.startswith(HOPS_PREFIX + "/")


def _hops_get(scope) -> bool:
    return scope.get("method") in ("GET", "HEAD") and scope.get("path", "") != HOPS_SOLVE \
        and is_hops_path(scope.get("path", ""))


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
    """401 unless the request carries the key (``X-API-Key: k`` or ``Authorization: Bearer k``;
    on Hops POSTs also ``RhinoComputeKey: k``, the header Hops sends); :data:`OPEN_PATHS`,
    paths under :data:`OPEN_PREFIXES`, the Hops GETs (``/hops``, ``/hops/...``: Hops never
    sends a key on them) and CORS preflights pass."""

    def __init__(self, app, key: str):
        self.app = app
        self.key = key.encode()

    def _ok(self, headers, hops: bool) -> bool:
        for k, v in headers:
            if k == b"x-api-key" and hmac.compare_digest(v.strip(), self.key):
                return True
            if hops and k == HOPS_KEY_HEADER and hmac.compare_digest(v.strip(), self.key):
                return True
            if k == b"authorization":
                scheme, _, token = v.partition(b" ")
                if scheme.lower() == b"bearer" and hmac.compare_digest(token.strip(), self.key):
                    return True
        return False

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        path = scope.get("path", "")
        hops = is_hops_path(path)
        if (path in OPEN_PATHS or path.startswith(OPEN_PREFIXES) or scope.get("method") == "OPTIONS"
                or (hops and _hops_get(scope))
                or self._ok(scope.get("headers", []), hops)):
            return await self.app(scope, receive, send)
        if hops:
            detail = ("This server needs an API key: enter it as the API Key in Hops' settings "
                      "(Grasshopper: File > Preferences > Solver, Hops), which Hops sends as "
                      "the RhinoComputeKey header.")
        else:
            detail = "An API key is required: send it in the X-API-Key header or as " \
                     "Authorization: Bearer."
        await _send_json(send, 401, {"detail": detail},
                         headers=[(b"www-authenticate", b"Bearer")])


def hops_schema(status: int, body: bytes) -> dict:
    """An error answer's JSON body -> a Resthopper schema with the message in ``errors``
    (the body's own ``errors`` if it has some; else its ``detail``: a sentence, or a list of
    ``{"msg"}``); ``detail`` is kept for other clients."""
    try:
        data = json.loads(body) if body.strip() else None
    except ValueError:
        data = None
    if isinstance(data, dict) and isinstance(data.get("errors"), list) and data["errors"] \
            and isinstance(data.get("values"), list):
        return data
    detail = data.get("detail") if isinstance(data, dict) else None
    if isinstance(detail, list):
        errors = [str(d.get("msg", d)) if isinstance(d, dict) else str(d) for d in detail]
    elif detail:
        errors = [str(detail)]
    else:
        text = body.decode("utf-8", "replace").strip()[:300]
        errors = [f"The server answered HTTP {status}" + (f": {text}" if text else ".")]
    out = {"values": [], "errors": errors or [f"The server answered HTTP {status}."],
           "warnings": []}
    if detail is not None:
        out["detail"] = detail
    return out


class HopsErrors:
    """On the Hops paths (:func:`is_hops_path`), every answer of status 400 or more in the
    shape Hops reads: for a POST a Resthopper schema whose ``errors`` hold the message
    (:func:`hops_schema`; status and headers kept); for a GET an empty body with a JSON
    content type ("not Hops related" to Hops, not a description without inputs).

    An exception from inside (the framework's 500 handler sits outside every middleware) is
    answered here, a 500 in the same shape, and raised on, so that the app's handler still
    logs and counts it."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or not is_hops_path(scope.get("path", "")):
            return await self.app(scope, receive, send)
        get = scope.get("method") in ("GET", "HEAD")
        held: dict = {"start": None, "body": [], "sent": False}

        async def finish(status, headers, data):
            headers = [(k, v) for k, v in headers
                       if k.lower() not in (b"content-length", b"content-type")]
            headers += [(b"content-type", b"application/json"),
                        (b"content-length", str(len(data)).encode())]
            held["sent"] = True
            await send({"type": "http.response.start", "status": status, "headers": headers})
            await send({"type": "http.response.body", "body": data})

        async def send_wrapper(msg):
            if msg["type"] == "http.response.start":
                if msg["status"] < 400:
                    held["sent"] = True
                    return await send(msg)
                held["start"] = msg
                return None
            if msg["type"] != "http.response.body" or held["start"] is None:
                return await send(msg)
            held["body"].append(msg.get("body", b""))
            if msg.get("more_body", False):
                return None
            start, held["start"] = held["start"], None
            status = start["status"]
            data = b"" if get else json.dumps(hops_schema(status, b"".join(held["body"]))
                                              ).encode()
            await finish(status, start.get("headers", []), data)
            return None

        try:
            await self.app(scope, receive, send_wrapper)
        except Exception:
            if not held["sent"]:
                rid = (scope.get("state") or {}).get("request_id")
                msg = ("The server failed on this request (an internal error); it has been "
                       "logged" + (f" (request {rid})." if rid else "."))
                await finish(500, [], b"" if get else json.dumps(
                    {"values": [], "errors": [msg], "warnings": [], "detail": msg}).encode())
            raise
