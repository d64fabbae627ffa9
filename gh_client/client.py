"""A small client for the morphsim HTTP service (wire format v1: docs/wire-format.md).

Every method takes and returns plain dicts in wire format v1; no Rhino types here::

    from gh_client.client import Client, ClientError
    c = Client("http://127.0.0.1:8000", timeout=30, api_key=None)
    result = c.simulate(scene)                # POST /v1/simulate     -> result dict
    job_id = c.submit(scene)                  # POST /v1/jobs         -> the job's id (str)
    c.status(job_id)                          # GET /v1/jobs/{id}     -> {"state", "progress"}
    c.result(job_id)                          # GET /v1/jobs/{id}/result -> result dict
    c.cancel(job_id)                          # DELETE /v1/jobs/{id}  -> the server's answer
    c.wait(job_id)                            # poll status until done -> result dict

``submit`` returns the job's id (a str), not the 202 body: every other job method takes that
id. The whole 202 body (``{"id", "status_url"}``) of the latest submit is kept in
``Client.last_submit``.

Errors raise :class:`ClientError`: ``status`` is the HTTP status (None when the server could
not be reached or did not answer in time), ``messages`` the server's ``detail`` entries as
readable lines (``"plies[1].thickness: must be greater than 0"``), ``detail`` the raw
``detail`` value, ``retry_after`` the seconds a busy server (503) asked to wait. ``str()`` of
the error is a headline plus those lines, ready for a Grasshopper panel.

Busy server: on a 503 with a ``Retry-After`` of at most ``max_retry_wait`` seconds (default
30), the client waits that long and tries once more; a second 503, a longer wait, or a 503
without ``Retry-After`` raises ClientError(status=503, retry_after=...) for the caller to
report. ``retry_busy=False`` turns the retry off.

API key: ``api_key`` is sent as the ``X-API-Key`` header on every request.

Timeouts: ``timeout`` (seconds, default 30) bounds each HTTP exchange: connecting, waiting
for the answer and reading it. ``simulate`` waits up to ``sync_timeout`` (default 120 s, never
less than ``timeout``), since the answer comes only when the solve is over;
``simulate(scene, timeout=...)`` overrides it for one call. Long solves belong in the job
API (``submit``/``status``/``result``), whose requests all return at once.

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

import json
import sys
import time
from email.utils import mktime_tz, parsedate_tz

from .transport import TransportError, make_transport

if sys.version_info[0] >= 3:  # CPython 3
    from urllib.parse import quote as _quote  # novm (version-guarded import)
else:  # Python 2 / IronPython 2.7
    from urllib import quote as _quote  # novm (version-guarded import)

__all__ = [
    "Client",
    "ClientError",
    "JOB_STATES",
    "TERMINAL_STATES",
    "format_detail",
    "error_from_response",
    "format_loc",
    "job_messages",
    "parse_retry_after",
]

__version__ = "0.1.0"

JOB_STATES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
TERMINAL_STATES = ("done", "failed", "cancelled", "interrupted")

_STRING_TYPES = (type(u""), type(""))


class ClientError(Exception):
    """A request that did not give a usable answer.

    Attributes: ``status`` (HTTP status or None), ``messages`` (list of readable lines),
    ``detail`` (the server's raw ``detail``), ``retry_after`` (seconds or None),
    ``timeout`` (True if the time limit ran out), ``headline`` (the first line).
    """

    def __init__(self, headline, status=None, messages=None, detail=None, retry_after=None,
                 timeout=False):
        self.headline = headline
        self.status = status
        self.messages = list(messages or [])
        self.detail = detail
        self.retry_after = retry_after
        self.timeout = timeout
        super(ClientError, self).__init__(self._text())

    def _text(self):
        if not self.messages:
            return self.headline
        if len(self.messages) == 1:
            return "%s: %s" % (self.headline, self.messages[0])
        return self.headline + ":\n" + "\n".join("- " + m for m in self.messages)

    def __str__(self):
        return self._text()


def format_loc(loc):
    """``["body", "plies", 1, "thickness"]`` -> ``"plies[1].thickness"`` (no "body")."""
    items = list(loc or [])
    if items and items[0] == "body":
        items = items[1:]
    out = ""
    for item in items:
        if isinstance(item, int) and not isinstance(item, bool):
            out += "[%d]" % item
        else:
            out += ("." if out else "") + str(item)
    return out


def format_detail(detail):
    """The server's ``detail`` (FastAPI's list of ``{"loc", "msg", "type"}``, or a string)
    as a list of readable lines ``"path: message"``.

    A message that already starts with its path (``"plies[0].thickness must be greater than
    0."``) is kept as it is.
    """
    if detail is None:
        return []
    if isinstance(detail, _STRING_TYPES):
        return [detail]
    if isinstance(detail, dict):
        detail = [detail]
    if not isinstance(detail, (list, tuple)):
        return [str(detail)]
    lines = []
    for item in detail:
        if not isinstance(item, dict):
            lines.append(str(item))
            continue
        msg = str(item.get("msg") or item.get("message") or "").strip()
        path = format_loc(item.get("loc"))
        if not msg:
            msg = json.dumps(item, sort_keys=True)
        if path and not msg.startswith(path):
            lines.append("%s: %s" % (path, msg))
        else:
            lines.append(msg)
    return lines


def parse_retry_after(value, now=None):
    """Seconds to wait from a ``Retry-After`` header (seconds or an HTTP date), or None."""
    if value is None:
        return None
    value = str(value).strip()
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    parsed = parsedate_tz(value)
    if parsed is None:
        return None
    when = mktime_tz(parsed)
    return max(0.0, float(when) - (time.time() if now is None else now))


_HEADLINES = {
    400: "The server could not read the request (HTTP 400)",
    401: "The server needs a valid API key (HTTP 401); set it in the client (X-API-Key)",
    403: "The API key was refused (HTTP 403)",
    404: "Not found on the server (HTTP 404)",
    409: "Not possible in the job's current state (HTTP 409)",
    413: "The scene is too large for the server (HTTP 413); use a coarser mesh preset or "
         "fewer pixels",
    422: "The server rejected the scene (HTTP 422)",
}


def _finite_json(payload):
    try:
        return json.dumps(payload, allow_nan=False, separators=(",", ":"))
    except ValueError:
        raise ClientError(
            "The scene holds a number that is NaN or infinite; every number must be finite"
        )
    except TypeError as e:
        raise ClientError("The scene holds a value that is not JSON (%s)" % e)


class Client(object):
    """The morphsim service at ``base_url`` (e.g. ``"http://127.0.0.1:8000"``).

    ``transport``: None or ``"auto"`` picks by platform (.NET under IronPython, urllib
    elsewhere), ``"urllib"`` or ``"dotnet"`` forces one, or pass a transport object.
    ``sleep`` is for tests (the wait before retrying a busy server).
    """

    def __init__(self, base_url, timeout=30.0, api_key=None, transport=None, retry_busy=True,
                 max_retry_wait=30.0, sleep=None, sync_timeout=120.0):
        url = str(base_url or "").strip()
        if not url:
            raise ClientError("No server address given (e.g. http://127.0.0.1:8000)")
        if "://" not in url:
            url = "http://" + url
        if not (url.startswith("http://") or url.startswith("https://")):
            raise ClientError("The server address must start with http:// or https://: %r" % url)
        self.base_url = url.rstrip("/")
        self.timeout = float(timeout)
        self.sync_timeout = max(float(sync_timeout), self.timeout)
        self.api_key = api_key or None
        self.transport = make_transport(transport)
        self.retry_busy = retry_busy
        self.max_retry_wait = float(max_retry_wait)
        self._sleep = sleep if sleep is not None else time.sleep
        self.last_submit = None

    def __repr__(self):
        return "Client(%r)" % self.base_url

    # -- the routes ------------------------------------------------------------------------

    def simulate(self, scene, timeout=None):
        """``POST /v1/simulate``: the result dict of a scene, synchronously.

        ``timeout`` defaults to ``sync_timeout`` (120 s): the server may take its own sync
        time limit (60 s by default) before it answers."""
        return self._call("POST", "/v1/simulate", scene,
                          timeout=self.sync_timeout if timeout is None else timeout)

    def submit(self, scene):
        """``POST /v1/jobs``: start a job; returns its id (str). The 202 body is kept in
        ``last_submit``."""
        body = self._call("POST", "/v1/jobs", scene)
        job_id = body.get("id") if isinstance(body, dict) else None
        if job_id is None:
            raise ClientError("The server accepted the job but sent no job id", detail=body)
        self.last_submit = body
        return str(job_id)

    def status(self, job_id):
        """``GET /v1/jobs/{id}``: ``{"state": ..., "progress": {...}}``."""
        return self._call("GET", self._job_path(job_id))

    def result(self, job_id):
        """``GET /v1/jobs/{id}/result``: the result dict of a finished job."""
        return self._call("GET", self._job_path(job_id) + "/result")

    def cancel(self, job_id):
        """``DELETE /v1/jobs/{id}``: cancel a job; returns the server's answer ({} if empty)."""
        return self._call("DELETE", self._job_path(job_id))

    def health(self):
        """``GET /healthz``."""
        return self._call("GET", "/healthz")

    def wait(self, job_id, poll_interval=0.3, timeout=None, on_status=None):
        """Poll ``status`` until the job ends; return its result (or raise ClientError).

        ``on_status(status_dict)`` is called after every poll. ``timeout`` (seconds, None =
        no limit) bounds the whole wait.
        """
        start = time.time()
        while True:
            st = self.status(job_id)
            if on_status is not None:
                on_status(st)
            state = st.get("state")
            if state == "done":
                return self.result(job_id)
            if state in TERMINAL_STATES:
                raise ClientError("The job ended %s" % state, messages=job_messages(st),
                                  detail=st)
            if timeout is not None and time.time() - start > timeout:
                raise ClientError("The job did not finish within %g s" % timeout, timeout=True)
            self._sleep(poll_interval)

    # -- plumbing --------------------------------------------------------------------------

    def _job_path(self, job_id):
        if job_id is None or str(job_id) == "":
            raise ClientError("No job id given")
        return "/v1/jobs/" + _quote(str(job_id), safe="")

    def _headers(self, with_body):
        h = {"Accept": "application/json", "User-Agent": "morphsim-gh-client/" + __version__}
        if with_body:
            h["Content-Type"] = "application/json"
        if self.api_key:
            h["X-API-Key"] = str(self.api_key)
        return h

    def _exchange(self, method, url, body, timeout):
        try:
            return self.transport.request(method, url, body=body,
                                          headers=self._headers(body is not None),
                                          timeout=timeout)
        except TransportError as e:
            if e.timeout:
                headline = "The server did not answer within %g s (%s %s)" % (timeout, method,
                                                                             url)
            else:
                headline = "Cannot reach the server at %s; is it running?" % self.base_url
            raise ClientError(headline, messages=[e.message], timeout=e.timeout)

    def _call(self, method, path, payload=None, timeout=None):
        body = None if payload is None else _finite_json(payload)
        t = self.timeout if timeout is None else float(timeout)
        url = self.base_url + path
        resp = self._exchange(method, url, body, t)
        if resp.status == 503 and self.retry_busy:
            wait = parse_retry_after(resp.header("retry-after"))
            if wait is not None and wait <= self.max_retry_wait:
                self._sleep(wait)
                resp = self._exchange(method, url, body, t)
        if 200 <= resp.status < 300:
            return _parse_body(resp)
        raise error_from_response(resp)


def _parse_body(resp):
    text = resp.text.strip() if resp.text else ""
    if not text:
        return {}
    try:
        return json.loads(text)
    except ValueError:
        raise ClientError("The server's answer is not JSON (HTTP %d)" % resp.status,
                          status=resp.status, messages=[text[:300]])


def error_from_response(resp):
    """The :class:`ClientError` for a non-2xx :class:`~gh_client.transport.Response`."""
    status = resp.status
    detail = None
    messages = []
    text = resp.text.strip() if resp.text else ""
    if text:
        try:
            data = json.loads(text)
        except ValueError:
            data = None
        if isinstance(data, dict) and "detail" in data:
            detail = data["detail"]
            messages = format_detail(detail)
        elif data is not None:
            detail = data
            messages = [json.dumps(data, sort_keys=True)[:300]]
        else:
            messages = [text[:300]]
    retry_after = None
    if status == 503:
        retry_after = parse_retry_after(resp.header("retry-after"))
        if retry_after is not None:
            headline = "The server is busy (HTTP 503); try again in %d s" % int(
                retry_after + 0.999)
        else:
            headline = "The server is busy (HTTP 503)"
    elif status in _HEADLINES:
        headline = _HEADLINES[status]
    elif status >= 500:
        headline = "Server error (HTTP %d)" % status
    else:
        headline = "Request failed (HTTP %d)" % status
    return ClientError(headline, status=status, messages=messages, detail=detail,
                       retry_after=retry_after)


def job_messages(status):
    """Readable lines from a failed job's status dict (``error``/``detail``/``message``)."""
    if not isinstance(status, dict):
        return []
    for key in ("error", "detail", "message"):
        value = status.get(key)
        if not value:
            continue
        if isinstance(value, dict) and "detail" in value:
            return format_detail(value["detail"])
        if isinstance(value, dict) and "message" in value and "loc" not in value:
            return [str(value["message"])]
        return format_detail(value)
    return []
