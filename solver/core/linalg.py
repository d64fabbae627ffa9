"""Sparse symmetric factorization with a positive-definiteness test.

Backends, chosen by measurement (see ``bench/solver_scaling.py``):

- ``"cholmod"``: CHOLMOD through scikit-sparse, if it is installed (optional extra
  ``cholmod``). The symbolic analysis is done once per sparsity pattern and reused;
  each Newton iteration only refactors numerically. A failed Cholesky means "not PD".
- ``"superlu"``: SciPy's SuperLU with a symmetric fill-reducing ordering and diagonal
  pivoting only (``diag_pivot_thresh=0``, ``SymmetricMode``). Then A = L D L^T up to
  scaling and, by Sylvester's law of inertia, A is positive definite exactly when every
  pivot (the diagonal of U) is positive. This is the always-available fallback.

``Factorizer(backend="auto")`` takes CHOLMOD when it imports, else SuperLU.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:  # optional accelerated backend
    from sksparse.cholmod import CholmodNotPositiveDefiniteError
    from sksparse.cholmod import analyze as _cholmod_analyze

    HAVE_CHOLMOD = True
except Exception:  # pragma: no cover - depends on the install
    HAVE_CHOLMOD = False


class NotPositiveDefinite(Exception):
    """The matrix has a non-positive pivot."""


def available_backends() -> list[str]:
    return (["cholmod"] if HAVE_CHOLMOD else []) + ["superlu"]


class Factorizer:
    """Factor symmetric matrices that share one sparsity pattern.

    ``factor(A)`` returns a solve function ``b -> A^-1 b`` or raises
    :class:`NotPositiveDefinite`.
    """

    def __init__(self, backend: str = "auto"):
        if backend == "auto":
            backend = "cholmod" if HAVE_CHOLMOD else "superlu"
        if backend not in ("cholmod", "superlu"):
            raise ValueError(f"unknown linear solver backend {backend!r}")
        if backend == "cholmod" and not HAVE_CHOLMOD:
            raise ValueError("backend 'cholmod' requested but scikit-sparse is not installed")
        self.backend = backend
        self._symbolic: Any = None  # CHOLMOD symbolic factor, analyzed on first use
        self.n_factorizations = 0

    def factor(self, A: sp.spmatrix):
        self.n_factorizations += 1
        if self.backend == "cholmod":
            return self._factor_cholmod(A)
        return self._factor_superlu(A)

    def _factor_cholmod(self, A):
        A = _as_csc_symmetric(A)
        if self._symbolic is None:
            # supernodal forces LL^T: a simplicial LDL^T would "succeed" on indefinite input
            self._symbolic = _cholmod_analyze(A, mode="supernodal", ordering_method="default")
        try:
            F = self._symbolic.cholesky(A)
        except CholmodNotPositiveDefiniteError as exc:
            raise NotPositiveDefinite(str(exc)) from None
        return F.solve_A

    def _factor_superlu(self, A):
        A = _as_csc_symmetric(A)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                lu = spla.splu(
                    A,
                    permc_spec="MMD_AT_PLUS_A",
                    diag_pivot_thresh=0.0,
                    options=dict(SymmetricMode=True),
                )
            except RuntimeError as exc:  # exactly singular
                raise NotPositiveDefinite(str(exc)) from None
        d = lu.U.diagonal()
        # Only diagonal pivots keep the inertia readable from U's diagonal.
        if not np.array_equal(lu.perm_r, lu.perm_c) or not np.all(np.isfinite(d)):
            raise NotPositiveDefinite("off-diagonal pivoting or non-finite pivot")
        # A pivot this small relative to the largest is a numerically singular direction.
        bad = d <= 1e-13 * np.max(np.abs(d))
        if np.any(bad):
            raise NotPositiveDefinite(f"{int(np.sum(bad))} non-positive pivots")
        return lu.solve


def _as_csc_symmetric(A):
    """CSC form of a symmetric matrix. A CSR matrix's transpose is a CSC view of the same
    arrays, and for symmetric A it is A: no conversion, no copy per factorization."""
    if sp.issparse(A) and A.format == "csr":
        return A.T
    return sp.csc_matrix(A)
