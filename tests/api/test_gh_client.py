"""gh_client.client against a live HTTP server, from CPython.

The server is a tiny fake of the service (``http.server`` in a thread) that implements the
routes of docs/wire-format.md with canned JSON, plus scripted answers for the error paths (422 with
detail, 413, 503 with Retry-After, 401 without the API key, non-JSON bodies, slow answers).
At the end, a test runs the same calls against the real ``server`` package (started as a
subprocess; a server that does not start fails the test).
"""

from __future__ import annotations

import copy
import json
import os
import socket
import subprocess
import sys
import threading
import time
from email.utils import formatdate
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from gh_client.client import Client, ClientError, format_detail, parse_retry_after
from gh_client.worker import JobWorker

ROOT = Path(__file__).resolve().parents[2]

# -- canned data ------------------------------------------------------------------------------

SCENE = {
    "version": 1,
    "units": "cm",
    "surface": {"kind": "ribbon", "length": 10, "width": 4},
    "plies": [
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0},
         "shrinkage": 0.0},
        {"thickness": 0.1, "material": "carbon_epoxy",
         "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": 0.01},
    ],
    "mesh": {"preset": "preview"},
}

RESULT = {
    "version": 1,
    "status": "converged",
    "message": "converged to a stable equilibrium",
    "iterations": 5,
    "residual": 3e-10,
    "energy": {"total": 1.0, "terms": {"membrane": 0.5, "bending": 0.5}},
    "timing": {"build_s": 0.01, "solve_s": 0.02, "analysis_s": 0.01, "total_s": 0.04},
    "mesh": {
        "vertices": [[0, 0, 0], [1, 0, 0.1], [1, 1, 0.2], [0, 1, 0.1]],
        "faces": [[0, 1, 2], [0, 2, 3]],
        "rest": [[0, 0], [1, 0], [1, 1], [0, 1]],
    },
    "plies": [{"vertices": [[0, 0, -0.05], [1, 0, 0.05], [1, 1, 0.15], [0, 1, 0.05]]}],
    "fields": {
        "k1": [0.04, 0.05, 0.043, 0.041], "k2": [0.0, -0.001, 0.001, 0.0],
        "dir1": [[1, 0, 0]] * 4, "dir2": [[0, 1, 0]] * 4,
        "mean": [0.02, 0.0245, 0.022, 0.0205], "gaussian": [0.0, -5e-5, 4.3e-5, 0.0],
        "region": [0, 0],
    },
    "summary": {"k1": 0.0428, "k2": 0.0, "dir1_angle": 0.0},
    "history": [],
}


