"""Finite differences and dense assembly shared by the derivative and invariance tests.

Terms are assembled here from their element arrays (dense, small systems only), so the
tests depend on :mod:`solver.terms` alone.
"""

from __future__ import annotations

import numpy as np


def fd_gradient(f, X, h=1e-6):
    """Central-difference gradient of scalar ``f`` at ``X`` (any shape)."""
    X = np.array(X, dtype=float)
    G = np.zeros_like(X)
    flat, gflat = X.reshape(-1), G.reshape(-1)
    for i in range(flat.size):
        old = flat[i]
        flat[i] = old + h
        fp = f(X)
        flat[i] = old - h
        fm = f(X)
        flat[i] = old
        gflat[i] = (fp - fm) / (2 * h)
    return G


def fd_jacobian(g, X, h=1e-6):
    """Central-difference Jacobian of vector ``g`` (flattened) at ``X``: (g.size, X.size)."""
    X = np.array(X, dtype=float)
    flat = X.reshape(-1)
    cols = []
    for i in range(flat.size):
        old = flat[i]
        flat[i] = old + h
        gp = np.asarray(g(X), dtype=float).reshape(-1)
        flat[i] = old - h
        gm = np.asarray(g(X), dtype=float).reshape(-1)
        flat[i] = old
        cols.append((gp - gm) / (2 * h))
    return np.stack(cols, axis=1)


