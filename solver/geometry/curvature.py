"""Principal curvature fields on a triangle mesh.

Method
------
Per-vertex weighted least-squares fit of a cubic height function ("osculating jet")
over the tangent plane, after F. Cazals and M. Pouget, *Estimating differential
quantities using polynomial fitting of osculating jets*, Computer Aided Geometric
Design 22(2), 2005, 121-146. In a local frame (t1, t2, n) at vertex i the neighbors
x_j are fitted with

    w = d u + e v + a u^2 + b u v + c v^2 + (u^3, u^2 v, u v^2, v^3 terms),

the surface passing through x_i, with Gaussian weights exp(-r^2 / h^2) (h: RMS
in-plane distance of the neighborhood). Neighborhood: the 2-ring, grown to the 3-ring
where the 2-ring has fewer than ``_MIN_POINTS`` vertices (free edges, corners). The
linear terms absorb a tilted initial normal; the fit is repeated once in the frame of
the refined normal (-d, -e, 1), and the curvatures are those of the fitted graph at
the origin (Weingarten map including the residual slope).

Why a cubic: a degree-n jet recovers k-th order coefficients with error
O(h^(n-k+1)) without any symmetry assumption on the samples (Cazals & Pouget 2005).
A quadric (n = 2) is only O(h) on a one-sided neighborhood, i.e. at every free edge
(and on irregular meshes also inside); the cubic is O(h^2) there too. Measured on the
jittered saddle z = 1.5 (x^2 - y^2) / 2, 64 x 64 cells, max over all vertices: quadric
8.6% (observed order 1.1), cubic 0.9% (order 1.85); see
``tests/convergence/test_curvature_analytic.py``.

Fallbacks, so results are always finite: where the cubic normal equations are
rank-deficient (tested by the determinant of the unit-diagonal normal matrix) the
quadric sub-fit (its leading 5x5 block) is used; where that fails too, the vertex
takes its valid neighbors' mean shape tensor projected onto its tangent plane, and
zero curvature if no valid vertex is connected to it.

Sign convention: II(u, v) = -dn(u) . dx(v), so curvature is positive where the surface
bends toward the normal (sphere with outward normals: k1 = k2 = -1/R; z = a x^2 / 2
with +z normals: k = a along x). The positive side is the right-hand-rule side of the
faces, or that of ``normals`` when given; returned normals are those of the fit.

Vectorized: neighborhoods come from powers of the sparse vertex adjacency, are padded
to a common size with zero weights and solved as stacked small normal equations.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["CurvatureField", "principal_curvatures"]

_MIN_POINTS = 16  # fewer 2-ring points than this: use the 3-ring
_DET_MIN = {9: 1e-14, 5: 1e-10}  # scaled normal-matrix determinant below: rank-deficient
_CHUNK_SLOTS = 1 << 18  # padded neighbor slots per batched solve (bounds memory)
#: recent meshes' neighbourhoods (:class:`_Topology`) by their faces: a re-solve of the
#: same mesh (a slider drag) skips building them, ~3 ms at preview. Bounded: the
#: _TOPOLOGY_CACHE_SIZE last meshes of at most _TOPOLOGY_CACHE_MAX_VERTICES vertices.
_TOPOLOGY_CACHE: OrderedDict = OrderedDict()
_TOPOLOGY_CACHE_SIZE = 4
_TOPOLOGY_CACHE_MAX_VERTICES = 100_000


@dataclass
class CurvatureField:
    """Per-vertex principal curvatures and directions.

    Attributes
    ----------
    k1, k2 : ndarray, shape (n,)
        Principal curvatures, ``k1 >= k2``; positive where the surface bends toward
        the normal.
    dir1, dir2 : ndarray, shape (n, 3)
        Unit tangent principal directions of ``k1`` and ``k2``
        (``dir1 x dir2 = normals``).
    mean, gaussian : ndarray, shape (n,)
        ``(k1 + k2) / 2`` and ``k1 * k2``.
    normals : ndarray, shape (n, 3)
        Unit vertex normals of the fitted surface.
    """

    k1: np.ndarray
    k2: np.ndarray
    dir1: np.ndarray
    dir2: np.ndarray
    mean: np.ndarray
    gaussian: np.ndarray
    normals: np.ndarray

    def to_dict(self) -> dict:
        """All fields as nested lists (JSON-ready)."""
        return {
            name: getattr(self, name).tolist()
            for name in ("k1", "k2", "dir1", "dir2", "mean", "gaussian", "normals")
        }


def principal_curvatures(*, vertices, faces, normals=None) -> CurvatureField:
    """Estimate principal curvatures and directions at every vertex.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        Vertex positions.
    faces : array_like of int, shape (m, 3)
        Consistently oriented triangles; their right-hand-rule normal marks the
        positive side.
    normals : array_like, shape (n, 3), optional
        Initial vertex normals (also fixing the positive side). Default: area-weighted
        face normals.

    Returns
    -------
    CurvatureField
        Finite everywhere; see the module docstring for the method.
    """
    X = np.asarray(vertices, dtype=float)
    F = np.asarray(faces)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"vertices must have shape (n, 3), got {X.shape}")
    if F.size == 0:
        F = np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"faces must be integers of shape (m, 3), got {F.dtype} {F.shape}")
    n = X.shape[0]
    F = F.astype(np.int64)
    if F.size and (F.min() < 0 or F.max() >= n):
        raise ValueError("faces index outside vertices")
    if not np.all(np.isfinite(X)):
        raise ValueError("vertices must be finite")

    top = _topology(F, n)
    adj = top.adj
    if normals is None:
        N0 = np.zeros((n, 3))
        fn = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
        for c in range(3):
            np.add.at(N0, F[:, c], fn)
    else:
        N0 = np.array(normals, dtype=float)
        if N0.shape != (n, 3):
            raise ValueError(f"normals must have shape ({n}, 3), got {N0.shape}")
        N0[~np.isfinite(N0)] = 0.0
    N0 = _fix_normals(N0, adj)

    k1 = np.zeros(n)
    k2 = np.zeros(n)
    D1 = np.zeros((n, 3))
    Nout = N0.copy()
    ok = np.zeros(n, dtype=bool)
    for chunk in top.chunks:
        idx = chunk[0]
        r = _fit_chunk(X, N0, *chunk)
        k1[idx], k2[idx], D1[idx], Nout[idx], ok[idx] = r

    if not ok.all():
        k1, k2, D1, Nout = _fill_invalid(k1, k2, D1, Nout, ok, adj)

    D2 = np.cross(Nout, D1)
    return CurvatureField(
        k1=k1, k2=k2, dir1=D1, dir2=D2, mean=0.5 * (k1 + k2), gaussian=k1 * k2, normals=Nout
    )


# --------------------------------------------------------------------------- helpers


def _adjacency(F, n):
    """Symmetric vertex adjacency (CSR, no diagonal, unit entries)."""
    r = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    c = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    keep = r != c
    A = sp.csr_matrix((np.ones(keep.sum()), (r[keep], c[keep])), shape=(n, n))
    A.data[:] = 1.0
    return A


def _neighborhoods(adj, n):
    """2-ring of each vertex, 3-ring where the 2-ring is small (CSR, no diagonal)."""
    R1 = (adj + sp.identity(n, format="csr")).tocsr()
    R2 = R1 @ R1
    small = np.flatnonzero(np.diff(R2.indptr) - 1 < _MIN_POINTS)
    if small.size:
        R3 = R2[small] @ R1
        keep = np.ones(n)
        keep[small] = 0.0
        lift = sp.csr_matrix((np.ones(small.size), (small, np.arange(small.size))),
                             shape=(n, small.size))
        R2 = sp.diags(keep) @ R2 + lift @ R3
    R2 = R2.tocsr()
    R2.setdiag(0.0)
    R2.eliminate_zeros()
    R2.sort_indices()
    return R2


def _unit(V):
    L = np.linalg.norm(V, axis=-1, keepdims=True)
    return V / np.where(L > 0, L, 1.0), L[..., 0]


def _fix_normals(N, adj):
    """Unit normals; zero ones borrow their neighbors' average, else +z."""
    N, L = _unit(N)
    bad = ~(L > 0)
    for _ in range(5):
        if not bad.any():
            break
        avg = adj[bad] @ (N * (~bad)[:, None])
        N[bad], Lb = _unit(avg)
        bad[np.flatnonzero(bad)[Lb > 0]] = False
    N[bad] = (0.0, 0.0, 1.0)
    return N


