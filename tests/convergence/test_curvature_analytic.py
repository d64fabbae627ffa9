"""Principal curvatures against analytic surfaces, at three resolutions.

Meshes are parametric grids with seeded random jitter of the interior parameter points
and random quad diagonals, so no vertex sees a symmetric neighborhood. Errors are
measured over ALL vertices, boundary included. Relative error at a vertex:
max(|k1 - k1_ref|, |k2 - k2_ref|) / max(|k1_ref|, |k2_ref|).

``python tests/convergence/test_curvature_analytic.py`` prints the error table.
"""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.geometry.curvature import principal_curvatures

RES = (16, 32, 64)  # grid cells per side
JITTER = 0.3  # interior parameter jitter, fraction of a cell


# ------------------------------------------------------------------ mesh + references


def grid_mesh(n, u_range, v_range, seed):
    """(n+1)^2 parameter points (interior ones jittered), 2 n^2 triangles, boundary mask.

    Faces are counter-clockwise in the (u, v) plane, so their right-hand normal is
    x_u x x_v.
    """
    rng = np.random.default_rng(seed)
    (u0, u1), (v0, v1) = u_range, v_range
    uu, vv = np.meshgrid(np.linspace(u0, u1, n + 1), np.linspace(v0, v1, n + 1), indexing="ij")
    boundary = np.zeros(uu.shape, dtype=bool)
    boundary[[0, -1], :] = True
    boundary[:, [0, -1]] = True
    jit = rng.uniform(-JITTER, JITTER, (2,) + uu.shape) * ~boundary
    uu = uu + jit[0] * (u1 - u0) / n
    vv = vv + jit[1] * (v1 - v0) / n
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    diag = rng.random(a.size) < 0.5  # split along a-c or along b-d
    f1 = np.where(diag[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    f2 = np.where(diag[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return uu.ravel(), vv.ravel(), np.concatenate([f1, f2]), boundary.ravel()


def graph_reference(fx, fy, fxx, fxy, fyy):
    """Exact k1 >= k2 and the k1 direction of the graph z = f(x, y), +z normal side.

    I = [[1 + fx^2, fx fy], [fx fy, 1 + fy^2]], II = Hess f / sqrt(1 + |grad f|^2);
    k are the eigenvalues of I^-1 II (curvature > 0 where the graph bends toward +z).
    """
    W = np.sqrt(1 + fx**2 + fy**2)
    E, F, G = 1 + fx**2, fx * fy, 1 + fy**2
    L, M, N = fxx / W, fxy / W, fyy / W
    det = E * G - F**2
    H = (E * N - 2 * F * M + G * L) / (2 * det)
    K = (L * N - M**2) / det
    r = np.sqrt(np.maximum(H**2 - K, 0.0))
    k1, k2 = H + r, H - r
    # Parameter direction (p, q) with (II - k1 I)(p, q) = 0, from the better-conditioned row.
    r1 = np.stack([L - k1 * E, M - k1 * F], 1)
    r2 = np.stack([M - k1 * F, N - k1 * G], 1)
    row = np.where((np.abs(r1).sum(1) > np.abs(r2).sum(1))[:, None], r1, r2)
    p, q = -row[:, 1], row[:, 0]
    d1 = np.stack([p, q, p * fx + q * fy], 1)  # p x_x + q x_y
    return k1, k2, d1 / np.linalg.norm(d1, axis=1, keepdims=True)


def sphere_cap(n, R=2.0, outward=True, seed=0):
    """z = sqrt(R^2 - x^2 - y^2) over |x|, |y| <= 0.6 R. Outward normals: k1 = k2 = -1/R."""
    x, y, faces, bnd = grid_mesh(n, (-0.6 * R, 0.6 * R), (-0.6 * R, 0.6 * R), seed)
    X = np.stack([x, y, np.sqrt(R**2 - x**2 - y**2)], 1)
    k = np.full(x.size, -1.0 / R if outward else 1.0 / R)
    return X, faces if outward else faces[:, ::-1], bnd, k, k, None  # umbilic: no direction


def cylinder(n, R=1.0, inward=True, seed=0):
    """Quarter cylinder of radius R, height 1.5. Inward normals: k1 = +1/R along the
    circumference, k2 = 0 along the axis (outward: k1 = 0 along the axis, k2 = -1/R)."""
    phi, z, faces, bnd = grid_mesh(n, (0.0, np.pi / 2), (0.0, 1.5), seed)
    X = np.stack([R * np.cos(phi), R * np.sin(phi), z], 1)  # x_phi x x_z points outward
    circ = np.stack([-np.sin(phi), np.cos(phi), 0 * phi], 1)
    axis = np.tile([0.0, 0.0, 1.0], (phi.size, 1))
    zero, k = np.zeros(phi.size), np.full(phi.size, 1.0 / R)
    if inward:
        return X, faces[:, ::-1], bnd, k, zero, circ
    return X, faces, bnd, zero, -k, axis


def saddle(n, c=1.5, seed=0):
    """z = c (x^2 - y^2) / 2 over [-1, 1]^2, +z normals: k1 = c along x, k2 = -c at 0."""
    x, y, faces, bnd = grid_mesh(n, (-1.0, 1.0), (-1.0, 1.0), seed)
    X = np.stack([x, y, 0.5 * c * (x**2 - y**2)], 1)
    one = np.ones_like(x)
    return (X, faces, bnd) + graph_reference(c * x, -c * y, c * one, 0 * one, -c * one)


def parabolic(n, a=2.0, seed=0):
    """z = a x^2 / 2 over [-0.5, 0.5]^2, +z normals: k1 = a / (1 + a^2 x^2)^1.5 along x."""
    x, y, faces, bnd = grid_mesh(n, (-0.5, 0.5), (-0.5, 0.5), seed)
    X = np.stack([x, y, 0.5 * a * x**2], 1)
    one = np.ones_like(x)
    return (X, faces, bnd) + graph_reference(a * x, 0 * y, a * one, 0 * one, 0 * one)


_ROT = Rotation.from_rotvec([0.7, -1.1, 0.4]).as_matrix()
_SHIFT = np.array([3.0, -1.0, 2.5])


def tilted_saddle(n, seed=0):
    """The saddle rotated and translated: same curvatures, rotated directions."""
    X, faces, bnd, k1, k2, d1 = saddle(n, seed=seed)
    return X @ _ROT.T + _SHIFT, faces, bnd, k1, k2, d1 @ _ROT.T


SURFACES = {
    "sphere_out": sphere_cap,
    "sphere_in": lambda n, seed=0: sphere_cap(n, outward=False, seed=seed),
    "cylinder_in": cylinder,
    "cylinder_out": lambda n, seed=0: cylinder(n, inward=False, seed=seed),
    "saddle": saddle,
    "parabolic": parabolic,
    "tilted_saddle": tilted_saddle,
}


def measure(name, n):
    """Estimate on one mesh; return the field, the mesh and the error statistics."""
    X, faces, bnd, k1e, k2e, d1e = SURFACES[name](n, seed=n)
    f = principal_curvatures(vertices=X, faces=faces)
    err = np.maximum(np.abs(f.k1 - k1e), np.abs(f.k2 - k2e)) / np.maximum(
        np.abs(k1e), np.abs(k2e)
    )
    st = {
        "max": err.max(),
        "median": np.median(err),
        "int_max": err[~bnd].max(),
        "bnd_max": err[bnd].max(),
        "int_med": np.median(err[~bnd]),
        "bnd_med": np.median(err[bnd]),
        "h": np.mean(np.linalg.norm(X[faces[:, 1]] - X[faces[:, 0]], axis=1)),
        "dir_max": np.nan,
        "dir_int": np.nan,
    }
    if d1e is not None:
        ang = np.degrees(np.arccos(np.clip(np.abs(np.sum(f.dir1 * d1e, 1)), 0.0, 1.0)))
        st["dir_max"], st["dir_int"] = ang.max(), ang[~bnd].max()
    return f, (X, faces, bnd), st


_CACHE = {}


def stats(name):
    if name not in _CACHE:
        _CACHE[name] = [measure(name, n) for n in RES]
    return _CACHE[name]


def observed_order(runs, key):
    h = np.array([r[2]["h"] for r in runs])
    e = np.array([r[2][key] for r in runs])
    return np.polyfit(np.log(h), np.log(e), 1)[0]


# ------------------------------------------------------------------------------ tests

# Tolerances at the finest resolution (64 x 64 cells), about 1.5x the measured values
# (comments: measured max relative error over all vertices; boundary max is 2-3x the
# interior max, see _print_table). Direction tolerances in degrees, about 2x measured.
FINEST_TOL = {
    "sphere_out": 0.0075,  # measured 0.0050 (interior 0.0016)
    "sphere_in": 0.0075,  # 0.0050
    "cylinder_in": 0.005,  # 0.0032 (interior 0.0012)
    "cylinder_out": 0.005,  # 0.0032
    "saddle": 0.015,  # 0.0091 (interior 0.0029)
    "parabolic": 0.0075,  # 0.0042 (interior 0.0022)
    "tilted_saddle": 0.015,  # 0.0091
}
DIR_TOL_DEG = {
    "cylinder_in": 0.06,  # measured 0.030
    "cylinder_out": 0.06,  # 0.030
    "saddle": 0.4,  # 0.193
    "parabolic": 0.12,  # 0.064
    "tilted_saddle": 0.4,  # 0.193
}


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_accuracy_and_convergence(name):
    runs = stats(name)
    finest = runs[-1][2]
    assert finest["max"] < FINEST_TOL[name], finest
    # Boundary vertices close to interior ones (one-sided cubic fits stay O(h^2));
    # measured ratio 1.9 to 3.2.
    assert finest["bnd_max"] < 4.0 * finest["int_max"], finest
    # The error decreases with resolution at about second order (measured: max 1.7 to
    # 2.2, median 1.9 to 2.1).
    for a, b in zip(runs[:-1], runs[1:], strict=True):
        assert b[2]["max"] < a[2]["max"] and b[2]["median"] < a[2]["median"]
    assert observed_order(runs, "max") > 1.5
    assert observed_order(runs, "median") > 1.6
    if name in DIR_TOL_DEG:
        assert finest["dir_max"] < DIR_TOL_DEG[name], finest
        assert runs[-1][2]["dir_max"] < runs[0][2]["dir_max"]


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_field_invariants(name):
    for f, _, _ in stats(name):
        arrays = (f.k1, f.k2, f.dir1, f.dir2, f.mean, f.gaussian, f.normals)
        assert all(np.all(np.isfinite(a)) for a in arrays)
        assert np.all(f.k1 >= f.k2)
        for d in (f.dir1, f.dir2, f.normals):
            np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
        for a, b in ((f.dir1, f.normals), (f.dir2, f.normals), (f.dir1, f.dir2)):
            assert np.abs(np.sum(a * b, axis=1)).max() < 1e-12
        np.testing.assert_allclose(f.mean, 0.5 * (f.k1 + f.k2))
        np.testing.assert_allclose(f.gaussian, f.k1 * f.k2)


def test_signs_and_directions():
    """Bending toward the normal is positive; directions as expected."""
    R = 2.0
    out = stats("sphere_out")[-1][0]
    assert np.all(out.k1 < 0) and np.all(out.k2 < 0)
    inn = stats("sphere_in")[-1][0]
    assert np.all(inn.k1 > 0) and np.all(inn.k2 > 0)
    assert np.allclose(inn.k1, 1 / R, rtol=0.01) and np.allclose(out.k2, -1 / R, rtol=0.01)
    # Sphere cap normals: outward faces -> normals along +position.
    X = stats("sphere_out")[-1][1][0]
    assert np.all(np.sum(out.normals * X, 1) > 0.99 * R)
    # Inward cylinder: k1 = +1/R along the circumference (dir1 horizontal), k2 along z.
    cyl = stats("cylinder_in")[-1][0]
    assert np.allclose(cyl.k1, 1.0, rtol=0.005) and np.all(np.abs(cyl.k2) < 0.005)
    assert np.all(np.abs(cyl.dir2[:, 2]) > np.cos(np.radians(0.2)))
    # Saddle near the origin: k = +-c with dir1 along x (exact values within 1% there).
    f, (X, _, _), _ = stats("saddle")[-1]
    near = np.linalg.norm(X[:, :2], axis=1) < 0.05
    assert near.sum() >= 5
    assert np.allclose(f.k1[near], 1.5, rtol=0.02) and np.allclose(f.k2[near], -1.5, rtol=0.02)
    d = f.dir1[near, :2] / np.linalg.norm(f.dir1[near, :2], axis=1, keepdims=True)
    assert np.all(np.abs(d[:, 0]) > np.cos(np.radians(0.5)))  # along x in plan view
    # z = a x^2 / 2 with +z normals: k = +a along x at x = 0.
    f, (X, _, _), _ = stats("parabolic")[-1]
    mid = np.abs(X[:, 0]) < 0.02
    assert np.allclose(f.k1[mid], 2.0, rtol=0.01) and np.all(np.abs(f.k2[mid]) < 0.01)


def test_rigid_motion_invariance():
    """Rotating + translating the mesh leaves k unchanged and rotates dir/normals."""
    for (f, *_), (g, *_) in zip(stats("saddle"), stats("tilted_saddle"), strict=True):
        np.testing.assert_allclose(g.k1, f.k1, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(g.k2, f.k2, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(g.normals, f.normals @ _ROT.T, atol=1e-9)
        assert np.abs(np.abs(np.sum(g.dir1 * (f.dir1 @ _ROT.T), 1)) - 1).max() < 1e-9


def test_given_normals_set_the_side():
    """Inward normals given with outward faces: the normals win, curvature flips sign."""
    X, faces, *_ = sphere_cap(32, seed=32)
    f = principal_curvatures(vertices=X, faces=faces, normals=-X)
    g = principal_curvatures(vertices=X, faces=faces)
    assert np.all(np.sum(f.normals * X, 1) < 0)
    np.testing.assert_allclose(f.normals, -g.normals, atol=1e-6)
    np.testing.assert_allclose(f.k1, -g.k2, atol=1e-6)
    np.testing.assert_allclose(f.k2, -g.k1, atol=1e-6)


def test_flat_plane_is_zero():
    x, y, faces, _ = grid_mesh(20, (-1.0, 2.0), (0.0, 1.0), seed=5)
    X = np.stack([x, y, 0 * x], 1) @ _ROT.T + _SHIFT
    f = principal_curvatures(vertices=X, faces=faces)
    assert np.abs(f.k1).max() < 1e-9 and np.abs(f.k2).max() < 1e-9
    np.testing.assert_allclose(f.normals, np.tile(_ROT[:, 2], (X.shape[0], 1)), atol=1e-12)


@pytest.mark.parametrize(
    "vertices, faces",
    [
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]),  # one triangle
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], [[0, 1, 2], [1, 2, 3]]),  # collinear
        (np.zeros((4, 3)), [[0, 1, 2], [0, 2, 3]]),  # all points coincide
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], [[0, 1, 2]]),  # isolated vertex
        (np.zeros((3, 3)), np.zeros((0, 3), dtype=int)),  # no faces
    ],
)
def test_degenerate_inputs_stay_finite(vertices, faces):
    f = principal_curvatures(vertices=np.asarray(vertices, float), faces=np.asarray(faces))
    for a in (f.k1, f.k2, f.dir1, f.dir2, f.normals):
        assert np.all(np.isfinite(a))
    for d in (f.dir1, f.dir2, f.normals):
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(np.sum(f.dir1 * f.normals, 1)).max() < 1e-12
    assert np.all(f.k1 == 0) and np.all(f.k2 == 0)


