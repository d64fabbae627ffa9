"""Ground barrier: energy against the IPC formula, gradient and Hessian against central
differences in each regime of the gap d (inactive, at the activation distance, near
contact)."""

import numpy as np
import pytest

from solver.terms import GroundBarrier
from tests.fd import check_term_derivatives

rng = np.random.default_rng(31)

D_HAT, KAPPA = 0.1, 2.0


def barrier_reference(d):
    d = np.asarray(d, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = -KAPPA * (d - D_HAT) ** 2 * np.log(d / D_HAT)
    return np.where(d >= D_HAT, 0.0, np.where(d <= 0, np.inf, b))


# name: (gaps as fractions of d_hat, z0, FD step); steps well below the smallest length
# the energy varies on there (the gap, or its distance to d_hat)
CASES = {
    "above_activation": (1.0 + np.array([1e-3, 2e-3, 0.5]), -0.3, 1e-7),
    "just_inside": (1.0 - np.array([1e-3, 2e-3, 3e-3]), -0.3, 1e-8),
    "inside": (np.array([0.2, 0.5, 0.8]), -0.3, 1e-7),
    # z0 = 0, so that the gap z - z0 is not rounded to the plane's height
    "near_contact": (np.array([1e-6, 2e-6, 5e-6]), 0.0, 1e-12),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fd(case):
    frac, z0, h = CASES[case]
    n = len(frac)
    X = np.c_[rng.normal(size=(n, 2)), z0 + frac * D_HAT]
    term = GroundBarrier(np.arange(n), z0, D_HAT, KAPPA)
    np.testing.assert_allclose(term.evaluate(X, order=0).energy,
                               barrier_reference(X[:, 2] - z0), rtol=1e-13)
    err = check_term_derivatives(term, X, h=h)
    if case == "above_activation":
        ev = term.evaluate(X)
        assert not np.any(ev.energy) and not np.any(ev.gradient) and not np.any(ev.hessian)
        assert err["gradient"] == 0.0 and err["hessian"] == 0.0


def test_c2_at_activation_distance():
    """b, b' and b'' vanish as d -> d_hat from below: at d = d_hat (1 - eps),
    b ~ kappa eps^3 d_hat^2, b' ~ -3 kappa eps^2 d_hat, b'' ~ 6 kappa eps."""
    eps = 1e-6
    X = np.array([[0.0, 0.0, D_HAT * (1 - eps)]])
    ev = GroundBarrier([0], 0.0, D_HAT, KAPPA).evaluate(X)
    assert np.isclose(ev.energy[0], KAPPA * eps**3 * D_HAT**2, rtol=1e-5)
    assert np.isclose(ev.gradient[0, 0, 2], -3 * KAPPA * eps**2 * D_HAT, rtol=1e-5)
    assert np.isclose(ev.hessian[0, 2, 2], 6 * KAPPA * eps, rtol=1e-5)


def test_penetration_is_infinite():
    X = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1e-3], [0.0, 0.0, 1e-3]])
    ev = GroundBarrier([0, 1, 2], 0.0, D_HAT, KAPPA).evaluate(X)
    assert np.isinf(ev.energy[:2]).all() and np.isfinite(ev.energy[2])
    assert np.all(np.isfinite(ev.gradient)) and np.all(np.isfinite(ev.hessian))
