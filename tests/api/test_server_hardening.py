"""Hardening of the service: the workers' thread cap survives a fork-server restart, one
server per data directory, a worker's death reported by its real cause (with its pid),
the OpenAPI contract (geometric rules, every method in ``Allow``, export media types),
``?fields=``, and ``/docs`` without the internet.

The live tests share one ``python -m server --workers 2`` (module scope); every job they
start is a long one that they stop themselves, so nothing depends on how fast a solve is.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from server import threads
from server.service import exit_cause

from .conftest import HAVE_PROC, ROOT, LiveServer, descendants, free_port, long_scene, tiny

JOB_ID = "0" * 32


def _poll(fn, timeout=30.0, every=0.05):
    """``fn()``'s first truthy value within ``timeout`` seconds, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = fn()
        if value:
            return value
        time.sleep(every)
    return None


def _wait_state(client, job_id, states, timeout=60.0) -> dict:
    last: dict = {}

    def check():
        nonlocal last
        last = client.get(f"/v1/jobs/{job_id}").json()
        return last if last["state"] in states else None

    rec = _poll(check, timeout)
    assert rec is not None, f"job {job_id} not in {states} after {timeout} s: {last}"
    return rec


def _log_lines(server: LiveServer) -> list[dict]:
    out = []
    for line in server.log().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            pass
    return out


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes()
    return dict(item.decode().split("=", 1) for item in raw.split(b"\0") if b"=" in item)


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] != "Z"
    except OSError:
        return False


def _forkserver_of(server_pid: int) -> int | None:
    found = [p for p in descendants(server_pid) if b"forkserver" in _cmdline(p)]
    return found[0] if found else None


@pytest.fixture(scope="module")
def hard(tmp_path_factory):
    base = tmp_path_factory.mktemp("hardening")
    server = LiveServer(base / "data", workers=2, log_path=base / "server.log").start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def hard_client(hard):
    with hard.client() as c:
        yield c


def _start_long_job(client, timeout: float = 60.0) -> dict:
    """A long job, running, with its worker's pid."""
    job_id = client.post("/v1/jobs", json=long_scene()).json()["id"]
    rec = _wait_state(client, job_id, ("running",), timeout)
    assert isinstance(rec["worker_pid"], int), rec
    return rec


# -- 5. the thread cap after a fork-server restart --------------------------------------------


@pytest.mark.skipif(not HAVE_PROC, reason="needs /proc")
def test_thread_cap_survives_a_forkserver_restart(hard, hard_client):
    """Kill the fork server: the next solve starts a new one, and its workers still run
    with OMP_NUM_THREADS etc. in their environment (the start's environment, read from
    /proc) and with every BLAS/OpenMP pool at the cap (threadpoolctl, in the job's log)."""
    c = hard_client
    expected = threads.limits(2, environ=os.environ)  # what `--workers 2` gives each worker
    old = _poll(lambda: _forkserver_of(hard.proc.pid), 10.0)
    assert old is not None, "no fork server under the live server"
    os.kill(old, signal.SIGKILL)
    assert _poll(lambda: not _alive(old), 10.0), "the fork server did not die"

    # the next start finds the fork server dead and starts it again in a thread (its
    # imports take seconds; on a loaded machine many): the job waits queued meanwhile
    rec = _start_long_job(c, timeout=180.0)
    try:
        assert c.get("/healthz").status_code == 200
        # the log line may land a moment after the job runs (written by another thread)
        assert _poll(lambda: [x for x in _log_lines(hard)
                              if x.get("event") == "forkserver_restart"], 10.0)
        pid = rec["worker_pid"]
        new = _poll(lambda: _forkserver_of(hard.proc.pid), 30.0)
        assert new is not None and new != old
        env = _environ(pid)  # the worker's start environment: the new fork server's
        assert {k: env.get(k) for k in threads.VARS} == expected
        assert {k: _environ(new).get(k) for k in threads.VARS} == expected
    finally:
        c.delete(f"/v1/jobs/{rec['id']}")

    done = c.post("/v1/jobs", json=tiny()).json()["id"]
    rec = _wait_state(c, done, ("done",))
    line = _poll(lambda: [x for x in _log_lines(hard)
                          if x.get("event") == "job" and x.get("id") == done], 10.0)
    assert line, "no job log line"
    pools = line[0]["threads"]
    assert line[0]["worker_pid"] == rec["worker_pid"]
    assert pools, "the worker reported no thread pool"
    cap = {"openmp": int(expected["OMP_NUM_THREADS"])}
    for api, n in pools.items():
        assert n == cap.get(api, int(expected["OPENBLAS_NUM_THREADS"])), pools


