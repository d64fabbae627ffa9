"""Energies are invariant under rigid motions; gradients and Hessians rotate with them, and
the rigid modes act on the Hessian as the invariance dictates."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.terms import GroundBarrier, Hinges, Membrane, Shell, Springs
from tests.fd import assemble, energy, grid_mesh, laminate_stiffness, shell_elements

rng = np.random.default_rng(3)

R = Rotation.from_rotvec([0.4, -1.2, 0.7]).as_matrix()
T = np.array([3.0, -2.0, 0.5])


def _springs():
    X = rng.normal(size=(6, 3))
    return [Springs([0, 1, 2], [3, 4, 5], [0.5, 1.0, 1.5], [1.0, 2.0, 3.0])], X


def _membrane():
    rest = rng.uniform(-1, 1, size=(6, 2))
    faces = np.array([[0, 1, 2], [2, 3, 4], [1, 4, 5]])
    for f in faces:
        a, b, c = rest[f]
        if (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0] < 0:
            f[[1, 2]] = f[[2, 1]]
    Q = np.array([[8.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 0.7]])
    return [Membrane(faces, rest, Q, [0.3, 1.1, 2.0], [-0.02, 0.0, 0.0])], rng.normal(size=(6, 3))


def _bent(V, amp=0.3):
    X = np.c_[V, amp * np.sin(V[:, 0]) * V[:, 1]]
    return X + rng.normal(size=X.shape) * 0.05


def _hinges():
    V, F = grid_mesh(2, 2, h=0.6)
    return [Hinges.from_mesh(V, F, 1.5, rest_angle=0.2)], _bent(V)


def _shell(s_star=(0.01, -0.02, 0.0, 0.4, -0.3, 0.1), noise=0.05):
    V, F = grid_mesh(2, 2, h=0.6)
    el, rest = shell_elements(V, F)
    term = Shell(el, V[F], laminate_stiffness(0.3), np.array(s_star), np.full(len(F), 1e-3))
    X = np.c_[rest, 0.3 * np.sin(rest[:, 0]) * rest[:, 1]]
    return [term], X + rng.normal(size=X.shape) * noise


def _laminate_system():
    """The shell with its director springs and the hinges of the same mesh."""
    [shell], X = _shell()
    V, F = grid_mesh(2, 2, h=0.6)
    el = shell.elements
    g = el[:, 3:].ravel()
    ends = np.c_[el[:, [1, 2, 0]].ravel(), el[:, [2, 0, 1]].ravel()]
    springs = Springs(np.r_[g, g], np.r_[ends[:, 0], ends[:, 1]], 0.5, 2.0)
    return [shell, springs, Hinges.from_mesh(V, F, 0.1)], X


BUILDERS = {"springs": _springs, "membrane": _membrane, "hinges": _hinges, "shell": _shell,
            "laminate_system": _laminate_system}


def rigid_modes(X):
    """Three translations and three infinitesimal rotations about the centroid, (6, n, 3)."""
    c = X.mean(axis=0)
    modes = [np.broadcast_to(np.eye(3)[k], X.shape) for k in range(3)]
    modes += [np.cross(np.eye(3)[k], X - c) for k in range(3)]
    return np.array(modes)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_rigid_invariance(name):
    terms, X = BUILDERS[name]()
    Y = X @ R.T + T
    eX, gX, HX = assemble(terms, X)
    eY, gY, HY = assemble(terms, Y)
    assert np.isclose(eX, eY, rtol=1e-12)
    gs, Hs = np.abs(gX).max(), np.abs(HX).max()
    np.testing.assert_allclose(gX @ R.T, gY, atol=1e-11 * gs)
    Rb = np.kron(np.eye(len(X)), R)
    np.testing.assert_allclose(Rb @ HX @ Rb.T, HY, atol=1e-11 * Hs)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_rigid_modes_and_hessian(name):
    """Translations: zero net force, H t = 0. Rotations about omega: zero net torque, and
    (H r_omega)_a = omega x g_a, so the rotations are null modes where g = 0."""
    terms, X = BUILDERS[name]()
    _, g, H = assemble(terms, X)
    scale = np.abs(H).max() * np.abs(X).max() + np.abs(g).max()
    np.testing.assert_allclose(g.sum(axis=0), 0.0, atol=1e-12 * np.abs(g).max())
    np.testing.assert_allclose(np.cross(X, g).sum(axis=0), 0.0,
                               atol=1e-12 * np.abs(g).max() * np.abs(X).max())
    modes = rigid_modes(X)
    for k in range(3):
        np.testing.assert_allclose(H @ modes[k].ravel(), 0.0, atol=1e-12 * scale)
        omega = np.eye(3)[k]
        np.testing.assert_allclose((H @ modes[3 + k].ravel()).reshape(X.shape),
                                   np.cross(omega, g), atol=1e-12 * scale)


@pytest.mark.parametrize("name", ["shell", "hinges"])
def test_rigid_modes_null_at_rest(name):
    """At a stationary state (flat, natural shape flat) all six rigid modes are null."""
    if name == "shell":
        terms, X = _shell(s_star=np.zeros(6), noise=0.0)
        X[:, 2] = 0.0
    else:
        V, F = grid_mesh(2, 2, h=0.6)
        terms, X = [Hinges.from_mesh(V, F, 1.5)], np.c_[V, np.zeros(len(V))]
    X = X @ R.T + T
    _, g, H = assemble(terms, X)
    np.testing.assert_allclose(g, 0.0, atol=1e-13)
    modes = rigid_modes(X).reshape(6, -1)
    assert np.abs(H @ modes.T).max() < 1e-12 * np.abs(H).max() * np.abs(X).max()


def test_ground_barrier_vertical_invariance():
    """Invariant under horizontal translations and rotations about z, not under a tilt."""
    X = np.c_[rng.normal(size=(5, 2)), -0.3 + rng.uniform(0.01, 0.09, 5)]
    term = GroundBarrier(np.arange(5), -0.3, 0.1, 2.0)
    Rz = Rotation.from_rotvec([0.0, 0.0, 1.1]).as_matrix()
    Y = X @ Rz.T + np.array([0.7, -1.3, 0.0])
    eX, gX, HX = assemble(term, X)
    eY, gY, HY = assemble(term, Y)
    assert np.isclose(eX, eY, rtol=1e-13)
    np.testing.assert_allclose(gX @ Rz.T, gY, atol=1e-13 * np.abs(gX).max())
    Rb = np.kron(np.eye(5), Rz)
    np.testing.assert_allclose(Rb @ HX @ Rb.T, HY, atol=1e-13 * np.abs(HX).max())
    tilt = Rotation.from_rotvec([0.05, 0.0, 0.0]).as_matrix()
    assert not np.isclose(energy(term, X @ tilt.T), eX, rtol=1e-6)


def test_membrane_independent_of_mesh_edges():
    """Same square, same material, two different diagonals: identical response to a
    homogeneous deformation (no dependence on edge directions)."""
    rest = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    Q = np.array([[10.0, 0.3, 0.0], [0.3, 1.0, 0.0], [0.0, 0.0, 0.5]])
    Fm = np.array([[1.1, 0.2], [0.05, 0.95], [0.1, -0.2]])  # 3x2 homogeneous map
    X = (Fm @ rest.T).T
    energies = [energy(Membrane(faces, rest, Q, np.deg2rad(30.0)), X)
                for faces in ([[0, 1, 2], [0, 2, 3]], [[0, 1, 3], [1, 2, 3]])]
    assert np.isclose(energies[0], energies[1], rtol=1e-12)


def test_hinge_angles_flip_under_reflection():
    [term], X = _hinges()
    M = np.diag([1.0, 1.0, -1.0])
    assert np.abs(term.angles(X)).min() > 1e-3
    np.testing.assert_allclose(term.angles(X @ M), -term.angles(X), atol=1e-12)
    assert np.isclose(energy(term, (X @ R.T) @ M), energy(Hinges(term.elements, term.k,
                                                                 -term.rest_angle), X),
                      rtol=1e-12)
