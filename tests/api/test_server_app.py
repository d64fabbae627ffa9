"""The app in-process (TestClient): schema and docs, API key, CORS, limits (queue, time,
result lifetime), settings."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import ENV, Settings

from .conftest import long_scene, medium_scene, tiny


def make_client(tmp_path, **settings) -> TestClient:
    s = Settings.from_env(environ={}, data_dir=tmp_path / "data", **settings)
    return TestClient(create_app(s), raise_server_exceptions=False)


def wait_state(c, job_id, states, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = c.get(f"/v1/jobs/{job_id}").json()
        if rec["state"] in states:
            return rec
        time.sleep(0.05)
    raise AssertionError(rec)


def test_schema_and_docs(app_client):
    from solver.scene.schema import Scene

    r = app_client.get("/v1/schema/scene")
    assert r.status_code == 200 and r.json() == Scene.model_json_schema()
    spec = app_client.get("/openapi.json").json()
    for path in ("/v1/simulate", "/v1/jobs", "/v1/jobs/{job_id}", "/v1/jobs/{job_id}/events",
                 "/v1/jobs/{job_id}/result", "/healthz", "/v1/schema/scene"):
        assert path in spec["paths"], path
    body = spec["paths"]["/v1/simulate"]["post"]["requestBody"]
    assert body["content"]["application/json"]["schema"]["$ref"] == "#/components/schemas/Scene"
    assert {"Scene", "Result", "Ply"} <= set(spec["components"]["schemas"])
    docs = app_client.get("/docs")
    assert docs.status_code == 200 and "swagger" in docs.text.lower()


def test_healthz(app_client):
    h = app_client.get("/healthz").json()
    assert h["status"] == "ok" and h["workers"] == 2
    assert {"running", "queued", "version", "uptime_s"} <= set(h)


def test_api_key(tmp_path):
    with make_client(tmp_path, workers=1, api_key="s3cret") as c:
        assert c.get("/healthz").status_code == 200  # open
        assert c.get("/docs").status_code == 200
        r = c.post("/v1/simulate", json=tiny())
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        assert c.get("/v1/schema/scene").status_code == 401
        assert c.get("/v1/schema/scene", headers={"X-API-Key": "wrong"}).status_code == 401
        assert c.get("/v1/schema/scene",
                     headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert c.get("/v1/schema/scene", headers={"X-API-Key": "s3cret"}).status_code == 200
        r = c.post("/v1/simulate", json=tiny(), headers={"Authorization": "Bearer s3cret"})
        assert r.status_code == 200
        # 401 comes before any parsing of the body
        r = c.post("/v1/simulate", content=b"not json")
        assert r.status_code == 401


def test_cors_off_by_default(app_client):
    r = app_client.get("/healthz", headers={"Origin": "https://example.com"})
    assert "access-control-allow-origin" not in r.headers
    r = app_client.options("/v1/simulate", headers={
        "Origin": "https://example.com", "Access-Control-Request-Method": "POST"})
    assert "access-control-allow-origin" not in r.headers


def test_cors_on(tmp_path):
    with make_client(tmp_path, workers=1, cors_origins=("https://app.example",),
                     api_key="k") as c:
        r = c.options("/v1/simulate", headers={
            "Origin": "https://app.example", "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "X-API-Key, Content-Type"})
        assert r.status_code == 200
        assert r.headers["access-control-allow-origin"] == "https://app.example"
        r = c.get("/v1/schema/scene", headers={"Origin": "https://app.example", "X-API-Key": "k"})
        assert r.headers["access-control-allow-origin"] == "https://app.example"
        r = c.get("/healthz", headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in r.headers


def test_queue_full_503(tmp_path):
    with make_client(tmp_path, workers=1, max_queued=1) as c:
        a = c.post("/v1/jobs", json=long_scene()).json()["id"]
        b = c.post("/v1/jobs", json=long_scene()).json()["id"]
        try:
            assert c.get(f"/v1/jobs/{b}").json()["state"] == "queued"
            for path in ("/v1/jobs", "/v1/simulate"):
                r = c.post(path, json=tiny())
                assert r.status_code == 503, r.text
                assert int(r.headers["retry-after"]) >= 1
                assert "busy" in r.json()["detail"]
            assert c.get("/healthz").json()["queued"] == 1
        finally:
            assert c.delete(f"/v1/jobs/{b}").json()["state"] == "cancelled"
            assert c.delete(f"/v1/jobs/{a}").json()["state"] == "cancelled"
        assert c.post("/v1/simulate", json=tiny()).status_code == 200


def test_time_limits(tmp_path):
    with make_client(tmp_path, workers=1, sync_timeout_s=0.5, job_timeout_s=0.5) as c:
        t0 = time.monotonic()
        r = c.post("/v1/simulate", json=medium_scene())
        assert r.status_code == 413, r.text
        d = r.json()["detail"][0]
        assert d["type"] == "value_error.too_slow" and "/v1/jobs" in d["msg"]
        assert time.monotonic() - t0 < 5
        job = c.post("/v1/jobs", json=long_scene()).json()["id"]
        rec = wait_state(c, job, ("failed",), 10)
        assert "time limit of 0.5 s" in rec["message"]
        assert c.get(f"/v1/jobs/{job}/result").status_code == 409
        assert c.post("/v1/simulate", json=tiny()).status_code == 200  # the pool recovered


def test_results_expire(tmp_path):
    with make_client(tmp_path, workers=1, result_ttl_s=1.0) as c:
        job = c.post("/v1/jobs", json=tiny()).json()["id"]
        rec = wait_state(c, job, ("done",))
        assert rec["expires_at"] is not None
        result_file = tmp_path / "data" / "results" / f"{job}.json"
        assert result_file.exists()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and c.get(f"/v1/jobs/{job}").status_code == 200:
            time.sleep(0.2)
        assert c.get(f"/v1/jobs/{job}").status_code == 404
        assert c.get(f"/v1/jobs/{job}/result").status_code == 404
        assert not result_file.exists()


def test_result_not_ready_409(app_client):
    job = app_client.post("/v1/jobs", json=long_scene()).json()["id"]
    try:
        r = app_client.get(f"/v1/jobs/{job}/result")
        assert r.status_code == 409 and r.headers["retry-after"] == "1"
    finally:
        app_client.delete(f"/v1/jobs/{job}")


def test_settings_from_env_and_cli(tmp_path):
    env = {ENV["host"]: "0.0.0.0", ENV["port"]: "9001", ENV["workers"]: "3",
           ENV["data_dir"]: str(tmp_path), ENV["result_ttl_s"]: "60",
           ENV["cors_origins"]: "https://a.example, https://b.example", ENV["api_key"]: "k"}
    s = Settings.from_env(environ=env)
    assert (s.host, s.port, s.workers, s.result_ttl_s) == ("0.0.0.0", 9001, 3, 60.0)
    assert s.cors_origins == ("https://a.example", "https://b.example") and s.api_key == "k"
    assert Settings.from_env(environ=env, port=9002, workers=None).port == 9002
    d = Settings.from_env(environ={})
    assert (d.host, d.port, d.api_key, d.cors_origins) == ("127.0.0.1", 8000, None, ())
    with pytest.raises(ValueError, match="MORPH_PORT"):
        Settings.from_env(environ={ENV["port"]: "eighty"})
    with pytest.raises(ValueError):
        Settings.from_env(environ={ENV["workers"]: "0"})

    from server.__main__ import main

    assert main(["--workers", "0"]) == 2


def test_graceful_stop_interrupts_running_job(tmp_path):
    """Stopping the app (lifespan shutdown) with a running and a queued job: both are
    interrupted with a message, and a new app on the same directory says so."""
    with make_client(tmp_path, workers=1) as c:
        done = c.post("/v1/jobs", json=tiny()).json()["id"]
        wait_state(c, done, ("done",))
        run = c.post("/v1/jobs", json=long_scene()).json()["id"]
        queued = c.post("/v1/jobs", json=tiny()).json()["id"]
        wait_state(c, run, ("running",))
    with make_client(tmp_path, workers=1) as c:
        assert c.get(f"/v1/jobs/{done}").json()["state"] == "done"
        assert c.get(f"/v1/jobs/{done}/result").status_code == 200
        for job, words in ((run, "while this job was running"), (queued, "before this job started")):
            rec = c.get(f"/v1/jobs/{job}").json()
            assert rec["state"] == "interrupted" and words in rec["message"], rec


def test_cooperative_cancel(tmp_path):
    """With a long grace time, only the solver's own cancel check can end the solve: it
    lands at the next Newton iteration."""
    with make_client(tmp_path, workers=1, cancel_grace_s=60.0) as c:
        job = c.post("/v1/jobs", json=medium_scene(0.2)).json()["id"]
        deadline = time.monotonic() + 60
        while c.get(f"/v1/jobs/{job}").json()["progress"]["iteration"] < 1:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        t0 = time.monotonic()
        rec = c.delete(f"/v1/jobs/{job}").json()
        assert rec["state"] == "cancelled", rec
        assert time.monotonic() - t0 < 10  # one iteration, far less than the grace time
