"""Shell material law alone: density, gradient and Hessian in the measures s."""

import numpy as np
import pytest

from solver.terms.material import QuadraticLaminate
from tests.fd import fd_gradient, fd_jacobian, laminate_stiffness, rel_err

rng = np.random.default_rng(17)


def law(m=5):
    C = np.stack([laminate_stiffness(a, t) for a, t in zip(rng.uniform(0, np.pi, m),
                                                          rng.uniform(0.2, 2.0, m), strict=True)])
    return QuadraticLaminate(C, rng.normal(size=(m, 6)) * 0.1, rng.uniform(0, 1e-2, m))


def total(mat, s):
    return float(np.sum(mat.evaluate(s, order=0)[0]))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])  # near s*, moderate, far
def test_derivatives(scale):
    mat = law()
    s = mat.s_star + rng.normal(size=mat.s_star.shape) * scale
    psi, grad, hess = mat.evaluate(s, order=2)
    h = 0.1 * scale  # psi is quadratic: central differences are exact up to rounding
    assert rel_err(grad, fd_gradient(lambda t: total(mat, t), s, h)) < 1e-8
    H_fd = fd_jacobian(lambda t: mat.evaluate(t, order=1)[1], s, h)
    blocks = np.zeros_like(H_fd)
    for e in range(len(s)):
        blocks[6 * e:6 * e + 6, 6 * e:6 * e + 6] = hess[e]
    assert rel_err(blocks, H_fd) < 1e-8
    np.testing.assert_allclose(hess, hess.transpose(0, 2, 1), rtol=1e-14)
    d = s - mat.s_star
    np.testing.assert_allclose(psi, 0.5 * np.einsum("mi,mij,mj->m", d, mat.C, d)
                               + mat.frustration, rtol=1e-13)


def test_minimum_and_orders():
    mat = law()
    psi, grad, hess = mat.evaluate(mat.s_star, order=2)
    np.testing.assert_allclose(psi, mat.frustration, rtol=1e-15)
    np.testing.assert_allclose(grad, 0.0, atol=1e-15)
    assert np.linalg.eigvalsh(hess).min() > 0
    s = rng.normal(size=(5, 6))
    p0, g0, h0 = mat.evaluate(s, order=0)
    p1, g1, h1 = mat.evaluate(s, order=1)
    assert g0 is None and h0 is None and h1 is None
    np.testing.assert_array_equal(p0, p1)


def test_rows_and_broadcasting():
    mat = law(6)
    s = rng.normal(size=(6, 6))
    full = mat.evaluate(s)
    part = mat.evaluate(s[2:5], rows=slice(2, 5))
    for a, b in zip(full, part, strict=True):
        np.testing.assert_array_equal(a[2:5], b)
    one = QuadraticLaminate(laminate_stiffness(), np.ones(6), n_elements=4)
    assert one.C.shape == (4, 6, 6) and one.s_star.shape == (4, 6)
    np.testing.assert_array_equal(one.frustration, 0.0)


def test_load_scaling():
    mat = law()
    s = rng.normal(size=(5, 6))
    mat.set_load(0.3)
    np.testing.assert_allclose(mat.s_star, 0.3 * mat.s_star_full)
    np.testing.assert_allclose(mat.frustration, 0.09 * mat.frustration_full)
    ref = QuadraticLaminate(mat.C, 0.3 * mat.s_star_full, 0.09 * mat.frustration_full)
    np.testing.assert_allclose(mat.evaluate(s)[0], ref.evaluate(s)[0], rtol=1e-14)
    mat.set_load(1.0)
    np.testing.assert_array_equal(mat.s_star, mat.s_star_full)


@pytest.mark.parametrize("factor", [1e-4, 0.01, 0.3])
def test_softened_membrane_keeps_the_natural_state(factor):
    """set_membrane(s): C -> W C W, W = diag(sqrt(s) I3, I3) (the membrane ramp of
    solver.core.continuation): the derivatives stay exact, s* stays the minimum, a pure
    membrane deviation costs s times as much and a pure bending one the same."""
    mat = law()
    devs = (_dev(0), _dev(3))
    full = [total(mat, mat.s_star + d) for d in devs]
    mat.set_membrane(factor)
    s = mat.s_star + rng.normal(size=mat.s_star.shape)
    assert rel_err(mat.evaluate(s, order=1)[1], fd_gradient(lambda t: total(mat, t), s, 0.1)) < 1e-8
    psi, grad, hess = mat.evaluate(mat.s_star, order=2)
    np.testing.assert_allclose(psi, mat.frustration, rtol=1e-15)
    np.testing.assert_allclose(grad, 0.0, atol=1e-15)
    assert np.linalg.eigvalsh(hess).min() > 0
    f = float(np.sum(mat.frustration))
    soft = [total(mat, mat.s_star + d) for d in devs]
    np.testing.assert_allclose(soft[0] - f, factor * (full[0] - f), rtol=1e-12)
    np.testing.assert_allclose(soft[1] - f, full[1] - f, rtol=1e-12)
    mat.set_membrane(1.0)
    assert mat.C is mat.C_full


def _dev(first):
    """A deviation (5, 6) in the membrane (first=0) or the bending (first=3) measures only."""
    d = np.zeros((5, 6))
    d[:, first:first + 3] = rng.normal(size=(5, 3)) * 0.1
    return d


@pytest.mark.parametrize("factor", [0.0, -0.1, 1.5, np.nan])
def test_membrane_factor_out_of_range_is_refused(factor):
    with pytest.raises(ValueError, match="membrane factor"):
        law().set_membrane(factor)
