"""Warm starts (solver.warm_start): same equilibrium as a cold start, fewer iterations where
the path is long, honest reports when a start cannot be used or a panel is bistable."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import solver
from solver import cases


def _at(scene: dict, angle: float) -> dict:
    s = copy.deepcopy(scene)
    s["plies"][-1]["fibers"]["angle"] = angle
    return s


def _same_shape(a, b, rtol):
    """Equal curvature fields and summaries (the shape up to a rigid motion)."""
    scale = max(np.max(np.abs(a.fields.k1)), np.max(np.abs(a.fields.k2)))
    assert np.max(np.abs(a.fields.k1 - b.fields.k1)) <= rtol * scale
    assert np.max(np.abs(a.fields.k2 - b.fields.k2)) <= rtol * scale
    for k in ("k1", "k2"):
        assert getattr(a.summary, k) == pytest.approx(getattr(b.summary, k), rel=rtol,
                                                      abs=rtol * scale)


@pytest.fixture(scope="module")
def setup1_pair():
    base = cases.setup1()
    prev = solver.simulate(_at(base, 40.0))
    return base, prev


def test_warm_start_reaches_the_cold_equilibrium(setup1_pair):
    base, prev = setup1_pair
    cold = solver.simulate(_at(base, 44.5))
    warm = solver.simulate(_at(base, 44.5), start=prev)
    assert warm.status == cold.status == "converged"
    assert warm.diagnostics["start"] == "warm"
    assert cold.diagnostics["start"] == "linear" and cold.diagnostics["warm_start"] is None
    info = warm.diagnostics["warm_start"]
    assert info["used"] and info["branch"] == "continued"
    assert set(info["energies"]) == {"previous", "secant", "linear"}
    # the chosen candidate is the one of least energy
    assert info["energies"][info["predictor"]] == min(info["energies"].values())
    _same_shape(warm, cold, rtol=1e-6)


def test_result_and_its_warm_start_are_interchangeable(setup1_pair):
    base, prev = setup1_pair
    ws = prev.warm_start()
    assert isinstance(ws, solver.WarmStart)
    assert ws.x.shape == (prev.diagnostics["dofs"] // 3, 3)
    a = solver.simulate(_at(base, 44.5), start=prev)
    b = solver.simulate(_at(base, 44.5), start=ws)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)


def test_restart_from_own_equilibrium_takes_no_iteration(setup1_pair):
    base, prev = setup1_pair
    again = solver.simulate(_at(base, 40.0), start=prev)
    assert again.iterations == 0
    assert again.diagnostics["warm_start"]["predictor"] in ("previous", "secant")
    np.testing.assert_allclose(again.mesh.vertices, prev.mesh.vertices, rtol=0, atol=1e-12)


def test_slender_slider_step_is_shorter_warm():
    """The long Newton paths of slender panels (issue 12) are where warm starts pay: the
    60 cm ribbon of six plies, measured 5 iterations warm, 15 cold. (The 40 cm ribbon at
    -30/30 took 11 and 23 until the cold start followed the laminate's preferred axis;
    now 9 and 8.)"""
    base = cases.slender_panel("ribbon60_6ply")
    a0 = base["plies"][-1]["fibers"]["angle"]
    prev = solver.simulate(_at(base, a0))
    cold = solver.simulate(_at(base, a0 + 4.5))
    warm = solver.simulate(_at(base, a0 + 4.5), start=prev)
    assert warm.status == cold.status == "converged"
    assert warm.diagnostics["warm_start"]["predictor"] == "previous"
    assert warm.iterations < cold.iterations
    _same_shape(warm, cold, rtol=1e-5)


def test_other_mesh_falls_back_to_a_cold_start(setup1_pair):
    base, prev = setup1_pair
    other = _at(base, 44.5)
    other["surface"]["length"] = 11.0
    res = solver.simulate(other, start=prev)
    assert res.status == "converged"
    assert res.diagnostics["start"] == "linear"
    info = res.diagnostics["warm_start"]
    assert not info["used"] and "vertices" in info["reason"]


def test_unconverged_start_is_not_used(setup1_pair):
    base, _ = setup1_pair
    s = _at(base, 40.0)
    s["solver"] = {"max_iterations": 1, "tolerance": 1e-14}
    stopped = solver.simulate(s, continuation=False)
    assert stopped.status != "converged" and stopped.warm_start() is None
    res = solver.simulate(_at(base, 44.5), start=stopped)
    assert res.diagnostics["start"] == "linear"
    assert not res.diagnostics["warm_start"]["used"]
    assert "did not converge" in res.diagnostics["warm_start"]["reason"]


def test_bad_start_type_is_a_type_error(setup1_pair):
    base, _ = setup1_pair
    with pytest.raises(TypeError, match="start"):
        solver.simulate(base, start={"x": [1, 2, 3]})


def test_bistable_panel_stays_on_the_start_branch_and_says_so():
    """A [0/90] square well above the saddle-to-cylinder transition has two stable
    cylinders (Hyer 1981). The cold start takes one; a warm start from the other
    (reached by nudging the shrinkages) stays there, and diagnostics tell which."""
    sc = cases.crossply_square(side=20, thickness=0.2, shrinkage=0.01,
                               material="isotropic_resin", mesh="preview")
    cold = solver.simulate(sc)
    nudged = copy.deepcopy(sc)
    nudged["plies"][0]["shrinkage"], nudged["plies"][1]["shrinkage"] = 0.012, 0.008
    other = solver.simulate(nudged)
    warm = solver.simulate(sc, start=other)
    assert cold.status == warm.status == "converged"
    assert cold.diagnostics["stable"] and warm.diagnostics["stable"]

    def dominant_angle(r):
        s = r.summary
        return s.dir1_angle if abs(s.k1) >= abs(s.k2) else (s.dir1_angle + 90.0) % 180.0

    turn = abs((dominant_angle(warm) - dominant_angle(cold) + 90.0) % 180.0 - 90.0)
    assert turn > 80.0  # the two branches: cylinders about perpendicular axes
    assert warm.diagnostics["warm_start"]["branch"] == "continued"
    # the same energy by symmetry of the two cylinders, to the mesh's asymmetry
    assert warm.energy.total == pytest.approx(cold.energy.total, rel=0.02)


def test_mesh_key_ignores_what_the_mesh_does_not_depend_on():
    base = cases.setup1()
    k = solver.mesh_key(base)
    changed = copy.deepcopy(base)
    changed["plies"][-1]["fibers"]["angle"] = 30.0
    changed["plies"][0]["thickness"] = 0.3
    changed["plies"][1]["shrinkage"] = 0.02
    changed["solver"] = {"tolerance": 1e-6}
    assert solver.mesh_key(changed) == k
    for edit in (lambda s: s["surface"].update(length=12.0),
                 lambda s: s.update(mesh={"preset": "default"}),
                 lambda s: s.update(units="mm")):
        other = copy.deepcopy(base)
        edit(other)
        assert solver.mesh_key(other) != k


def test_mesh_key_of_pixels_follows_the_pattern_of_equal_angles():
    def pix(angles):
        s = cases.setup1()
        s["plies"][-1]["fibers"] = {"kind": "pixels", "angles": angles}
        return solver.mesh_key(s)

    assert pix([[0, 90], [90, 0]]) == pix([[10, 45], [45, 10]])
    assert pix([[0, 90], [90, 0]]) != pix([[0, 90], [90, 90]])
