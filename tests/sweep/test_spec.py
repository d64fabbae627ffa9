"""The sweep spec: validation errors name the field, design order and ids, the folder rules."""

from __future__ import annotations

import copy
import json

import pytest

import solver
from solver.sweep import SweepError, SweepSpec, designs, load_spec, scene_of
from solver.sweep.designs import values_hash
from solver.sweep.spec import normalized

from .helpers import PIXELS, grid_spec, random_spec


def _error(spec) -> solver.SceneError:
    with pytest.raises(solver.SceneError) as e:
        load_spec(spec)
    return e.value


def _paths(exc) -> list[tuple]:
    return [tuple(d["loc"][1:]) for d in exc.to_detail()]


def test_pointer_that_does_not_resolve_names_the_vary_path():
    spec = grid_spec()
    spec["vary"][1]["path"] = "/plies/3/thickness"
    e = _error(spec)
    assert e.path == ("vary", 1, "path")
    assert "plies has 2 items" in e.message and "base scene" in e.message
    spec["vary"][1]["path"] = "plies/0/thickness"
    assert _error(spec).path == ("vary", 1, "path")
    spec["vary"][1]["path"] = "/plies/0/thikness"
    assert "no member 'thikness'" in _error(spec).message


def test_values_of_the_wrong_kind_are_named_one_by_one():
    spec = grid_spec()
    spec["vary"][0]["values"] = [0, "45", [90], True]
    e = _error(spec)
    assert _paths(e) == [("vary", 0, "values", 1), ("vary", 0, "values", 2),
                         ("vary", 0, "values", 3)]
    assert "is string \"45\", but the base scene has number 90" in e.message


def test_schema_errors_have_spec_paths():
    spec = grid_spec()
    spec["vary"][0]["valuez"] = [1]
    assert ("vary", 0, "valuez") in _paths(_error(spec))
    spec = grid_spec()
    spec["mode"] = "grod"
    assert _error(spec).path == ("mode",)
    spec["mode"] = {"random": 0}
    assert _error(spec).path == ("mode", "random")
    spec = grid_spec()
    spec["scene"]["plies"][0]["thickness"] = -1
    e = _error(spec)
    assert e.path == ("scene", "plies", 0, "thickness")
    assert "scene.plies[0].thickness must be greater than 0" in e.message
    spec = grid_spec()
    spec["vary"] = []
    assert _error(spec).path == ("vary",)
    spec = grid_spec()
    spec["outputs"] = ["summary", "fields"]
    assert _error(spec).path == ("outputs", 1)


def test_mode_rules():
    spec = grid_spec()
    spec["vary"][0]["lower"] = 0
    assert ("vary", 0, "lower") in _paths(_error(spec))
    spec = grid_spec()
    del spec["vary"][0]["values"]
    assert _error(spec).path == ("vary", 0, "values")
    spec = random_spec()
    spec["vary"][0]["upper"] = -100
    assert _error(spec).path == ("vary", 0, "upper")
    spec = random_spec()
    del spec["vary"][0]["lower"], spec["vary"][0]["upper"]
    assert _error(spec).path == ("vary", 0, "lower")
    spec = random_spec()
    spec["vary"][0]["path"] = "/plies/1/material"
    e = _error(spec)
    assert e.path == ("vary", 0, "path") and "lower/upper draw numbers" in e.message
    spec = random_spec()
    spec["vary"][0]["values"] = [1]
    assert _error(spec).path == ("vary", 0, "values")
    spec = random_spec()
    spec["vary"][0]["integer"] = True
    spec["vary"][0]["lower"] = 0.5
    assert _error(spec).path == ("vary", 0, "lower")


def test_repeated_or_overlapping_paths():
    spec = grid_spec()
    spec["vary"][1]["path"] = "/plies/1/fibers/angle"
    assert "repeats vary[0].path" in _error(spec).message
    spec["vary"][1]["path"] = "/plies/1"
    spec["vary"][1]["values"] = [{}]
    assert "overlaps" in _error(spec).message


