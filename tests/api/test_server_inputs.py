"""Bad input gets 400 / 413 / 422 with the field's path and a sentence, never a 500.

Every case runs against the in-process app and against the live server; after all of them
the catch-all handler's counter (shown by /healthz) must still be 0.
"""

from __future__ import annotations

import json

import pytest

from .conftest import tiny


def _body(mutate=None) -> bytes:
    s = tiny()
    if mutate is not None:
        mutate(s)
    return json.dumps(s).encode()


def _set(path, value):
    def f(s):
        o = s
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value
    return f


FREEFORM = {"kind": "freeform"}

# (id, body bytes, status, loc the first error must start with, word the message must name)
CASES = [
    ("negative thickness", _body(_set(["plies", 0, "thickness"], -0.1)), 422,
     ["body", "plies", 0, "thickness"], "greater than 0"),
    ("zero thickness", _body(_set(["plies", 1, "thickness"], 0)), 422,
     ["body", "plies", 1, "thickness"], "greater than 0"),
    ("non-numeric thickness", _body(_set(["plies", 0, "thickness"], "thick")), 422,
     ["body", "plies", 0, "thickness"], "number"),
    ("thickness as list", _body(_set(["plies", 0, "thickness"], [0.1])), 422,
     ["body", "plies", 0, "thickness"], "number"),
    ("no plies", _body(_set(["plies"], [])), 422, ["body", "plies"], "at least 1 ply"),
    ("plies missing", _body(lambda s: s.pop("plies")), 422, ["body", "plies"], "required"),
    ("ragged pixel matrix",
     _body(_set(["plies", 0, "fibers"], {"kind": "pixels", "angles": [[0, 90, 0], [0, 90]]})),
     422, ["body", "plies", 0, "fibers", "angles", 1], "same number of columns"),
    ("unknown material preset", _body(_set(["plies", 1, "material"], "unobtainium")), 422,
     ["body", "plies", 1, "material"], "not a material preset"),
    ("outline of two points",
     _body(_set(["surface"], {**FREEFORM, "boundary": [[0, 0], [1, 1]]})), 422,
     ["body", "surface", "boundary"], "at least 3"),
    ("outline of two distinct points",
     _body(_set(["surface"], {**FREEFORM, "boundary": [[0, 0], [1, 1], [0, 0]]})), 422,
     ["body", "surface", "boundary"], "3 distinct points"),
    ("bow-tie outline",
     _body(_set(["surface"], {**FREEFORM, "boundary": [[0, 0], [2, 2], [2, 0], [0, 2]]})), 422,
     ["body", "surface", "boundary"], "crosses itself"),
    ("shrinkage of 100 %", _body(_set(["plies", 1, "shrinkage"], 1.0)), 422,
     ["body", "plies", 1, "shrinkage"], "100 %"),
    ("shrinkage over 100 %", _body(_set(["plies", 1, "shrinkage"], {"transverse": 1.5})), 422,
     ["body", "plies", 1, "shrinkage", "transverse"], "100 %"),
    ("NaN thickness", _body().replace(b'"thickness": 0.1', b'"thickness": NaN', 1), 422,
     ["body", "plies", 0, "thickness"], "finite"),
    ("Infinity angle", _body().replace(b'"angle": 90', b'"angle": Infinity', 1), 422,
     ["body", "plies", 1, "fibers", "angle"], "finite"),
    ("-Infinity length", _body().replace(b'"length": 4', b'"length": -Infinity', 1), 422,
     ["body", "surface", "length"], "finite"),
    ("NaN in effects", _body(_set(["effects"], {"thermal": {"delta_T": -20}})).replace(
        b"-20", b"NaN"), 422, ["body", "effects", "thermal", "delta_T"], "finite"),
    ("huge number is infinite", _body().replace(b'"length": 4', b'"length": 1e999', 1), 422,
     ["body", "surface", "length"], "finite"),
    ("unknown field", _body(_set(["plies", 0, "thicknes"], 0.1)), 422,
     ["body", "plies", 0, "thicknes"], "spelling"),
    ("unknown surface kind", _body(_set(["surface", "kind"], "sphere")), 422,
     ["body", "surface"], "kind"),
    ("label point outside",
     _body(_set(["plies", 0, "fibers"], {"kind": "regions", "cutters": [[[0, -5], [0, 5]]],
                                         "regions": [{"point": [50, 0], "angle": 30}]})),
     422, ["body", "plies", 0, "fibers", "regions", 0, "point"], "outside"),
    ("scene is a list", b"[1, 2, 3]", 422, ["body"], "object"),
    ("scene is a string", b'"plate"', 422, ["body"], "object"),
    ("nested too deeply", _body(_set(["effects"], {"x": json.loads("[" * 200 + "]" * 200)})), 422,
     ["body"], "nested"),
    ("not JSON", b"{surface: plate}", 400, None, "JSON"),
    ("truncated JSON", _body()[:-5], 400, None, "JSON"),
    ("empty body", b"", 400, None, "empty"),
    ("not UTF-8", b'{"surface": "\xff\xfe"}', 400, None, "JSON"),
    ("integer too long", b'{"version": ' + b"9" * 5000 + b"}", 400, None, "JSON"),
    ("deep array", b"[" * 100000 + b"]" * 100000, 400, None, "nested"),
    ("mesh too large for sync", _body(_set(["mesh"], {"size": 0.01})), 413, ["body", "mesh"],
     "/v1/jobs"),
    ("mesh size underflows", _body(_set(["mesh"], {"size": 1e-300})), 413, ["body", "mesh"],
     "vertices"),
    # (plies at least 1e-6 of the panel's diagonal: thinner is a 422 at the thickness)
    ("panel overflows", _body(lambda s: (_set(["surface", "length"], 1e300)(s),
                                         [p.update(thickness=1e295) for p in s["plies"]])),
     413, ["body", "mesh"], "vertices"),
    ("panel overflows, plies thin for it", _body(_set(["surface", "length"], 1e300)), 422,
     ["body", "plies", 0, "thickness"], "diagonal"),
    ("thickness as text", _body(_set(["plies", 0, "thickness"], "0.1")), 422,
     ["body", "plies", 0, "thickness"], "number"),
    ("8,000 plies", _body(lambda s: s.update(plies=s["plies"] * 4000)), 413, ["body", "plies"],
     "MORPH_MAX_PLIES"),
]
IDS = [c[0] for c in CASES]


