"""Strict and honest checks: numbers are numbers, angles are reduced exactly, extreme
coordinates are counted right, and a scene over a size limit is refused before any
geometry runs (naming what is too large)."""

from __future__ import annotations

import copy
import math
import time

import numpy as np
import pytest

import solver
from solver.geometry.meshing import build_mesh
from solver.geometry.panel import distinct_ring
from solver.laminate.fields import ply_fields
from solver.scene import checks
from solver.scene.checks import parse_scene
from solver.scene.limits import DEFAULT_LIMITS, Limits, SceneTooLarge, count_costs

from .test_scene_errors import BASE, only_error, scene_with

# -- strict types ------------------------------------------------------------------------------


@pytest.mark.parametrize("path, value", [
    ("plies__0__thickness", "0.1"),
    ("plies__0__thickness", True),
    ("surface__length", "10"),
    ("plies__0__fibers__angle", "45"),
    ("plies__1__shrinkage", "0.03"),
    ("mesh", {"size": "0.5"}),
    ("solver", {"tolerance": "1e-8"}),
    ("effects", {"gravity": {"g": "9.81"}, "supports": [{"points": [[0, 0]]}]}),
    ("effects", {"thermal": {"delta_T": "-20"}}),
    ("effects", {"supports": [{"points": [["0", 0]]}]}),
])
def test_numbers_given_as_text_are_refused(path, value):
    data = scene_with(**{path: value})
    with pytest.raises(solver.SceneError) as info:
        parse_scene(data)
    d = info.value.to_detail()[0]
    assert d["type"] in ("float_type", "int_type"), d
    assert "number" in d["msg"], d


def test_ints_are_fine_for_floats_and_whole_floats_for_ints():
    s = parse_scene(scene_with(plies__0__thickness=1, surface__length=10,
                               mesh={"size": 1, "seed": 3.0},
                               solver={"tolerance": 1, "max_iterations": 50.0}))
    assert s.plies[0].thickness == 1.0 and s.mesh.seed == 3 and s.solver.max_iterations == 50
    for mesh in ({"seed": "3"}, {"seed": True}, {"seed": 3.5}):
        only_error(scene_with(mesh=mesh), ["mesh", "seed"])
    only_error(scene_with(solver={"max_iterations": "200"}), ["solver", "max_iterations"])
    err = only_error(scene_with(mesh={"estimate_error": "true"}), ["mesh", "estimate_error"])
    assert "true or false" in err["msg"]


# -- angles ------------------------------------------------------------------------------------


def test_huge_angles_are_reduced_exactly():
    """1e20 degrees is 280 mod 360, the fiber at 100 degrees (it was evaluated as ~160)."""
    assert math.fmod(1e20, 180.0) == 100.0
    fields = {}
    for a in (1e20, 100.0, -80.0, 280.0):
        s = parse_scene(scene_with(plies__1__fibers__angle=a, mesh={"preset": "preview"}))
        fields[a] = ply_fields(s, build_mesh(s)).angle[1]
    assert np.all(fields[1e20] == 100.0) and np.all(fields[280.0] == 100.0)
    assert np.all(fields[-80.0] == -80.0)  # (-180, 180): unchanged, bit for bit
    pix = scene_with(plies__1__fibers={"kind": "pixels", "angles": [[1e20, -1e300, 45]]},
                     mesh={"preset": "preview"})
    s = parse_scene(pix)
    a = ply_fields(s, build_mesh(s)).angle[1]
    assert set(np.unique(a)) == {100.0, math.fmod(-1e300, 180.0), 45.0}


# -- extreme coordinates -----------------------------------------------------------------------


def test_outline_near_the_float_limit_has_its_distinct_points():
    B = 1e308
    square = [[-B, -B], [B, -B], [B, B], [-B, B]]
    assert len(distinct_ring(square)) == 4  # the tolerance used to overflow to infinity
    data = scene_with(surface={"kind": "freeform", "boundary": square})
    err = only_error(data, ["plies", 0, "thickness"])  # not "1 distinct point"
    assert "thinner than 1e-06 of the panel's diagonal" in err["msg"]
    for p in data["plies"]:
        p["thickness"] = 1e306
    with pytest.raises(solver.SceneError) as info:  # a valid panel, too large to mesh
        solver.simulate(data)
    assert info.value.path == ("mesh",) and "distinct" not in info.value.message


