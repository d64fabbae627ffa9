"""The fit problem's schema and its checks: every bad problem is a SceneError (a 422) whose
path names the field, never a crash."""

import copy

import pytest

from solver import SceneError, cases
from solver.fit import FitProblem, load_problem


def _scene():
    sc = cases.setup4(angle=30.0, thickness=0.2)
    sc["plies"][0]["material"] = dict(cases.CARBON_EPOXY)
    return sc


def _problem(**over):
    p = {"version": 1, "scenes": [_scene()],
         "targets": [{"kind": "curvature", "k1": 0.1}],
         "vary": [{"path": "/plies/1/fibers/angle", "lower": -90, "upper": 90}]}
    p.update(over)
    return p


def _error(problem) -> SceneError:
    with pytest.raises(SceneError) as exc:
        load_problem(problem)
    return exc.value


def test_a_good_problem_gives_its_parameters():
    two = _problem(scenes=[_scene(), _scene()], targets=[{"kind": "curvature", "k1": 0.1},
                                                          {"kind": "curvature", "k2": 0.0}],
                   vary=[{"path": "/plies/1/fibers/angle", "lower": -90, "upper": 90},
                         {"path": "/plies/0/material/E2", "lower": 1000},
                         {"path": "/plies/1/thickness"}])
    prob, params = load_problem(two)
    assert [p.quantity for p in params] == ["angle", "modulus", "thickness"]
    assert params[0].periodic and not params[1].periodic
    assert params[2].lower[0] == 0.0  # thickness stays positive
    assert [p.offset for p in params] == [0, 1, 2]
    assert prob.raw_scenes[0]["plies"][1]["fibers"]["angle"] == 30.0


@pytest.mark.parametrize("path, loc, words", [
    ("plies/1/thickness", ("vary", 0, "path"), "must start with '/'"),
    ("/plies/5/thickness", ("vary", 0, "path"), "no index 5"),
    ("/plies/0/material", ("vary", 0, "path"), "must name a number"),
    ("/surface/length", ("vary", 0, "path"), "not a value a fit can vary"),
    ("/mesh/preset", ("vary", 0, "path"), "must name a number"),
])
def test_bad_pointers(path, loc, words):
    err = _error(_problem(vary=[{"path": path}]))
    assert err.path == loc and words in err.message, err.message
    assert err.detail[0]["loc"] == ["body", *loc]


def test_a_pointer_must_resolve_in_every_scene():
    other = _scene()
    other["plies"][1]["fibers"] = {"kind": "pixels", "angles": [[0.0, 10.0]]}
    err = _error(_problem(scenes=[_scene(), other], targets=[{"kind": "curvature", "k1": 0.1}] * 2))
    assert err.path == ("vary", 0, "path") and "scenes[1]" in err.message


def test_a_pointer_must_have_one_shape_in_every_scene():
    a, b = _scene(), _scene()
    a["plies"][1]["fibers"] = {"kind": "pixels", "angles": [[0.0, 10.0]]}
    b["plies"][1]["fibers"] = {"kind": "pixels", "angles": [[0.0], [10.0]]}
    err = _error(_problem(scenes=[a, b], targets=[{"kind": "curvature", "k1": 0.1}] * 2,
                          vary=[{"path": "/plies/1/fibers/angles"}]))
    assert err.path == ("vary", 0, "path") and "different shapes" in err.message


def test_bounds():
    err = _error(_problem(vary=[{"path": "/plies/0/material/E2", "lower": 5e4, "upper": 1e4}]))
    assert err.path == ("vary", 0, "upper")
    err = _error(_problem(vary=[{"path": "/plies/0/material/E2", "lower": 1e3, "upper": 1e4}]))
    assert err.path == ("vary", 0, "upper") and "outside" in err.message
    err = _error(_problem(vary=[{"path": "/plies/0/thickness", "lower": 0.5}]))
    assert err.path == ("vary", 0, "lower")
    # an angle range of 180 degrees or more is periodic: any start is fine
    load_problem(_problem(vary=[{"path": "/plies/1/fibers/angle", "lower": 40, "upper": 220}]))


def test_overlapping_pointers():
    err = _error(_problem(vary=[{"path": "/plies/1/fibers/angle"},
                                {"path": "/plies/1/fibers/angle"}]))
    assert err.path == ("vary", 1, "path") and "repeats" in err.message


def test_targets_and_scenes():
    err = _error(_problem(targets=[{"kind": "curvature", "k1": 0.1}] * 2))
    assert err.path == ("targets",)
    err = _error(_problem(targets=[{"kind": "curvature"}]))
    assert err.path[:2] == ("targets", 0) and "at least one" in err.message
    err = _error(_problem(targets=[{"kind": "shape"}]))
    assert err.path[:2] == ("targets", 0)
    err = _error(_problem(targets=[{"kind": "surface", "vertices": [[0, 0, 0], [1, 0]]}]))
    assert err.path[:3] == ("targets", 0, "vertices")
    bad = _scene()
    bad["plies"][0]["thickness"] = -1
    err = _error(_problem(scenes=[bad]))
    assert err.path == ("scenes", 0, "plies", 0, "thickness")
    ground = _scene()
    ground["effects"] = {"ground": {}}
    err = _error(_problem(scenes=[ground]))
    assert err.path == ("scenes", 0, "effects", "ground")
    err = _error(_problem(options={"method": "newton"}))
    assert err.path == ("options", "method")
    err = _error(_problem(extra=1))
    assert err.path == ("extra",)


def test_a_value_that_breaks_the_scene_is_named():
    """Varying E1 of an isotropic ply alone would make it anisotropic."""
    sc = _scene()
    sc["plies"][0] = cases.ply(thickness=0.1, material=dict(cases.RESIN),
                               fibers={"kind": "isotropic"})
    import solver
    from solver.fit.adjoint import field_map
    from solver.simulate import prepare

    prob, params = load_problem(_problem(scenes=[sc], vary=[{"path": "/plies/0/material/E1"}]))
    st = prepare(sc)
    with pytest.raises(SceneError) as exc:
        field_map(scene=copy.deepcopy(sc), params=params, values=params[0].start, mesh=st.mesh,
                  fields=st.fields)
    assert exc.value.path == ("vary", 0, "path")
    assert solver.SceneError is SceneError


def test_the_schema_is_published():
    schema = FitProblem.model_json_schema()
    assert set(schema["properties"]) == {"version", "scenes", "targets", "vary", "options"}
    assert "surface" in str(schema) and "curvature" in str(schema)


def test_schema_of_a_fit_on_the_command_line(capsys):
    import json

    from solver.__main__ import main

    assert main(["schema", "fit"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert {"scenes", "targets", "vary", "options"} <= set(schema["properties"])
