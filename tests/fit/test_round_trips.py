"""Round trips: a known design is simulated, its shape (or curvature) is the target, the fit
starts elsewhere and must find a design that makes the same shape."""

import math

import numpy as np
import pytest

import solver
from solver.fit.examples import calibration_problem, design_problem, design_scene, regions_problem
from solver.fit.objective import angle_difference


def _shape_error(scene, target_points):
    """The shape error of a scene's simulation, recomputed from scratch."""
    from solver.fit.objective import SurfaceObjective
    from solver.fit.problem import SurfaceTarget

    res = solver.simulate(scene)
    rest = res.mesh.rest
    diag = math.hypot(*np.ptp(rest, axis=0))
    obj = SurfaceObjective(SurfaceTarget(vertices=target_points), diag)
    return obj.evaluate(vertices=res.mesh.vertices, faces=res.mesh.faces).shape_error


def test_design_round_trip_pixels():
    problem, truth = design_problem(3, seed=0)
    start_error = _shape_error(problem["scenes"][0], problem["targets"][0]["vertices"])
    seen = []
    res = solver.fit(problem, progress=seen.append)
    assert res.status == "converged", res.message
    assert res.shape_error < 0.005 < start_error
    assert "the target is matched" in res.message
    assert res.forward_solves >= res.iterations >= 1
    assert [h["iteration"] for h in res.history] == list(range(len(res.history)))
    assert seen and seen[-1]["objective"] == pytest.approx(res.history[-1]["objective"])
    # the fitted scene, simulated on its own, makes the same shape
    again = _shape_error(res.scenes[0], problem["targets"][0]["vertices"])
    assert again == pytest.approx(res.shape_error, rel=1e-3, abs=1e-6)
    angles = np.asarray(res.values["/plies/1/fibers/angles"])
    assert angles.shape == (3, 3) and np.all((angles >= -90) & (angles < 90))
    d = res.to_dict()
    assert d["status"] == "converged" and len(d["results"]) == 1
    assert d["results"][0]["mesh"]["faces"]


def test_regions_round_trip_recovers_the_angles():
    problem, truth = regions_problem()
    res = solver.fit(problem)
    assert res.status == "converged", res.message
    for path, want in truth.items():
        assert abs(float(angle_difference(res.values[path], want))) < 2.0, (path, res.values)


def test_calibration_recovers_shrinkage_and_modulus():
    problem, truth = calibration_problem(mesh={"size": 0.5})
    res = solver.fit(problem)
    assert res.status == "converged", res.message
    assert res.shape_error is None and res.shape_errors == [None] * 4
    start = {"/plies/1/material/E2": 15000.0, "/plies/1/shrinkage/transverse": 0.01}
    for path, want in truth.items():
        assert abs(start[path] / want - 1) > 0.3  # the start is wrong by a third or more
        assert res.values[path] == pytest.approx(want, rel=0.01), (path, res.values)


def test_unreachable_target_returns_the_best_fit_honestly():
    """A dome cannot be made by a uniform top ply (it would have to stretch)."""
    g = np.linspace(-4.5, 4.5, 10)
    X, Y = np.meshgrid(g, g)
    dome = np.c_[X.ravel(), Y.ravel(), -(X.ravel() ** 2 + Y.ravel() ** 2) / 16.0]
    problem = {"scenes": [design_scene([[45.0]], mesh={"size": 1.2})],
               "targets": [{"kind": "surface", "vertices": dome.tolist()}],
               "vary": [{"path": "/plies/1/fibers/angles", "lower": -90, "upper": 90}]}
    res = solver.fit(problem)
    assert res.status in ("converged", "stalled")
    assert "not reached" in res.message
    assert res.shape_error > 0.01
    assert res.objective <= res.history[0]["objective"]
    assert res.objective == pytest.approx(res.shape_error ** 2, rel=1e-9)
    again = _shape_error(res.scenes[0], dome.tolist())
    assert again == pytest.approx(res.shape_error, rel=1e-3)


def test_cancel_returns_the_best_so_far():
    problem, _ = design_problem(2, seed=1, mesh={"size": 1.5})
    calls = []
    res = solver.fit(problem, progress=calls.append, cancel=lambda: len(calls) >= 2)
    assert res.status == "cancelled"
    assert res.iterations == 1 and len(res.history) == 2
    assert res.objective == pytest.approx(min(h["objective"] for h in res.history))


def test_iteration_limit():
    problem, _ = design_problem(2, seed=1, mesh={"size": 1.5}, options={"max_iterations": 2})
    res = solver.fit(problem)
    assert res.status == "max_iterations" and res.iterations == 2
    assert "iteration limit" in res.message