def test_thread_limits_respect_the_environment():
    assert threads.limits(1, environ={"OMP_NUM_THREADS": "3"})["OMP_NUM_THREADS"] == "3"
    assert set(threads.limits(10 ** 6, environ={}).values()) == {"1"}
    saved = dict(os.environ)
    with threads.start_env({"OMP_NUM_THREADS": "7"}):
        assert os.environ["OMP_NUM_THREADS"] == "7"
    assert dict(os.environ) == saved


# -- 6. one data directory, one server --------------------------------------------------------


def _second_server(data_dir: Path, port: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, MORPH_DATA_DIR=str(data_dir), PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-m", "server", "--port", str(port),
                           "--workers", "1"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=60)


def test_second_server_on_the_same_data_dir_refuses_to_start(hard, hard_client):
    """A second server on the data directory (on the first one's port, whose bind would
    fail, and on a free port) exits non-zero naming the directory and the first server's
    pid; the first server's running job is untouched."""
    c = hard_client
    rec = _start_long_job(c)
    try:
        for port in (hard.port, free_port()):
            out = _second_server(hard.data_dir, port)
            assert out.returncode != 0, out
            assert str(hard.data_dir.resolve()) in out.stderr, out.stderr
            assert f"pid {hard.proc.pid}" in out.stderr, out.stderr
            assert "Traceback" not in out.stderr, out.stderr
        now = c.get(f"/v1/jobs/{rec['id']}").json()
        if now["state"] == "running":
            assert now["message"] == "", now
            assert _alive(rec["worker_pid"])
        else:  # finished on its own meanwhile (a fast machine): neither failed nor cancelled
            assert now["state"] == "done" and now["message"].startswith("converged"), now
        assert (hard.data_dir / "server.lock").read_text().strip() == str(hard.proc.pid)
    finally:
        c.delete(f"/v1/jobs/{rec['id']}")


def test_data_dir_lock_is_reentrant_in_one_process_and_released(tmp_path):
    from server import datalock

    other = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from server import datalock; "
         "datalock.acquire(sys.argv[1]); print('locked', flush=True); time.sleep(60)",
         str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout is not None and other.stdout.readline().strip() == "locked"
        with pytest.raises(datalock.DataDirInUse) as err:
            datalock.acquire(tmp_path)
        assert err.value.pid == other.pid and str(tmp_path.resolve()) in str(err.value)
    finally:
        other.kill()
        other.wait(10)
    key = datalock.acquire(tmp_path)  # free once the holder is gone
    assert datalock.acquire(tmp_path) == key  # re-entrant
    datalock.release(key)
    datalock.release(key)


# -- 7. a worker's death: its real cause, its pid ---------------------------------------------


@pytest.mark.parametrize(("sig", "says", "not_says"), [
    (signal.SIGTERM, "SIGTERM", "memory"),
    (signal.SIGKILL, "out of memory", "SIGTERM"),
])
def test_worker_killed_by_a_signal_is_reported_as_such(hard, hard_client, sig, says, not_says):
    c = hard_client
    rec = _start_long_job(c)
    pid = rec["worker_pid"]
    assert pid in descendants(hard.proc.pid)
    os.kill(pid, sig)
    rec = _wait_state(c, rec["id"], ("failed",))
    assert rec["worker_pid"] == pid
    assert says in rec["message"] and not_says not in rec["message"], rec["message"]
    assert f"pid {pid}" in rec["message"] and signal.Signals(sig).name in rec["message"]

    def events():
        found = {x["event"]: x for x in _log_lines(hard) if x.get("id") == rec["id"]
                 and x.get("event") in ("job", "worker_died")}
        return found if len(found) == 2 else None

    logged = _poll(events, 10.0, 0.1)
    assert logged, "no job and worker_died log lines"
    assert logged["job"]["worker_pid"] == pid and logged["job"]["state"] == "failed"
    assert logged["worker_died"]["signal"] == signal.Signals(sig).name
    assert logged["worker_died"]["worker_pid"] == pid


