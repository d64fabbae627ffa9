"""Laminate shell term: energy against an independent evaluation, gradient and Hessian
against central differences, at generic and near-degenerate configurations."""

import numpy as np
import pytest

from solver.terms import Shell
from solver.terms.material import QuadraticLaminate, ShellMaterial
from tests.fd import (
    check_term_derivatives,
    grid_mesh,
    laminate_stiffness,
    rotate_about,
    shell_elements,
)

rng = np.random.default_rng(2024)

S_STAR = np.array([0.02, -0.01, 0.005, 0.3, -0.2, 0.1])


def shell_on(V, F, s_star=S_STAR, angle=0.4, frustration=None):
    """Shell term over mesh (V, F) and the flat rest configuration of all its vertices."""
    el, rest = shell_elements(V, F)
    m = len(F)
    f = rng.uniform(0.0, 0.01, m) if frustration is None else frustration
    term = Shell(el, np.asarray(V, float)[F], laminate_stiffness(angle), s_star, f)
    return term, np.c_[rest, np.zeros(len(rest))]


def one_face(rest_tri=((0.0, 0.0), (1.0, 0.1), (0.3, 0.9))):
    return shell_on(np.array(rest_tri), np.array([[0, 1, 2]]))


def reference_energy(term, X):
    """Element loop, written from the formulas of solver.terms.midedge, not its code."""
    total = 0.0
    for e, el in enumerate(term.elements):
        x = X[el]
        r = term.kinematics.rest[e]
        G = np.linalg.inv(np.column_stack([r[1] - r[0], r[2] - r[0]]))  # d(s, t)/dX
        Fd = np.column_stack([x[1] - x[0], x[2] - x[0]]) @ G
        Eg = 0.5 * (Fd.T @ Fd - np.eye(2))
        eps = np.array([Eg[0, 0], Eg[1, 1], 2 * Eg[0, 1]])
        m = []
        for i in range(3):
            a, b, g = x[(i + 1) % 3], x[(i + 2) % 3], x[3 + i]
            n = np.cross(b - a, g - a)
            sigma = 1.0 if el[(i + 1) % 3] < el[(i + 2) % 3] else -1.0
            m.append(sigma * n / np.linalg.norm(n))
        e1, e2 = x[1] - x[0], x[2] - x[0]
        II = np.array([[2 * (m[1] - m[0]) @ e1, (m[1] - m[0]) @ e2 + (m[2] - m[0]) @ e1],
                       [0.0, 2 * (m[2] - m[0]) @ e2]])
        II[1, 0] = II[0, 1]
        Km = G.T @ II @ G
        s = np.r_[eps, Km[0, 0], Km[1, 1], 2 * Km[0, 1]]
        d = s - term.s_star[e]
        total += term.kin.area[e] * (0.5 * d @ term.C[e] @ d + term.frustration[e])
    return total


def test_energy_matches_reference():
    V, F = grid_mesh(2, 2, h=0.5)
    term, X = shell_on(V, F)
    X = X + rng.normal(size=X.shape) * 0.1
    assert np.isclose(term.energy(X), reference_energy(term, X), rtol=1e-12)
    ev = term.evaluate(X, order=2)
    np.testing.assert_allclose(ev.energy, term.evaluate(X, order=0).energy, rtol=1e-14)


def test_flat_rest_state():
    """With s* = 0 the flat panel is a minimum: energy = sum A f, zero gradient, PSD Hessian."""
    V, F = grid_mesh(2, 1, h=0.7)
    term, X = shell_on(V, F, s_star=np.zeros(6))
    ev = term.evaluate(X)
    assert np.isclose(ev.energy.sum(), term.kin.area @ term.frustration, rtol=1e-14)
    np.testing.assert_allclose(ev.gradient, 0.0, atol=1e-14)
    assert np.linalg.eigvalsh(ev.hessian).min() > -1e-12


def _patch(noise, bend=0.0):
    V, F = grid_mesh(2, 2, h=0.5)
    term, X = shell_on(V, F)
    x, y = X[:, 0] - 0.5, X[:, 1] - 0.5
    X[:, 2] = bend * (x * x - 0.5 * y * y + 0.3 * x * y)
    return term, X + rng.normal(size=X.shape) * noise


def _sharp_fold(angle):
    """Two faces folded about their shared edge by ``angle`` (pi: folded flat onto each
    other); the shared edge's director at half the fold, as in a smooth crease."""
    V = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    term, X = shell_on(V, F)
    a, b = X[0].copy(), X[2].copy()
    second = [3]  # vertex 3 and the directors of edges (2, 3), (0, 3) follow face 2
    for el in term.elements:
        for i in range(3):
            lo_hi = {el[(i + 1) % 3], el[(i + 2) % 3]}
            if lo_hi == {0, 2}:
                shared = el[3 + i]
            elif 3 in lo_hi:
                second.append(el[3 + i])
    X[second] = rotate_about(X[second], a, b, angle)
    X[shared] = rotate_about(X[shared], a, b, angle / 2)
    return term, X + rng.normal(size=X.shape) * 1e-3


def _director_rotated(phi):
    """One face, each director rotated about its edge by about ``phi`` (pi/2: the mid-edge
    normals lie nearly in the face plane)."""
    term, X = one_face()
    for i, sign in enumerate((1.0, -1.0, 1.0)):
        el = term.elements[0]
        a, b = X[el[(i + 1) % 3]], X[el[(i + 2) % 3]]
        X[el[3 + i]] = rotate_about(X[el[3 + i]], a, b, sign * phi + 0.01 * i)
    return term, X + rng.normal(size=X.shape) * 1e-3


