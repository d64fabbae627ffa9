"""Sparse symmetric factorization with a positive-definiteness test.

Backends, chosen by measurement (see ``bench/solver_scaling.py``):

- ``"cholmod"``: CHOLMOD through scikit-sparse, if it is installed (optional extra
  ``cholmod``). The symbolic analysis is done once per sparsity pattern and reused, across
  solves too (a small cache by pattern: a warm-started re-solve of the same mesh skips
  it); each Newton iteration only refactors numerically. Below
  :data:`SIMPLICIAL_MAX_DOFS` unknowns the factorization is simplicial LDL^T, which is
  faster than supernodal there (measured on shell Hessians: 3.4 against 6.3 ms at 2.4k
  DOFs; at 3.9k supernodal wins, 5.9 against 7.0 ms, and at 10.9k 24 against 33 ms),
  and A is positive definite exactly when every entry of D is positive; above it,
  supernodal LL^T, where a failed Cholesky means "not PD".
- ``"superlu"``: SciPy's SuperLU with a symmetric fill-reducing ordering and diagonal
  pivoting only (``diag_pivot_thresh=0``, ``SymmetricMode``). Then A = L D L^T up to
  scaling and, by Sylvester's law of inertia, A is positive definite exactly when every
  pivot (the diagonal of U) is positive. This is the always-available fallback.

``Factorizer(backend="auto")`` takes CHOLMOD when it imports, else SuperLU.
"""

from __future__ import annotations

import hashlib
import warnings
from collections import OrderedDict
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


#: unknowns below which CHOLMOD factors simplicially (module docstring; bench/solver_scaling.py)
SIMPLICIAL_MAX_DOFS = 3500
#: symbolic analyses kept by pattern, for re-solves of the same mesh; only of systems of
#: at most _SYMBOLIC_CACHE_MAX_DOFS unknowns (a large one's analysis holds L's pattern)
_SYMBOLIC_CACHE: OrderedDict = OrderedDict()
_SYMBOLIC_CACHE_SIZE = 4
_SYMBOLIC_CACHE_MAX_DOFS = 100_000


def _symbolic_for(A):
    """The CHOLMOD symbolic factor of A's pattern (CSC), from the cache or analyzed."""
    mode = "simplicial" if A.shape[0] < SIMPLICIAL_MAX_DOFS else "supernodal"
    if A.shape[0] > _SYMBOLIC_CACHE_MAX_DOFS:  # not cached: no need to hash the pattern
        return mode, _cholmod_analyze(A, mode=mode, ordering_method="default")
    h = hashlib.blake2b(A.indptr.tobytes(), digest_size=16)
    h.update(A.indices.tobytes())
    key = (mode, A.shape, h.hexdigest())
    sym = _SYMBOLIC_CACHE.get(key)
    if sym is None:
        sym = _cholmod_analyze(A, mode=mode, ordering_method="default")
        _SYMBOLIC_CACHE[key] = sym
        while len(_SYMBOLIC_CACHE) > _SYMBOLIC_CACHE_SIZE:
            _SYMBOLIC_CACHE.popitem(last=False)
    else:
        _SYMBOLIC_CACHE.move_to_end(key)
    return mode, sym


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
        self._mode = "supernodal"
        self.n_factorizations = 0

    def factor(self, A: sp.spmatrix):
        self.n_factorizations += 1
        if self.backend == "cholmod":
            return self._factor_cholmod(A)
        return self._factor_superlu(A)

    def _factor_cholmod(self, A):
        A = _as_csc_symmetric(A)
        if self._symbolic is None:
            self._mode, self._symbolic = _symbolic_for(A)
        try:
            F = self._symbolic.cholesky(A)
        except CholmodNotPositiveDefiniteError as exc:
            raise NotPositiveDefinite(str(exc)) from None
        if self._mode == "simplicial":
            # LDL^T "succeeds" on indefinite input: the inertia is in D (Sylvester)
            d = F.D()
            if not np.all(np.isfinite(d)) or not np.all(d > 0):
                raise NotPositiveDefinite(f"{int(np.sum(~(d > 0)))} non-positive pivots")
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
