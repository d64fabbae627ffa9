"""Mid-edge director kinematics alone: measures against closed forms, their Jacobian and
the weighted Hessian sum_v w_v d^2 s_v against central differences."""

import numpy as np
import pytest

from solver.terms.midedge import MidedgeKinematics
from tests.fd import fd_jacobian, rel_err

rng = np.random.default_rng(5)


def random_elements(k, spread=0.3):
    """k rest triangles (CCW) and element coordinates (k, 6, 3) near a bent copy."""
    rest = np.empty((k, 3, 2))
    x = np.empty((k, 6, 3))
    for e in range(k):
        tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) + rng.normal(size=(3, 2)) * 0.2
        d1, d2 = tri[1] - tri[0], tri[2] - tri[0]
        if d1[0] * d2[1] - d1[1] * d2[0] < 0:
            tri = tri[[0, 2, 1]]
        rest[e] = tri
        x[e, :3] = np.c_[tri, np.zeros(3)]
        for i in range(3):
            a, b = x[e, (i + 1) % 3], x[e, (i + 2) % 3]
            x[e, 3 + i] = 0.5 * (a + b) + np.r_[0.0, 0.0, 0.8] + rng.normal(size=3) * 0.2
    x += rng.normal(size=x.shape) * spread
    sign = rng.choice([-1.0, 1.0], size=(k, 3))
    return MidedgeKinematics(rest, sign), x


def block_diag(blocks):
    k, r, c = blocks.shape
    out = np.zeros((k * r, k * c))
    for e in range(k):
        out[e * r:(e + 1) * r, e * c:(e + 1) * c] = blocks[e]
    return out


def near_edge_director(kin, x, delta):
    """Move director 0 of every element to ``delta`` from its edge's line, close to the
    face plane (a sliver director triangle: dm/dx grows like 1 / delta)."""
    x = x.copy()
    a, b = x[:, 1], x[:, 2]
    t = b - a
    n = np.cross(t, x[:, 0] - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    u = np.cross(n, t) / np.linalg.norm(t, axis=1)[:, None]
    x[:, 3] = a + 0.3 * t + delta * (0.95 * u + 0.3 * n)
    return x


CASES = {
    "random": (lambda kin, x: x, 1e-6),
    "large_strain": (lambda kin, x: x * np.array([2.5, 0.5, 1.5]), 1e-6),
    "director_near_edge": (lambda kin, x: near_edge_director(kin, x, 1e-3), 1e-7),
}


@pytest.mark.parametrize("case", list(CASES))
def test_jacobian(case):
    kin, x = random_elements(4)
    modify, h = CASES[case]
    x = modify(kin, x)
    s, J, _ = kin.measures(x, order=1)
    J_fd = fd_jacobian(lambda y: kin.measures(y, 0)[0], x, h)
    for v in range(6):  # each measure on its own: strains and curvatures differ in size
        assert rel_err(block_diag(J[:, v:v + 1]), J_fd[v::6]) < 1e-7, v
    np.testing.assert_array_equal(kin.measures(x, 0)[0], s)


@pytest.mark.parametrize("case", list(CASES))
def test_contracted_hessian(case):
    kin, x = random_elements(4)
    modify, h = CASES[case]
    x = modify(kin, x)

    def weighted_gradient(y, w):
        _, J, _ = kin.measures(y, order=1)
        return np.einsum("mvd,mv->md", J, w)

    for v in range(6):  # d^2 s_v alone, then a random combination
        w = np.zeros((len(x), 6))
        w[:, v] = rng.uniform(0.5, 2.0, len(x))
        H = kin.hessian_contract(kin.measures(x, order=1)[2], w)
        H_fd = fd_jacobian(lambda y, w=w: weighted_gradient(y, w), x, h)
        assert rel_err(block_diag(H), H_fd) < 1e-6, v
        np.testing.assert_allclose(H, H.transpose(0, 2, 1), atol=1e-12 * np.abs(H).max())
    w = rng.normal(size=(len(x), 6))
    out = rng.normal(size=(len(x), 18, 18))
    H = kin.hessian_contract(kin.measures(x, order=1)[2], w, out=out.copy())
    H_fd = fd_jacobian(lambda y: weighted_gradient(y, w), x, h)
    assert rel_err(block_diag(H - out), H_fd) < 1e-6


def test_rows_match_full():
    kin, x = random_elements(7)
    w = rng.normal(size=(7, 6))
    s, J, st = kin.measures(x, order=2)
    H = kin.hessian_contract(st, w)
    sl = slice(2, 6)
    s2, J2, st2 = kin.measures(x[sl], order=2, rows=sl)
    np.testing.assert_allclose(s2, s[sl], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(J2, J[sl], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(kin.hessian_contract(st2, w[sl]), H[sl], rtol=1e-14, atol=1e-13)


def test_green_strain_of_homogeneous_map():
    kin, _ = random_elements(3)
    Fm = np.array([[1.2, 0.3], [-0.1, 0.9], [0.4, 0.2]])
    x = np.zeros((3, 6, 3))
    x[:, :3] = np.einsum("cd,mad->mac", Fm, kin.rest)
    x[:, 3:] = rng.normal(size=(3, 3, 3))
    E = 0.5 * (Fm.T @ Fm - np.eye(2))
    np.testing.assert_allclose(kin.measures(x, 0)[0][:, :3],
                               np.tile([E[0, 0], E[1, 1], 2 * E[0, 1]], (3, 1)), atol=1e-14)


@pytest.mark.parametrize("R", [0.5, 2.0, 40.0])
def test_sphere_curvature_and_sign(R):
    """Equilateral triangle on a sphere, directors along the outward normal at the edge
    midpoints (perpendicular to the chords): K = -(1/r, 1/r, 0), r the midpoints' distance
    to the centre; an inward director flips the sign."""
    L = 0.3
    tri2 = L * np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    c = tri2.mean(axis=0)
    rc = L / np.sqrt(3)  # circumradius
    z = np.sqrt(R * R - rc * rc)
    x3 = np.c_[tri2 - c, np.full(3, z)]  # on the sphere |x| = R, centre at 0
    sign = np.array([[1.0, -1.0, 1.0]])
    for outward in (1.0, -1.0):
        x = np.zeros((1, 6, 3))
        x[0, :3] = x3
        for i in range(3):
            a, b = x3[(i + 1) % 3], x3[(i + 2) % 3]
            mid = 0.5 * (a + b)
            n = outward * mid / np.linalg.norm(mid)
            # normal(a, b, g) = sigma n for g = mid + sigma (n x t), t = b - a
            x[0, 3 + i] = mid + sign[0, i] * np.cross(n, b - a)
        kin = MidedgeKinematics(tri2[None], sign)
        K = kin.measures(x, 0)[0][0, 3:]
        r = np.linalg.norm(0.5 * (x3[0] + x3[1]))
        np.testing.assert_allclose(K, -outward * np.array([1 / r, 1 / r, 0.0]), rtol=1e-10,
                                   atol=1e-10 / R)