def test_degenerate_vertex_falls_back_to_neighbors():
    """A given normal lying in the surface makes that vertex's fit rank-deficient (its
    neighborhood projects onto a line): it takes its neighbors' normal and curvature."""
    x, y, faces, bnd = grid_mesh(12, (-1.0, 1.0), (-1.0, 1.0), seed=2)
    X = np.stack([x, y, 0 * x], 1)
    N = np.tile([0.0, 0.0, 1.0], (x.size, 1))
    i = int(np.argmin(x**2 + y**2))
    N[i] = (1.0, 0.0, 0.0)
    f = principal_curvatures(vertices=X, faces=faces, normals=N)
    np.testing.assert_allclose(f.normals[i], [0.0, 0.0, 1.0], atol=1e-12)
    assert abs(f.k1[i]) < 1e-9 and abs(f.k2[i]) < 1e-9
    assert abs(f.dir1[i, 2]) < 1e-12 and abs(f.dir2[i, 2]) < 1e-12


def test_to_dict_is_json():
    f = stats("saddle")[0][0]
    d = json.loads(json.dumps(f.to_dict()))
    assert set(d) == {"k1", "k2", "dir1", "dir2", "mean", "gaussian", "normals"}
    assert len(d["dir1"]) == f.k1.size and len(d["dir1"][0]) == 3


def _print_table():
    cols = ("max", "median", "int_max", "int_med", "bnd_max", "bnd_med", "dir_max", "dir_int")
    print(f"{'surface':14s} {'n':>5s} " + " ".join(f"{c:>8s}" for c in cols))
    for name in SURFACES:
        runs = stats(name)
        for f, _, s in runs:
            print(f"{name:14s} {f.k1.size:5d} "
                  + " ".join(f"{s[c]:8.2e}" if "dir" not in c else f"{s[c]:8.3f}" for c in cols))
        print(f"{'':14s} observed order: max {observed_order(runs, 'max'):.2f}, "
              f"median {observed_order(runs, 'median'):.2f}")


if __name__ == "__main__":
    _print_table()
