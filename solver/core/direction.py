"""The Newton direction: model Hessians tried in turn, and the step from one of them.

Models, in the order :func:`model_hessians` yields them:

1. The exact Hessian (``"none"``). Where it is positive definite its step gives
   quadratic convergence near a minimum.
   Where it is not, but only just (a soft mode near a bifurcation: the +-45 strip at
   its twist/coil pitchfork has a lowest eigenvalue of -6e-9 of the mean diagonal), the
   exact Hessian plus a tiny shift (``"none+shift(mu)"``, ``mu`` = ``exact_shift`` times
   the mean |diagonal|, one try per iterate; the caller moves ``exact_shift`` between
   :data:`EXACT_SHIFT_MIN` and :data:`EXACT_SHIFT_MAX`). It keeps the true curvature of
   every other direction, which the projection loses: the projection's steps crawl
   along the soft mode (the strip: 640 iterations and no convergence, against 28).
2. Its element-wise positive semidefinite projection (``"psd"``): every element Hessian
   with its negative eigenvalues clamped to zero. Convex, but no longer the true model
   where elements are compressed, so convergence is only linear there.
3. The projection plus a shift ``mu`` on the diagonal (``"psd+shift(mu)"``,
   Levenberg-Marquardt), starting at ``max(1e-6 * mean|diag|, 0.1 * mu_last)`` and
   growing tenfold per try. ``mu_last`` is the shift of an earlier accepted step: a
   problem that needed a large shift once usually needs it again.

Every model has the held DOFs (:mod:`solver.core.constraints`) decoupled, so it is
nonsingular on the rigid modes and the step leaves the held DOFs where they are.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import scipy.sparse as sp

from .constraints import constrain
from .system import Assembly, System

#: range of the exact Hessian's shift, relative to its mean |diagonal| (module docstring)
EXACT_SHIFT_MIN = 1e-8
EXACT_SHIFT_MAX = 1e-6


def model_hessians(system: System, asm: Assembly, held: np.ndarray, mu_last: float,
                   exact: bool = True, exact_shift: float = 0.0
                   ) -> Iterator[tuple[str, float, sp.csr_matrix]]:
    """Yield the model Hessians at one iterate, from the exact one to ever larger shifts.

    Lazy: the projection is only computed when the exact Hessian has been rejected, and
    the sequence is endless (the caller bounds the number of tries).

    Parameters
    ----------
    system : System
    asm : Assembly
        Assembly (order 2) at the current iterate.
    held : ndarray of int
        Flat DOF indices held in the step.
    mu_last : float
        Shift of the last accepted shifted step (0 if none yet).
    exact : bool
        Start with the exact Hessian; False starts with the projection.
    exact_shift : float
        Shift of the exact Hessian's second model, relative to its mean |diagonal|; 0
        skips that model.

    Yields
    ------
    regularization : str
        ``"none"``, ``"none+shift(mu)"``, ``"psd"`` or ``"psd+shift(mu)"``, as recorded
        in the history.
    mu : float
        Diagonal shift of this model (0 for the exact Hessian and the plain projection).
    H : csr_matrix, shape (3n, 3n)
        The model, with held DOFs decoupled.
    """
    if exact:
        Hx = constrain(system, asm.hessian, held)
        yield "none", 0.0, Hx
        if exact_shift > 0:
            mu = exact_shift * (float(np.mean(np.abs(Hx.diagonal()))) or 1.0)
            yield f"none+shift({mu:.3g})", mu, shifted(system, Hx, mu)
    Hp = constrain(system, system.projected_hessian(asm), held)
    dscale = float(np.mean(np.abs(Hp.diagonal()))) or 1.0
    yield "psd", 0.0, Hp
    mu = max(1e-6 * dscale, 0.1 * mu_last)
    while True:
        # A shift that underflowed to 0 is no shift: the plain projection again.
        yield (f"psd+shift({mu:.3g})", mu, shifted(system, Hp, mu)) if mu else ("psd", mu, Hp)
        mu = mu * 10.0 if mu != 0.0 else max(1e-6 * dscale, 0.1 * mu_last)


def shifted(system: System, H: sp.csr_matrix, mu: float) -> sp.csr_matrix:
    """``H + mu I`` in the system's sparsity pattern (which always holds the diagonal).

    Parameters
    ----------
    system : System
    H : csr_matrix, shape (3n, 3n)
    mu : float

    Returns
    -------
    csr_matrix, shape (3n, 3n)
    """
    data = H.data.copy()
    data[system.pattern["diag_pos"]] += mu
    return system.matrix(data)


def descent_direction(solve: Callable, g: np.ndarray, held: np.ndarray
                      ) -> tuple[np.ndarray, float] | None:
    """The Newton step ``p = -H^-1 g`` of a factored model, if it goes downhill.

    Parameters
    ----------
    solve : callable
        ``b -> H^-1 b`` for the factored model ``H`` (from ``Factorizer.factor``).
    g : ndarray, shape (3n,)
        Gradient dE/dx (flat, vertex-major), Dirichlet DOFs already zeroed.
    held : ndarray of int
        Flat DOF indices held in the step.

    Returns
    -------
    (p, slope) or None
        ``p`` (3n,) with the held DOFs zero, and the directional derivative
        ``slope = p . g`` (negative for a descent direction); None when ``p`` is not
        finite or does not descend.
    """
    gstep = g.copy()
    gstep[held] = 0.0  # the model decouples held DOFs: their right-hand side is zero
    p = -np.asarray(solve(gstep), dtype=float).reshape(-1)
    p[held] = 0.0
    slope = float(p @ g)
    if not np.all(np.isfinite(p)) or slope >= 0:
        return None
    return p, slope
