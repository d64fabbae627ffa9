"""Sweeps over HTTP: ``GET /v1/schema/sweep``, ``POST /v1/sweeps``, polling, the Parquet
table, cancel (the in-process app, its 2-worker pool)."""

from __future__ import annotations

import io
import time

import pyarrow.parquet as pq

import solver.cases

from .conftest import tiny


def grid_spec(shrinkage=(0.005, 0.01), thickness=(0.1, 0.12)) -> dict:
    return {"version": 1, "scene": solver.cases.setup1(),
            "vary": [{"path": "/plies/1/shrinkage", "values": list(shrinkage)},
                     {"path": "/plies/0/thickness", "values": list(thickness)}]}


def wait_sweep(c, sid, states=("done", "cancelled", "failed"), timeout=30.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = c.get(f"/v1/sweeps/{sid}").json()
        if rec["state"] in states:
            return rec
        time.sleep(0.1)
    raise AssertionError(rec)


def test_schema_route(app_client):
    from solver.sweep import SweepSpec

    r = app_client.get("/v1/schema/sweep")
    assert r.status_code == 200
    assert r.json() == SweepSpec.model_json_schema()
    assert {"scene", "vary"} <= set(r.json()["required"])
    paths = app_client.get("/openapi.json").json()["paths"]
    for p in ("/v1/schema/sweep", "/v1/sweeps", "/v1/sweeps/{sweep_id}",
              "/v1/sweeps/{sweep_id}/results.parquet"):
        assert p in paths, p


def test_bad_spec_is_422_naming_the_field(app_client):
    spec = grid_spec()
    spec["vary"][0]["path"] = "/plies/5/shrinkage"
    r = app_client.post("/v1/sweeps", json=spec)
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "vary", 0, "path"] and "/plies has 2 items" in d["msg"]
    spec = grid_spec()
    spec["scene"]["plies"][0]["thickness"] = -1
    d = app_client.post("/v1/sweeps", json=spec).json()["detail"][0]
    assert d["loc"][:4] == ["body", "scene", "plies", 0], d
    assert app_client.post("/v1/sweeps", content=b"{nope").status_code == 400
    assert app_client.get("/v1/sweeps/" + "0" * 32).status_code == 404
    assert app_client.get("/v1/sweeps/not-an-id").status_code == 404


def test_grid_sweep_runs_to_a_table(app_client):
    r = app_client.post("/v1/sweeps", json=grid_spec())
    assert r.status_code == 202, r.text
    sid = r.json()["id"]
    assert r.headers["location"] == r.json()["status_url"] == f"/v1/sweeps/{sid}"
    rec = wait_sweep(app_client, sid)
    assert rec["state"] == "done", rec
    assert rec["progress"] == {"done": 4, "total": 4}
    assert rec["result"]["total"] == 4 and rec["result"]["state"] == "complete"
    assert rec["results_url"] == f"/v1/sweeps/{sid}/results.parquet"
    r = app_client.get(rec["results_url"])
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/vnd.apache.parquet"
    table = pq.read_table(io.BytesIO(r.content))
    assert table.num_rows == 4
    assert table.column("/plies/1/shrinkage").to_pylist() == [0.005, 0.005, 0.01, 0.01]
    assert table.column("/plies/0/thickness").to_pylist() == [0.1, 0.12, 0.1, 0.12]
    assert set(table.column("status").to_pylist()) <= {"converged", "max_iterations", "stalled"}


def test_cancel_a_running_sweep(app_client):
    spec = grid_spec(shrinkage=[0.001 * (i + 1) for i in range(40)],
                     thickness=[0.1, 0.11, 0.12, 0.13, 0.14])  # 200 designs, minutes
    r = app_client.post("/v1/sweeps", json=spec)
    assert r.status_code == 202, r.text
    sid = r.json()["id"]
    try:
        busy = app_client.post("/v1/sweeps", json=grid_spec())  # one at a time
        assert busy.status_code == 503 and int(busy.headers["retry-after"]) >= 1
        assert app_client.get(f"/v1/sweeps/{sid}/results.parquet").status_code == 409
        deadline = time.monotonic() + 20
        while app_client.get(f"/v1/sweeps/{sid}").json()["progress"]["done"] < 1:
            assert time.monotonic() < deadline, "no design finished"
            time.sleep(0.1)
        # the service keeps solving while a sweep runs (its process starts are not held up)
        t0 = time.monotonic()
        assert app_client.post("/v1/simulate", json=tiny()).status_code == 200
        assert time.monotonic() - t0 < 10
    finally:
        t0 = time.monotonic()
        r = app_client.delete(f"/v1/sweeps/{sid}")
    assert r.status_code == 200 and time.monotonic() - t0 < 10
    rec = r.json()
    assert rec["state"] == "cancelled", rec
    assert 1 <= rec["progress"]["done"] < 200 and rec["progress"]["total"] == 200
    table = pq.read_table(io.BytesIO(app_client.get(rec["results_url"]).content))
    assert table.num_rows == rec["progress"]["done"]
    assert app_client.delete(f"/v1/sweeps/{sid}").json()["state"] == "cancelled"
