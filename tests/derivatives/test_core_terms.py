"""Springs, anchors, loads and membranes: energies against direct formulas, gradients and
Hessians against central differences, at generic and near-degenerate configurations."""

import numpy as np
import pytest

from solver.terms import Anchors, Loads, Membrane, Springs
from tests.fd import check_term_derivatives

rng = np.random.default_rng(7)


def random_X(n, scale=1.0):
    return rng.normal(size=(n, 3)) * scale


# -- springs ----------------------------------------------------------------------------
def _springs(X, rest_factor, rest=None):
    i = np.array([0, 1, 2, 3, 4, 0, 2])
    j = np.array([1, 2, 3, 4, 5, 3, 5])
    L = np.linalg.norm(X[j] - X[i], axis=1)
    k = rng.uniform(0.5, 3.0, size=len(i))
    return Springs(i, j, rest_factor * L if rest is None else rest, k)


@pytest.mark.parametrize("rest_factor", [0.3, 0.999, 1.0, 2.5])
def test_springs(rest_factor):
    """Stretched, near rest, at rest (zero gradient: absolute error), compressed."""
    X = random_X(6)
    term = _springs(X, rest_factor)
    d = X[term.elements[:, 1]] - X[term.elements[:, 0]]
    ref = 0.5 * term.k * (np.linalg.norm(d, axis=1) - term.rest) ** 2
    np.testing.assert_allclose(term.evaluate(X, order=0).energy, ref, rtol=1e-14)
    check_term_derivatives(term, X, g_floor=1.0 if rest_factor == 1.0 else None)


@pytest.mark.parametrize("rest", [0.0, 0.7])
def test_springs_nearly_zero_length(rest):
    """Lengths of about 3e-3: the transverse stiffness k (L - rest) / L is about 200 k for
    rest 0.7; with rest 0 the energy is smooth, 1/2 k |d|^2."""
    X = random_X(6)
    X[1:] = X[0] + np.cumsum(rng.normal(size=(5, 3)), axis=0) * 3e-3 / np.sqrt(3)
    check_term_derivatives(_springs(X, None, rest=np.full(7, rest)), X, h=1e-7)


# -- anchors and loads ------------------------------------------------------------------
@pytest.mark.parametrize("at_target", [False, True])
def test_anchors(at_target):
    X = random_X(4)
    targets = X[[0, 2]].copy() if at_target else rng.normal(size=(2, 3))
    term = Anchors([0, 2], targets, [1.0, 5.0])
    ref = 0.5 * np.array([1.0, 5.0]) * np.sum((X[[0, 2]] - targets) ** 2, axis=1)
    np.testing.assert_allclose(term.evaluate(X, order=0).energy, ref, rtol=1e-14)
    check_term_derivatives(term, X)


def test_loads():
    X = random_X(4)
    f = rng.normal(size=(2, 3))
    term = Loads([1, 3], f)
    np.testing.assert_allclose(term.evaluate(X, order=0).energy, -np.sum(f * X[[1, 3]], axis=1),
                               rtol=1e-14)
    check_term_derivatives(term, X)


# -- membranes --------------------------------------------------------------------------
Q = np.array([[10.0, 0.9, 0.0], [0.9, 2.0, 0.0], [0.0, 0.0, 1.3]])


def _membrane(rest=None, faces=None):
    if rest is None:
        rest = rng.uniform(-1, 1, size=(5, 2))
        faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [1, 3, 4]])
    faces = np.array(faces)
    for f in faces:  # make rest triangles CCW
        a, b, c = rest[f]
        if (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0] < 0:
            f[[1, 2]] = f[[2, 1]]
    ang = rng.uniform(0, np.pi, size=len(faces))
    E0 = rng.uniform(-0.05, 0.0, size=(len(faces), 3))
    return Membrane(faces, rest, Q, ang, E0), rest, ang, E0


