"""The second-order step correction: the shell's remainder force against central
differences of its measures, and the System's sum of it.

For a step P the remainder of the measures is r = s(x + P) - s(x) - J P; its force is
A J^T C r (:meth:`solver.terms.Shell.remainder_force`). For a short step, r is the
second directional derivative 1/2 d^2/de^2 s(x + e P) at e = 0 up to O(|P|^3): written
here with central differences of the measures, not with the term's code.
"""

import numpy as np

from solver import System
from solver.terms import Loads
from tests.derivatives.test_shell import shell_on
from tests.fd import grid_mesh

rng = np.random.default_rng(7)


def curved_shell():
    V, F = grid_mesh(3, 3)
    V = V + 0.1 * rng.uniform(-1, 1, V.shape)  # an irregular rest mesh
    term, X = shell_on(V, F)
    X = X + 0.05 * rng.standard_normal(X.shape)  # a generic, non-flat configuration
    return term, X


def remainder_by_differences(term, X, P, h=1e-3):
    """1/2 A J^T C d^2 s(x + e P)/de^2 at e = 0, per element (m, 18)."""
    el = term.elements
    s = [term.kinematics.measures(X[el] + e * P[el], 0)[0] for e in (-h, 0.0, h)]
    d2 = (s[0] - 2 * s[1] + s[2]) / (h * h)
    _, J, _ = term.kinematics.measures(X[el], 1)
    w = term.kin.area[:, None] * np.einsum("mij,mj->mi", term.C, 0.5 * d2)
    return np.einsum("mvd,mv->md", J, w)


def test_remainder_force_is_second_order_in_the_step():
    term, X = curved_shell()
    P = rng.standard_normal(X.shape)
    for eps in (1e-3, 1e-4):
        f = term.remainder_force(X, eps * P).reshape(len(term.elements), -1)
        ref = eps**2 * remainder_by_differences(term, X, P)
        err = np.linalg.norm(f - ref) / np.linalg.norm(ref)
        assert err < 5 * eps, (eps, err)  # relative error O(eps): the next term is O(eps^3)


def test_remainder_force_vanishes_for_a_rigid_translation():
    term, X = curved_shell()
    f = term.remainder_force(X, np.tile([0.3, -0.2, 0.5], (len(X), 1)))
    assert np.abs(f).max() < 1e-12 * np.abs(term.C).max()


def test_system_sums_remainder_forces_and_knows_who_corrects():
    term, X = curved_shell()
    plain = System(len(X))
    plain.add(Loads([0], [[0.0, 0.0, -1.0]]))  # linear: nothing to correct
    assert not plain.corrects_steps
    system = System(len(X))
    system.add(term)
    system.add(Loads([0], [[0.0, 0.0, -1.0]]))
    assert system.corrects_steps
    P = 1e-3 * rng.standard_normal(X.shape)
    F = system.remainder_force(X, P)
    f = term.remainder_force(X, P)
    ref = np.zeros_like(X)
    np.add.at(ref, term.elements.reshape(-1), f.reshape(-1, 3))
    np.testing.assert_allclose(F, ref, rtol=1e-12, atol=1e-300)


def test_spring_remainder_force_is_k_times_the_length_remainder():
    """r = 1/2 d^2/de^2 |d + e dp| at e = 0 = (|dp|^2 - (u . dp)^2) / (2 |d|), exactly
    up to O(|dp|^3); the force is k r (-u, u)."""
    from solver.terms import Springs

    X = rng.standard_normal((2, 3))
    P = 1e-4 * rng.standard_normal((2, 3))
    k = 2.5
    f = Springs([0], [1], [0.7], k).remainder_force(X, P)
    d, dp = X[1] - X[0], P[1] - P[0]
    L = np.linalg.norm(d)
    u = d / L
    r = (dp @ dp - (u @ dp) ** 2) / (2 * L)
    np.testing.assert_allclose(f[0, 1], k * r * u, rtol=1e-3)
    np.testing.assert_allclose(f[0, 0], -k * r * u, rtol=1e-3)


def test_kept_measures_give_the_same_remainder_force_and_never_a_stale_one():
    """The shell keeps the measures and Jacobian of its last evaluation of order >= 1
    for the correction at that point: the same force bit for bit as computing them
    afresh, and at any other point (or after the kept point moved) they are not used."""
    term, X = curved_shell()
    P = 1e-3 * rng.standard_normal(X.shape)
    fresh = term.remainder_force(X, P)  # nothing kept yet
    term.evaluate(X, order=2)
    assert term._kept_at(X) is not None
    np.testing.assert_array_equal(term.remainder_force(X, P), fresh)
    Y = X + 1e-2 * rng.standard_normal(X.shape)
    assert term._kept_at(Y) is None
    term.evaluate(Y, order=0)  # a line-search energy: the kept point stays X
    np.testing.assert_array_equal(term.remainder_force(X, P), fresh)
    term.evaluate(Y, order=1)  # now Y's are kept
    assert term._kept_at(X) is None
    np.testing.assert_array_equal(term.remainder_force(X, P), fresh)
