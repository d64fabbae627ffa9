"""Does a deformed mid-surface pass through itself?

The model has no self-contact: a panel that rolls past one turn goes through itself, and
its shape is then not physical. A triangle surface passes through itself exactly when an
edge of it crosses a triangle that does not share a vertex with that edge (two triangles
that cross transversally always have such an edge). Broad phase: a k-d tree of triangle
centroids, each edge asked for the triangles within reach of its midpoint; narrow phase:
the Moeller-Trumbore segment-triangle test, vectorized over the candidate pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SelfIntersection", "self_intersections"]

#: candidate pairs tested per vectorized batch (bounds memory)
_BATCH = 1 << 18


@dataclass
class SelfIntersection:
    """Where a surface crosses itself.

    Attributes
    ----------
    edges : (k, 2) int, mesh edges that cross a triangle.
    faces : (k,) int, the triangle each of them crosses.
    points : (k, 3) the crossing points.
    """

    edges: np.ndarray
    faces: np.ndarray
    points: np.ndarray

    def __bool__(self) -> bool:
        return len(self.faces) > 0


def self_intersections(*, vertices: np.ndarray, faces: np.ndarray,
                       rtol: float = 1e-9) -> SelfIntersection:
    """Edges of the mesh that cross a non-adjacent triangle of the same mesh.

    Parameters
    ----------
    vertices : (n, 3) positions.
    faces : (m, 3) triangles.
    rtol : float
        Crossings closer than ``rtol`` (in barycentric and segment parameters) to an
        edge or vertex of the triangle are not counted: surfaces that only touch are left
        alone, and round-off does not make a crossing.
    """
    X = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E = np.unique(np.sort(e, axis=1), axis=0)
    tri = X[F]
    cent = tri.mean(axis=1)
    r_tri = np.max(np.linalg.norm(tri - cent[:, None], axis=2), axis=1)
    a, b = X[E[:, 0]], X[E[:, 1]]
    mid = 0.5 * (a + b)
    r_edge = 0.5 * np.linalg.norm(b - a, axis=1)
    reach = r_edge + float(r_tri.max()) if len(F) else r_edge
    tree = cKDTree(cent)
    lists = tree.query_ball_point(mid, reach)
    counts = np.fromiter((len(c) for c in lists), dtype=np.int64, count=len(lists))
    ei = np.repeat(np.arange(len(E)), counts)
    fi = np.fromiter((f for c in lists for f in c), dtype=np.int64, count=int(counts.sum()))
    # an edge touches every triangle that shares one of its vertices: not a crossing
    shared = (F[fi] == E[ei, 0:1]).any(axis=1) | (F[fi] == E[ei, 1:2]).any(axis=1)
    ei, fi = ei[~shared], fi[~shared]
    hit_e, hit_f, hit_p = [], [], []
    for s in range(0, len(ei), _BATCH):
        ee, ff = ei[s:s + _BATCH], fi[s:s + _BATCH]
        ok, p = _segment_crosses_triangle(X[E[ee, 0]], X[E[ee, 1]], tri[ff], rtol)
        hit_e.append(ee[ok])
        hit_f.append(ff[ok])
        hit_p.append(p[ok])
    if not hit_e:
        return SelfIntersection(np.zeros((0, 2), np.int64), np.zeros(0, np.int64),
                                np.zeros((0, 3)))
    he = np.concatenate(hit_e)
    return SelfIntersection(E[he], np.concatenate(hit_f), np.concatenate(hit_p))


def _segment_crosses_triangle(a, b, tri, rtol):
    """Moeller-Trumbore for segments a -> b (k, 3) against triangles (k, 3, 3): strict
    crossings (parameters inside by more than ``rtol``), and the crossing points."""
    d = b - a
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    pvec = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    scale = np.linalg.norm(d, axis=1) * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    ok = np.abs(det) > 1e-12 * np.where(scale > 0, scale, 1.0)  # not parallel
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = a - tri[:, 0]
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = np.einsum("ij,ij->i", d, qvec) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    ok &= (u > rtol) & (v > rtol) & (u + v < 1.0 - rtol) & (t > rtol) & (t < 1.0 - rtol)
    return ok, a + t[:, None] * d
