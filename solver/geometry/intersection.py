"""Does a deformed mid-surface pass through itself?

The model has no self-contact: a panel that rolls past one turn goes through itself, and
its shape is then not physical. A triangle surface passes through itself exactly when an
edge of it crosses a triangle that does not share a vertex with that edge (two triangles
that cross transversally always have such an edge). Broad phase: k-d trees of triangle
centroids and edge midpoints, the pairs whose bounding balls meet; narrow phase:
the Moeller-Trumbore segment-triangle test, vectorized over the candidate pairs whose
edge has its ends on both sides of the triangle's plane (or near it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SelfIntersection", "self_intersections"]

#: candidate pairs tested per vectorized batch (bounds memory)
_BATCH = 1 << 18
#: ends of an edge farther than this fraction of its length on one side of a triangle's
#: plane: the edge cannot cross the triangle (:func:`_straddling`)
STRADDLE_MARGIN = 1e-2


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
    E = _edges(F, len(X))
    tri = X[F]
    cent = tri.mean(axis=1)
    r_tri = np.max(np.linalg.norm(tri - cent[:, None], axis=2), axis=1)
    a, b = X[E[:, 0]], X[E[:, 1]]
    mid = 0.5 * (a + b)
    r_edge = 0.5 * np.linalg.norm(b - a, axis=1)
    ei, fi = _candidates(mid, r_edge, cent, r_tri)
    # an edge touches every triangle that shares one of its vertices: not a crossing
    shared = (F[fi] == E[ei, 0:1]).any(axis=1) | (F[fi] == E[ei, 1:2]).any(axis=1)
    ei, fi = ei[~shared], fi[~shared]
    # an edge with both ends clearly on one side of the triangle's plane cannot cross it
    ei, fi = _straddling(a[ei], b[ei], tri[fi], ei, fi)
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
    he, hf, hp = np.concatenate(hit_e), np.concatenate(hit_f), np.concatenate(hit_p)
    order = np.lexsort((hf, he))  # by edge, then triangle
    return SelfIntersection(E[he[order]], hf[order], hp[order])


def _edges(F: np.ndarray, n: int) -> np.ndarray:
    """The mesh's edges (k, 2), each once, low vertex first, sorted (by a 1-D key: the
    row-wise unique of the (3m, 2) pairs costs 5x more)."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    key = np.unique(e[:, 0] * max(n, 1) + e[:, 1])
    return np.stack([key // max(n, 1), key % max(n, 1)], axis=1)


def _candidates(mid, r_edge, cent, r_tri) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (edge, triangle) whose bounding balls meet: every pair that can cross (a
    crossing point is within ``r_edge`` of the edge's midpoint ``mid`` and within
    ``r_tri`` of the triangle's centroid ``cent``).

    One tree-against-tree query out to the largest reach, whose pairs come as arrays (a
    ball query per edge returns Python lists, slower to flatten than to test), then each
    pair's own reach.
    """
    if not len(mid) or not len(cent):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    reach = float(r_edge.max() + r_tri.max())
    pairs = cKDTree(mid).sparse_distance_matrix(cKDTree(cent), reach, output_type="ndarray")
    ei, fi = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    near = pairs["v"] <= r_edge[ei] + r_tri[fi]
    return ei[near], fi[near]


def _straddling(a, b, tri, ei, fi):
    """The pairs of segments a -> b (k, 3) and triangles (k, 3, 3) whose plane the segment
    may cross: all but those with both ends on one side by more than STRADDLE_MARGIN of
    the segment's length.

    Sound for the Moeller-Trumbore test below: it only counts a crossing at segment
    parameter t in (rtol, 1 - rtol), while a pair left out has its plane crossing at
    t <= -STRADDLE_MARGIN or t >= 1 + STRADDLE_MARGIN (the ends' distances to the plane
    differ by at most the length), farther than the test's round-off reaches (its
    parallel cut, |det| > 1e-12 of the scale, bounds that error by ~1e-4 * |a - p0| /
    |d| for a candidate within reach). On a curved surface nearly every candidate lies
    off the triangle's plane on one side, so few pairs are left to test.
    """
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nn = np.linalg.norm(n, axis=1)
    n = n / np.where(nn > 0, nn, 1.0)[:, None]
    da = np.einsum("ij,ij->i", n, a - tri[:, 0])
    db = np.einsum("ij,ij->i", n, b - tri[:, 0])
    margin = STRADDLE_MARGIN * np.linalg.norm(b - a, axis=1)
    apart = ((da > margin) & (db > margin)) | ((da < -margin) & (db < -margin))
    keep = ~apart | ~(nn > 0)
    return ei[keep], fi[keep]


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