# -- size limits -------------------------------------------------------------------------------


def _outline(n, r=5.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[r * np.cos(t), r * np.sin(t)].tolist()


def _no_geometry(monkeypatch):
    def boom(*a, **k):  # pragma: no cover - must not run
        raise AssertionError("geometry ran before the size limits")

    monkeypatch.setattr(checks, "validate_geometry", boom)
    monkeypatch.setattr(checks.Scene, "model_validate", boom)


def test_million_point_outline_is_refused_before_any_check(monkeypatch):
    data = scene_with(surface={"kind": "freeform", "boundary": _outline(1_000_000)})
    _no_geometry(monkeypatch)
    t = time.perf_counter()
    with pytest.raises(SceneTooLarge) as info:
        parse_scene(data)
    assert time.perf_counter() - t < 0.1  # it was 15 s of geometric validation
    e = info.value
    assert e.path == ("surface", "boundary") and e.what == "points"
    d = e.to_detail()[0]
    assert d["type"] == "value_error.too_large" and d["ctx"]["count"] == 1_000_000
    assert "1,000,000 points" in d["msg"] and "100,000" in d["msg"]


@pytest.mark.parametrize("what, data, path", [
    ("holes", scene_with(surface={"kind": "freeform", "boundary": _outline(4, 100),
                                  "holes": [_outline(3, 0.01)] * 10_000}),
     ("surface", "holes")),
    ("plies", scene_with(plies=[copy.deepcopy(BASE["plies"][0])] * 8000), ("plies",)),
    ("pixels", scene_with(plies__0__fibers={"kind": "pixels", "angles": [[0, 90] * 300] * 600}),
     ("plies", 0, "fibers", "angles")),
    ("cutters", scene_with(plies__0__fibers={"kind": "regions", "cutters": [
        [[-6, y], [6, y]] for y in np.linspace(-4, 4, 300).tolist()]}),
     ("plies", 0, "fibers", "cutters")),
    ("points", scene_with(effects={"supports": [{"points": [[0, 0]] * 60_000},
                                                {"points": [[1, 0]] * 50_000}]}),
     ("effects", "supports", 0)),
])
def test_each_limit(monkeypatch, what, data, path):
    _no_geometry(monkeypatch)
    with pytest.raises(SceneTooLarge) as info:
        parse_scene(data)
    assert info.value.what == what and info.value.path == path
    assert info.value.count > getattr(DEFAULT_LIMITS, what)


def test_limits_can_be_changed_and_count_models_too():
    s = parse_scene(BASE)
    counts = count_costs(s)
    assert counts["plies"][0] == 2 and counts["points"][0] == 0
    assert count_costs(BASE) == counts
    with pytest.raises(SceneTooLarge):
        parse_scene(BASE, limits=Limits(plies=1))
    with pytest.raises(SceneTooLarge):
        solver.simulate(BASE, limits=Limits(plies=1))


@pytest.mark.parametrize("junk", [{"boundary": "x"}, {"holes": 5}, {"holes": [3, None]}])
def test_counting_ignores_malformed_input(junk):
    """The schema reports malformed input; counting it must not fail first."""
    data = scene_with(surface={"kind": "freeform", **junk})
    data["plies"].append({"fibers": {"kind": "pixels", "angles": [1, [2]]}})
    count_costs(data)
    with pytest.raises(solver.SceneError) as info:
        parse_scene(data)
    assert not isinstance(info.value, SceneTooLarge)


def test_many_holes_are_checked_fast():
    """The holes-apart check is a tree query now, not all pairs."""
    k = 44  # 1,936 holes, under the limit
    holes = [[[x, y], [x + 0.05, y], [x + 0.05, y + 0.05], [x, y + 0.05]]
             for x in np.linspace(-4.5, 4.4, k).tolist() for y in np.linspace(-4.5, 4.4, k).tolist()]
    data = scene_with(surface={"kind": "freeform", "boundary": [[-5, -5], [5, -5], [5, 5], [-5, 5]],
                               "holes": holes})
    t = time.perf_counter()
    parse_scene(data)
    assert time.perf_counter() - t < 3.0
    holes[-1] = [[p[0] - 0.04, p[1]] for p in holes[-2]]  # overlaps its neighbour
    err = only_error(data, ["surface", "holes", len(holes) - 1])
    assert f"hole {len(holes) - 2}" in err["msg"]
