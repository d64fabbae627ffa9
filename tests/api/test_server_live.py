"""The live server (``python -m server --workers 2``): sync and job paths, events, cancel,
exports, /healthz under load, logs, and persistence across restarts."""

from __future__ import annotations

import io
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from .conftest import (
    HAVE_PROC,
    ROOT,
    LiveServer,
    descendants,
    descendants_cpu_rate,
    long_scene,
    medium_scene,
    tiny,
)

EXAMPLE = json.loads((ROOT / "examples" / "setup1_bilayer_ribbon.json").read_text())


def strip_timing(d: dict) -> dict:
    """The result without wall-clock fields (``timing``, ``diagnostics.solver_timing`` and
    every ``time_s`` inside ``diagnostics``)."""
    d = json.loads(json.dumps(d))
    d.pop("timing", None)

    def drop(o):
        if isinstance(o, dict):
            for k in [k for k in o if k in ("solver_timing", "time_s")]:
                del o[k]
            for v in o.values():
                drop(v)
        elif isinstance(o, list):
            for v in o:
                drop(v)

    drop(d.get("diagnostics", {}))
    return d


def wait_state(client, job_id, states, timeout=60.0, pred=None) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = client.get(f"/v1/jobs/{job_id}").json()
        if rec["state"] in states and (pred is None or pred(rec)):
            return rec
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not in {states} after {timeout} s: {rec}")