def _check(r, status, loc, word):
    assert r.status_code == status, r.text
    body = r.json()
    assert "detail" in body
    if loc is None:
        assert isinstance(body["detail"], str) and word.lower() in body["detail"].lower()
        return
    detail = body["detail"]
    assert isinstance(detail, list) and detail, body
    for d in detail:
        assert set(d) >= {"loc", "msg", "type"}
        assert d["loc"][0] == "body"
        assert isinstance(d["msg"], str) and d["msg"].endswith(".") and len(d["msg"]) > 10
    first = detail[0]
    assert first["loc"][: len(loc)] == loc, detail
    assert word.lower() in " ".join(d["msg"] for d in detail).lower(), detail


@pytest.mark.parametrize(("name", "body", "status", "loc", "word"), CASES, ids=IDS)
def test_bad_input_inprocess(app_client, name, body, status, loc, word):
    r = app_client.post("/v1/simulate", content=body,
                        headers={"Content-Type": "application/json"})
    _check(r, status, loc, word)
    assert app_client.app.state.stats["internal_errors"] == 0


@pytest.mark.parametrize(("name", "body", "status", "loc", "word"), CASES, ids=IDS)
def test_bad_input_live(live_client, name, body, status, loc, word):
    r = live_client.post("/v1/simulate", content=body,
                         headers={"Content-Type": "application/json"})
    _check(r, status, loc, word)
    assert live_client.get("/healthz").json()["internal_errors"] == 0


