"""Backtracking (Armijo) line search on the energy."""

from __future__ import annotations

import numpy as np

from .system import System

ARMIJO_C1 = 1e-4  # sufficient decrease: E(x + a p) <= E(x) + c1 a (p . g)
MAX_HALVINGS = 30  # the last step tried is 2^-29 of the full Newton step
FLAT_RTOL = 1e-14  # energy changes below this, relative to |E|, are round-off


def backtrack(system: System, x: np.ndarray, p: np.ndarray, E0: float, slope: float, *,
              flat_ok: bool = False) -> tuple[float, np.ndarray] | None:
    """Halve the step along ``p`` from length 1 until the energy decreases enough.

    Parameters
    ----------
    system : System
    x : ndarray, shape (n, 3)
        Current iterate.
    p : ndarray, shape (3n,)
        Search direction (flat, vertex-major), a descent direction: ``slope < 0``.
    E0 : float
        Energy at ``x``.
    slope : float
        Directional derivative ``p . g`` at ``x``.
    flat_ok : bool
        Also accept a step that does not raise the energy by more than round-off
        (``FLAT_RTOL * |E0|``). For a residual already near the tolerance, where energy
        differences are below floating-point precision and Armijo cannot be decided.

    Returns
    -------
    (alpha, x_new) or None
        Accepted step length and ``x + alpha p`` as (n, 3); None when no step of the
        ``MAX_HALVINGS`` tried is accepted. A non-finite energy is a rejection (a
        barrier or an inverted element).
    """
    found = backtrack_curve(system, x, p, None, E0, slope, flat_ok=flat_ok)
    return None if found is None else found[:2]


def backtrack_curve(system: System, x: np.ndarray, p: np.ndarray, q: np.ndarray | None,
                    E0: float, slope: float, *, flat_ok: bool = False
                    ) -> tuple[float, np.ndarray, bool] | None:
    """:func:`backtrack` along the curve ``x + alpha p + alpha^2 q`` and the line
    ``x + alpha p`` at once: at each trial length the lower of the two energies counts.

    Both paths leave ``x`` with the slope ``p . g``, so the Armijo test is the same. With
    ``q`` None this is :func:`backtrack`.

    Returns
    -------
    (alpha, x_new, curved) or None
        ``curved`` tells whether the curve was taken.
    """
    alpha = 1.0
    P = p.reshape(-1, 3)
    Q = None if q is None else q.reshape(-1, 3)
    for _ in range(MAX_HALVINGS):
        xt = x + alpha * P
        Et = system.energy(xt)
        curved = False
        if Q is not None:
            xc = xt + (alpha * alpha) * Q
            Ec = system.energy(xc)
            if np.isfinite(Ec) and not Ec >= Et:  # also when the line's energy is NaN
                xt, Et, curved = xc, Ec, True
        if np.isfinite(Et) and (Et <= E0 + ARMIJO_C1 * alpha * slope
                                or (flat_ok and Et <= E0 + FLAT_RTOL * abs(E0))):
            return alpha, xt, curved
        alpha *= 0.5
    return None