def headless(scene: dict, workers: int = 2) -> dict:
    """``solver.simulate(scene).to_dict()`` in a fresh process with the BLAS thread count the
    server gives each of its ``workers`` (round-off depends on it)."""
    from server.config import cpu_count

    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, str(max(1, cpu_count() // workers)))
    code = "import json, sys, solver; print(json.dumps(solver.simulate(json.load(sys.stdin)).to_dict()))"
    out = subprocess.run([sys.executable, "-c", code], input=json.dumps(scene), env=env,
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout)


@pytest.mark.parametrize("scene", [tiny(), EXAMPLE], ids=["tiny", "setup1-preview"])
def test_sync_equals_headless(live_client, scene):
    r = live_client.post("/v1/simulate", json=scene)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/json")
    got = r.json()
    # bit for bit against a headless run with the same BLAS threading (a different thread
    # count changes the round-off, and near convergence the residual is all round-off)
    want = headless(scene)
    assert r.headers["x-solver-status"] == want["status"]
    assert strip_timing(got) == strip_timing(want)


def test_job_roundtrip_and_exports(live_client):
    # a mesh no other test of the session solves, so the server solves it cold: a warm
    # start (server.warm_cache) reaches the same equilibrium by another path, compared
    # within the tolerance in tests/api/test_warm_starts.py, not bit for bit as here
    scene = tiny()
    scene["mesh"] = {"size": 0.47}
    r = live_client.post("/v1/jobs", json=scene)
    assert r.status_code == 202, r.text
    body = r.json()
    job_id = body["id"]
    assert body["status_url"] == f"/v1/jobs/{job_id}" == r.headers["location"]
    rec = wait_state(live_client, job_id, ("done",), 30)
    assert rec["result_url"] == f"/v1/jobs/{job_id}/result"
    assert rec["result"]["status"] == "converged" and rec["result"]["vertices"] > 0
    assert rec["progress"]["iteration"] >= 1 and rec["progress"]["residual"] is not None
    res = live_client.get(rec["result_url"])
    assert res.status_code == 200 and "content-disposition" not in res.headers
    assert strip_timing(res.json()) == strip_timing(headless(scene))
    result = res.json()

    import numpy as np
    import rhino3dm
    import trimesh

    n = len(result["mesh"]["vertices"])
    k1 = np.asarray(result["fields"]["k1"])
    for fmt in ("obj", "ply", "glb", "3dm"):
        for _attempt in range(2):  # the second request is served from the export cache
            r = live_client.get(f"{rec['result_url']}?format={fmt}")
            assert r.status_code == 200, r.text
            assert r.headers["content-disposition"] == \
                f'attachment; filename="morph-{job_id}.{fmt}"'
            data = r.content
        if fmt in ("obj", "ply"):
            m = trimesh.load(io.BytesIO(data), file_type=fmt, process=False)
            assert m.vertices.shape == (n, 3)
            assert len(m.faces) == len(result["mesh"]["faces"])
            colors = m.visual.vertex_colors
            assert colors.shape[0] == n and len(np.unique(colors[:, :3], axis=0)) > 1
            np.testing.assert_allclose(m.vertices, result["mesh"]["vertices"], atol=1e-5)
            if fmt == "ply":
                raw = m.metadata["_ply_raw"]["vertex"]["data"]
                np.testing.assert_allclose(raw["k1"], k1)
                np.testing.assert_allclose(raw["k2"], result["fields"]["k2"])
        elif fmt == "glb":
            sc = trimesh.load(io.BytesIO(data), file_type="glb", process=False)
            assert {"mid_surface", "ply_0", "ply_1"} <= set(sc.geometry)
            mid = sc.geometry["mid_surface"]
            assert len(mid.vertices) == n
            np.testing.assert_allclose(np.ravel(mid.vertex_attributes["_K1"]), k1 / 0.01, rtol=1e-5)
            V = np.asarray(result["mesh"]["vertices"]) * 0.01  # cm -> m, z-up -> y-up
            np.testing.assert_allclose(mid.vertices, np.c_[V[:, 0], V[:, 2], -V[:, 1]],
                                       atol=1e-6)
        else:
            f = rhino3dm.File3dm.FromByteArray(data)
            assert f.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Centimeters
            names = [o.Attributes.Name for o in f.Objects]
            assert names == ["mid-surface", "ply 0", "ply 1"]
            mesh = f.Objects[0].Geometry
            assert isinstance(mesh, rhino3dm.Mesh)
            assert len(mesh.Vertices) == n and len(mesh.VertexColors) == n
            assert [layer.Name for layer in f.Layers] == ["mid-surface", "ply 0", "ply 1"]
            assert json.loads(f.Objects[0].Attributes.GetUserString("morph.k1")) == \
                pytest.approx(k1.tolist())


@pytest.mark.parametrize("units,unit_name", [("mm", "Millimeters"), ("m", "Meters")])
def test_sync_exports(live_client, units, unit_name):
    import rhino3dm
    import trimesh

    scene = tiny()
    scene["units"] = units
    for fmt in ("obj", "ply", "glb"):
        r = live_client.post(f"/v1/simulate?format={fmt}", json=scene)
        assert r.status_code == 200, r.text
        cd = r.headers["content-disposition"]
        assert cd.startswith('attachment; filename="morph-') and cd.endswith(f'.{fmt}"')
        loaded = trimesh.load(io.BytesIO(r.content), file_type=fmt, process=False)
        assert len(loaded.vertices if fmt != "glb" else loaded.geometry["mid_surface"].vertices)
    r = live_client.post("/v1/simulate?format=3dm", json=scene)
    f = rhino3dm.File3dm.FromByteArray(r.content)
    assert f.Settings.ModelUnitSystem == getattr(rhino3dm.UnitSystem, unit_name)


def _sse(lines):
    """Parse server-sent events from an iterator of lines."""
    event, data = None, []
    for line in lines:
        if line == "":
            if data:
                yield event, json.loads("\n".join(data))
            event, data = None, []
        elif line.startswith("event:"):
            event = line[6:].strip()
        elif line.startswith("data:"):
            data.append(line[5:].strip())


def test_events_progress_and_final_state(live_client):
    job_id = live_client.post("/v1/jobs", json=medium_scene()).json()["id"]
    events = []
    with live_client.stream("GET", f"/v1/jobs/{job_id}/events") as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        for ev in _sse(r.iter_lines()):
            events.append(ev)
    kinds = [e[0] for e in events]
    assert kinds[0] == "state" and kinds[-1] == "state"
    assert events[-1][1]["state"] == "done"
    progress = [d for k, d in events if k == "progress"]
    assert len(progress) >= 2
    for p in progress:
        assert set(p) == {"iteration", "residual", "energy", "elapsed_s"}
    its = [p["iteration"] for p in progress]
    assert its == sorted(its) and its[-1] >= 2
    # a finished job's stream is its final state alone
    with live_client.stream("GET", f"/v1/jobs/{job_id}/events") as r:
        again = list(_sse(r.iter_lines()))
    assert [e[0] for e in again] == ["state"] and again[0][1]["state"] == "done"


@pytest.mark.skipif(not HAVE_PROC, reason="needs /proc")
def test_cancel_frees_cpu(live, live_client):
    """DELETE returns once the worker is gone (here it is still meshing or in its first
    Newton iteration, where the cooperative cancel cannot land: it is terminated)."""
    server_pid = live.proc.pid
    job_id = live_client.post("/v1/jobs", json=long_scene()).json()["id"]
    wait_state(live_client, job_id, ("running",))
    # a worker is busy (on a loaded machine it may get less than a core)
    assert descendants_cpu_rate(server_pid, 1.0) > 0.1
    t0 = time.monotonic()
    r = live_client.delete(f"/v1/jobs/{job_id}")
    took = time.monotonic() - t0
    assert r.status_code == 200 and r.json()["state"] == "cancelled", r.text
    assert took < 2.0
    assert descendants_cpu_rate(server_pid) < 0.05  # nothing left computing
    rec = live_client.get(f"/v1/jobs/{job_id}").json()
    assert rec["state"] == "cancelled" and rec["message"] == "Cancelled by the client."
    assert live_client.get(f"/v1/jobs/{job_id}/result").status_code == 409
    # cancelling again is harmless
    assert live_client.delete(f"/v1/jobs/{job_id}").json()["state"] == "cancelled"


@pytest.mark.skipif(not HAVE_PROC, reason="needs /proc")
def test_sync_client_disconnect_stops_solve(live):
    """A client that gives up on POST /v1/simulate does not leave a solve running."""
    with httpx.Client(base_url=live.url, timeout=1.0) as c:
        with pytest.raises(httpx.TimeoutException):
            c.post("/v1/simulate", json=medium_scene(0.2))  # a few seconds of work
    assert _poll(lambda: descendants_cpu_rate(live.proc.pid, 0.3) < 0.05, 3.0)
    with live.client() as c:
        assert c.get("/healthz").json()["running"] == 0


def test_healthz_fast_while_solving(live_client):
    """Both workers busy and one job queued: /healthz still answers in milliseconds."""
    ids = [live_client.post("/v1/jobs", json=long_scene()).json()["id"] for _ in range(3)]
    try:
        for j in ids[:2]:
            wait_state(live_client, j, ("running",))
        queued = live_client.get(f"/v1/jobs/{ids[2]}").json()
        assert queued["state"] == "queued" and queued["queue_position"] == 0
        lat = []
        with httpx.Client(base_url=str(live_client.base_url), timeout=5) as c:
            c.get("/healthz")
            for _ in range(40):
                t0 = time.perf_counter()
                h = c.get("/healthz")
                lat.append(time.perf_counter() - t0)
                assert h.status_code == 200
                time.sleep(0.02)
        h = h.json()
        assert h["running"] == 2 and h["queued"] == 1
        p95 = statistics.quantiles(lat, n=20)[-1]
        assert p95 < 0.1, f"healthz p95 {p95 * 1000:.1f} ms: {sorted(lat)}"
        # cancelling the queued job never starts it
        r = live_client.delete(f"/v1/jobs/{ids[2]}").json()
        assert r["state"] == "cancelled" and "before it started" in r["message"]
        assert r["started_at"] is None
    finally:
        for j in ids:
            live_client.delete(f"/v1/jobs/{j}")


def test_structured_logs(live, live_client):
    live_client.get("/healthz")
    lines = [json.loads(x) for x in live.log().splitlines() if x.startswith("{")]
    reqs = [x for x in lines if x.get("event") == "request"]
    jobs = [x for x in lines if x.get("event") == "job"]
    assert reqs and jobs
    for x in reqs:
        assert {"method", "path", "status", "duration_s", "request_id", "ts"} <= set(x)
    for x in jobs:
        assert {"id", "state", "status", "duration_s"} <= set(x)
    assert not [x for x in lines if x.get("level") == "error"], "errors logged"


def _poll(fn, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if fn():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(not HAVE_PROC, reason="needs /proc")
def test_restart_keeps_results_and_interrupts_running(tmp_path):
    """Crash the server (SIGKILL) with one finished and one running job, start it again on
    the same data directory: the result is still there, the running job is interrupted,
    and no worker outlived the crash. (A graceful stop: test_server_app.py.)"""
    data = tmp_path / "data"
    a = LiveServer(data, workers=1, log_path=tmp_path / "a.log").start()
    try:
        with a.client() as c:
            done_id = c.post("/v1/jobs", json=tiny()).json()["id"]
            wait_state(c, done_id, ("done",))
            before = c.get(f"/v1/jobs/{done_id}/result").content
            run_id = c.post("/v1/jobs", json=long_scene()).json()["id"]
            wait_state(c, run_id, ("running",))
            time.sleep(0.5)
            kids = descendants(a.proc.pid)
            assert kids
    finally:
        a.stop(signal.SIGKILL)  # a crash: nothing gets to clean up

    def alive(pid):
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] != "Z"
        except OSError:
            return False

    assert _poll(lambda: not any(alive(p) for p in kids), 5.0), "orphaned workers"

    b = LiveServer(data, workers=1, log_path=tmp_path / "b.log").start()
    try:
        with b.client() as c:
            rec = c.get(f"/v1/jobs/{done_id}").json()
            assert rec["state"] == "done"
            assert c.get(f"/v1/jobs/{done_id}/result").content == before
            rec = c.get(f"/v1/jobs/{run_id}").json()
            assert rec["state"] == "interrupted"
            assert "stopped while this job was running" in rec["message"]
            assert c.get(f"/v1/jobs/{run_id}/result").status_code == 409
    finally:
        assert b.stop(signal.SIGTERM) in (0, -signal.SIGTERM)  # uvicorn re-raises the signal
