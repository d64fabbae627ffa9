"""``estimate_vertices`` is an upper bound of the real vertex count, and rarely above 2x.

Random scenes (tests/validation/random_scenes.py: plates, ribbons, freeform outlines with
holes, many tiny holes, pixels, cutters, supports; mesh sizes from fine to 1e9 times the
panel; random, regular and seeded patterns) are meshed for real and compared.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import solver
from solver.geometry import meshing
from solver.scene.checks import parse_scene

from .random_scenes import FAMILIES, HypothesisDraw, RngDraw, real_vertices

TARGET = 6_000  # largest area term drawn: keeps each real mesh well under a second


def _pattern(scene) -> str:
    m = scene["mesh"]
    return "regular" if m.get("pattern") == "regular" else "seeded" if m.get("seed") else "random"


def _compare(scene):
    try:
        sc = parse_scene(scene)
    except solver.SceneError:
        return None
    est = solver.estimate_vertices(sc, limit=10**6)
    assume(est <= 60_000)  # a drawn scene can be finer than TARGET (small features)
    return est, real_vertices(scene)


# 60 drawn scenes (27 s at 100, the suite's slowest test); the seeded test below adds 48
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                 HealthCheck.data_too_large])
@given(family=st.sampled_from(sorted(FAMILIES)), data=st.data())
def test_estimate_is_an_upper_bound(family, data):
    scene = FAMILIES[family](HypothesisDraw(data), target=TARGET)
    out = _compare(scene)
    assume(out is not None)
    est, real = out
    assert est >= real, (family, scene["mesh"], est, real)
    if _pattern(scene) == "random":  # the default: within 2x (+ a few on tiny meshes)
        assert est <= 2.0 * real + 20, (family, scene["mesh"], est, real)
    else:  # lattice patterns are counted exactly (by meshing, within the cap)
        assert est == real, (family, scene["mesh"], est, real)


def test_estimate_ratio_over_random_scenes():
    """Min, median and share above 2x of estimate / real over 48 seeded scenes."""
    ratios = {"random": [], "lattice": []}
    for k, fam in enumerate(sorted(FAMILIES) * 8):
        scene = FAMILIES[fam](RngDraw(np.random.default_rng(4242 + k)), target=TARGET)
        try:
            sc = parse_scene(scene)
        except solver.SceneError:
            continue
        est = solver.estimate_vertices(sc, limit=10**6)
        if est > 60_000:
            continue
        real = real_vertices(scene)
        ratios["random" if _pattern(scene) == "random" else "lattice"].append(est / real)
    r = np.array(ratios["random"])
    lat = np.array(ratios["lattice"])
    assert len(r) >= 15 and len(lat) >= 10
    assert r.min() >= 1.0 and lat.min() >= 1.0
    assert np.median(r) < 1.35 and np.mean(r > 2.0) <= 0.05, np.sort(r)
    assert np.all(lat == 1.0), np.sort(lat)


def _plate_with_holes(n, rel=0.05, preset="default"):
    k = int(round(math.sqrt(n)))
    s = 10.0 / k
    a = s * rel
    holes = []
    for i in range(k):
        for j in range(k):
            cx, cy = -5 + (i + 0.5) * s, -5 + (j + 0.5) * s
            holes.append([[cx - a, cy - a], [cx + a, cy - a], [cx + a, cy + a], [cx - a, cy + a]])
    return {"surface": {"kind": "freeform", "boundary": [[-5, -5], [5, -5], [5, 5], [-5, 5]],
                        "holes": holes},
            "plies": [{"thickness": 0.02, "material": "carbon_epoxy",
                       "fibers": {"kind": "uniform", "angle": 0}},
                      {"thickness": 0.02, "material": "carbon_epoxy",
                       "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": 0.01}],
            "mesh": {"preset": preset}}


def test_many_tiny_holes_are_counted():
    """Like the issue's plate with 3,600 tiny square holes (estimated 648, meshed 25,865;
    now over the hole limit): 1,600 of them, a tenth of the mesh size each."""
    scene = _plate_with_holes(1600, rel=0.025)
    est = solver.estimate_vertices(parse_scene(scene), limit=10**6)
    real = real_vertices(scene)
    assert real <= est <= 1.6 * real
    # over the synchronous limit: refused before any meshing starts
    with pytest.raises(solver.SceneError) as info:
        meshing.build_mesh(scene, max_vertices=5000)
    assert info.value.path == ("mesh",)


@pytest.mark.parametrize("size", [1e-300, 1e-6, 1e3, 1e9, 1e300])
def test_mesh_size_from_tiny_to_huge(size):
    scene = _plate_with_holes(4, rel=0.01)
    scene["mesh"] = {"size": size}
    sc = parse_scene(scene)
    est = solver.estimate_vertices(sc)
    if est > meshing.COUNT_CAP:
        with pytest.raises(solver.SceneError):
            meshing.build_mesh(sc)
        return
    assert est >= real_vertices(scene)


def test_elongated_panel_is_too_large_for_any_mesh():
    """A ribbon 1.7e308 long on preview: the message says what is wrong (its proportions),
    not 'choose the preset preview'."""
    scene = _plate_with_holes(1)
    scene["surface"] = {"kind": "ribbon", "length": 1.7e308, "width": 2.0}
    scene["mesh"] = {"preset": "preview"}
    # plies thin for the panel but above 1e-6 of its diagonal, so the mesh is what fails
    scene["plies"][0]["thickness"] = scene["plies"][1]["thickness"] = 1e303
    with pytest.raises(solver.SceneError) as info:
        solver.simulate(scene)
    msg = info.value.message
    assert info.value.path == ("mesh",)
    assert "preview" not in msg and "no mesh of this panel fits" in msg
    assert "longer than it is wide" in msg


def test_too_many_vertices_suggests_what_fits():
    scene = _plate_with_holes(1)
    scene["mesh"] = {"preset": "accurate"}
    with pytest.raises(solver.SceneError) as info:
        meshing.build_mesh(scene, max_vertices=1000)
    assert "choose a coarser mesh: the preset 'default'" in info.value.message
    scene["mesh"] = {"preset": "preview"}
    with pytest.raises(solver.SceneError) as info:
        meshing.build_mesh(scene, max_vertices=100)
    msg = info.value.message
    assert "preset" not in msg.split(";")[-1] and "mesh.size" in msg


def test_estimate_is_cheap_for_big_scenes():
    """Over the limit, the cheap count answers without building any geometry."""
    scene = _plate_with_holes(100)
    scene["mesh"] = {"size": 1e-3}
    sc = parse_scene(scene)
    t = time.perf_counter()
    assert solver.estimate_vertices(sc, limit=200_000) > 200_000
    assert time.perf_counter() - t < 0.2