class FakeService:
    """State and routes of the fake server. ``script`` answers first, then the routes."""

    def __init__(self):
        self.api_key = None
        self.requests = []  # dicts: method, path, headers, body
        self.script = []  # (method, path, status, body, headers, delay)
        self.jobs = {}
        self.polls_to_done = 3  # status polls until a new job is done
        self.lock = threading.Lock()
        self.url = None

    def push(self, method, path, status, body=None, headers=None, delay=0.0):
        """Answer the next ``method path`` with this (once)."""
        self.script.append((method, path, status, body, headers or {}, delay))

    def count(self, method, path):
        return sum(1 for r in self.requests if r["method"] == method and r["path"] == path)

    def handle(self, method, path, headers, body):
        with self.lock:
            self.requests.append({"method": method, "path": path, "headers": headers,
                                  "body": body})
            for i, (m, p, status, out, hdrs, delay) in enumerate(self.script):
                if m == method and p == path:
                    del self.script[i]
                    return status, out, hdrs, delay
            if self.api_key is not None and headers.get("x-api-key") != self.api_key:
                return 401, {"detail": "Missing or invalid API key (X-API-Key)"}, {}, 0.0
            return self.route(method, path, body) + (0.0,)

    def route(self, method, path, body):
        if method == "GET" and path == "/healthz":
            return 200, {"status": "ok"}, {}
        if method == "POST" and path in ("/v1/simulate", "/v1/jobs"):
            try:
                scene = json.loads(body)
            except ValueError:
                return 400, {"detail": "body is not JSON"}, {}
            bad = [
                {"loc": ["body", "plies", i, "thickness"],
                 "msg": "Input should be greater than 0", "type": "greater_than"}
                for i, ply in enumerate(scene.get("plies", [])) if ply.get("thickness", 1) <= 0
            ]
            if bad:
                return 422, {"detail": bad}, {}
            if path == "/v1/simulate":
                return 200, RESULT, {}
            job_id = "job-%d" % (len(self.jobs) + 1)
            self.jobs[job_id] = {"polls": 0, "state": "queued", "scene": scene,
                                 "polls_to_done": self.polls_to_done}
            return 202, {"id": job_id, "status_url": "/v1/jobs/" + job_id}, {}
        if path.startswith("/v1/jobs/"):
            rest = path[len("/v1/jobs/"):]
            job_id, _, tail = rest.partition("/")
            job = self.jobs.get(job_id)
            if job is None:
                return 404, {"detail": "No job %s (it may have expired)" % job_id}, {}
            if method == "GET" and tail == "":
                if job["state"] in ("queued", "running"):
                    job["polls"] += 1
                    if job["polls"] >= job["polls_to_done"]:
                        job["state"] = "done"
                    elif job["polls"] >= 2:
                        job["state"] = "running"
                progress = {"iteration": job["polls"], "residual": 10.0 ** -job["polls"]}
                return 200, {"id": job_id, "state": job["state"], "progress": progress}, {}
            if method == "GET" and tail == "result":
                if job["state"] != "done":
                    return 409, {"detail": "The job is %s" % job["state"]}, {}
                return 200, RESULT, {}
            if method == "DELETE" and tail == "":
                if job["state"] in ("queued", "running"):
                    job["state"] = "cancelled"
                return 200, {"id": job_id, "state": job["state"]}, {}
        return 404, {"detail": "Not Found"}, {}


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def log_message(self, *args):  # keep test output clean
        pass

    def _serve(self):
        n = int(self.headers.get("Content-Length") or 0)
        body = self.rfile.read(n).decode("utf-8") if n else ""
        headers = {k.lower(): v for k, v in self.headers.items()}
        status, out, hdrs, delay = self.server.service.handle(self.command, self.path, headers,
                                                              body)
        if delay:
            time.sleep(delay)
        if isinstance(out, (dict, list)):
            data = json.dumps(out).encode("utf-8")
            ctype = "application/json"
        elif out is None:
            data = b""
            ctype = "application/json"
        else:
            data = str(out).encode("utf-8")
            ctype = "text/html"
        try:
            self.send_response(status)
            for k, v in hdrs.items():
                self.send_header(k, v)
            if status != 204:
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            if status != 204:
                self.wfile.write(data)
        except (BrokenPipeError, ConnectionResetError):  # the client gave up (timeout test)
            pass

    do_GET = do_POST = do_DELETE = _serve


@pytest.fixture
def service():
    svc = FakeService()
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    httpd.daemon_threads = True
    httpd.service = svc
    t = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05},
                         daemon=True)
    t.start()
    svc.url = "http://127.0.0.1:%d" % httpd.server_address[1]
    try:
        yield svc
    finally:
        httpd.shutdown()
        httpd.server_close()


def make_client(service, **kw):
    sleeps = []
    kw.setdefault("timeout", 5.0)
    c = Client(service.url, sleep=sleeps.append, transport="urllib", **kw)
    return c, sleeps


# -- simulate and errors ----------------------------------------------------------------------


def test_simulate_returns_the_result_dict(service):
    c, _ = make_client(service)
    res = c.simulate(SCENE)
    assert res == RESULT
    req = service.requests[-1]
    assert (req["method"], req["path"]) == ("POST", "/v1/simulate")
    assert json.loads(req["body"]) == SCENE
    assert req["headers"]["content-type"] == "application/json"
    assert req["headers"]["accept"] == "application/json"
    assert "x-api-key" not in req["headers"]


