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

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: a director whose distances to its edge's ends are within this of the rest ones is at rest
REST_RTOL = 1e-12


@dataclass
class Reduction:
    """The basis T of one iterate and the fixed-pattern map ``A -> T^T A T``.

    Attributes
    ----------
    T : csr_matrix, shape (3N, nr)
        Columns: the 3n mesh DOFs (vertex-major), then one per director (edge order).
    pattern : csr_matrix, shape (nr, nr)
        Structural pattern of ``T^T A T`` (the same at every iterate, so CHOLMOD's
        symbolic analysis is reused).
    lin : ndarray of int64
        Row-major linear index (``row * nr + col``) of every entry of ``pattern``, sorted.
    """

    T: sp.csr_matrix
    pattern: sp.csr_matrix
    lin: np.ndarray

    def reduce(self, A: sp.spmatrix) -> sp.csr_matrix:
        """``T^T A T`` (nr, nr) in :attr:`pattern`, explicit zeros kept."""
        Q = (self.T.T @ A @ self.T).tocoo()
        nr = self.pattern.shape[0]
        pos = np.searchsorted(self.lin, Q.row.astype(np.int64) * nr + Q.col)
        data = np.bincount(pos, weights=Q.data, minlength=self.pattern.nnz)
        return sp.csr_matrix((data, self.pattern.indices, self.pattern.indptr),
                             shape=self.pattern.shape)

    def factored(self, solve_reduced):
        """``b (3N,) -> T (T^T A T)^-1 T^T b`` from the reduced solve."""
        T = self.T

        def solve(b):
            y = solve_reduced(T.T @ np.asarray(b, dtype=float).reshape(-1))
            return T @ np.asarray(y, dtype=float).reshape(-1)

        return solve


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
        self._pattern: tuple | None = None  # (A's (shape, nnz), P, lin): one per system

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

    # -- basis ------------------------------------------------------------------------------
    def basis(self, X: np.ndarray, held: np.ndarray, A_pattern: sp.csr_matrix) -> Reduction:
        """The :class:`Reduction` at ``X`` (N, 3) for the held flat DOFs ``held`` and the
        sparsity pattern of the full matrices it will reduce."""
        n, E = self.n, self.E
        N3 = 3 * (n + E)
        ea, eb = self.edges[:, 0], self.edges[:, 1]
        a, b, g = X[ea], X[eb], X[n:n + E]
        u = np.cross(b - a, g - a)
        u /= np.linalg.norm(u, axis=1)[:, None]
        # rows of M: (g - a), (g - b), u; columns of M^-1: the responses to each row
        Minv = np.linalg.inv(np.stack([g - a, g - b, u], axis=1))
        Da = Minv[:, :, 0, None] * (g - a)[:, None, :]  # (E, 3 row c of g, 3 col c' of a)
        Db = Minv[:, :, 1, None] * (g - b)[:, None, :]
        hmask = np.zeros(N3, dtype=bool)
        hmask[held] = True
        gid = n + np.arange(E)
        g_held = np.asarray(hmask.reshape(-1, 3)[gid].any(axis=1), dtype=bool)
        rows = [np.arange(3 * n)]
        cols = [np.arange(3 * n)]
        data = [np.ones(3 * n)]
        r_g = 3 * gid[:, None, None] + np.arange(3)[None, :, None]  # (E, 3, 1): g's rows
        for V, D in ((ea, Da), (eb, Db)):
            c_v = 3 * V[:, None, None] + np.arange(3)[None, None, :]  # (E, 1, 3): v's cols
            # held: zero entries, not absent ones, so that the pattern (and CHOLMOD's
            # symbolic analysis of T^T A T) does not depend on what is held
            follow = ~(hmask[c_v] | g_held[:, None, None])
            rows.append(np.broadcast_to(r_g, D.shape).reshape(-1))
            cols.append(np.broadcast_to(c_v, D.shape).reshape(-1))
            data.append((D * follow).reshape(-1))
        rows.append((3 * gid[:, None] + np.arange(3)).reshape(-1))
        cols.append(np.repeat(3 * n + np.arange(E), 3))
        data.append(u.reshape(-1))
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        T = sp.csr_matrix((np.concatenate(data), (rows_a, cols_a)), shape=(N3, self.n_reduced))
        key = (A_pattern.shape, A_pattern.nnz)
        if self._pattern is None or self._pattern[0] != key:
            ones = sp.csr_matrix((np.ones(rows_a.size), (rows_a, cols_a)),
                                 shape=(N3, self.n_reduced))
            S = sp.csr_matrix((np.ones(A_pattern.nnz), A_pattern.indices, A_pattern.indptr),
                              shape=A_pattern.shape)
            P = (ones.T @ S @ ones).tocsr()
            P.sort_indices()
            nr = self.n_reduced
            lin = (np.repeat(np.arange(nr, dtype=np.int64), np.diff(P.indptr)) * nr
                   + P.indices)
            self._pattern = (key, P, lin)
        return Reduction(T, self._pattern[1], self._pattern[2])


class ReducedFactorizer:
    """A :class:`~solver.core.linalg.Factorizer` seen through one iterate's
    :class:`Reduction`: ``factor(A)`` factors ``T^T A T`` and returns the lifted solve."""

    def __init__(self, fac, reduction: Reduction):
        self.fac = fac
        self.reduction = reduction

    @property
    def n_factorizations(self) -> int:
        return self.fac.n_factorizations

    def factor(self, A):
        solve_r = self.fac.factor(self.reduction.reduce(A))
        return self.reduction.factored(solve_r)
