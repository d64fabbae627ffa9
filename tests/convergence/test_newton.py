"""Newton convergence: quadratic near the minimum, robust far from it, free bodies."""

import numpy as np
import pytest
import scipy.sparse as sp

from solver import System, minimize
from solver.core.linalg import HAVE_CHOLMOD, Factorizer, NotPositiveDefinite, available_backends
from solver.terms import Anchors, Loads, Membrane, Springs


def sagging_net(m=12, slack=1.0, g=0.05):
    """m x m grid of springs, corners anchored, uniform gravity."""
    n = m * m
    idx = np.arange(n).reshape(m, m)
    i = np.r_[idx[:, :-1].ravel(), idx[:-1, :].ravel()]
    j = np.r_[idx[:, 1:].ravel(), idx[1:, :].ravel()]
    s = System(n)
    s.add(Springs(i, j, slack, 1.0))
    corners = [idx[0, 0], idx[0, -1], idx[-1, 0], idx[-1, -1]]
    P = np.c_[np.meshgrid(np.arange(m), np.arange(m))[0].ravel(),
              np.meshgrid(np.arange(m), np.arange(m))[1].ravel(), np.zeros(n)].astype(float)
    s.add(Anchors(corners, P[corners], 1e3))
    s.add(Loads(np.arange(n), np.tile([0, 0, -g], (n, 1))))
    return s, P


def test_quadratic_convergence_visible_in_history():
    s, P = sagging_net()
    r = minimize(s, P, tol=1e-10)
    assert r.success, r.message
    res = [h["residual"] for h in r.history]
    # final steps: r_{k+1} <= C r_k^2 (a linear method would give r_{k+1} ~ c r_k)
    # both residuals above the round-off floor (the last, 2.7e-12, is that floor: the
    # same from any path to this equilibrium)
    tail = [(a, b) for a, b in zip(res[:-1], res[1:], strict=True)
            if 1e-7 < a < 1e-2 and b > 1e-11]
    assert tail, res
    for a, b in tail[-2:]:
        assert b <= 50 * a**2 + 1e-13, res
    assert r.history[-1]["regularization"] == "none"


def truss_cantilever(m=20, P=0.02):
    """Planar truss (two chords and diagonals), left end anchored, tip load down:
    the bottom chord ends in compression at equilibrium."""
    x = np.arange(m + 1, dtype=float)
    top = np.arange(m + 1)
    bot = top + m + 1
    X = np.r_[np.c_[x, np.ones(m + 1), np.zeros(m + 1)], np.c_[x, np.zeros(m + 1), np.zeros(m + 1)]]
    i = np.r_[top[:-1], bot[:-1], top, top[:-1]]
    j = np.r_[top[1:], bot[1:], bot, bot[1:]]
    L = np.linalg.norm(X[j] - X[i], axis=1)
    s = System(len(X))
    s.add(Springs(i, j, L, 1.0))
    s.add(Anchors([top[0], bot[0]], X[[top[0], bot[0]]], 1e2))
    s.add(Loads([top[-1]], [[0, -P, 0]]))
    fixed = np.zeros(X.shape, dtype=bool)
    fixed[:, 2] = True
    return s, X, fixed


def test_projected_hessian_loses_quadratic_convergence_on_compressed_springs():
    """At equilibrium the bottom chord is compressed, so its element Hessians are
    indefinite (negative geometric stiffness) while the global Hessian is positive
    definite. Newton with the exact Hessian converges quadratically; projecting every
    element to PSD changes the model at the solution and converges only linearly."""
    s, X, fixed = truss_cantilever()
    exact = minimize(s, X, tol=1e-10, max_iter=500, fixed=fixed)
    proj = minimize(s, X, tol=1e-10, max_iter=500, fixed=fixed, hessian="projected")
    assert exact.success and proj.success, (exact.message, proj.message)
    ev = s.terms[0].evaluate(exact.x)
    assert np.any(np.linalg.eigvalsh(ev.hessian)[:, 0] < -1e-8)  # compressed members
    assert exact.nit < proj.nit
    np.testing.assert_allclose(exact.x, proj.x, atol=1e-7)