def test_422_detail_becomes_readable_lines(service):
    c, _ = make_client(service)
    bad = copy.deepcopy(SCENE)
    bad["plies"][1]["thickness"] = 0
    with pytest.raises(ClientError) as ei:
        c.simulate(bad)
    e = ei.value
    assert e.status == 422
    assert e.messages == ["plies[1].thickness: Input should be greater than 0"]
    assert "plies[1].thickness: Input should be greater than 0" in str(e)
    assert str(e).startswith("The server rejected the scene (HTTP 422)")
    assert e.detail[0]["type"] == "greater_than"


def test_422_several_messages_and_messages_that_name_their_path(service):
    detail = [
        {"loc": ["body", "plies", 0, "thickness"], "msg": "plies[0].thickness must be greater "
         "than 0.", "type": "greater_than"},
        {"loc": ["body", "surface", "boundary"], "msg": "The outline crosses itself near "
         "(1, 2).", "type": "value_error.scene"},
    ]
    service.push("POST", "/v1/simulate", 422, {"detail": detail})
    c, _ = make_client(service)
    with pytest.raises(ClientError) as ei:
        c.simulate(SCENE)
    assert ei.value.messages == [
        "plies[0].thickness must be greater than 0.",
        "surface.boundary: The outline crosses itself near (1, 2).",
    ]
    text = str(ei.value)
    assert text.splitlines()[1:] == ["- " + m for m in ei.value.messages]


def test_503_with_retry_after_is_retried_once(service):
    service.push("POST", "/v1/simulate", 503, {"detail": "busy"}, {"Retry-After": "2"})
    c, sleeps = make_client(service)
    assert c.simulate(SCENE) == RESULT
    assert sleeps == [2.0]
    assert service.count("POST", "/v1/simulate") == 2


def test_503_twice_is_reported_with_retry_after(service):
    for _ in range(2):
        service.push("POST", "/v1/jobs", 503, {"detail": "All workers are busy"},
                     {"Retry-After": "3"})
    c, sleeps = make_client(service)
    with pytest.raises(ClientError) as ei:
        c.submit(SCENE)
    e = ei.value
    assert (e.status, e.retry_after) == (503, 3.0)
    assert "busy" in str(e) and "3 s" in str(e)
    assert e.messages == ["All workers are busy"]
    assert sleeps == [3.0]


def test_503_with_a_long_retry_after_or_none_is_reported_at_once(service):
    service.push("POST", "/v1/simulate", 503, {"detail": "busy"}, {"Retry-After": "120"})
    service.push("POST", "/v1/simulate", 503, {"detail": "busy"})
    c, sleeps = make_client(service)
    for expected in (120.0, None):
        with pytest.raises(ClientError) as ei:
            c.simulate(SCENE)
        assert ei.value.status == 503 and ei.value.retry_after == expected
    assert sleeps == []
    assert service.count("POST", "/v1/simulate") == 2


def test_retry_after_as_http_date():
    now = time.time()
    assert parse_retry_after(formatdate(now + 10, usegmt=True), now=now) == pytest.approx(10, 1)
    assert parse_retry_after("5") == 5.0
    assert parse_retry_after("soon") is None and parse_retry_after(None) is None
    assert parse_retry_after(formatdate(now - 10, usegmt=True), now=now) == 0.0


def test_401_without_api_key_and_success_with_it(service):
    service.api_key = "s3cret"
    c, _ = make_client(service)
    with pytest.raises(ClientError) as ei:
        c.simulate(SCENE)
    assert ei.value.status == 401
    assert "API key" in str(ei.value)
    c2, _ = make_client(service, api_key="s3cret")
    assert c2.simulate(SCENE) == RESULT
    assert service.requests[-1]["headers"]["x-api-key"] == "s3cret"


def test_413_and_other_statuses(service):
    service.push("POST", "/v1/simulate", 413, {"detail": "The mesh would have 2,000,000 "
                                               "vertices; the limit is 200,000."})
    service.push("GET", "/healthz", 502, "<html><body>Bad gateway</body></html>")
    c, _ = make_client(service)
    with pytest.raises(ClientError) as ei:
        c.simulate(SCENE)
    assert ei.value.status == 413
    assert "too large" in str(ei.value) and "limit is 200,000" in str(ei.value)
    with pytest.raises(ClientError) as ei:
        c.health()
    assert ei.value.status == 502 and "Bad gateway" in str(ei.value)
    assert c.health() == {"status": "ok"}