def _tangent_frame(N):
    """Unit t1, t2 with (t1, t2, N) right-handed orthonormal."""
    a = np.where(np.abs(N[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1, _ = _unit(np.cross(a, N))
    return t1, np.cross(N, t1)


def _sym2_eig(s11, s12, s22):
    """Eigenvalues (k1 >= k2) and the angle of the k1 eigenvector of [[s11,s12],[s12,s22]]."""
    m = 0.5 * (s11 + s22)
    r = np.hypot(0.5 * (s11 - s22), s12)
    return m + r, m - r, 0.5 * np.arctan2(2.0 * s12, s11 - s22)


@dataclass(frozen=True)
class _Topology:
    """What the fit needs of a mesh's connectivity alone (arrays read-only).

    Attributes
    ----------
    adj : vertex adjacency (:func:`_adjacency`).
    chunks : per batched fit, ``(idx, counts, mask, nbr)``: its vertices (c,), their
        neighbour counts (c,), the valid slots (c, K) and the padded neighbours (c, K)
        (the vertex itself in padded slots).
    """

    adj: sp.csr_matrix
    chunks: tuple


def _topology(F: np.ndarray, n: int) -> _Topology:
    """The :class:`_Topology` of faces ``F`` (m, 3) int64 over ``n`` vertices, cached."""
    key = None
    if n <= _TOPOLOGY_CACHE_MAX_VERTICES:
        h = hashlib.blake2b(np.ascontiguousarray(F).tobytes(), digest_size=16)
        key = (n, F.shape, h.hexdigest())
        top = _TOPOLOGY_CACHE.get(key)
        if top is not None:
            _TOPOLOGY_CACHE.move_to_end(key)
            return top
    adj = _adjacency(F, n)
    nbr_csr = _neighborhoods(adj, n)
    counts = np.diff(nbr_csr.indptr)
    order = np.argsort(counts, kind="stable")  # similar sizes share a chunk: less padding
    order = order[counts[order] > 0]
    chunks = []
    s = 0
    while s < order.size:  # chunks of at most _CHUNK_SLOTS padded neighbor slots
        e = min(order.size, s + _CHUNK_SLOTS // 16)
        K = int(counts[order[e - 1]])
        if (e - s) * K > _CHUNK_SLOTS:
            e = s + max(1, _CHUNK_SLOTS // K)
        chunks.append(_chunk(nbr_csr, order[s:e]))
        s = e
    for a in (adj.data, adj.indices, adj.indptr, *(a for c in chunks for a in c)):
        a.setflags(write=False)
    top = _Topology(adj, tuple(chunks))
    if key is not None:
        _TOPOLOGY_CACHE[key] = top
        while len(_TOPOLOGY_CACHE) > _TOPOLOGY_CACHE_SIZE:
            _TOPOLOGY_CACHE.popitem(last=False)
    return top


def _chunk(nbr_csr, idx):
    """``(idx, counts, mask, nbr)`` of the vertices ``idx`` (see :class:`_Topology`)."""
    counts = np.diff(nbr_csr.indptr)[idx]
    K = int(counts.max())
    slot = np.arange(K)
    mask = slot[None, :] < counts[:, None]
    pos = np.minimum(nbr_csr.indptr[idx][:, None] + slot[None, :], nbr_csr.indices.size - 1)
    nbr = np.where(mask, nbr_csr.indices[pos], idx[:, None])
    return idx, counts, mask, nbr


def _fit_chunk(X, N0, idx, counts, mask, nbr):
    """Jet fit for the vertices ``idx`` (their neighbourhoods as :func:`_chunk` gives
    them): returns k1, k2, dir1, normal, ok."""
    K = nbr.shape[1]
    P = X[nbr] - X[idx][:, None, :]  # (c, K, 3), zero in padded slots

    Nv = N0[idx]
    for it in range(2):
        t1, t2 = _tangent_frame(Nv)
        loc = P @ np.stack([t1, t2, Nv], axis=2)  # (c, K, 3) local coordinates
        u, v, w = loc[..., 0], loc[..., 1], loc[..., 2]
        h = np.sqrt(np.sum(u * u + v * v, axis=1) / np.maximum(counts, 1))
        h = np.where(h > 0, h, 1.0)
        s, t, z = u / h[:, None], v / h[:, None], w / h[:, None]
        Mt = np.empty((idx.size, 9, K))  # monomials, one row each
        s2, t2_ = s * s, t * t
        for r, mono in enumerate((s, t, s2, s * t, t2_, s2 * s, s2 * t, s * t2_, t2_ * t)):
            Mt[:, r] = mono
        sw = mask * np.exp(-0.5 * (s2 + t2_))  # sqrt of the Gaussian weight exp(-r^2/h^2)
        Mt *= sw[:, None, :]
        A = Mt @ Mt.transpose(0, 2, 1)
        b = (Mt @ (z * sw)[..., None])[..., 0]
        g, ok = _solve_jet(A, b)
        d, e = g[:, 0], g[:, 1]
        n_new, _ = _unit(Nv - d[:, None] * t1 - e[:, None] * t2)
        if it == 0:
            Nv = np.where(ok[:, None], n_new, Nv)

    # Weingarten map of the graph w = f(u, v) at the origin, in local (t1, t2, n) coords.
    fuu, fuv, fvv = 2.0 * g[:, 2] / h, g[:, 3] / h, 2.0 * g[:, 4] / h
    W = np.sqrt(1.0 + d * d + e * e)
    ex = np.stack([np.ones_like(d), np.zeros_like(d), d], axis=1)  # x_u
    ey = np.stack([np.zeros_like(d), np.ones_like(d), e], axis=1)  # x_v
    nl = np.stack([-d, -e, np.ones_like(d)], axis=1) / W[:, None]
    e1, lu = _unit(ex)
    e2 = np.cross(nl, e1)
    # [x_u x_v] = [e1 e2] T with T upper triangular; S = T^-T II T^-1.
    T11, T12, T22 = lu, np.sum(ey * e1, axis=1), np.sum(ey * e2, axis=1)
    L, Mm, Nn = fuu / W, fuv / W, fvv / W
    # Ti = T^-1 = [[1/T11, -T12/(T11 T22)], [0, 1/T22]]
    a11, a12, a22 = 1.0 / T11, -T12 / (T11 * T22), 1.0 / T22
    s11 = a11 * a11 * L
    s12 = a11 * (a12 * L + a22 * Mm)
    s22 = a12 * a12 * L + 2.0 * a12 * a22 * Mm + a22 * a22 * Nn
    k1, k2, th = _sym2_eig(s11, s12, s22)
    dl = np.cos(th)[:, None] * e1 + np.sin(th)[:, None] * e2
    frame = np.stack([t1, t2, Nv], axis=1)  # rows: local axes in global coords
    D1 = np.einsum("ci,cij->cj", dl, frame)
    Ng = np.einsum("ci,cij->cj", nl, frame)
    D1 = _unit(D1 - np.sum(D1 * Ng, axis=1, keepdims=True) * Ng)[0]
    ok &= np.isfinite(k1) & np.isfinite(k2) & np.all(np.isfinite(D1), axis=1)
    ok &= np.all(np.isfinite(Ng), axis=1)
    Ng = np.where(ok[:, None], Ng, N0[idx])
    return np.where(ok, k1, 0.0), np.where(ok, k2, 0.0), np.where(ok[:, None], D1, 0.0), Ng, ok


def _solve_jet(A, b):
    """Cubic fit where well-posed, else the quadric sub-fit; flags vertices with neither.

    Well-posedness test: the determinant of the unit-diagonal (Jacobi-scaled) normal
    matrix, which lies in [0, 1] and vanishes exactly for a rank-deficient fit.
    """
    c, p = b.shape
    dg = np.einsum("cii->ci", A)
    rs = 1.0 / np.sqrt(np.where(dg > 0, dg, np.inf))
    C = A * rs[:, :, None] * rs[:, None, :]
    g = np.zeros((c, p))
    ok = np.zeros(c, dtype=bool)
    for q in (9, 5):
        todo = np.flatnonzero(~ok & np.all(dg[:, :q] > 0, axis=1))
        Cq = C[todo, :q, :q]
        good = np.linalg.det(Cq) > _DET_MIN[q]
        Cq[~good] = np.eye(q)
        x = np.linalg.solve(Cq, (b[todo, :q] * rs[todo, :q])[..., None])[..., 0]
        x *= rs[todo, :q]
        good &= np.all(np.isfinite(x), axis=1)
        g[todo[good], :q] = x[good]
        ok[todo[good]] = True
    return g, ok


def _fill_invalid(k1, k2, D1, N, ok, adj):
    """Invalid vertices take their valid neighbors' mean normal and mean shape tensor
    (projected onto the new tangent plane), spreading inward for up to 10 rings."""
    n = k1.size
    D2 = np.cross(N, D1)
    S = (k1[:, None, None] * D1[:, :, None] * D1[:, None, :]
         + k2[:, None, None] * D2[:, :, None] * D2[:, None, :]).reshape(n, 9)
    N = N.copy()
    valid = ok.copy()
    for _ in range(10):
        bad = np.flatnonzero(~valid)
        if bad.size == 0:
            break
        sub = adj[bad]
        cnt = sub @ valid.astype(float)
        has = cnt > 0
        if not has.any():
            break
        rows, sub = bad[has], sub[has]
        S[rows] = (sub @ (S * valid[:, None])) / cnt[has, None]
        Nn, L = _unit(sub @ (N * valid[:, None]))
        N[rows[L > 0]] = Nn[L > 0]
        valid[rows] = True
    fix = np.flatnonzero(~ok)
    t1, t2 = _tangent_frame(N[fix])
    S3 = S[fix].reshape(-1, 3, 3)
    s11 = np.einsum("ci,cij,cj->c", t1, S3, t1)
    s12 = 0.5 * (np.einsum("ci,cij,cj->c", t1, S3, t2) + np.einsum("ci,cij,cj->c", t2, S3, t1))
    s22 = np.einsum("ci,cij,cj->c", t2, S3, t2)
    a, b, th = _sym2_eig(s11, s12, s22)
    k1, k2, D1 = k1.copy(), k2.copy(), D1.copy()
    k1[fix], k2[fix] = a, b  # zero where no valid vertex was reachable (S stayed 0)
    D1[fix] = np.cos(th)[:, None] * t1 + np.sin(th)[:, None] * t2
    return k1, k2, D1, N