def _free_sheet(m=6, shrink=0.0):
    g = np.linspace(0, 1, m)
    X, Y = np.meshgrid(g, g)
    rest = np.c_[X.ravel(), Y.ravel()]
    idx = np.arange(m * m).reshape(m, m)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.r_[np.c_[a, b, c], np.c_[a, c, d]]
    s = System(m * m)
    Q = np.array([[5.0, 0.3, 0], [0.3, 1.0, 0], [0, 0, 0.6]])
    s.add(Membrane(faces, rest, Q, 0.4, [shrink, 0, 0]))
    return s, rest


def test_free_floating_body_converges_without_drift():
    s, rest = _free_sheet()
    assert s.is_free_floating
    rng = np.random.default_rng(0)
    X0 = np.c_[rest * 1.2, 0.05 * rng.normal(size=len(rest))]
    r = minimize(s, X0, tol=1e-10)
    assert r.success, r.message
    assert r.energy < 1e-18
    # no drift: the held 3-2-1 vertex stays where it started
    held_vertex = np.argmin(np.sum((X0 - X0.mean(0)) ** 2, axis=1))
    np.testing.assert_allclose(r.x[held_vertex], X0[held_vertex], atol=1e-12)
    # every triangle back at its rest shape (a membrane alone may fold along edges)
    faces = s.terms[0].elements
    for a, b in [(0, 1), (1, 2), (2, 0)]:
        L = np.linalg.norm(r.x[faces[:, a]] - r.x[faces[:, b]], axis=1)
        L0 = np.linalg.norm(rest[faces[:, a]] - rest[faces[:, b]], axis=1)
        np.testing.assert_allclose(L, L0, atol=1e-8)


def test_callback_cancels():
    s, P = sagging_net()
    seen = []

    def cb(info):
        seen.append(info["iteration"])
        return info["iteration"] >= 2

    r = minimize(s, P, callback=cb)
    assert r.status == "cancelled" and not r.success
    assert seen == [1, 2]


def test_stall_is_honest_and_returns_finite_best_iterate():
    """An energy that becomes non-finite beyond a barrier: the solver backtracks."""

    class Wall(Springs):
        def evaluate(self, X, order=2):
            ev = super().evaluate(X, order)
            if np.any(X[:, 0] > 2.0):
                ev.energy = ev.energy + np.inf
            return ev

    s = System(2)
    s.add(Wall([0], [1], 5.0, 1.0))
    s.add(Anchors([0], [[0, 0, 0]], 1.0))
    r = minimize(s, np.array([[0, 0, 0], [1.0, 0, 0]]), max_iter=50)
    assert np.all(np.isfinite(r.x)) and np.isfinite(r.energy)
    assert r.status in ("converged", "stalled", "max_iterations")


@pytest.mark.parametrize("backend", available_backends())
def test_backends_detect_indefinite(backend):
    A = sp.csr_matrix(np.array([[2.0, 1.0, 0], [1.0, 2.0, 0], [0, 0, 1.0]]))
    solve = Factorizer(backend).factor(A)
    np.testing.assert_allclose(A @ solve(np.ones(3)), np.ones(3))
    with pytest.raises(NotPositiveDefinite):
        Factorizer(backend).factor(sp.csr_matrix(np.diag([1.0, -1.0, 2.0])))


@pytest.mark.parametrize("backend", available_backends())
def test_fallback_and_accelerated_backends_agree(backend):
    s, P = sagging_net(m=8)
    r = minimize(s, P, tol=1e-11, linear_solver=backend)
    ref = minimize(s, P, tol=1e-11, linear_solver="superlu")
    assert r.success and ref.success
    np.testing.assert_allclose(r.x, ref.x, atol=1e-9)