def _director_near_edge(delta):
    """One face whose directors sit ``delta`` from their edges' lines (sliver director
    triangles: the mid-edge normals' derivatives grow like 1 / delta)."""
    term, X = one_face()
    el = term.elements[0]
    for i in range(3):
        a, b = X[el[(i + 1) % 3]], X[el[(i + 2) % 3]]
        t = (b - a) / np.linalg.norm(b - a)
        off = np.cross([0.0, 0.0, 1.0], t)
        X[el[3 + i]] = a + 0.4 * (b - a) + delta * (np.cos(0.3 * i) * off + np.sin(0.3 * i) * np.r_[0, 0, 1])
    return term, X + rng.normal(size=X.shape) * 0.05 * delta


def _sliver_rest():
    """Rest triangle of aspect ratio 1/50 (large shape-function gradients)."""
    term, X = one_face(((0.0, 0.0), (1.0, 0.0), (0.45, 0.02)))
    return term, X + rng.normal(size=X.shape) * 2e-3


def _collinear_deformed():
    """Deformed triangle collapsed to within 1e-4 of a segment (strong compression)."""
    term, X = one_face()
    X[2] = 0.5 * (X[0] + X[1]) + np.array([0.0, 1e-4, 2e-5])
    return term, X


def _large_strain():
    term, X = _patch(0.02, bend=1.0)
    Fm = np.array([[2.5, 0.6, 0.0], [0.0, 0.4, 0.0], [0.3, 0.0, 1.0]])
    return term, X @ Fm.T


CASES = {
    # name: (build, FD step); steps ~1e-5 of the smallest length a derivative sees
    "random": (lambda: _patch(0.15), 1e-6),
    "curved": (lambda: _patch(0.02, bend=0.8), 1e-6),
    "near_flat": (lambda: _patch(1e-5), 1e-6),
    "sharp_fold": (lambda: _sharp_fold(np.deg2rad(170.0)), 1e-6),
    "director_in_face_plane": (lambda: _director_rotated(np.pi / 2 - 1e-3), 1e-6),
    "director_near_edge": (lambda: _director_near_edge(1e-3), 1e-8),
    "sliver_rest_triangle": (_sliver_rest, 1e-7),
    "collinear_deformed": (_collinear_deformed, 1e-7),
    "large_strain": (_large_strain, 1e-6),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fd(case):
    build, h = CASES[case]
    term, X = build()
    check_term_derivatives(term, X, h=h)


@pytest.mark.parametrize("load", [0.0, 0.37])
def test_fd_under_load_scaling(load):
    term, X = _patch(0.1)
    term.set_load(load)
    np.testing.assert_allclose(term.s_star, load * term._full[0])
    np.testing.assert_allclose(term.frustration, load**2 * term._full[1])
    check_term_derivatives(term, X)


class _StiffeningLaw(ShellMaterial):
    """psi = 1/2 d^T C d + beta/4 (d . d)^2, d = s - s*: a non-constant d^2 psi."""

    def __init__(self, C, s_star, beta):
        self.C, self.s_star, self.beta = C, s_star, beta

    def evaluate(self, s, order=2, rows=None):
        d = s - self.s_star
        dd = np.einsum("mi,mi->m", d, d)
        psi = 0.5 * np.einsum("mi,ij,mj->m", d, self.C, d) + 0.25 * self.beta * dd**2
        if order == 0:
            return psi, None, None
        grad = d @ self.C + self.beta * dd[:, None] * d
        hess = None
        if order == 2:
            hess = self.C + self.beta * (dd[:, None, None] * np.eye(6)
                                         + 2 * d[:, :, None] * d[:, None, :])
        return psi, grad, hess


@pytest.mark.parametrize("case", ["random", "sharp_fold", "director_in_face_plane"])
def test_fd_other_material(case):
    """The chain rule holds for a material law whose Hessian depends on s."""
    build, h = CASES[case]
    base, X = build()
    law = _StiffeningLaw(laminate_stiffness(1.1), S_STAR, beta=50.0)
    term = Shell(base.elements, base.kinematics.rest, material=law)
    check_term_derivatives(term, X, h=h)


def test_chunks_change_nothing(monkeypatch):
    import solver.terms.shell as shell_mod

    term, X = _patch(0.1, bend=0.5)
    ref = term.evaluate(X)
    monkeypatch.setattr(shell_mod, "_CHUNK", 3)
    ev = term.evaluate(X)
    np.testing.assert_allclose(ev.energy, ref.energy, rtol=1e-15)
    np.testing.assert_allclose(ev.gradient, ref.gradient, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ev.hessian, ref.hessian, rtol=0, atol=1e-12)
    np.testing.assert_allclose(term.evaluate(X, order=1).gradient, ref.gradient, atol=1e-14)


def test_public_attributes():
    """The attributes the model, continuation and analysis code read."""
    term, X = _patch(0.1)
    m = term.n_elements
    assert term.C.shape == (m, 6, 6) and term.s_star.shape == (m, 6)
    assert term.frustration.shape == (m,) and term.kin.area.shape == (m,)
    assert term.kin.b.shape == (m, 3, 2) and term.elements.shape == (m, 6)
    s = term._measures(X[term.elements], 0)[0]
    np.testing.assert_allclose(s[:, 3:], term.curvature(X))
    np.testing.assert_allclose(s[:, :3], term.strain(X))
    assert isinstance(term.material, QuadraticLaminate)
    with pytest.raises(ValueError, match="material"):
        Shell(term.elements, term.kinematics.rest)
