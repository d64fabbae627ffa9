"""The service's warm-start cache (server.warm_cache): a re-solve of a recent mesh starts
from its equilibrium, through /v1/simulate, /v1/jobs and Hops alike."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.warm_cache import WarmCache

from .conftest import tiny
from .test_hops import ok, rect, request


def _client(tmp_path, **kw) -> TestClient:
    s = Settings.from_env(environ={}, data_dir=tmp_path / "data", workers=1, **kw)
    return TestClient(create_app(s), raise_server_exceptions=False)


def _at(angle: float) -> dict:
    s = tiny()
    s["plies"][1]["fibers"]["angle"] = angle
    return s


def _stats(c) -> dict:
    return c.get("/healthz").json()["warm_starts"]


def test_sync_and_job_solves_start_warm(tmp_path):
    with _client(tmp_path) as c:
        first = c.post("/v1/simulate", json=_at(90)).json()
        assert first["diagnostics"]["start"] == "linear"
        second = c.post("/v1/simulate", json=_at(85)).json()
        assert second["diagnostics"]["start"] == "warm"
        assert second["diagnostics"]["warm_start"]["branch"] == "continued"
        job = c.post("/v1/jobs", json=_at(80)).json()
        for _ in range(600):
            rec = c.get(f"/v1/jobs/{job['id']}").json()
            if rec["state"] in ("done", "failed"):
                break
            time.sleep(0.05)
        assert rec["state"] == "done"
        res = c.get(f"/v1/jobs/{job['id']}/result").json()
        assert res["diagnostics"]["start"] == "warm"
        st = _stats(c)
        assert st["hits"] == 2 and st["misses"] == 1 and st["entries"] == 1


def test_other_mesh_is_a_miss_and_its_own_entry(tmp_path):
    with _client(tmp_path) as c:
        c.post("/v1/simulate", json=_at(90))
        other = _at(90)
        other["surface"]["length"] = 5
        res = c.post("/v1/simulate", json=other).json()
        assert res["diagnostics"]["start"] == "linear"
        assert _stats(c)["entries"] == 2


def test_warm_starts_off(tmp_path):
    with _client(tmp_path, warm_starts=0) as c:
        c.post("/v1/simulate", json=_at(90))
        res = c.post("/v1/simulate", json=_at(85)).json()
        assert res["diagnostics"]["start"] == "linear"
        assert _stats(c) == {"entries": 0, "hits": 0, "misses": 0, "bytes": 0}


def test_hops_slider_ticks_start_warm(tmp_path):
    with _client(tmp_path) as c:
        for a in (90, 85, 80):
            ok(c, request(rect(4, 2), angles={"{0}": [0], "{1}": [a]}), path="/hops/morph")
        st = _stats(c)
        assert st["misses"] == 1 and st["hits"] == 2


def test_cache_is_least_recently_used_and_bounded():
    import numpy as np

    import solver

    def ws(n):
        return solver.WarmStart.of(rest=np.zeros((n, 2)), faces=np.zeros((1, 3), int),
                                   x=np.zeros((n, 3)), summary={}, guess=np.zeros((n, 3)))

    cache = WarmCache(2, max_bytes=10_000)
    cache.put("a", ws(10))
    cache.put("b", ws(10))
    assert cache.get("a") is not None  # a is now the most recent
    cache.put("c", ws(10))
    assert cache.get("b") is None and cache.get("a") is not None
    cache.put("big", ws(1000))  # larger than the whole budget: not kept
    assert cache.get("big") is None
    assert cache.stats()["entries"] == 2


@pytest.mark.parametrize("value", ["-1", "x"])
def test_bad_setting(value):
    with pytest.raises(ValueError, match="warm_starts|MORPH_WARM_STARTS"):
        Settings.from_env(environ={"MORPH_WARM_STARTS": value})
