"""Reduced director coordinates (solver.core.gauge): the basis, the retraction, the reduced
Hessian against finite differences of the reduced gradient, and the same equilibria as
Newton in all coordinates."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import solver
from solver import cases
from solver.laminate.model import build_shell_model


def _model_and_shape(seed=0):
    """A laminate model of setup 1 at preview and a curved, non-equilibrium shape of it
    (the converged shape plus noise, directors retracted)."""
    res = solver.simulate(cases.setup1())
    model = sys.modules["solver.simulate"].prepare(cases.setup1()).model
    X = res.warm_start().x.copy()
    rng = np.random.default_rng(seed)
    X[: model.n_mesh] += 1e-3 * rng.standard_normal((model.n_mesh, 3))
    return model, model.system.gauge.retract(X)


@pytest.fixture(scope="module")
def shaped():
    return _model_and_shape()


def _distances(model, X):
    gz = model.system.gauge
    g = X[gz.n:gz.n + gz.E]
    return (np.linalg.norm(g - X[gz.edges[:, 0]], axis=1),
            np.linalg.norm(g - X[gz.edges[:, 1]], axis=1))


def test_retraction_restores_rest_distances_and_keeps_the_shell_energy(shaped):
    model, X = shaped
    gz = model.system.gauge
    da, db = _distances(model, X)
    np.testing.assert_allclose(da, gz.La, rtol=1e-12)
    np.testing.assert_allclose(db, gz.Lb, rtol=1e-12)
    # slide every director in its own plane (a gauge move): the normal, and so the shell's
    # energy, is unchanged, and the retraction puts it back
    n, E = gz.n, gz.E
    a, b, g = X[gz.edges[:, 0]], X[gz.edges[:, 1]], X[n:n + E]
    moved = X.copy()
    moved[n:n + E] = g + 0.2 * (b - a) + 0.1 * (g - 0.5 * (a + b))
    shell = model.shell
    assert shell.evaluate(moved, order=0).energy == pytest.approx(
        shell.evaluate(X, order=0).energy, rel=1e-10)
    np.testing.assert_allclose(gz.retract(moved), X, atol=1e-12 * np.abs(X).max())
    np.testing.assert_array_equal(gz.retract(X), gz.retract(gz.retract(X)))


def test_basis_keeps_director_distances_to_first_order(shaped):
    model, X = shaped
    gz = model.system.gauge
    A = model.system.assemble(X, order=2).hessian
    T = gz.basis(X, np.array([], dtype=int), A).T
    rng = np.random.default_rng(1)
    y = rng.standard_normal(T.shape[1])
    d0 = np.concatenate(_distances(model, X))
    for h in (1e-4, 1e-5):
        d = np.concatenate(_distances(model, X + h * (T @ y).reshape(-1, 3)))
        # first order zero: the change is O(h^2)
        assert np.abs(d - d0).max() < 50 * h * h * np.abs(y).max() ** 2


def test_reduced_hessian_is_the_derivative_of_the_reduced_gradient(shaped):
    """T^T H T against central differences of y -> T^T grad E(retract(x + T y))."""
    model, X = shaped
    system, gz = model.system, model.system.gauge
    A = system.assemble(X, order=2).hessian
    red = gz.basis(X, np.array([], dtype=int), A)
    Ar = red.reduce(A)
    y = np.random.default_rng(2).standard_normal(Ar.shape[0])

    def grad(t):
        Xt = gz.retract(X + (red.T @ (t * y)).reshape(-1, 3))
        return red.T.T @ system.assemble(Xt, order=1).gradient.reshape(-1)

    errs = []
    for h in (1e-4, 1e-5):
        fd = (grad(h) - grad(-h)) / (2 * h)
        errs.append(np.linalg.norm(fd - Ar @ y) / np.linalg.norm(Ar @ y))
    assert errs[1] < 1e-6 and errs[1] < errs[0]  # and it falls as h^2
    # the fixed-pattern reduction is the plain product
    assert abs(Ar - red.T.T @ A @ red.T).max() <= 1e-12 * abs(Ar).max()


def test_held_dofs_stay_held(shaped):
    """A held mesh DOF moves no director; a held director neither turns nor follows."""
    model, X = shaped
    gz = model.system.gauge
    A = model.system.assemble(X, order=2).hessian
    held = np.r_[0, 1, 2, 3 * (gz.n + 5) + np.arange(3)]
    T = gz.basis(X, held, A).T.tocsc()
    for c in (0, 1, 2):
        assert set(T[:, c].nonzero()[0]) == {c}
    rows = 3 * (gz.n + 5) + np.arange(3)
    follow = T[rows][:, : 3 * gz.n]
    assert follow.count_nonzero() == 0


def _without_gauge(monkeypatch):
    sim = sys.modules["solver.simulate"]

    def build(*a, **k):
        m = build_shell_model(*a, **k)
        m.system.gauge = None
        return m

    monkeypatch.setattr(sim, "build_shell_model", build)


@pytest.mark.parametrize("scene", [
    cases.setup1(),
    cases.slender_panel("ribbon40_m30_30"),
    dict(cases.bilayer_ribbon(thickness=0.2, shrinkage=0.01, width=2.0, mesh="preview"),
         effects={"gravity": {"g": 9.81},
                  "supports": [{"segment": [[-5, -1], [-5, 1]], "fix": "clamp"}]}),
], ids=["setup1", "ribbon40", "clamped"])
def test_same_equilibrium_as_all_coordinates(scene, monkeypatch):
    reduced = solver.simulate(scene)
    _without_gauge(monkeypatch)
    full = solver.simulate(scene)
    assert reduced.status == full.status == "converged"
    assert reduced.energy.total == pytest.approx(full.energy.total, rel=1e-8)
    assert reduced.summary.k1 == pytest.approx(full.summary.k1, rel=1e-5, abs=1e-9)
    # the same shape up to a rigid motion (a free panel's placement follows its held DOFs)
    A, B = reduced.mesh.vertices, full.mesh.vertices
    assert _aligned_rms(A, B) < 1e-6 * np.ptp(B)


def _aligned_rms(A, B):
    """RMS distance of point sets (n, 3) after the best rigid motion (Kabsch 1976)."""
    A0, B0 = A - A.mean(axis=0), B - B.mean(axis=0)
    U, _, Vt = np.linalg.svd(A0.T @ B0)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return float(np.sqrt(np.mean(np.sum((A0 @ (U @ D @ Vt) - B0) ** 2, axis=1))))


def test_newton_factors_one_unknown_per_director(monkeypatch):
    """Every factorization of a laminate solve is of 3 n + E unknowns (n mesh vertices,
    E edges), not 3 (n + E): about 6 per vertex instead of 12."""
    from solver.core import linalg

    sizes = []
    orig = linalg.Factorizer.factor

    def factor(self, A):
        sizes.append(A.shape[0])
        return orig(self, A)

    monkeypatch.setattr(linalg.Factorizer, "factor", factor)
    r = solver.simulate(cases.setup1())
    n, E = r.diagnostics["vertices"], r.diagnostics["dofs"] // 3 - r.diagnostics["vertices"]
    assert sizes and set(sizes) == {3 * n + E}
    assert 3 * n + E < 0.55 * 3 * (n + E)


def test_diagnostics_report_the_factored_unknowns():
    d = solver.simulate(cases.setup1()).diagnostics
    edges = d["dofs"] // 3 - d["vertices"]
    assert d["factored_dofs"] == 3 * d["vertices"] + edges


def test_models_of_one_mesh_share_the_layout_and_reduce_alike(shaped):
    """The layout (index maps of the reduction) is cached by mesh and pattern: a second
    model of the same mesh reuses it, and reduces the same matrix to the same entries as
    a layout built afresh."""
    from solver.core.gauge import _Layout

    model, X = shaped
    other = sys.modules["solver.simulate"].prepare(cases.setup1(thickness=0.3)).model
    held = np.array([0, 1, 2], dtype=np.int64)
    A = model.system.assemble(X, order=2).hessian
    red = model.system.gauge.basis(X, held, A)
    assert other.system.gauge.basis(X, held, A).layout is red.layout
    gz = model.system.gauge
    fresh = _Layout(gz.n, gz.E, gz.edges, A)
    cached = red.reduce(A)
    red.layout = fresh
    again = red.reduce(A)
    np.testing.assert_array_equal(cached.indptr, again.indptr)
    np.testing.assert_array_equal(cached.indices, again.indices)
    np.testing.assert_array_equal(cached.data, again.data)
