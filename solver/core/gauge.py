"""Reduced coordinates for director vertices: one unknown per mid-edge director.

A laminate's system (:mod:`solver.laminate.model`) has a director vertex g per mesh edge
(a, b): the unit normal of the triangle (a, b, g) is the shell's normal at the edge
midpoint. The energy depends on g only through that normal, and two springs hold g at its
rest distances from a and b, so of g's three coordinates one is physical (the rotation
about the edge) and two are gauge. Newton on all three factors 12 unknowns per mesh vertex
(3 per vertex, 3 per edge, ~3 edges per vertex); in reduced coordinates it factors 6, as a
scalar-per-edge discretization would (libshell's MidedgeAngle family), with the same
discrete energy and so the same equilibria.

Per iterate x, the step is ``p = T y`` with T (3N x (3n + E)), a fixed sparsity pattern:

- a mesh-vertex column moves that vertex and carries each director of its edges along
  rigidly: dg solves (g - a) . (dg - da) = 0, (g - b) . (dg - db) = 0, u . dg = 0 (the
  distances to a and b kept to first order, no turn about the edge; u is the unit normal
  of the triangle (a, b, g)), so dg = c_a (g - a)^T da + c_b (g - b)^T db with c_a, c_b
  the first two columns of [g - a; g - b; u]^-1;
- a director column turns the director about its edge: dg = u.

The model is ``T^T H T`` and its step ``T (T^T H T)^-1 T^T g``: Newton in those
coordinates. The director springs add nothing to ``T^T H T`` at rest (a tangent step keeps
their lengths to first order), and what a step leaves of their stretch (second order) is
taken back by :meth:`DirectorGauge.retract`, which puts every director back at its rest
distances from its edge, keeping its turn; the line search evaluates retracted points,
whose energy is never higher (the shell's energy does not change, the springs' falls to
zero).

Held DOFs stay held: a held mesh DOF's column is that DOF alone (no director follows it),
and a held director (a clamped edge) neither turns nor follows its edge.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np
import scipy.sparse as sp

#: a director whose distances to its edge's ends are within this of the rest ones is at rest
REST_RTOL = 1e-12
#: layouts kept by mesh and pattern, for re-solves of the same mesh (a slider's ticks, a
#: sweep); only of systems of at most _LAYOUT_CACHE_MAX_DOFS unknowns, like
#: solver.core.linalg's symbolic analyses
_LAYOUT_CACHE: OrderedDict = OrderedDict()
_LAYOUT_CACHE_SIZE = 4
_LAYOUT_CACHE_MAX_DOFS = 100_000
_LAYOUT_LOCK = threading.Lock()


class Reduction:
    """The basis T of one iterate and the fixed-pattern map ``A -> T^T A T``.

    T is held in 3 x 3 blocks (BSR) with every column padded to a block: a director's
    one column (its turn u) is the first of its block, the other two are zero. Block
    products keep zero blocks (SciPy's ``bsr_matmat`` does not prune them, unlike CSR
    products, which drop exact zeros), so ``T^T A T`` always has the same block pattern
    and its reduced entries are read out by one fixed gather: no search, no scatter per
    model (:class:`_Layout`).

    Attributes
    ----------
    Tb, Tt : bsr_matrix, shape (3N, 3N)
        T and T^T, padded (block rows and columns: system vertices).
    layout : _Layout
        The fixed index maps of the system's pattern.
    """

    def __init__(self, Tb: sp.bsr_matrix, Tt: sp.bsr_matrix, layout: _Layout):
        self.Tb, self.Tt, self.layout = Tb, Tt, layout

    @property
    def T(self) -> sp.csr_matrix:
        """T (3N, nr) in CSR, unpadded: the 3n mesh DOFs (vertex-major), then one column
        per director (edge order)."""
        return self.Tb.tocsr()[:, self.layout.keep]

    def reduce(self, A: sp.spmatrix) -> sp.csr_matrix:
        """``T^T A T`` (nr, nr) in the fixed reduced pattern, explicit zeros kept."""
        lay = self.layout
        Ab = sp.bsr_matrix((A.data[lay.a_perm].reshape(-1, 3, 3), lay.a_indices, lay.a_indptr),
                           shape=A.shape, blocksize=(3, 3))
        P = self.Tt @ (Ab @ self.Tb)
        return sp.csr_matrix((lay.gather(P), lay.r_indices, lay.r_indptr),
                             shape=(lay.nr, lay.nr))

    def lift(self, y: np.ndarray) -> np.ndarray:
        """``T y`` (3N,) of a reduced vector ``y`` (nr,)."""
        yp = np.zeros(self.Tb.shape[1])
        yp[self.layout.keep] = np.asarray(y, dtype=float).reshape(-1)
        return self.Tb @ yp

    def factored(self, solve_reduced):
        """``b (3N,) -> T (T^T A T)^-1 T^T b`` from the reduced solve."""
        keep, Tt = self.layout.keep, self.Tt

        def solve(b):
            return self.lift(solve_reduced((Tt @ np.asarray(b, dtype=float).reshape(-1))[keep]))

        return solve


class _Layout:
    """Index maps of one system pattern, built once (every array indexes data only).

    Parameters
    ----------
    n, E : int
        Mesh vertices and directors (system vertices N = n + E).
    edges : ndarray of int, shape (E, 2)
    A_pattern : csr_matrix, shape (3N, 3N)
        The full models' pattern: dense 3 x 3 blocks (every term couples whole vertices).

    Attributes
    ----------
    keep : ndarray of int, shape (nr,)
        Padded index of every reduced DOF: 3v + c for the mesh, 3(n + e) for director e.
    t_indptr, t_indices, t_order : block pattern of T and the order that sorts its
        blocks as built by :meth:`DirectorGauge.basis` (mesh identities, then each
        director's a, b and own block); ``tt_*`` the same for T^T.
    a_perm, a_indptr, a_indices : A's CSR data reordered into 3 x 3 blocks.
    r_indptr, r_indices : the reduced CSR pattern (sorted); its data comes from the
        product's blocks by :meth:`gather`.
    """

    def __init__(self, n: int, E: int, edges: np.ndarray, A_pattern: sp.csr_matrix):
        N = n + E
        self.key = (A_pattern.shape, A_pattern.nnz)
        self.n, self.E, self.nr = n, E, 3 * n + E
        self.keep = np.concatenate([np.arange(3 * n), 3 * (n + np.arange(E))])
        gid = n + np.arange(E)
        # T's blocks in build order: (v, v) identities, (g, a), (g, b), (g, g)
        brow = np.concatenate([np.arange(n), gid, gid, gid])
        bcol = np.concatenate([np.arange(n), edges[:, 0], edges[:, 1], gid])
        self.t_order, self.t_indptr, self.t_indices = _block_pattern(brow, bcol, N)
        self.tt_order, self.tt_indptr, self.tt_indices = _block_pattern(bcol, brow, N)
        self.a_perm, self.a_indptr, self.a_indices = _csr_to_blocks(A_pattern)
        self._product_key: tuple | None = None

    def gather(self, P: sp.bsr_matrix) -> np.ndarray:
        """The reduced CSR data from the padded product P (its block pattern is fixed; the
        read-out positions are built on the first product and checked on every one)."""
        if (self._product_key is None or not np.array_equal(P.indptr, self._product_key[0])
                or not np.array_equal(P.indices, self._product_key[1])):
            self._build_gather(P)
        return P.data.reshape(-1)[self._pos]

    def _build_gather(self, P: sp.bsr_matrix) -> None:
        N = self.n + self.E
        bi = np.repeat(np.arange(N), np.diff(P.indptr))  # block row of every block
        bj = P.indices
        r, c = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
        rows = (3 * bi[:, None, None] + r).reshape(-1)  # padded indices of every entry
        cols = (3 * bj[:, None, None] + c).reshape(-1)
        pos = np.arange(rows.size)
        to_reduced = np.full(3 * N, -1, dtype=np.int64)
        to_reduced[self.keep] = np.arange(self.nr)
        rr, cc = to_reduced[rows], to_reduced[cols]
        ok = (rr >= 0) & (cc >= 0)
        rr, cc, pos = rr[ok], cc[ok], pos[ok]
        order = np.lexsort((cc, rr))
        self._pos = pos[order]
        self.r_indices = cc[order].astype(np.int32)
        self.r_indptr = np.concatenate(
            [[0], np.cumsum(np.bincount(rr, minlength=self.nr))]).astype(np.int32)
        self._product_key = (P.indptr.copy(), P.indices.copy())


def _layout_for(n: int, E: int, edges: np.ndarray, A_pattern: sp.csr_matrix) -> _Layout:
    """The :class:`_Layout` of the mesh ``edges`` and the pattern, from the cache or built.

    A layout only holds index maps (its product read-out is checked on every use), so
    systems of the same mesh share it: a re-solve skips building it (a slider tick of
    setup 1 at preview went 95-99 -> 85-86 ms, bench/interactive.py's drag side by side)."""
    if 3 * (n + E) > _LAYOUT_CACHE_MAX_DOFS:
        return _Layout(n, E, edges, A_pattern)
    h = hashlib.blake2b(np.ascontiguousarray(edges).tobytes(), digest_size=16)
    h.update(A_pattern.indptr.tobytes())
    h.update(A_pattern.indices.tobytes())
    key = (n, E, A_pattern.shape, h.hexdigest())
    with _LAYOUT_LOCK:
        lay = _LAYOUT_CACHE.get(key)
        if lay is not None:
            _LAYOUT_CACHE.move_to_end(key)
            return lay
    lay = _Layout(n, E, edges, A_pattern)
    with _LAYOUT_LOCK:
        _LAYOUT_CACHE[key] = lay
        while len(_LAYOUT_CACHE) > _LAYOUT_CACHE_SIZE:
            _LAYOUT_CACHE.popitem(last=False)
    return lay


def _block_pattern(brow: np.ndarray, bcol: np.ndarray, N: int):
    """Sorting order, indptr and indices of the blocks (brow[k], bcol[k]) of an N x N
    block matrix (no duplicates)."""
    order = np.lexsort((bcol, brow))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(brow, minlength=N))])
    return order, indptr.astype(np.int32), bcol[order].astype(np.int32)


