"""Certificates of indefiniteness from small principal submatrices, without factoring.

If a principal submatrix A[S, S] has an eigenvalue lam < 0 with unit eigenvector w, the
vector v (w on S, zero elsewhere) has v^T A v = lam < 0, so A is not positive definite
(Cauchy's interlacing theorem: lam_min(A) <= lam_min(A[S, S])); and A + mu M is not either
while lam + mu v^T M v < 0. Newton tries the exact Hessian first at every iterate, and
where it is indefinite a failed Cholesky costs about as much as a successful one. Where
the indefiniteness is local (a compressed spring that its neighbours do not hold
sideways: the hanging net's folds), the 3 x 3 block of a vertex or the block of an edge's
DOFs already shows it, for the price of a batch of small eigenvalue problems.

The groups are the system's to choose (:meth:`solver.core.system.System.principal_groups`,
:meth:`solver.core.gauge.DirectorGauge.principal_groups`): each an (m, k) array of DOF
indices of the factored matrix, m submatrices of size k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: a Rayleigh quotient above -ROUNDOFF times its block's largest diagonal entry is round-off
ROUNDOFF = 1e-10


@dataclass
class Certificate:
    """The lowest eigenvalue over the principal submatrices and where it is.

    Attributes
    ----------
    lam : float
        Lowest eigenvalue of any group's submatrix (an upper bound on lam_min(A)).
    v : ndarray, shape (N,)
        Its unit eigenvector, zero outside the group (N = A's order).
    """

    lam: float
    v: np.ndarray

    def rules_out(self, mu: float = 0.0, vMv: float = 1.0) -> bool:
        """``A + mu M`` is certainly not positive definite (``vMv`` = v^T M v)."""
        return self.lam + mu * vMv < 0.0


class PrincipalBlocks:
    """Gather the principal submatrices of fixed DOF groups from matrices of one pattern.

    Parameters
    ----------
    groups : list of ndarray of int, each shape (m, k)
        DOF groups (rows of each array), in the matrix's coordinates.
    pattern : csr_matrix, shape (N, N)
        The sparsity pattern (sorted indices) of every matrix to certify; an entry of a
        submatrix outside it is zero.
    """

    def __init__(self, groups: list[np.ndarray], pattern: sp.csr_matrix):
        N = pattern.shape[0]
        row = np.repeat(np.arange(N, dtype=np.int64), np.diff(pattern.indptr))
        keys = row * N + pattern.indices  # row-major: sorted for sorted indices
        self.key = (pattern.shape, pattern.nnz)
        self.N = N
        self.groups = [np.asarray(g, dtype=np.int64) for g in groups if len(g)]
        self._pos = []
        for g in self.groups:
            want = (g[:, :, None] * N + g[:, None, :]).reshape(-1)
            pos = np.minimum(np.searchsorted(keys, want), keys.size - 1)
            # outside the pattern: read the appended zero (index nnz)
            self._pos.append(np.where(keys[pos] == want, pos, pattern.nnz))

    def certify(self, A: sp.csr_matrix) -> Certificate:
        """The :class:`Certificate` of ``A`` (in the pattern given at construction)."""
        data = np.append(A.data, 0.0)
        best_lam, best_v = np.inf, None
        for g, pos in zip(self.groups, self._pos, strict=True):
            m, k = g.shape
            found = _first_negative_pivot(data[pos].reshape(m, k, k))
            if found is not None and found[0] < best_lam:
                best_lam = found[0]
                best_v = np.zeros(self.N)
                best_v[g[found[1]]] = found[2]
        if best_v is None:
            return Certificate(np.inf, np.zeros(self.N))
        return Certificate(best_lam, best_v)


def _first_negative_pivot(S: np.ndarray) -> tuple[float, int, np.ndarray] | None:
    """Unpivoted LDL^T of every matrix of ``S`` (m, k, k), vectorized over m: a matrix is
    not positive definite exactly when a pivot d_j <= 0 comes (Sylvester). With v =
    L^-T e_j on its leading j + 1 rows, v^T S v = d_j (Golub and Van Loan, *Matrix
    Computations*, 4th ed., sec. 4.1). Returns (the lowest Rayleigh quotient v^T S v /
    |v|^2 below -:data:`ROUNDOFF` of its block's scale, the index of its matrix, v / |v|),
    or None when there is none."""
    m, k = S.shape[:2]
    L = np.zeros((m, k, k))
    d = np.ones((m, k))
    first = np.full(m, k)  # index of the first non-positive pivot (k: none)
    for j in range(k):
        LDj = L[:, j, :j] * d[:, :j]  # row j of L D
        dj = S[:, j, j] - (LDj * L[:, j, :j]).sum(axis=1)
        bad = (dj <= 0.0) & (first == k)
        first[bad] = j
        d[:, j] = np.where(first < k, np.where(bad, dj, 1.0), dj)  # failed: go on with 1
        if j + 1 < k:
            s = S[:, j + 1:, j] - (L[:, j + 1:, :j] * LDj[:, None, :]).sum(axis=2)
            L[:, j + 1:, j] = s / d[:, j, None]
    hit = np.flatnonzero(first < k)
    if hit.size == 0:
        return None
    jh = first[hit]
    Lh = L[hit]
    v = np.zeros((hit.size, k))
    v[np.arange(hit.size), jh] = 1.0
    for i in range(k - 2, -1, -1):  # L^T v = e_j, from the bottom row up
        below = i < jh
        acc = np.einsum("mp,mp->m", Lh[:, i + 1:, i], v[:, i + 1:])
        v[:, i] = np.where(below, -acc, v[:, i])
    nv2 = np.einsum("mi,mi->m", v, v)
    # the quotient evaluated directly (d_j in exact arithmetic), and only where it is
    # clearly negative: a round-off pivot of a positive definite block certifies nothing
    rho = np.einsum("mi,mij,mj->m", v, S[hit], v) / nv2
    scale = np.abs(np.diagonal(S[hit], axis1=1, axis2=2)).max(axis=1)
    rho = np.where(rho < -ROUNDOFF * scale, rho, np.inf)
    b = int(np.argmin(rho))
    if not np.isfinite(rho[b]):
        return None
    return float(rho[b]), int(hit[b]), v[b] / np.sqrt(nv2[b])
