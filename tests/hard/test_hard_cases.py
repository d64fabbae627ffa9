"""Scenes chosen to break solvers (:mod:`solver.cases`): each has an expected outcome."""

import math
import time

import numpy as np
import pytest

import solver
from solver import cases
from solver.geometry.meshing import estimate_vertices
from solver.scene.errors import SceneError


def run(scene, **kw):
    r = solver.simulate(scene, **kw)
    d = r.to_dict()
    for key in ("k1", "k2", "mean", "gaussian"):
        assert np.all(np.isfinite(d["fields"][key])), key
    assert np.all(np.isfinite(d["mesh"]["vertices"]))
    assert np.all(np.asarray(d["fields"]["k1"]) >= np.asarray(d["fields"]["k2"]) - 1e-12)
    return r


@pytest.mark.slow
def test_thin_laminate_rolls_up_several_turns():
    r = run(cases.thin_rollup())
    assert r.status == "converged", r.message
    ref = cases.bilayer_finite_strain_estimate(0.05) * 0.05 / 0.01
    assert r.summary.k1 == pytest.approx(ref, rel=0.08)  # mesh size 0.04: h k = 0.3
    turns = r.summary.k1 * 10.0 / (2 * math.pi)
    assert turns > 10


def test_shrinkage_30_percent():
    r = run(cases.shrinkage_30pct())
    assert r.status == "converged", r.message
    ref = cases.bilayer_finite_strain_estimate(0.30) * 0.30 / 0.4
    assert r.summary.k1 == pytest.approx(ref, rel=0.03)


def test_stiffness_contrast_1e6():
    r = run(cases.stiffness_contrast_1e6())
    assert r.status == "converged", r.message
    ref = cases.timoshenko_curvature(0.01, 0.1, 0.1, 3500.0e6, 3500.0)
    assert r.summary.k1 == pytest.approx(ref, rel=0.03)


@pytest.mark.parametrize("name", ["six_plies", "checkerboard_0_90", "needle_notch"])
def test_converges_stably(name):
    r = run(cases.HARD_CASES[name]())
    assert r.status == "converged", r.message
    assert "stable" in r.message


def test_units_mm_and_m_agree_in_proportion():
    a = run(cases.units_ribbon("mm"))
    b = run(cases.units_ribbon("m"))
    assert a.status == b.status == "converged"
    # curvature is 1/length: k[1/mm] = k[1/m] / 1000
    assert a.summary.k1 * 1000.0 == pytest.approx(b.summary.k1, rel=1e-6)
    np.testing.assert_allclose(np.asarray(a.to_dict()["mesh"]["vertices"]) / 1000.0,
                               np.asarray(b.to_dict()["mesh"]["vertices"]), rtol=1e-6, atol=1e-9)


def test_symmetric_bifurcation_is_deterministic():
    a = run(cases.bifurcation_0_90())
    b = run(cases.bifurcation_0_90())
    assert a.status == "converged", a.message
    da, db = a.to_dict(), b.to_dict()
    assert da["mesh"]["vertices"] == db["mesh"]["vertices"]  # bitwise
    assert da["fields"]["k1"] == db["fields"]["k1"]
    # documented branch: the one bending along the first principal natural direction
    assert a.summary.k1 > abs(a.summary.k2)


def test_all_passive_comes_back_flat_at_once():
    r = run(cases.all_passive())
    assert r.status == "converged", r.message
    assert r.iterations <= 1
    z = np.asarray(r.to_dict()["mesh"]["vertices"])[:, 2]
    assert np.max(np.abs(z)) < 1e-12


def test_mesh_near_the_vertex_limit():
    scene = cases.near_vertex_limit()
    est = estimate_vertices(solver.Scene.model_validate(scene))
    r = run(scene, max_vertices=int(1.3 * est))
    assert r.status == "converged", r.message
    assert r.diagnostics["vertices"] <= int(1.3 * est)
    t0 = time.perf_counter()
    with pytest.raises(SceneError) as err:
        solver.simulate(scene, max_vertices=int(0.5 * est))
    assert err.value.path[0] == "mesh"
    assert time.perf_counter() - t0 < 2.0  # rejected before meshing


def test_same_input_same_output():
    scene = cases.needle_notch()
    a, b = solver.simulate(scene).to_dict(), solver.simulate(scene).to_dict()
    for d in (a, b):
        d.pop("timing")
        d["diagnostics"].pop("solver_timing")
        for t in d["diagnostics"]["assembled_terms"].values():
            t.pop("time_s")
    assert a == b