def _csr_to_blocks(A: sp.csr_matrix):
    """For a CSR matrix made of dense 3 x 3 blocks with sorted indices (a system's
    pattern is), the permutation of its data into BSR block order ((nb, 3, 3),
    row-major in each block), and the BSR indptr and indices."""
    indptr, indices = A.indptr, A.indices
    nb_row = np.diff(indptr)[0::3] // 3  # blocks per block row
    b_indptr = np.concatenate([[0], np.cumsum(nb_row)])
    start = indptr[0:-1:3]  # CSR position of each block row's first entry
    blk_row = np.repeat(np.arange(nb_row.size), nb_row)
    rank = np.arange(b_indptr[-1]) - b_indptr[blk_row]  # block's rank in its block row
    r, c = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    perm = (start[blk_row][:, None, None] + r * 3 * nb_row[blk_row][:, None, None]
            + 3 * rank[:, None, None] + c)
    b_indices = indices[start[blk_row] + 3 * rank] // 3
    dense = np.array_equal(np.diff(indptr), np.repeat(3 * nb_row, 3)) and np.array_equal(
        indices[perm].reshape(-1),
        np.broadcast_to(3 * b_indices[:, None, None] + c, perm.shape).reshape(-1))
    if not dense:
        raise ValueError("the models' pattern is not made of dense 3 x 3 blocks")
    return perm.reshape(-1), b_indptr.astype(np.int32), b_indices.astype(np.int32)


