"""Coarse-to-fine: a coarse mesh's equilibrium as the start of a finer mesh's solve.

Used by :func:`solver.simulate` when plain Newton crawls on a mesh finer than the
preview (docs/model.md, "The crawl's cause"): the preview is solved (its own membrane ramp
if it crawls too), and its deformed mid-surface, piecewise linear over its rest triangles,
is read at the finer mesh's rest vertices. Directors: each mid-edge normal is the mean of
the normals of the (interpolated) fine faces beside its edge.
"""

from __future__ import annotations

import numpy as np
from matplotlib.tri import Triangulation
from scipy.spatial import cKDTree

from .initial_guess import place_directors

__all__ = ["prolong"]


def prolong(*, coarse_rest: np.ndarray, coarse_x: np.ndarray, coarse_faces: np.ndarray,
            rest: np.ndarray, faces: np.ndarray, elements: np.ndarray, n_mesh: int,
            edges: np.ndarray) -> np.ndarray:
    """The finer system's state (N, 3) on the coarse deformed mesh.

    Parameters
    ----------
    coarse_rest : ndarray, shape (nc, 2)
        Coarse rest (flat) vertex positions.
    coarse_x : ndarray, shape (nc, 3)
        Coarse deformed mesh vertices.
    coarse_faces : ndarray of int, shape (mc, 3)
    rest : ndarray, shape (N, 2)
        Fine system rest positions: ``n_mesh`` mesh vertices, then one director per edge.
    faces : ndarray of int, shape (m, 3)
    elements : ndarray of int, shape (m, 6)
        The shell's elements (v0, v1, v2, g0, g1, g2): ``g_i - n_mesh`` is the edge of face
        edge i.
    n_mesh : int
    edges : ndarray of int, shape (E, 2)

    Returns
    -------
    ndarray, shape (N, 3)
    """
    V = rest[:n_mesh]
    tri = Triangulation(coarse_rest[:, 0], coarse_rest[:, 1], coarse_faces)
    k = np.asarray(tri.get_trifinder()(V[:, 0], V[:, 1]), dtype=np.int64)
    outside = k < 0  # a fine boundary vertex just outside the coarse polygon (curved outline)
    if outside.any():
        centroids = coarse_rest[coarse_faces].mean(axis=1)
        k[outside] = cKDTree(centroids).query(V[outside])[1]
    T = coarse_rest[coarse_faces[k]]  # (n, 3, 2), barycentric coordinates in it
    e1, e2, d = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0], V - T[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    b1 = (d[:, 0] * e2[:, 1] - d[:, 1] * e2[:, 0]) / det
    b2 = (e1[:, 0] * d[:, 1] - e1[:, 1] * d[:, 0]) / det
    b = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
    X = np.zeros((len(rest), 3))
    X[:n_mesh] = np.einsum("vc,vcd->vd", b, coarse_x[coarse_faces[k]])
    P = X[faces]
    fn = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    normal = np.zeros((len(edges), 3))
    np.add.at(normal, elements[:, 3:].reshape(-1) - n_mesh, np.repeat(fn, 3, axis=0))
    place_directors(X, rest, n_mesh, edges, normal)
    return X
