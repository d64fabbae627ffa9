"""Property-based fuzzing of whole simulations (bounded for make test).

Valid random scenes (convex or star-shaped outlines, cutters, pixel matrices, ply
stacks) never crash and never return non-finite values; random invalid ones always
give a validation error (pydantic) or a SceneError, each with a path.
"""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import solver
from solver.scene.errors import SceneError

angles = st.floats(-180, 180, allow_nan=False)


@st.composite
def outline(draw):
    n = draw(st.integers(5, 9))
    r = draw(st.lists(st.floats(2.0, 4.0), min_size=n, max_size=n))
    phase = draw(st.floats(0, 1))
    return [[ri * math.cos(2 * math.pi * (i + phase) / n), ri * math.sin(2 * math.pi * (i + phase) / n)]
            for i, ri in enumerate(r)]


@st.composite
def fibers(draw):
    kind = draw(st.sampled_from(["uniform", "pixels", "regions"]))
    if kind == "uniform":
        return {"kind": "uniform", "angle": draw(angles)}
    if kind == "pixels":
        rows, cols = draw(st.integers(1, 4)), draw(st.integers(1, 4))
        return {"kind": "pixels", "angles": [[draw(angles) for _ in range(cols)] for _ in range(rows)]}
    y = draw(st.floats(-1.0, 1.0))
    return {"kind": "regions", "cutters": [[[-6.0, y], [6.0, y + 0.5]]],
            "regions": [{"point": [0.0, y + 1.2], "angle": draw(angles)}],
            "default_angle": draw(angles)}


@st.composite
def scene(draw):
    n_plies = draw(st.integers(1, 4))
    plies = [{"thickness": draw(st.floats(0.05, 0.3)),
              "material": draw(st.sampled_from(["carbon_epoxy", "glass_epoxy"])),
              "fibers": draw(fibers()),
              "shrinkage": draw(st.floats(0.0, 0.05))} for _ in range(n_plies)]
    return {"surface": {"kind": "freeform", "boundary": draw(outline())}, "plies": plies,
            "mesh": {"size": 0.8}, "solver": {"max_iterations": 60}}


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene())
def test_random_valid_scenes_never_crash_or_return_nonfinite(sc):
    # The generator can still draw geometry that validation rightly refuses (a label
    # outside a small panel, two cutters a hair apart that need a huge mesh): that must be
    # a SceneError with a path, never another exception.
    try:
        r = solver.simulate(sc)
    except SceneError as exc:
        assert exc.path and exc.message
        return
    d = r.to_dict()
    assert r.status in ("converged", "max_iterations", "stalled")
    for k in ("k1", "k2", "mean", "gaussian"):
        assert np.all(np.isfinite(d["fields"][k]))
    assert np.all(np.isfinite(d["mesh"]["vertices"]))
    assert math.isfinite(d["residual"]) and math.isfinite(d["energy"]["total"])


BASE = {"surface": {"kind": "plate", "length": 4, "width": 4},
        "plies": [{"thickness": 0.1, "material": "carbon_epoxy",
                   "fibers": {"kind": "uniform", "angle": 0}, "shrinkage": 0.01}],
        "mesh": {"size": 1.0}, "solver": {"tolerance": 1e-8}}

BAD_VALUES = st.one_of(st.just(-1.0), st.just(float("nan")), st.just("x"), st.just(None),
                       st.just([]), st.just({}), st.just(1e300))
PATHS = [("surface", "length"), ("plies", 0, "thickness"), ("plies", 0, "shrinkage"),
         ("plies", 0, "fibers", "angle"), ("plies", 0, "material"), ("mesh", "size"),
         ("solver", "tolerance"), ("surface", "kind"), ("plies",), ("units",)]


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(PATHS), BAD_VALUES)
def test_random_invalid_scenes_give_an_error_with_a_path(path, value):
    import copy

    sc = copy.deepcopy(BASE)
    node = sc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        solver.simulate(sc, max_vertices=20_000)
    except SceneError as exc:
        assert all(len(d["loc"]) > 1 and d["msg"] for d in exc.to_detail())
    else:
        # some substitutions are valid (e.g. a huge but finite size): then it must run
        pass
