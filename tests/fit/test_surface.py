"""Closest points on a triangle mesh and the best rigid alignment."""

import numpy as np

from solver.fit.surface import align, closest_points, kabsch

rng = np.random.default_rng(0)


def _height(x, y, bend=0.3):
    """No symmetry: a rigid motion of the sheet onto itself is the identity only."""
    return bend * x**2 - 0.1 * x * y + 0.08 * x**3 + 0.05 * y**2


def _sheet(n=9, bend=0.3):
    """A bent square sheet: vertices (n*n, 3), faces."""
    g = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(g, g)
    V = np.c_[X.ravel(), Y.ravel(), _height(X.ravel(), Y.ravel(), bend)]
    F = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1
            F += [[a, b, d], [a, d, c]]
    return V, np.array(F)


def _brute(P, V, F):
    """Closest distance by dense sampling of every triangle (an upper bound, tight)."""
    s = np.linspace(0, 1, 31)
    u, v = np.meshgrid(s, s)
    keep = (u + v) <= 1
    u, v = u[keep], v[keep]
    T = V[F]
    S = (T[:, 0, None] * (1 - u - v)[None, :, None] + T[:, 1, None] * u[None, :, None]
         + T[:, 2, None] * v[None, :, None]).reshape(-1, 3)
    return np.min(np.linalg.norm(P[:, None] - S[None], axis=2), axis=1)


def test_closest_points_are_closest_and_on_the_mesh():
    V, F = _sheet()
    P = rng.uniform(-1.5, 1.5, (120, 3))
    c = closest_points(points=P, vertices=V, faces=F)
    q = np.einsum("ka,kad->kd", c.bary, V[F[c.face]])
    assert np.allclose(q, c.points, atol=1e-12)
    assert np.all(c.bary >= -1e-12) and np.allclose(c.bary.sum(axis=1), 1.0)
    assert np.allclose(np.linalg.norm(P - c.points, axis=1), c.dist)
    brute = _brute(P, V, F)
    assert np.all(c.dist <= brute + 1e-12)
    assert np.all(brute - c.dist < 5e-3)  # the sampling's spacing


def test_kabsch_recovers_a_rigid_motion():
    P = rng.normal(size=(50, 3))
    w = rng.normal(size=3)
    from solver.fit.surface import _rotation

    R0, t0 = _rotation(w), rng.normal(size=3)
    R, t = kabsch(source=P, target=P @ R0.T + t0)
    assert np.allclose(R, R0, atol=1e-12) and np.allclose(t, t0, atol=1e-12)


def test_align_finds_a_moved_copy():
    from solver.fit.surface import _rotation

    V, F = _sheet()
    rest = rng.uniform(-0.9, 0.9, (200, 2))
    on = closest_points(points=np.c_[rest, _height(rest[:, 0], rest[:, 1])], vertices=V,
                        faces=F).points
    R0, t0 = _rotation(np.array([0.4, -1.2, 2.0])), np.array([3.0, -2.0, 5.0])
    target = on @ R0.T + t0  # far away and turned: the search must find it
    al = align(target=target, vertices=V, faces=F)
    assert np.sqrt(al.mse) < 1e-8
    assert np.allclose(al.moved, on, atol=1e-7)
