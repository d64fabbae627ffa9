"""Stability of a stationary point, and the deterministic escape from a saddle.

A point with a small residual is only a minimum if the exact Hessian, with the held DOFs
(Dirichlet conditions and rigid modes) decoupled, is positive definite. At a saddle the
most negative eigenpair is found by shift-invert Lanczos from a fixed start vector, and
the escape steps along that eigenvector: sign ``+`` or ``-``, whichever gives the lower
energy (``+`` on a tie, as at a symmetric saddle). Same input, same escape.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .gauge import ReducedFactorizer
from .linalg import Factorizer, NotPositiveDefinite
from .system import System

SEMIDEFINITE_RTOL = 1e-9  # eigenvalues above -SEMIDEFINITE_RTOL * max|diag| count as zero
ESCAPE_SPAN = 1e-2  # first escape step: this fraction of the bounding-box diagonal
SMALL_SHIFT = 1e-6  # first shift of the eigen-solver, times max|diag| (lowest_eigenpair)


def is_positive_definite(fac: Factorizer | ReducedFactorizer, H: sp.spmatrix) -> bool:
    """True if ``H`` factors as positive definite (one factorization, counted by ``fac``)."""
    try:
        fac.factor(H)
    except NotPositiveDefinite:
        return False
    return True


def lowest_eigenpair(H: sp.spmatrix) -> tuple[float, np.ndarray, float] | None:
    """Most negative eigenvalue and its eigenvector, deterministically (near a
    bifurcation, a negative one of the three nearest zero; see the comment below).

    Parameters
    ----------
    H : sparse matrix, shape (N, N)
        Symmetric; held DOFs decoupled.

    Returns
    -------
    (lam, v, scale) or None
        Eigenvalue, eigenvector (N,) and ``scale = max|diag H|`` (the shift used, and the
        yardstick for "zero"); None if Lanczos fails.
    """
    N = H.shape[0]
    d = np.abs(H.diagonal())
    scale = float(np.max(d)) if d.size else 1.0
    v0 = np.cos(np.arange(N) * 0.7)  # fixed start vector: the same eigenvector every run
    # Shift-invert about -scale finds the eigenvalue nearest -scale: the lowest one unless
    # the spectrum reaches below -scale. Near a bifurcation the lowest eigenvalues are ~1e-9
    # of scale and, seen from -scale, clustered: ARPACK did not converge in 5000 iterations
    # (300 s) on the +-45 strip at its pitchfork. So first the three nearest a small
    # negative shift, where they are far apart (0.2 s there); a negative one among them is
    # the lowest unless the spectrum reaches farther below than the third lies above.
    near = _eigsh(H, k=min(3, N - 1), sigma=-SMALL_SHIFT * scale, v0=v0, maxiter=1000)
    if near is not None and near[0][0] < 0 and near[0][-1] > -near[0][0]:
        return float(near[0][0]), near[1][:, 0], scale
    far = _eigsh(H, k=1, sigma=-scale, v0=v0, maxiter=5000)
    if far is None:
        far = _eigsh(H, k=1, sigma=None, v0=v0, maxiter=20000)
    if far is None:
        far = near  # the nearest zero, when nothing else converged
    if far is None:
        return None
    return float(far[0][0]), far[1][:, 0], scale


def _eigsh(H, *, k, sigma, v0, maxiter):
    """``eigsh`` eigenvalues (ascending) and vectors nearest ``sigma`` (the lowest for
    None), or None if ARPACK fails."""
    if k < 1:
        return None
    try:
        if sigma is None:
            w, V = spla.eigsh(H, k=k, which="SA", v0=v0, tol=1e-8, maxiter=maxiter)
        else:
            w, V = spla.eigsh(H, k=k, sigma=sigma, which="LM", v0=v0, tol=1e-8,
                              maxiter=maxiter)
    except Exception:
        return None
    order = np.argsort(w)
    return w[order], V[:, order]


def escape_saddle(system: System, x: np.ndarray, E0: float, Hc: sp.spmatrix, held: np.ndarray
                  ) -> tuple[str, np.ndarray | None, float]:
    """Step along the most negative eigenvector of the constrained Hessian.

    Parameters
    ----------
    system : System
    x : ndarray, shape (n, 3)
        The stationary point.
    E0 : float
        Energy at ``x``.
    Hc : sparse matrix, shape (3n, 3n)
        Exact Hessian at ``x`` with the held DOFs decoupled (it failed to factor).
    held : ndarray of int
        Flat DOF indices held fixed.

    Returns
    -------
    kind : {"step", "semidefinite", "none"}
        ``"step"``: a lower energy was found along the eigenvector; ``"semidefinite"``:
        the lowest eigenvalue is zero to round-off (a degenerate minimum, not a saddle);
        ``"none"``: no eigenpair, or no descent along it.
    x_new : ndarray, shape (n, 3), or None
        The escaped configuration (only for ``"step"``).
    lam : float
        Lowest eigenvalue (nan if Lanczos failed).
    """
    pair = lowest_eigenpair(Hc)
    if pair is None:
        return "none", None, float("nan")
    lam, v, scale = pair
    if lam >= -SEMIDEFINITE_RTOL * scale:
        return "semidefinite", None, lam
    v[held] = 0.0
    v = v.reshape(-1, 3)
    span = float(np.linalg.norm(np.ptp(x, axis=0))) or 1.0
    # first try: the largest coordinate change is ESCAPE_SPAN * span
    alpha = ESCAPE_SPAN * span / max(np.max(np.abs(v)), 1e-300)
    for _ in range(30):
        Ep = system.energy(x + alpha * v)
        Em = system.energy(x - alpha * v)
        if min(Ep, Em) < E0:
            return "step", (x + alpha * v if Ep <= Em else x - alpha * v), lam
        alpha *= 0.5
    return "none", None, lam