class DirectorGauge:
    """Reduced coordinates and retraction for the director vertices of a laminate system.

    Parameters
    ----------
    n_mesh : int
        Mesh vertices (system vertices 0..n_mesh-1).
    edges : ndarray of int, shape (E, 2)
        Mesh edges (a, b); system vertex ``n_mesh + e`` is edge e's director.
    rest_a, rest_b : ndarray, shape (E,)
        Rest distances of each director from a and from b (its springs' rest lengths).
    """

    def __init__(self, n_mesh: int, edges: np.ndarray, rest_a: np.ndarray,
                 rest_b: np.ndarray):
        self.n = int(n_mesh)
        self.edges = np.asarray(edges, dtype=np.int64)
        self.La = np.asarray(rest_a, dtype=float)
        self.Lb = np.asarray(rest_b, dtype=float)
        E = self.edges.shape[0]
        self.E = E
        self.n_reduced = 3 * self.n + E
        self._layout: _Layout | None = None  # index maps of the system's pattern

    # -- retraction -------------------------------------------------------------------------
    def retract(self, X: np.ndarray) -> np.ndarray:
        """``X`` (N, 3) with every director at its rest distances from its edge's ends, in
        the half-plane (bounded by the edge's line) it is in; a new array. Directors
        already at rest (to :data:`REST_RTOL`) are left exactly as they are, so that a
        retracted configuration is a fixed point (a warm start's equilibrium is not moved
        by round-off)."""
        n, E = self.n, self.E
        X = np.array(X, dtype=float)
        a, b = X[self.edges[:, 0]], X[self.edges[:, 1]]
        g = X[n:n + E]
        off = ((np.abs(np.linalg.norm(g - a, axis=1) - self.La) > REST_RTOL * self.La)
               | (np.abs(np.linalg.norm(g - b, axis=1) - self.Lb) > REST_RTOL * self.Lb))
        if not off.any():
            return X
        a, b, g = a[off], b[off], g[off]
        La, Lb = self.La[off], self.Lb[off]
        e = b - a
        d = np.linalg.norm(e, axis=1)
        e /= d[:, None]
        s = (La ** 2 - Lb ** 2 + d ** 2) / (2.0 * d)  # foot along the edge from a
        h = np.sqrt(np.maximum(La ** 2 - s ** 2, 0.0))  # height above the edge's line
        w = g - a
        w -= np.einsum("ij,ij->i", w, e)[:, None] * e
        w /= np.linalg.norm(w, axis=1)[:, None]
        X[n + np.flatnonzero(off)] = a + s[:, None] * e + h[:, None] * w
        return X

    def principal_groups(self) -> list[np.ndarray]:
        """DOF groups of the reduced matrix whose principal submatrices certify
        indefiniteness (:mod:`solver.core.certificate`): each mesh vertex's 3 DOFs, and
        each edge's 7 (its two vertices and its director's turn)."""
        n, E = self.n, self.E
        vert = 3 * np.arange(n)[:, None] + np.arange(3)
        edge = np.concatenate([vert[self.edges[:, 0]], vert[self.edges[:, 1]],
                               (3 * n + np.arange(E))[:, None]], axis=1)
        return [vert, edge]

    # -- basis ------------------------------------------------------------------------------
    def basis(self, X: np.ndarray, held: np.ndarray, A_pattern: sp.csr_matrix) -> Reduction:
        """The :class:`Reduction` at ``X`` (N, 3) for the held flat DOFs ``held`` and the
        sparsity pattern of the full matrices it will reduce."""
        n, E = self.n, self.E
        ea, eb = self.edges[:, 0], self.edges[:, 1]
        a, b, g = X[ea], X[eb], X[n:n + E]
        u = np.cross(b - a, g - a)
        u /= np.linalg.norm(u, axis=1)[:, None]
        # rows of M: (g - a), (g - b), u; columns of M^-1: the responses to each row
        Minv = np.linalg.inv(np.stack([g - a, g - b, u], axis=1))
        Da = Minv[:, :, 0, None] * (g - a)[:, None, :]  # (E, 3 row c of g, 3 col c' of a)
        Db = Minv[:, :, 1, None] * (g - b)[:, None, :]
        hmask = np.zeros(3 * (n + E), dtype=bool)
        hmask[held] = True
        hv = hmask.reshape(-1, 3)
        g_held = np.asarray(hv[n:].any(axis=1), dtype=bool)
        # held: zero entries, not absent ones, so that the pattern (and CHOLMOD's
        # symbolic analysis of T^T A T) does not depend on what is held
        Da *= ~(hv[ea][:, None, :] | g_held[:, None, None])
        Db *= ~(hv[eb][:, None, :] | g_held[:, None, None])
        Du = np.zeros((E, 3, 3))
        Du[:, :, 0] = u  # a director's column: its turn, first of its padded block
        blocks = np.concatenate([np.broadcast_to(np.eye(3), (n, 3, 3)), Da, Db, Du])
        lay = self._layout
        if lay is None or lay.key != (A_pattern.shape, A_pattern.nnz):
            lay = self._layout = _layout_for(n, E, self.edges, A_pattern)
        shape = (3 * (n + E), 3 * (n + E))
        Tb = sp.bsr_matrix((blocks[lay.t_order], lay.t_indices, lay.t_indptr), shape=shape)
        Tt = sp.bsr_matrix((blocks[lay.tt_order].transpose(0, 2, 1), lay.tt_indices,
                            lay.tt_indptr), shape=shape)
        return Reduction(Tb, Tt, lay)


class ReducedFactorizer:
    """A :class:`~solver.core.linalg.Factorizer` seen through one iterate's
    :class:`Reduction`: ``factor(A)`` factors ``T^T A T`` and returns the lifted solve."""

    def __init__(self, fac, reduction: Reduction):
        self.fac = fac
        self.reduction = reduction
        self._last: tuple | None = None  # (A, T^T A T) of the last model reduced

    def reduced(self, A):
        """``T^T A T``, reduced once per model (a certificate and the factorization of the
        same model share it)."""
        if self._last is None or self._last[0] is not A:
            self._last = (A, self.reduction.reduce(A))
        return self._last[1]

    @property
    def n_factorizations(self) -> int:
        return self.fac.n_factorizations

    def factor(self, A):
        solve_r = self.fac.factor(self.reduced(A))
        return self.reduction.factored(solve_r)