def test_unreachable_server_and_timeout(service):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    c = Client("127.0.0.1:%d/" % port, timeout=2, transport="urllib")
    assert c.base_url == "http://127.0.0.1:%d" % port
    with pytest.raises(ClientError) as ei:
        c.health()
    assert ei.value.status is None and "Cannot reach" in str(ei.value)

    service.push("GET", "/healthz", 200, {"status": "ok"}, delay=1.0)
    c, _ = make_client(service, timeout=0.2)
    t0 = time.time()
    with pytest.raises(ClientError) as ei:
        c.health()
    assert ei.value.timeout and ei.value.status is None
    assert time.time() - t0 < 0.9


def test_bad_scene_values_are_caught_before_sending(service):
    c, _ = make_client(service)
    bad = copy.deepcopy(SCENE)
    bad["plies"][0]["thickness"] = float("nan")
    with pytest.raises(ClientError) as ei:
        c.simulate(bad)
    assert "NaN" in str(ei.value)
    assert service.requests == []
    with pytest.raises(ClientError):
        Client("ftp://example")
    with pytest.raises(ClientError):
        Client("")


# -- jobs -------------------------------------------------------------------------------------


def test_job_routes(service):
    c, _ = make_client(service)
    job_id = c.submit(SCENE)
    assert job_id == "job-1"
    assert c.last_submit == {"id": "job-1", "status_url": "/v1/jobs/job-1"}
    st = c.status(job_id)
    assert st["state"] == "queued" and st["progress"]["iteration"] == 1
    with pytest.raises(ClientError) as ei:
        c.result(job_id)
    assert ei.value.status == 409
    assert c.status(job_id)["state"] == "running"
    assert c.status(job_id)["state"] == "done"
    assert c.result(job_id) == RESULT

    job2 = c.submit(SCENE)
    assert c.cancel(job2) == {"id": job2, "state": "cancelled"}
    assert c.status(job2)["state"] == "cancelled"
    assert [r["method"] for r in service.requests if r["path"] == "/v1/jobs/" + job2] == [
        "DELETE", "GET"]

    with pytest.raises(ClientError) as ei:
        c.status("nope")
    assert ei.value.status == 404 and "nope" in str(ei.value)


def test_wait_polls_until_done(service):
    c, sleeps = make_client(service)
    seen = []
    res = c.wait(c.submit(SCENE), poll_interval=0.3, on_status=lambda s: seen.append(s["state"]))
    assert res == RESULT
    assert seen == ["queued", "running", "done"]
    assert sleeps == [0.3, 0.3]


def test_cancel_with_204_and_job_ids_are_quoted(service):
    service.push("DELETE", "/v1/jobs/a%2Fb", 204, None)
    c, _ = make_client(service)
    assert c.cancel("a/b") == {}


def test_job_validation_errors_come_back_as_422(service):
    c, _ = make_client(service)
    bad = copy.deepcopy(SCENE)
    bad["plies"][0]["thickness"] = -1
    with pytest.raises(ClientError) as ei:
        c.submit(bad)
    assert ei.value.messages == ["plies[0].thickness: Input should be greater than 0"]


def test_format_detail_shapes():
    assert format_detail("plain text") == ["plain text"]
    assert format_detail({"loc": ["body", "mesh", "size"], "msg": "bad"}) == ["mesh.size: bad"]
    assert format_detail([{"loc": [], "msg": "whole scene"}]) == ["whole scene"]
    assert format_detail(None) == []