def test_exit_cause_sentences():
    assert "out of memory" in exit_cause(-signal.SIGKILL, 12)
    assert "pid 12" in exit_cause(-signal.SIGKILL, 12)
    term = exit_cause(-signal.SIGTERM, 12)
    assert "SIGTERM (signal 15)" in term and "memory" not in term
    assert "SIGSEGV" in exit_cause(-signal.SIGSEGV) and "bug" in exit_cause(-signal.SIGSEGV)
    assert "exited with code 3" in exit_cause(3)
    assert "signal 77" in exit_cause(-77)  # not a named signal


# -- 8. the OpenAPI contract ------------------------------------------------------------------


def test_allow_lists_every_method_of_the_path(app_client):
    cases = {"/hops/morph": "GET, POST", f"/v1/jobs/{JOB_ID}": "DELETE, GET",
             "/v1/simulate": "POST", f"/v1/jobs/{JOB_ID}/result": "GET"}
    for path, allow in cases.items():
        r = app_client.request("PUT", path)
        assert r.status_code == 405, (path, r.text)
        assert r.headers["allow"] == allow, (path, r.headers)
        assert r.json()["detail"] == "Method Not Allowed"  # (Hops adds its own fields)
    r = app_client.request("PATCH", "/v1/jobs")
    assert r.status_code == 405 and r.headers["allow"] == "POST"


def test_openapi_declares_export_media_types_and_fields(app_client):
    spec = app_client.get("/openapi.json").json()
    for path, method in (("/v1/simulate", "post"), ("/v1/jobs/{job_id}/result", "get")):
        op = spec["paths"][path][method]
        content = op["responses"]["200"]["content"]
        assert {"application/json", "model/obj", "application/x-ply", "model/gltf-binary",
                "application/x-3dm"} <= set(content), (path, content)
        params = {p["name"]: p for p in op["parameters"]}
        assert params["format"]["in"] == "query"
        assert "pattern" in params["fields"]["schema"] or any(
            "pattern" in s for s in params["fields"]["schema"].get("anyOf", []))
    assert "ResultFields" in spec["components"]["schemas"]


def _validator(spec: dict):
    # jsonschema_rs comes with schemathesis (the dev extra)
    import jsonschema_rs

    schema = {"$ref": "#/components/schemas/Scene", "components": spec["components"]}
    return jsonschema_rs.Draft202012Validator(schema)


def test_openapi_scene_states_the_geometric_rules(app_client):
    """The rules parse_scene checks beyond pydantic are in the OpenAPI schema: as JSON
    Schema where it can say them (each case below is rejected by both the schema and the
    solver), in the descriptions otherwise; every example still validates."""
    import solver

    spec = app_client.get("/openapi.json").json()
    comps = spec["components"]["schemas"]
    assert "1e-06" in comps["PlateSurface"]["description"]
    assert "1e-06" in comps["FreeformSurface"]["description"]
    assert "diagonal" in comps["Ply"]["properties"]["thickness"]["description"]
    assert "same length" in comps["PixelFibers"]["properties"]["angles"]["description"]
    assert "sqrt(E1/E2)" in comps["CustomMaterial"]["properties"]["nu12"]["description"]
    v = _validator(spec)
    for example in sorted((ROOT / "examples").glob("*.json")):
        errors = list(v.iter_errors(json.loads(example.read_text())))
        assert not errors, (example.name, errors[:1])
    supported = tiny()
    supported["effects"] = {"gravity": {}, "supports": [{"points": [[0, 0]]}]}
    assert not list(v.iter_errors(supported))
    bad = []
    s = tiny()
    s["mesh"] = {"preset": "preview", "size": 0.5}
    bad.append(s)
    s = tiny()
    s["effects"] = {"gravity": {"direction": [0, 0, 0]}, "supports": [{"points": [[0, 0]]}]}
    bad.append(s)
    s = tiny()
    s["effects"] = {"supports": [{"points": []}]}
    bad.append(s)
    s = tiny()
    s["effects"] = {"supports": [{"points": [[0, 0]], "segment": [[0, 0], [1, 0]]}]}
    bad.append(s)
    s = tiny()
    s["effects"] = {"supports": [{"fix": "pin"}]}
    bad.append(s)
    for scene in bad:
        assert list(v.iter_errors(scene)), scene
        with pytest.raises(solver.SceneError):
            solver.parse_scene(scene)