@pytest.mark.parametrize("name", ["negative thickness", "bow-tie outline", "NaN thickness",
                                  "not JSON", "ragged pixel matrix"])
def test_bad_input_jobs_live(live_client, name):
    _, body, status, loc, word = CASES[IDS.index(name)]
    r = live_client.post("/v1/jobs", content=body, headers={"Content-Type": "application/json"})
    _check(r, status, loc, word)


def test_jobs_size_limit(live_client):
    """/v1/jobs takes scenes over the synchronous limit but not over the absolute one."""
    s = tiny()
    s["surface"] = {"kind": "plate", "length": 100, "width": 100}
    s["mesh"] = {"size": 0.1}
    r = live_client.post("/v1/jobs", json=s)
    assert r.status_code == 413
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "mesh"] and "200,000" in d["msg"]


def test_bad_query_and_path(live_client):
    r = live_client.post("/v1/simulate?format=stl", json=tiny())
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["query", "format"]
    for path in ("/v1/jobs/nope", "/v1/jobs/" + "0" * 32, "/v1/jobs/../../etc/passwd",
                 "/v1/jobs/" + "0" * 32 + "/result", "/v1/jobs/" + "f" * 32 + "/events"):
        assert live_client.get(path).status_code == 404, path
    assert live_client.delete("/v1/jobs/" + "0" * 32).status_code == 404
    assert live_client.get("/v1/nothing").status_code == 404
    assert live_client.put("/v1/simulate", json=tiny()).status_code == 405


def test_body_too_large(tmp_path):
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    app = create_app(Settings.from_env(environ={}, data_dir=tmp_path / "d", workers=1,
                                       max_body_bytes=1000))
    with TestClient(app, raise_server_exceptions=False) as c:
        big = json.dumps({**tiny(), "effects": {"pad": "x" * 2000}})
        r = c.post("/v1/simulate", content=big, headers={"Content-Type": "application/json"})
        assert r.status_code == 413 and "1,000 bytes" in r.json()["detail"]

        def chunks():  # no Content-Length: counted while reading
            for _ in range(5):
                yield b" " * 400

        r = c.post("/v1/jobs", content=chunks(), headers={"Content-Type": "application/json"})
        assert r.status_code == 413
        assert c.post("/v1/simulate", json=tiny()).status_code == 200
        assert app.state.stats["internal_errors"] == 0


def test_catch_all_not_hit(app_client, live_client):
    """Run after the bad-input cases (file order): the generic 500 handler never ran."""
    assert app_client.app.state.stats["internal_errors"] == 0
    h = live_client.get("/healthz").json()
    assert h["internal_errors"] == 0 and h["solver_errors"] == 0


def test_catch_all_handler(tmp_path, caplog):
    """A bug in a route gives a generic 500 that names the request id, and is logged."""
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    app = create_app(Settings.from_env(environ={}, data_dir=tmp_path / "d", workers=1))

    @app.get("/boom")
    async def boom():
        raise RuntimeError("secret internals")

    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/boom")
    assert r.status_code == 500
    msg = r.json()["detail"]
    assert "secret" not in msg and r.headers["x-request-id"] in msg
    assert app.state.stats["internal_errors"] == 1


@pytest.mark.parametrize("mutate", [
    _set(["plies", 0, "thickness"], 1e300),
    _set(["plies", 0, "material"], {"E1": 100, "E2": 10, "G12": 1.7e308, "nu12": 0.3,
                                     "density": 1500}),
], ids=["thickness 1e300", "G12 1.7e308"])
def test_absurd_magnitudes_are_422(app_client, mutate):
    """Finite but absurd numbers pass the schema and overflow in the solver's model builder
    (a solver bug, reported). The client still gets a 422, never a 500; once the solver
    rejects them itself, the 422 names the field."""
    r = app_client.post("/v1/simulate", content=_body(mutate),
                        headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"][0] == "body" and d["msg"].endswith(".")
    assert app_client.app.state.stats["internal_errors"] == 0