def test_worker_runs_jobs_against_the_http_server(service):
    """The component's worker with the real client: submit, poll, result; then supersede."""
    done = []
    w = JobWorker(client_factory=lambda url, key: Client(url, api_key=key, transport="urllib"),
                  poll_interval=0.01, on_done=done.append)
    assert w.request(SCENE, service.url)
    w.join(5)
    snap = w.snapshot()
    assert snap["state"] == "done" and snap["result"] == RESULT
    assert len(done) == 1

    service.polls_to_done = 10 ** 6  # the next job runs until cancelled
    other = copy.deepcopy(SCENE)
    other["plies"][1]["shrinkage"] = 0.02
    w.request(other, service.url)
    deadline = time.time() + 5
    while w.snapshot()["state"] != "running" and time.time() < deadline:
        time.sleep(0.01)
    job = w.snapshot()["job_id"]
    assert job == "job-2"
    third = copy.deepcopy(SCENE)
    third["plies"][1]["shrinkage"] = 0.03
    service.polls_to_done = 3  # job-3 ends; job-2 would run forever
    w.request(third, service.url)
    w.join(5)
    deadline = time.time() + 5
    while service.jobs["job-2"]["state"] != "cancelled" and time.time() < deadline:
        time.sleep(0.01)
    assert service.jobs["job-2"]["state"] == "cancelled"
    assert w.snapshot()["state"] == "done" and len(done) == 2


# -- the real server, if there is one ---------------------------------------------------------


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def real_server(tmp_path):
    port = _free_port()
    env = dict(os.environ)
    for key in [k for k in env if "API_KEY" in k.upper()]:
        env.pop(key)  # run without authentication
    env.update({"MORPH_DATA_DIR": str(tmp_path / "data"), "MORPH_WORKERS": "1"})
    log = open(tmp_path / "server.log", "w+b")  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-m", "server", "--host", "127.0.0.1", "--port",
                             str(port)], cwd=ROOT, env=env, stdout=log, stderr=log)
    url = "http://127.0.0.1:%d" % port
    c = Client(url, timeout=2, transport="urllib", retry_busy=False)
    deadline = time.time() + 15
    try:
        while True:
            if proc.poll() is not None:
                log.seek(0)
                pytest.fail("the server did not start (import error?): %s"
                            % log.read()[-300:].decode("utf-8", "replace"))
            try:
                c.health()
                break
            except ClientError:
                if time.time() > deadline:
                    pytest.fail("the server did not answer /healthz within 15 s")
                time.sleep(0.2)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
        log.close()


def test_against_the_real_server(real_server):
    c = Client(real_server, timeout=60, transport="urllib")
    res = c.simulate(SCENE)
    assert res["version"] == 1 and res["status"] in ("converged", "max_iterations", "stalled")
    assert len(res["fields"]["k1"]) == len(res["mesh"]["vertices"])

    bad = copy.deepcopy(SCENE)
    bad["plies"][1]["thickness"] = 0
    with pytest.raises(ClientError) as ei:
        c.simulate(bad)
    assert ei.value.status == 422
    assert any("plies[1].thickness" in m for m in ei.value.messages), ei.value.messages

    result = c.wait(c.submit(SCENE), poll_interval=0.1, timeout=60)
    assert result["status"] == res["status"]

    # the component's worker: a job superseded by a new input is cancelled on the server
    slow = copy.deepcopy(SCENE)
    slow["mesh"] = {"preset": "accurate"}
    slow["solver"] = {"tolerance": 1e-14, "max_iterations": 500}
    done = []
    w = JobWorker(client_factory=lambda url, key: Client(url, timeout=30, transport="urllib"),
                  poll_interval=0.05, on_done=done.append)
    w.request(slow, real_server)
    deadline = time.time() + 30
    while w.snapshot()["job_id"] is None and time.time() < deadline:
        time.sleep(0.02)
    first = w.snapshot()["job_id"]
    w.request(SCENE, real_server)
    w.join(60)
    snap = w.snapshot()
    assert snap["state"] == "done", snap
    assert snap["result"]["status"] == res["status"] and len(done) == 1
    deadline = time.time() + 30
    while c.status(first)["state"] not in ("cancelled", "done") and time.time() < deadline:
        time.sleep(0.1)
    assert c.status(first)["state"] in ("cancelled", "done")  # done if it beat the DELETE
