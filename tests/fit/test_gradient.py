"""The adjoint gradient and the tangent Jacobian against central differences of the whole
forward map (simulate, align, objective) for angles, a shrinkage, a modulus and a thickness."""

import copy

import numpy as np
import pytest

import solver
from solver import cases
from solver.fit.examples import design_scene
from solver.fit.problem import load_problem
from solver.fit.run import FitRun


def _scene(angles, *, E2=10300.0, thickness=0.05, shrinkage=0.01):
    sc = design_scene(angles, thickness=2 * thickness, mesh={"size": 1.6})
    sc["plies"][0]["material"] = dict(cases.CARBON_EPOXY, E2=E2)
    sc["plies"][0]["thickness"] = thickness
    sc["plies"][1]["shrinkage"] = {"transverse": shrinkage, "fiber": 0.0}
    sc["solver"] = {"tolerance": 1e-13}
    return sc


VARY = [{"path": "/plies/1/fibers/angles", "lower": -90, "upper": 90},
        {"path": "/plies/1/shrinkage/transverse"},
        {"path": "/plies/0/material/E2"},
        {"path": "/plies/0/thickness"}]
#: central-difference steps of the forward map, per parameter kind: large enough that the
#: equilibria's own error (their residual is resolved to round-off, which thin shells'
#: soft modes turn into position noise) stays far below the change, small enough for the
#: truncation error (h^2)
STEPS = {"angle": 1e-2, "shrinkage": 1e-5, "modulus": 10.0, "thickness": 1e-4}


def _run(target, *, effects=None, vary=VARY):
    start = _scene([[30.0, 10.0], [-20.0, 50.0]], E2=9000.0, thickness=0.045,
                   shrinkage=0.012)
    if effects:
        start["effects"] = effects
    problem = {"scenes": [start], "targets": [target], "vary": copy.deepcopy(vary)}
    prob, params = load_problem(problem)
    run = FitRun(prob, params, progress=None, cancel=None, limits=None, max_vertices=None)
    ev = run.evaluate(run.p0.copy())
    assert ev.ok
    run.accept(ev, None)  # every later solve warm-starts here and aligns from here
    return run, ev, params


def _fd(run, p0, params, f):
    out = np.zeros(p0.size)
    for prm in params:
        for j in range(prm.offset, prm.offset + prm.size):
            e = np.zeros(p0.size)
            e[j] = STEPS[prm.quantity]
            out[j] = (f(run.evaluate(p0 + e)) - f(run.evaluate(p0 - e))) / (2 * e[j])
    return out


def _inner_points(effects=None):
    """Points inside the faces of another design's surface, away from its outline: a point
    whose closest point sits on a mesh edge or corner makes the distance kinked, and a
    finite step across a kink measures neither side's slope."""
    sc = _scene([[60.0, -30.0], [10.0, 80.0]])
    if effects:
        sc["effects"] = effects
    res = solver.simulate(sc)
    V, F, rest = res.mesh.vertices, res.mesh.faces, res.mesh.rest
    inner = np.all(np.abs(rest[F].mean(axis=1)) < 3.5, axis=1)
    w = np.array([[1 / 3, 1 / 3, 1 / 3], [0.6, 0.25, 0.15], [0.15, 0.6, 0.25]])
    pts = np.einsum("sa,mad->msd", w, V[F[inner]]).reshape(-1, 3)
    return {"kind": "surface", "vertices": pts.tolist()}


@pytest.fixture(scope="module")
def surface_target():
    return _inner_points()


def test_adjoint_gradient_matches_central_differences(surface_target):
    run, ev, params = _run(surface_target)
    g = run.gradient(ev)
    fd = _fd(run, ev.p, params, lambda e: e.objective)
    for prm in params:
        a, b = g[prm.slice], fd[prm.slice]
        rel = np.linalg.norm(a - b) / np.linalg.norm(b)
        assert rel < 1e-5, (prm.path, a, b, rel)
    assert run.adjoint_solves == 1  # one solve for all the parameters


def test_tangent_jacobian_matches_central_differences(surface_target):
    run, ev, params = _run(surface_target)
    J = run.jacobian(ev)
    gn = 2.0 * J.T @ ev.residuals  # the Gauss-Newton gradient is the exact one
    fd = _fd(run, ev.p, params, lambda e: e.objective)
    assert np.linalg.norm(gn - fd) / np.linalg.norm(fd) < 1e-5


def test_curvature_gradient_matches_central_differences():
    target = {"kind": "curvature", "k1": 0.05, "k2": -0.01, "dir1_angle": 30.0}
    run, ev, params = _run(target)
    g = run.gradient(ev)
    fd = _fd(run, ev.p, params, lambda e: e.objective)
    # the summary is a median over vertices: its derivative is that of one vertex's
    # curvature, which a finite step can hand to a neighbour (a few 1e-4 at most)
    assert np.linalg.norm(g - fd) / np.linalg.norm(fd) < 1e-3


def test_adjoint_gradient_with_held_dofs():
    """A clamped edge under gravity: Dirichlet DOFs instead of the free panel's rigid modes
    (the thickness is not varied: the weight would change with it)."""
    effects = {"supports": [{"segment": [[-5, -5], [-5, 5]], "fix": "clamp"}],
               "gravity": {"g": 9.81}}
    vary = [v for v in VARY if "thickness" not in v["path"]]
    run, ev, params = _run(_inner_points(effects), effects=effects, vary=vary)
    g = run.gradient(ev)
    fd = _fd(run, ev.p, params, lambda e: e.objective)
    assert np.linalg.norm(g - fd) / np.linalg.norm(fd) < 1e-5
