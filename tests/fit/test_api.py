"""Fits over HTTP: ``POST /v1/fits`` as a job to completion, the schema route, the refusals,
and the Hops function ``/hops/fit`` through the Hops client emulator."""

from __future__ import annotations

import time
import urllib.parse

import numpy as np
import pytest
import rhino3dm
from fastapi.testclient import TestClient

import solver
from gh_client.inputs import build_scene
from server.app import create_app
from server.config import Settings
from solver.fit.examples import design_problem
from tests.api.hops_emulator import Hops, HttpResponse


def _settings(tmp_path, **kw) -> Settings:
    return Settings.from_env(environ={}, data_dir=tmp_path / "data", workers=1, **kw)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(_settings(tmp_path_factory.mktemp("fits")))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def _wait(c, job_id, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = c.get(f"/v1/jobs/{job_id}").json()
        if rec["state"] not in ("queued", "running"):
            return rec
        time.sleep(0.1)
    raise AssertionError(rec)


def _small_problem(**options):
    problem, truth = design_problem(2, seed=3, mesh={"size": 1.5}, options=options)
    return problem, truth


def test_schema_route(client):
    schema = client.get("/v1/schema/fit").json()
    assert set(schema["properties"]) == {"version", "scenes", "targets", "vary", "options"}
    assert "/v1/fits" in client.get("/openapi.json").json()["paths"]


def test_fit_job_to_completion(client):
    problem, _ = _small_problem()
    r = client.post("/v1/fits", json=problem)
    assert r.status_code == 202, r.text
    rec = r.json()
    assert rec["kind"] == "fit" and r.headers["Location"] == rec["status_url"]
    with client.stream("GET", f"/v1/jobs/{rec['id']}/events") as ev:
        text = "".join(ev.iter_text())
    assert "event: progress" in text and '"objective"' in text
    done = _wait(client, rec["id"])
    assert done["state"] == "done", done
    assert done["result"]["status"] == "converged"
    res = client.get(f"/v1/jobs/{rec['id']}/result")
    assert res.status_code == 200
    fit = res.json()
    assert fit["status"] == "converged" and fit["shape_error"] < 0.005
    assert fit["values"]["/plies/1/fibers/angles"] == done["result"]["values"][
        "/plies/1/fibers/angles"]
    assert fit["results"][0]["mesh"]["vertices"] and fit["scenes"][0]["plies"]
    part = client.get(f"/v1/jobs/{rec['id']}/result?fields=status,shape_error").json()
    assert part == {"status": fit["status"], "shape_error": fit["shape_error"]}
    bad = client.get(f"/v1/jobs/{rec['id']}/result?format=obj")
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "format"]
    # the fitted scene, simulated headless, makes the same shape as in the result (up to
    # where the free panel sits in space)
    from solver.fit.surface import kabsch

    again = solver.simulate(fit["scenes"][0]).mesh.vertices
    there = np.asarray(fit["results"][0]["mesh"]["vertices"])
    R, t = kabsch(source=again, target=there)
    assert np.max(np.abs(again @ R.T + t - there)) < 1e-5


def test_cancel_a_fit(client):
    problem, _ = design_problem(4, seed=0)
    rec = client.post("/v1/fits", json=problem).json()
    deadline = time.monotonic() + 60
    while client.get(f"/v1/jobs/{rec['id']}").json()["state"] != "running":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    out = client.delete(f"/v1/jobs/{rec['id']}").json()
    assert out["state"] == "cancelled"
    assert client.get(f"/v1/jobs/{rec['id']}/result").status_code == 409