def test_schema_route_is_still_the_models_schema(app_client):
    from solver.scene.schema import Scene

    assert app_client.get("/v1/schema/scene").json() == Scene.model_json_schema()


# -- 9. ?fields= and /docs --------------------------------------------------------------------


def test_fields_on_simulate_and_job_result(app_client):
    c = app_client
    full = c.post("/v1/simulate", json=tiny()).json()
    r = c.post("/v1/simulate?fields=summary,status", json=tiny())
    assert r.status_code == 200, r.text
    assert list(r.json()) == ["status", "summary"]  # in the result's order
    assert r.json() == {"status": full["status"], "summary": full["summary"]}
    assert r.headers["x-solver-status"] == full["status"]
    assert len(r.content) < 500
    assert list(c.post("/v1/simulate?fields= summary ,", json=tiny()).json()) == ["summary"]

    job = c.post("/v1/jobs", json=tiny()).json()["id"]
    _wait_state(c, job, ("done",))
    r = c.get(f"/v1/jobs/{job}/result", params={"fields": "summary,mesh"})
    assert r.status_code == 200 and set(r.json()) == {"summary", "mesh"}
    whole = c.get(f"/v1/jobs/{job}/result").json()
    assert r.json()["mesh"] == whole["mesh"]


@pytest.mark.parametrize(("query", "needle"), [
    ("fields=summary,curvature", "'curvature'"),
    ("fields=", "names no field"),
    ("fields=,,", "names no field"),
    ("fields=summary&format=obj", "format=json only"),
])
def test_bad_fields_are_422_naming_them(app_client, query, needle):
    for r in (app_client.post(f"/v1/simulate?{query}", json=tiny()),
              app_client.get(f"/v1/jobs/{JOB_ID}/result?{query}")):
        assert r.status_code == 422, r.text
        d = r.json()["detail"][0]
        assert d["loc"] == ["query", "fields"] and needle in d["msg"], d


def test_docs_work_offline(tmp_path):
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    app = create_app(Settings.from_env(environ={}, data_dir=tmp_path / "data", workers=1,
                                       api_key="k"))
    with TestClient(app) as c:  # with an API key: the page and its assets stay open
        page = c.get("/docs")
        assert page.status_code == 200
        urls = re.findall(r"""(?:src|href)=["']([^"']+)""", page.text)
        assert urls and all(u.startswith("/docs/assets/") for u in urls), urls
        assert "http://" not in page.text and "https://" not in page.text
        for url in urls:
            r = c.get(url)
            assert r.status_code == 200 and len(r.content) > 100, url
        js = c.get("/docs/assets/swagger-ui-bundle.js")
        assert js.headers["content-type"].startswith(("text/javascript", "application/javascript"))
        assert "SwaggerUIBundle" in js.text[:5000]
        assert c.get("/docs/assets/swagger-ui.css").headers["content-type"].startswith("text/css")
        assert c.get("/docs/assets/nope.js").status_code == 404
        assert c.get("/docs/assets/../jobs.sqlite3").status_code in (401, 404)
        assert c.get("/docs/oauth2-redirect").status_code == 200
        assert c.get("/v1/schema/scene").status_code == 401  # the rest still needs the key


def test_readme_paths_exist():
    """Every repository path the READMEs name in backticks exists."""
    for doc in (ROOT / "README.md", ROOT / "examples" / "README.md"):
        text = doc.read_text()
        missing = []
        for tok in set(re.findall(r"`([^`\s]+)`", text)):
            if (tok.startswith(("/", "http", "-", ".venv", "$")) or "<" in tok
                    or re.search(r"[*={}()\[\],:'\"]", tok)):
                continue
            if "/" in tok or re.search(r"\.(json|py|md|toml|ya?ml)$", tok):
                if not ((ROOT / tok).exists() or (doc.parent / tok).exists()):
                    missing.append(tok)
        assert not missing, (doc.name, sorted(missing))