def test_grid_order_last_path_fastest_and_stable_ids():
    spec = load_spec(grid_spec())
    ds = designs(spec)
    assert [d.values for d in ds] == [(a, t) for a in (0, 45, 90) for t in (0.05, 0.1, 0.2)]
    assert [d.index for d in ds] == list(range(9))
    assert ds[4].id == "0004-" + values_hash([45, 0.1])
    assert values_hash([45, 0.1]) == values_hash([45.0, 0.1])  # ints hash as floats
    assert [d.id for d in designs(load_spec(grid_spec()))] == [d.id for d in ds]
    scene = scene_of(spec, ds[5])
    assert scene["plies"][1]["fibers"]["angle"] == 45 and scene["plies"][0]["thickness"] == 0.2
    assert spec.base_scene["plies"][1]["fibers"]["angle"] == 90  # the base is not touched


def test_random_designs_are_reproducible_and_shaped_like_the_base():
    a = designs(load_spec(random_spec(n=5, seed=7)))
    b = designs(load_spec(random_spec(n=10, seed=7)))
    c = designs(load_spec(random_spec(n=5, seed=8)))
    assert [d.values for d in a] == [d.values for d in b[:5]]  # design i does not depend on N
    assert [d.values for d in a] != [d.values for d in c]
    m = a[0].values[0]
    assert len(m) == 4 and all(len(r) == 4 for r in m)
    assert all(-90 <= x <= 90 for d in a for r in d.values[0] for x in r)
    assert len({x for r in m for x in r}) == 16  # every element drawn independently
    spec = random_spec(n=50)
    spec["vary"] = [{"path": "/mesh/size", "values": [0.5, 0.25]},
                    {"path": "/plies/1/material", "values": ["carbon_epoxy", "glass_epoxy"]}]
    ds = designs(load_spec(spec))
    assert {d.values for d in ds} == {(s, m) for s in (0.5, 0.25)
                                      for m in ("carbon_epoxy", "glass_epoxy")}
    spec = random_spec(n=30)
    spec["scene"]["mesh"] = {"size": 0.5, "seed": 0}
    spec["vary"] = [{"path": "/mesh/seed", "lower": 1, "upper": 3, "integer": True}]
    seeds = [d.values[0] for d in designs(load_spec(spec))]
    assert set(seeds) == {1, 2, 3} and all(isinstance(s, int) for s in seeds)


def test_pointer_escapes_in_vary_paths():
    spec = grid_spec()
    spec["scene"]["plies"][1]["fibers"] = {"kind": "uniform", "angle": 90}
    spec["vary"] = [{"path": "/plies/1/fibers/angle", "values": [1]}]
    load_spec(spec)
    spec["vary"] = [{"path": "/plies/1/fibers~1angle", "values": [1]}]
    assert "no member 'fibers/angle'" in _error(spec).message


def test_json_schema_and_normalized_spec():
    schema = SweepSpec.model_json_schema()
    assert set(schema["properties"]) == {"version", "scene", "vary", "mode", "outputs"}
    spec = load_spec(random_spec())
    norm = normalized(spec)
    assert norm["mode"] == {"random": 20, "seed": 1}
    assert norm["scene"] == PIXELS  # as written: no defaults filled in
    assert norm["vary"] == [{"path": "/plies/1/fibers/angles", "lower": -90.0, "upper": 90.0}]
    assert load_spec(norm) is not None and normalized(load_spec(norm)) == norm
    assert normalized(load_spec(spec)) == norm  # a SweepSpec passes through


def test_folder_rules(tmp_path):
    (tmp_path / "junk.txt").write_text("x")
    with pytest.raises(SweepError, match="not empty and holds no sweep"):
        solver.sweep(grid_spec(), out=tmp_path, workers=0, progress=False)
    out = tmp_path / "run"
    spec = grid_spec(outputs=["summary"])
    spec["vary"][0]["values"] = [90]
    spec["vary"][1]["values"] = [0.1]
    res = solver.sweep(spec, out=out, workers=0, progress=False)
    assert res.state == "complete" and res.computed == 1
    assert json.loads((out / "spec.json").read_text()) == normalized(load_spec(spec))
    other = copy.deepcopy(spec)
    other["vary"][1]["values"] = [0.2]
    with pytest.raises(SweepError, match="holds a different sweep.*'vary'"):
        solver.sweep(other, out=out, workers=0, progress=False)
    res = solver.sweep(spec, out=out, workers=0, progress=False)
    assert (res.computed, res.skipped, res.done) == (0, 1, 1)
