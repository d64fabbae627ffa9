"""Property-based: whatever JSON a client sends to /v1/simulate, the answer is never a 5xx.

Two generators: arbitrary JSON-ish bodies (with NaN, infinities, huge integers, wrong
types), and valid preview scenes with one random mutation (a field replaced by a random
value or an extreme number, a key dropped, a list emptied). In-process (TestClient) against
the real worker pool. A 422 must have FastAPI's shape; a 200 must be a result; the
catch-all handler never runs.

A scene that passes validation but makes the solver raise is answered 422 with type
``solver_error`` (not a 500: the client sent it) and logged. Those are solver bugs: they are
collected, and :func:`test_no_solver_errors` reports them (as an expected failure while the
known ones are open; see docs/service.md).
"""

from __future__ import annotations

import copy
import json
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

N = int(os.environ.get("MORPH_FUZZ_EXAMPLES", "30"))
SETTINGS = settings(max_examples=N, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

PLY = {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}}
BASES = [
    {"surface": {"kind": "ribbon", "length": 4, "width": 2},
     "plies": [PLY, {**PLY, "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": 0.01}],
     "mesh": {"preset": "preview"}},
    {"units": "mm", "surface": {"kind": "freeform", "boundary": [[0, 0], [6, 0], [6, 3], [0, 4]],
                                "holes": [[[2, 1], [3, 1], [3, 2]]]},
     "plies": [PLY, {**PLY, "shrinkage": {"transverse": 0.02, "fiber": 0.001},
                     "fibers": {"kind": "pixels", "angles": [[0, 90], [45, -45]]}}],
     "mesh": {"preset": "preview", "pattern": "regular"}},
    {"surface": {"kind": "plate", "length": 4, "width": 4},
     "plies": [{"thickness": 0.05, "material": {"E1": 100, "E2": 10, "G12": 5, "nu12": 0.3,
                                                 "density": 1500},
                "fibers": {"kind": "regions", "cutters": [[[0, -3], [0, 3]]],
                           "regions": [{"point": [1, 0], "angle": 30}], "default_angle": 0}},
               {"thickness": 0.05, "material": "isotropic_resin", "fibers": {"kind": "isotropic"},
                "shrinkage": 0.02}],
     "mesh": {"preset": "preview", "seed": 3}, "solver": {"tolerance": 1e-6,
                                                           "max_iterations": 50}},
]

KEYS = ["version", "units", "surface", "kind", "length", "width", "boundary", "holes", "plies",
        "thickness", "material", "fibers", "angle", "angles", "cutters", "regions", "point",
        "default_angle", "shrinkage", "transverse", "fiber", "mesh", "preset", "size",
        "pattern", "seed", "solver", "tolerance", "max_iterations", "effects", "E1"]
EXTREME = [0, -0.0, -1, 1, 1e-300, 5e-324, 1e300, 1.7e308, float("nan"), float("inf"),
           float("-inf"), 2**63, -(2**70), 0.999999, -0.999999, 89.99999, 1e-9, 3, True, None,
           "", "preview", "plate", "carbon_epoxy", [], {}, [0, 0], [[0, 0], [1, 0], [0, 1]]]

leaves = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.sampled_from(EXTREME),
)
json_values = st.recursive(
    leaves,
    lambda ch: st.lists(ch, max_size=4)
    | st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=5), ch, max_size=5),
    max_leaves=25,
)


def paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from paths(v, (*prefix, i))


def get(obj, path):
    for k in path:
        obj = obj[k]
    return obj


@st.composite
def mutated_scenes(draw):
    scene = copy.deepcopy(draw(st.sampled_from(BASES)))
    path = draw(st.sampled_from(list(paths(scene))[1:]))
    parent, key = get(scene, path[:-1]), path[-1]
    op = draw(st.sampled_from(["value", "extreme", "extreme", "delete", "empty", "wrap"]))
    if op == "value":
        parent[key] = draw(json_values)
    elif op == "extreme":
        parent[key] = draw(st.sampled_from(EXTREME))
    elif op == "delete":
        del parent[key]
    elif op == "empty":
        parent[key] = [] if isinstance(parent[key], list) else {}
    else:
        parent[key] = [parent[key]]
    return scene


@pytest.fixture(scope="module")
def fuzz_client(tmp_path_factory):
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    # a low synchronous size limit keeps every solve a preview-sized one
    s = Settings.from_env(environ={}, data_dir=tmp_path_factory.mktemp("fuzz") / "data",
                          workers=2, sync_max_vertices=600, sync_timeout_s=30.0)
    with TestClient(create_app(s), raise_server_exceptions=False) as c:
        yield c
        assert c.app.state.stats["internal_errors"] == 0


SOLVER_ERRORS: list = []


def check(client, body: bytes):
    r = client.post("/v1/simulate", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code < 500, (r.status_code, r.text, body[:2000])
    assert r.status_code in (200, 400, 413, 422), (r.status_code, r.text)
    data = r.json()
    if r.status_code == 200:
        assert data["status"] in ("converged", "max_iterations", "stalled")
        assert len(data["mesh"]["vertices"]) == len(data["fields"]["k1"])
    elif r.status_code in (413, 422) and isinstance(data["detail"], list):
        for d in data["detail"]:
            assert d["loc"][0] == "body" and isinstance(d["msg"], str) and d["msg"]
            if d["type"] in ("solver_error", "value_error.scene_check"):
                SOLVER_ERRORS.append((d["msg"], body[:500].decode(errors="replace")))
    else:
        assert isinstance(data["detail"], str)
    return r


@SETTINGS
@given(body=json_values)
def test_random_json_never_5xx(fuzz_client, body):
    check(fuzz_client, json.dumps(body, allow_nan=True).encode())


@SETTINGS
@given(scene=mutated_scenes())
def test_mutated_scene_never_5xx(fuzz_client, scene):
    check(fuzz_client, json.dumps(scene, allow_nan=True).encode())


def test_bases_solve(fuzz_client):
    for b in BASES:
        r = check(fuzz_client, json.dumps(b).encode())
        assert r.status_code == 200, r.text


def test_no_solver_errors(fuzz_client):
    """Runs after the generators (file order): no scene they sent made the solver raise
    (a 422 of type solver_error / value_error.scene_check is a solver bug, not an answer)."""
    assert fuzz_client.app.state.stats["internal_errors"] == 0
    kinds = sorted({m for m, _ in SOLVER_ERRORS})
    assert not SOLVER_ERRORS, (f"{len(SOLVER_ERRORS)} scene(s) made the solver raise: {kinds}; "
                               f"first: {SOLVER_ERRORS[0][1] if SOLVER_ERRORS else ''}")