@pytest.mark.parametrize("change, status, loc", [
    (lambda p: p["vary"].__setitem__(0, {"path": "/plies/1/fibers/nope"}), 422,
     ["body", "vary", 0, "path"]),
    (lambda p: p["vary"].__setitem__(0, {"path": "/mesh/size"}), 422,
     ["body", "vary", 0, "path"]),
    (lambda p: p["vary"][0].update(lower=10, upper=0), 422, ["body", "vary", 0, "upper"]),
    (lambda p: p["scenes"][0]["plies"][0].update(thickness=-1), 422,
     ["body", "scenes", 0, "plies", 0, "thickness"]),
    (lambda p: p["scenes"][0].update(mesh={"size": 0.001}), 413,
     ["body", "scenes", 0, "mesh"]),
    (lambda p: p.update(options={"max_forward_solves": 100000}), 422,
     ["body", "options", "max_forward_solves"]),
])
def test_refusals(tmp_path, change, status, loc):
    problem, _ = _small_problem()
    change(problem)
    with TestClient(create_app(_settings(tmp_path, max_vertices=20_000)),
                    raise_server_exceptions=False) as c:
        r = c.post("/v1/fits", json=problem)
    assert r.status_code == status, r.text
    assert r.json()["detail"][0]["loc"] == loc, r.json()


def test_garbage_bodies(client):
    for body in (b"", b"not json", b"[1]"):
        r = client.post("/v1/fits", content=body)
        assert r.status_code in (400, 422), r.text


# -- Hops ---------------------------------------------------------------------------------------


def _transport(c):
    def transport(method, url, headers, body, timeout):
        u = urllib.parse.urlsplit(url)
        r = c.request(method, u.path + (f"?{u.query}" if u.query else ""), headers=headers,
                      content=body)
        return HttpResponse(r.status_code, {k.lower(): v for k, v in r.headers.items()},
                            r.content)
    return transport


def _rect(w, h):
    pts = [rhino3dm.Point3d(x, y, 0) for x, y in ((-w / 2, -h / 2), (w / 2, -h / 2),
                                                 (w / 2, h / 2), (-w / 2, h / 2), (-w / 2, -h / 2))]
    return rhino3dm.PolylineCurve(pts)


def test_hops_fit_through_the_emulator(client):
    outline = [(-5, -5), (5, -5), (5, 5), (-5, 5)]
    truth = [[20.0, 70.0], [-30.0, 40.0]]
    scene = build_scene(outline=[list(p) for p in outline],
                        angles={"{0}": [0.0], "{1;0}": truth[0], "{1;1}": truth[1]},
                        thickness=[0.1], shrinkage=[0.0, 0.01], preset="2", units="cm")
    target = solver.simulate(scene).mesh.vertices
    emu = Hops(units="Centimeters", transport=_transport(client))
    assert ("fit", "http://testserver/hops/fit") in emu.available_functions(
        "http://testserver/hops")
    comp = emu.component("http://testserver/hops/fit")
    sol = comp.solve({"Outline": _rect(10, 10),
                      "Target": [rhino3dm.Point(rhino3dm.Point3d(*p)) for p in target],
                      "Thickness": [0.1], "Shrinkage": [0.0, 0.01], "Rows": 2, "Columns": 2,
                      "Preset": "2"})
    assert sol.errors == [], sol.messages
    angles = sol.tree("Angles")
    assert sorted(angles) == [(0,), (1, 0), (1, 1)]
    assert angles[(0,)] == [0.0] and len(angles[(1, 0)]) == 2
    (err,) = sol.values("Shape error")
    assert err < 0.005
    (status,) = sol.values("Status")
    assert status.startswith("converged")
    (mesh,) = sol.values("Mesh")
    assert isinstance(mesh, rhino3dm.Mesh) and len(mesh.Vertices) == len(target)


def test_hops_fit_refuses_what_will_not_finish(client):
    emu = Hops(units="Centimeters", transport=_transport(client))
    comp = emu.component("http://testserver/hops/fit")
    sol = comp.solve({"Outline": _rect(10, 10),
                      "Target": [rhino3dm.Point(rhino3dm.Point3d(0, 0, 0)),
                                 rhino3dm.Point(rhino3dm.Point3d(1, 0, 0)),
                                 rhino3dm.Point(rhino3dm.Point3d(0, 1, 0))],
                      "Thickness": [0.1], "Shrinkage": [0.0, 0.01], "Preset": "0.15"})
    assert sol.errors and "/v1/fits" in sol.errors[0], sol.messages
    assert sol.values("Angles") == [] and sol.values("Status")[0].startswith("error: ")
