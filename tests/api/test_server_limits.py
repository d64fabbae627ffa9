"""The size limits count what costs: oversized scenes get 413 at once, before any check;
a worker that runs out of memory fails its own solve with an "out of memory" message and
the server stays healthy."""

from __future__ import annotations

import json
import time

import pytest

from .conftest import LiveServer, long_scene, tiny


def _plies(n):
    return [{"thickness": 0.001, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": 90 * (i % 2)},
             "shrinkage": 0.01 * (i % 2)} for i in range(n)]


def _post(client, body: bytes, route="/v1/simulate"):
    t = time.perf_counter()
    r = client.post(route, content=body, headers={"Content-Type": "application/json"})
    return r, time.perf_counter() - t


def _outline(n):
    """A circle of n points (coordinates rounded, so that 1e6 of them fit the 16 MiB body
    limit: about 13 MB)."""
    import math

    return [[round(5 * math.cos(2 * math.pi * k / n), 2), round(5 * math.sin(2 * math.pi * k / n), 2)]
            for k in range(n)]


def _holes(n):
    k = int(n ** 0.5)
    s, a = 10.0 / k, 10.0 / k * 0.05
    return [[[-5 + (i + .5) * s - a, -5 + (j + .5) * s - a], [-5 + (i + .5) * s + a, -5 + (j + .5) * s - a],
             [-5 + (i + .5) * s + a, -5 + (j + .5) * s + a], [-5 + (i + .5) * s - a, -5 + (j + .5) * s + a]]
            for i in range(k) for j in range(k)]


SQUARE = [[-5, -5], [5, -5], [5, 5], [-5, 5]]


@pytest.mark.parametrize("name, mutate, loc, setting", [
    ("1e6-point outline",
     lambda s: s.update(surface={"kind": "freeform", "boundary": _outline(1_000_000)}),
     ["body", "surface", "boundary"], "MORPH_MAX_POINTS"),
    ("10,000 holes",
     lambda s: s.update(surface={"kind": "freeform", "boundary": SQUARE, "holes": _holes(10_000)}),
     ["body", "surface", "holes"], "MORPH_MAX_HOLES"),
    ("8,000 plies", lambda s: s.update(plies=_plies(8000)), ["body", "plies"], "MORPH_MAX_PLIES"),
    ("1000 x 1000 pixels",
     lambda s: s["plies"][0].update(fibers={"kind": "pixels", "angles": [[0, 90] * 500] * 1000}),
     ["body", "plies", 0, "fibers", "angles"], "MORPH_MAX_PIXELS"),
    ("300 cutters",
     lambda s: s["plies"][0].update(fibers={"kind": "regions", "cutters": [
         [[-3, -1 + k / 150], [3, -1 + k / 150]] for k in range(300)]}),
     ["body", "plies", 0, "fibers", "cutters"], "MORPH_MAX_CUTTERS"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_oversized_scenes_are_refused_at_once(app_client, name, mutate, loc, setting):
    s = tiny()
    mutate(s)
    body = json.dumps(s).encode()
    for route in ("/v1/simulate", "/v1/jobs"):
        r, dt = _post(app_client, body, route)
        assert r.status_code == 413, r.text[:500]
        d = r.json()["detail"][0]
        assert d["loc"] == loc and d["type"] == "value_error.too_large"
        assert setting in d["msg"] and d["msg"].endswith(".")
        assert d["ctx"]["count"] > d["ctx"]["limit"] and d["ctx"]["setting"] == setting
        # JSON parsing of the body is most of it (a 14 MB outline: about a second)
        assert dt < 3.0, (name, dt)
    assert app_client.get("/healthz").json()["internal_errors"] == 0


def test_limits_are_settings(tmp_path):
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    settings = Settings.from_env(environ={"MORPH_MAX_PLIES": "2", "MORPH_MAX_POINTS": "8"},
                                 data_dir=tmp_path / "d", workers=1)
    assert settings.limits.plies == 2 and settings.limits.points == 8
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        s = tiny()
        s["plies"] = _plies(3)
        r = c.post("/v1/simulate", json=s)
        assert r.status_code == 413 and "3 plies" in r.json()["detail"][0]["msg"]
        s["plies"] = tiny()["plies"]
        s["surface"] = {"kind": "freeform", "boundary": _outline(9)[:8] + [[0, 0]]}
        r = c.post("/v1/simulate", json=s)
        assert r.status_code == 413 and r.json()["detail"][0]["loc"] == ["body", "surface",
                                                                          "boundary"]
        s["surface"] = {"kind": "freeform", "boundary": _outline(8)}
        assert c.post("/v1/simulate", json=s).status_code == 200


def test_string_numbers_are_422(app_client):
    s = tiny()
    s["plies"][0]["thickness"] = "0.1"
    r = app_client.post("/v1/simulate", json=s)
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "plies", 0, "thickness"] and "number" in d["msg"]


@pytest.fixture(scope="module")
def tight(tmp_path_factory):
    """A live server whose workers may map only what they have at start plus the minimum
    headroom (server.worker.MEMORY_HEADROOM_MB), with a synchronous limit high enough for
    a scene that needs more."""
    base = tmp_path_factory.mktemp("tight")
    env = {"MORPH_WORKER_MAX_MEMORY_MB": "1", "MORPH_SYNC_MAX_VERTICES": "50000"}
    server = LiveServer(base / "data", workers=1, env=env, log_path=base / "server.log").start()
    yield server
    server.stop()


def test_worker_out_of_memory_fails_alone(tight):
    big = long_scene(0.1)  # about 13,000 vertices: about 1 GB for the solve
    with tight.client() as c:
        r = c.post("/v1/simulate", json=big)
        assert r.status_code == 413, r.text[:500]
        d = r.json()["detail"][0]
        assert d["type"] == "value_error.out_of_memory" and d["loc"] == ["body", "mesh"]
        assert "out of memory" in d["msg"] and "MORPH_WORKER_MAX_MEMORY_MB" in d["msg"]
        job = c.post("/v1/jobs", json=big).json()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            rec = c.get(job["status_url"]).json()
            if rec["state"] not in ("queued", "running"):
                break
            time.sleep(0.2)
        assert rec["state"] == "failed" and "out of memory" in rec["message"], rec
        # the server and the next (small) solve are fine
        h = c.get("/healthz").json()
        assert h["status"] == "ok" and h["internal_errors"] == 0 and h["solver_errors"] == 0
        r = c.post("/v1/simulate", json=tiny())
        assert r.status_code == 200 and r.json()["status"] == "converged"