def membrane_reference(term, rest, ang, E0, X):
    """Green strain from F = Ds Dm^-1, rotated to the fiber frame as a tensor."""
    out = []
    for f, a, e0 in zip(term.elements, ang, E0, strict=True):
        Dm = np.column_stack([rest[f[1]] - rest[f[0]], rest[f[2]] - rest[f[0]]])
        Fd = np.column_stack([X[f[1]] - X[f[0]], X[f[2]] - X[f[0]]]) @ np.linalg.inv(Dm)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])  # fiber axes
        Em = R.T @ (0.5 * (Fd.T @ Fd - np.eye(2))) @ R
        d = np.array([Em[0, 0], Em[1, 1], 2 * Em[0, 1]]) - e0
        out.append(0.5 * abs(np.linalg.det(Dm)) * 0.5 * (d @ Q @ d))
    return np.array(out)


@pytest.mark.parametrize("case", ["stretched", "sheared", "inverted", "large_strain"])
def test_membrane(case):
    term, rest, ang, E0 = _membrane()
    X = np.c_[rest, np.zeros(len(rest))]
    if case == "stretched":
        X = X * 1.3 + rng.normal(size=X.shape) * 0.1
    elif case == "sheared":
        X[:, 0] += 0.8 * X[:, 1]
        X[:, 2] = rng.normal(size=len(X)) * 0.3
    elif case == "inverted":  # mirrored: every triangle inverted
        X[:, 0] *= -1
        X += rng.normal(size=X.shape) * 0.05
    else:  # stretches of 3 and 1/3
        X = X @ np.diag([3.0, 1.0 / 3.0, 1.0]) + rng.normal(size=X.shape) * 0.1
    np.testing.assert_allclose(term.evaluate(X, order=0).energy,
                               membrane_reference(term, rest, ang, E0, X), rtol=1e-12)
    check_term_derivatives(term, X)


def test_membrane_sliver_rest():
    """Rest triangles of aspect ratio 1/100: shape-function gradients of 100."""
    rest = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.01], [0.52, -0.012]])
    term, rest, ang, E0 = _membrane(rest, [[0, 1, 2], [0, 3, 1]])
    X = np.c_[rest, np.zeros(4)] + rng.normal(size=(4, 3)) * 1e-3
    np.testing.assert_allclose(term.evaluate(X, order=0).energy,
                               membrane_reference(term, rest, ang, E0, X), rtol=1e-12)
    check_term_derivatives(term, X, h=1e-8)


def test_membrane_collapsed_deformed():
    """Deformed triangles within 1e-5 of a segment."""
    term, rest, ang, E0 = _membrane(np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 0.8], [0.6, -0.7]]),
                                    [[0, 1, 2], [0, 3, 1]])
    X = np.zeros((4, 3))
    X[:, 0] = [0.0, 1.0, 0.4, 0.7]
    X[:, 1:] = rng.normal(size=(4, 2)) * 1e-5
    check_term_derivatives(term, X, h=1e-7)


@pytest.mark.parametrize("rest_factor", [0.3, 0.999, 1.0, 2.5])
def test_springs_closed_form_projection_matches_eigh(rest_factor):
    """The springs' closed-form PSD projection (``Evaluation.projected``) equals the
    generic one: the element Hessians' eigenvalues clamped at zero by eigh."""
    X = random_X(6)
    term = _springs(X, rest_factor)
    term.k[0] = 0.0  # a zero stiffness: all of that block's eigenvalues are zero
    ev = term.evaluate(X)
    w, V = np.linalg.eigh(ev.hessian)
    ref = np.einsum("mij,mj,mkj->mik", V, np.maximum(w, 0.0), V)
    scale = np.max(np.abs(ev.hessian))
    np.testing.assert_allclose(ev.projected(), ref, rtol=0, atol=1e-12 * scale)
    assert np.all(np.linalg.eigvalsh(ev.projected()) >= -1e-12 * scale)
