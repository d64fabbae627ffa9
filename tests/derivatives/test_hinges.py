"""Discrete-shells hinges: finite-difference checks, flat state, mesh building."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.terms import Hinges, Springs
from solver.terms.hinges import dihedral_angle, interior_edges
from tests.fd import assemble, check_term_derivatives, grid_mesh, hessian

rng = np.random.default_rng(11)


def hinge_points(theta, L=1.0, ha=0.8, hb=1.1, sa=0.3, sb=-0.2):
    """Corners (i, j, a, b) of one hinge with dihedral angle ``theta`` (our convention):
    edge on the x axis, a in the xy plane, b rotated about the edge by theta."""
    x = np.zeros((4, 3))
    x[1] = [L, 0.0, 0.0]
    x[2] = [sa, ha, 0.0]
    x[3] = [sb, -hb * np.cos(theta), hb * np.sin(theta)]
    return x


def strip_of_hinges(thetas, jitter=0.0):
    """A chain of hinges with prescribed angles, embedded by a random rigid motion of each
    hinge, so the angles are exactly known; returns (X, quads)."""
    pts, quads = [], []
    for h, th in enumerate(thetas):
        x = hinge_points(th, L=rng.uniform(0.7, 1.5), ha=rng.uniform(0.5, 1.2),
                         hb=rng.uniform(0.5, 1.2), sa=rng.uniform(-0.3, 1.0),
                         sb=rng.uniform(-0.3, 1.0))
        x = x + jitter * rng.normal(size=x.shape)
        R = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        pts.append(x @ R.T + rng.normal(size=3))
        quads.append(4 * h + np.arange(4))
    return np.concatenate(pts), np.array(quads)


def test_angle_convention():
    for th in (-2.9, -1.0, -1e-3, 0.0, 1e-3, 0.7, 2.5, 3.1):
        assert np.isclose(dihedral_angle(hinge_points(th)[None])[0], th, atol=1e-13)
    # folding toward the normals of flat CCW triangles (+z) is positive
    x = hinge_points(0.0)
    x[2, 2] = x[3, 2] = 0.1
    assert dihedral_angle(x[None])[0] > 0


def test_shared_vertex_configuration():
    """Random positions, hinges that share vertices (off-diagonal blocks accumulate)."""
    X = rng.normal(size=(7, 3))
    quads = np.array([[0, 1, 2, 3], [1, 2, 4, 5], [3, 0, 5, 2], [6, 4, 1, 0]])
    term = Hinges(quads, rng.uniform(0.5, 3.0, 4), rng.uniform(-1.0, 1.0, 4))
    check_term_derivatives(term, X)


@pytest.mark.parametrize("case", ["near_flat", "folded", "folded_negative", "mixed",
                                  "nearly_closed"])
def test_fd(case):
    if case == "near_flat":
        thetas = rng.choice([-1, 1], 4) * rng.uniform(0.5e-3, 2e-3, 4)
    elif case == "folded":
        thetas = rng.uniform(2.4, 2.6, 4)
    elif case == "folded_negative":
        thetas = -rng.uniform(2.4, 2.6, 4)
    elif case == "nearly_closed":  # wings within 1e-3 rad of folding onto each other
        thetas = rng.choice([-1, 1], 4) * (np.pi - rng.uniform(0.5e-3, 1e-3, 4))
    else:
        thetas = rng.uniform(-2.0, 2.0, 4)
    X, quads = strip_of_hinges(thetas)
    term = Hinges(quads, rng.uniform(0.2, 5.0, len(quads)), rng.uniform(-1.5, 1.5, len(quads)))
    np.testing.assert_allclose(term.angles(X), thetas, atol=1e-12)
    check_term_derivatives(term, X)


@pytest.mark.parametrize("which", ["wing", "edge"])
def test_fd_sliver_triangles(which):
    """A wing vertex 1e-3 from the edge's line (d theta / dx ~ 1 / h_a), or an edge of
    length 1e-3 between long triangles."""
    if which == "wing":
        x = hinge_points(0.7, ha=1e-3, hb=0.9, sa=0.4)
    else:
        x = hinge_points(-0.9, L=1e-3, ha=0.8, hb=1.1, sa=0.3, sb=-0.2)
    X = x @ Rotation.from_rotvec([0.3, -0.8, 0.5]).as_matrix().T
    term = Hinges([[0, 1, 2, 3]], 1.3, 0.4)
    check_term_derivatives(term, X, h=3e-8)


def test_near_flat_at_rest_angle_zero():
    """Near the minimum the Hessian is dominated by k grad theta grad theta^T."""
    X, quads = strip_of_hinges(rng.uniform(-1e-3, 1e-3, 3))
    check_term_derivatives(Hinges(quads, 2.0), X)


def test_gradient_closed_form():
    """d theta / d x_a = n1_hat / h_a and d theta / d x_b = n2_hat / h_b (our sign)."""
    X, quads = strip_of_hinges(rng.uniform(-2.5, 2.5, 5))
    term = Hinges(quads, 1.0, 0.0)
    theta = term.angles(X)
    g = term.evaluate(X, order=1).gradient / theta[:, None, None]  # k=1, rest 0
    x = X[quads]
    e, u, w = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]
    n1, n2 = np.cross(e, u), np.cross(w, e)
    L = np.linalg.norm(e, axis=1)
    ha = np.linalg.norm(n1, axis=1) / L
    hb = np.linalg.norm(n2, axis=1) / L
    n1 /= np.linalg.norm(n1, axis=1)[:, None]
    n2 /= np.linalg.norm(n2, axis=1)[:, None]
    np.testing.assert_allclose(g[:, 2], n1 / ha[:, None], atol=1e-12)
    np.testing.assert_allclose(g[:, 3], n2 / hb[:, None], atol=1e-12)
    np.testing.assert_allclose(g.sum(axis=1), 0.0, atol=1e-12)  # translation invariance


def test_flat_mesh_is_at_rest():
    V, F = grid_mesh(4, 3)
    term = Hinges.from_mesh(V, F, bending_stiffness=2.0)
    X = np.c_[V, np.zeros(len(V))] @ Rotation.from_rotvec([0.3, 0.2, -0.5]).as_matrix().T
    ev = term.evaluate(X)
    np.testing.assert_allclose(term.angles(X), 0.0, atol=1e-14)
    np.testing.assert_allclose(ev.energy, 0.0, atol=1e-28)
    np.testing.assert_allclose(ev.gradient, 0.0, atol=1e-14)
    # at a flat rest state the Hessian is k grad theta grad theta^T: PSD
    w = np.linalg.eigvalsh(hessian(term, X))
    assert w.min() > -1e-10


@pytest.mark.parametrize("nx,ny", [(1, 1), (3, 2), (5, 5)])
def test_from_mesh_interior_edges(nx, ny):
    V, F = grid_mesh(nx, ny)
    term = Hinges.from_mesh(V, F, 1.0)
    assert term.n_elements == 3 * nx * ny - nx - ny
    q = term.elements
    # each quad: (i, j, a) and (j, i, b) are faces in their cyclic CCW order
    cyc = {tuple(np.roll(f, s)) for f in F for s in range(3)}
    for i, j, a, b in q:
        assert (i, j, a) in cyc and (j, i, b) in cyc
    # unique undirected edges
    keys = np.sort(q[:, :2], axis=1)
    assert len(np.unique(keys, axis=0)) == len(q)


def test_from_mesh_weights_and_3d_rest():
    V, F = grid_mesh(2, 2, h=0.5)
    D = 3.0
    term = Hinges.from_mesh(V, F, D)
    L2 = np.sum((V[term.elements[:, 1]] - V[term.elements[:, 0]]) ** 2, axis=1)
    # every triangle has area h^2/2 = 0.125
    np.testing.assert_allclose(term.k, D * 3 * L2 / 0.25)
    # a 3D rest shape: folded grid, rest angles measured with "rest"
    V3 = np.c_[V, 0.4 * (V[:, 0] - 0.5) ** 2]
    t3 = Hinges.from_mesh(V3, F, D, rest_angle="rest")
    assert np.any(np.abs(t3.rest_angle) > 1e-3)
    ev = t3.evaluate(V3)
    np.testing.assert_allclose(ev.gradient, 0.0, atol=1e-12)


def test_from_mesh_rejects_bad_meshes():
    V, F = grid_mesh(1, 1)
    bad = F.copy()
    bad[1] = bad[1, [0, 2, 1]]  # flip one face
    with pytest.raises(ValueError, match="oriented"):
        Hinges.from_mesh(V, bad, 1.0)
    V4 = np.r_[V, [[0.8, 0.3]]]
    nm = np.r_[F, [[0, 3, 4]]]  # a third face on the diagonal edge (0, 3)
    with pytest.raises(ValueError, match="non-manifold"):
        Hinges.from_mesh(V4, nm, 1.0)
    quads, f1, f2 = interior_edges(np.zeros((0, 3), int))
    assert quads.shape == (0, 4)


def test_rest_angle_is_a_stable_equilibrium():
    """Wing b on its circle about the edge (two springs at rest): at the rest angle the
    force on b vanishes and its Hessian is positive definite."""
    x = hinge_points(-0.8)
    terms = [Hinges([[0, 1, 2, 3]], 1.0, rest_angle=-0.8),
             Springs([3, 3], [0, 1], np.linalg.norm(x[[0, 1]] - x[3], axis=1), 10.0)]
    _, g, H = assemble(terms, x)
    np.testing.assert_allclose(g[3], 0.0, atol=1e-14)
    assert np.linalg.eigvalsh(H[9:, 9:]).min() > 1e-3
    # off the rest angle the hinge pulls b back toward it
    y = hinge_points(0.3)
    gy = assemble(terms, y, order=1)[1][3]
    tangent = hinge_points(0.3 + 1e-6)[3] - y[3]
    assert gy @ tangent > 0  # energy grows with theta above the rest angle


def test_blocked_evaluation_matches(monkeypatch):
    """The Hessian is evaluated in blocks of elements; block boundaries change nothing."""
    import solver.terms.hinges as hmod

    V, F = grid_mesh(4, 4)
    X = np.c_[V, 0.3 * np.sin(V[:, 0]) * V[:, 1]] + rng.normal(size=(len(V), 3)) * 0.05
    term = Hinges.from_mesh(V, F, 1.5, rest_angle=0.2)
    ref = term.evaluate(X)
    monkeypatch.setattr(hmod, "_CHUNK", 5)
    ev = term.evaluate(X)
    np.testing.assert_array_equal(ev.energy, ref.energy)
    np.testing.assert_allclose(ev.gradient, ref.gradient, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ev.hessian, ref.hessian, rtol=0, atol=1e-13)
    np.testing.assert_allclose(term.evaluate(X, order=1).gradient, ref.gradient, atol=1e-14)


def test_cylinder_energy_calibration():
    """Characterizes the discrete-shells weight on a right-triangle grid: a cylindrical bend
    of curvature kappa gives about 3x the plate energy D/2 kappa^2 per area (see the
    from_mesh docstring); guards against silent changes of the weight."""
    V, F = grid_mesh(16, 16, h=1.0 / 16)
    term = Hinges.from_mesh(V, F, 1.0)
    kappa = 0.5
    for axis in (0, 1):
        X = np.zeros((len(V), 3))
        X[:, axis] = np.sin(kappa * V[:, axis]) / kappa
        X[:, 2] = (1 - np.cos(kappa * V[:, axis])) / kappa
        X[:, 1 - axis] = V[:, 1 - axis]
        ratio = term.energy(X) / (0.5 * kappa**2)
        assert 2.75 < ratio < 3.0