def rel_err(a, b, floor=1e-300):
    """||a - b|| / ||b|| (Frobenius); ||a - b|| / floor when ||b|| < floor."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), floor))


def assemble(terms, X, order=2):
    """Total energy, gradient (n, 3) and dense Hessian (3n, 3n) of ``terms`` at ``X``."""
    if not isinstance(terms, (list, tuple)):
        terms = [terms]
    X = np.asarray(X, dtype=float)
    N = X.size
    E, G, H = 0.0, np.zeros(N), np.zeros((N, N)) if order >= 2 else None
    for t in terms:
        ev = t.evaluate(X, order=order)
        E += float(np.sum(ev.energy))
        if order == 0:
            continue
        dof = (3 * t.elements[:, :, None] + np.arange(3)).reshape(t.elements.shape[0], -1)
        np.add.at(G, dof, ev.gradient.reshape(dof.shape))
        if order >= 2:
            np.add.at(H, (dof[:, :, None], dof[:, None, :]), ev.hessian)
    return E, G.reshape(X.shape), H


def energy(terms, X):
    return assemble(terms, X, order=0)[0]


def gradient(terms, X):
    return assemble(terms, X, order=1)[1]


def hessian(terms, X):
    return assemble(terms, X, order=2)[2]


def derivative_errors(terms, X, h=1e-6, g_floor=None):
    """Relative errors of the gradient (vs FD of the energy) and of the Hessian (vs FD of
    the gradient), the Hessian's asymmetry, and the spread of the energy over orders.

    ``g_floor``: lower bound of the gradient norm the error is relative to (for
    configurations where the gradient vanishes); by default 1 if the FD gradient is
    exactly zero, else none."""
    X = np.array(X, dtype=float)
    e0 = energy(terms, X)
    e1, g, _ = assemble(terms, X, order=1)
    e2, g2, H = assemble(terms, X, order=2)
    g_fd = fd_gradient(lambda Y: energy(terms, Y), X, h)
    H_fd = fd_jacobian(lambda Y: gradient(terms, Y), X, h)
    hscale = max(float(np.linalg.norm(H)), 1e-300)
    return dict(
        gradient=rel_err(g, g_fd, floor=g_floor or (1e-300 if np.any(g_fd) else 1.0)),
        hessian=rel_err(H, H_fd, floor=1e-300 if np.any(H_fd) else 1.0),
        symmetry=float(np.linalg.norm(H - H.T) / hscale),
        orders=float(max(abs(e1 - e0), abs(e2 - e0), np.abs(g2 - g).max())
                     / max(abs(e0), np.abs(g).max(), 1e-300)),
    )


def check_term_derivatives(terms, X, g_tol=1e-8, h_tol=1e-7, h=1e-6, g_floor=None):
    """Assert gradient and Hessian match central differences at ``X``.

    ``g_tol`` and ``h_tol`` bound the relative (Frobenius) errors; every order of
    ``evaluate`` must return the same energy and gradient, and the Hessian must be
    symmetric. Returns the errors.
    """
    err = derivative_errors(terms, X, h, g_floor)
    assert err["gradient"] < g_tol, err
    assert err["hessian"] < h_tol, err
    assert err["symmetry"] < 1e-12, err
    assert err["orders"] < 1e-13, err
    return err


# -- small meshes ---------------------------------------------------------------------
def grid_mesh(nx, ny, h=1.0):
    """(nx+1)(ny+1) vertices, 2 nx ny CCW triangles (one diagonal per square)."""
    xs, ys = np.meshgrid(np.arange(nx + 1) * h, np.arange(ny + 1) * h, indexing="xy")
    V = np.c_[xs.ravel(), ys.ravel()]
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    v00, v10 = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    v01, v11 = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.c_[v00, v10, v11], np.c_[v00, v11, v01]])
    return V, F


def shell_elements(V, F):
    """Shell elements of a flat mesh with one director vertex per edge.

    Returns ``elements`` (m, 6) and the rest positions (n + E, 2) of all vertices: mesh
    vertices first, then per edge (lo, hi) the apex of the equilateral triangle on its
    left, so that (lo, hi, g) is counter-clockwise and its rest normal is +z.
    """
    V, F = np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64)
    n = len(V)
    a, b = F[:, [1, 2, 0]].ravel(), F[:, [2, 0, 1]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    uniq, inv = np.unique(lo * n + hi, return_inverse=True)
    edges = np.c_[uniq // n, uniq % n]
    t = V[edges[:, 1]] - V[edges[:, 0]]
    g = 0.5 * (V[edges[:, 0]] + V[edges[:, 1]]) + np.sqrt(3.0) / 2.0 * np.c_[-t[:, 1], t[:, 0]]
    return np.c_[F, n + inv.reshape(-1, 3)], np.vstack([V, g])


def _rotate_stiffness(Q, angle):
    """Plane-stress stiffness (engineering Voigt) of fibers at ``angle`` from x: T^T Q T,
    T the strain transformation into the fiber frame."""
    c, s = np.cos(angle), np.sin(angle)
    T = np.array([[c * c, s * s, c * s], [s * s, c * c, -c * s],
                  [-2 * c * s, 2 * c * s, c * c - s * s]])
    return T.T @ Q @ T


def laminate_stiffness(angle=0.0, t=1.0):
    """CLT [[A, -B], [-B, D]] of a [0/90] bilayer of thickness ``t``, rotated by ``angle``.

    With t = 1 the membrane and bending blocks are of comparable size, so neither hides
    errors in the other in a derivative test.
    """
    Q = np.array([[10.0, 0.9, 0.0], [0.9, 2.0, 0.0], [0.0, 0.0, 1.3]])
    plies = [_rotate_stiffness(Q, angle), _rotate_stiffness(Q, angle + np.pi / 2)]
    z = np.array([-t / 2, 0.0, t / 2])
    A = sum(Qk * (z[k + 1] - z[k]) for k, Qk in enumerate(plies))
    B = sum(Qk * (z[k + 1] ** 2 - z[k] ** 2) / 2 for k, Qk in enumerate(plies))
    D = sum(Qk * (z[k + 1] ** 3 - z[k] ** 3) / 3 for k, Qk in enumerate(plies))
    return np.block([[A, -B], [-B, D]])


def rotate_about(p, a, b, phi):
    """Point(s) ``p`` rotated by ``phi`` about the axis through ``a`` and ``b`` (right hand)."""
    k = (b - a) / np.linalg.norm(b - a)
    v = p - a
    vk = np.sum(v * k, axis=-1, keepdims=True)
    return a + v * np.cos(phi) + np.cross(k, v) * np.sin(phi) + k * vk * (1 - np.cos(phi))