def test_missing_cholmod_is_a_clear_error():
    if HAVE_CHOLMOD:
        pytest.skip("CHOLMOD installed")
    with pytest.raises(ValueError, match="scikit-sparse"):
        Factorizer("cholmod")


def von_mises_truss(half_span=0.6, rest=1.0):
    """Two springs from held supports at x = -+half_span to a free apex, all on a line.

    Straight, both springs are compressed (rest length > half-span): by symmetry the net
    force on the apex is zero, and its transverse stiffness is negative, so the straight
    truss is a saddle. The minima are the two buckled states with the apex at
    y = +-sqrt(rest^2 - half_span^2), springs at rest length, energy 0. The truss is kept
    in the xy plane (z held) so that those minima are isolated."""
    X = np.array([[-half_span, 0.0, 0.0], [0.0, 0.0, 0.0], [half_span, 0.0, 0.0]])
    s = System(3)
    s.add(Springs([0, 1], [1, 2], rest, 1.0))
    fixed = np.zeros((3, 3), dtype=bool)
    fixed[[0, 2]] = True
    fixed[1, 2] = True
    return s, X, fixed


def test_saddle_start_escapes_to_a_stable_buckled_state():
    s, X, fixed = von_mises_truss()
    r = minimize(s, X, fixed=fixed, tol=1e-10)
    assert r.history[0]["residual"] == 0.0  # the start is an exact equilibrium
    assert r.success and r.stable is True, r.message
    assert "left a saddle point" in r.message
    assert [h["regularization"] for h in r.history].count("saddle-escape") == 1
    assert abs(r.x[1, 1]) == pytest.approx(0.8, rel=1e-9)
    assert r.x[1, 0] == pytest.approx(0.0, abs=1e-9)
    assert r.energy < 1e-18
    again = minimize(s, X, fixed=fixed, tol=1e-10)
    np.testing.assert_array_equal(again.x, r.x)  # the escape is deterministic


def test_fun_is_the_final_energy():
    s, P = sagging_net(m=6)
    for r in (minimize(s, P), minimize(s, P, max_iter=2), minimize(s, P, check_stability=False)):
        assert r.fun == r.energy
        assert r.fun == pytest.approx(s.energy(r.x), rel=1e-12)


def test_lowest_eigenpair_near_a_bifurcation_is_found_quickly():
    """A spectrum whose lowest eigenvalues are ~1e-9 of the largest (a soft mode at a
    pitchfork): seen from the shift -max|diag| they are clustered and ARPACK crawled for
    minutes on the +-45 strip; the small shift finds the negative one."""
    from solver.core.stability import lowest_eigenpair

    rng = np.random.default_rng(3)
    n = 600
    w = np.concatenate([[-2e-9, 5e-9, 3e-8], np.geomspace(1e-6, 1.0, n - 3)]) * 3e5
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    H = sp.csr_matrix((Q * w) @ Q.T)
    lam, v, scale = lowest_eigenpair(H)
    assert scale == pytest.approx(np.max(np.abs(H.diagonal())))
    assert lam == pytest.approx(w[0], rel=1e-6)
    assert abs(v @ Q[:, 0]) == pytest.approx(1.0, abs=1e-6)


def test_lowest_eigenpair_of_a_strongly_indefinite_matrix_is_the_lowest():
    """Far below zero the small shift's three nearest are not the lowest: -max|diag| is."""
    from solver.core.stability import lowest_eigenpair

    w = np.concatenate([[-5.0, -1e-3], np.linspace(1e-4, 1e-3, 5), np.linspace(1.0, 10.0, 93)])
    lam, v, _ = lowest_eigenpair(sp.diags(w).tocsr())
    assert lam == pytest.approx(-5.0, rel=1e-9)
    assert abs(v[0]) == pytest.approx(1.0, abs=1e-9)
