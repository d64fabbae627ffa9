"""Backtracking (Armijo) line search on the energy, with extrapolation on request."""

from __future__ import annotations

import numpy as np

from .system import System

ARMIJO_C1 = 1e-4  # sufficient decrease: E(x + a p) <= E(x) + c1 a (p . g)
MAX_HALVINGS = 30  # the last step tried is 2^-29 of the full Newton step
# Extrapolation past an accepted full step (backtrack_curve(extrapolate=True)); on the
# hanging-net family (12 nets) 4 / 1.25 / 3 gave 268 iterations, 8 or 5 tries 269-296:
EXTRAP_MAX = 4.0  # a trial is at most this multiple of the last accepted length
EXTRAP_MIN = 1.25  # ... and at least this multiple (a smaller gain is not worth a trial)
EXTRAP_TRIES = 3  # trials past the full step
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
                    E0: float, slope: float, *, flat_ok: bool = False,
                    extrapolate: bool = False) -> tuple[float, np.ndarray, bool] | None:
    """:func:`backtrack` along the curve ``x + alpha p + alpha^2 q`` and the line
    ``x + alpha p`` at once: at each trial length the lower of the two energies counts.

    Both paths leave ``x`` with the slope ``p . g``, so the Armijo test is the same. With
    ``q`` None this is :func:`backtrack`.

    ``extrapolate``: when the full step is accepted, also try longer ones (the caller asks
    for it when a convexified model's steps keep pointing the same way, see
    :func:`solver.core.newton.minimize`). The trial length is the minimizer of the
    parabola through ``E0``, the slope and the last accepted energy, between
    :data:`EXTRAP_MIN` and :data:`EXTRAP_MAX` times the last accepted length; after a
    trial that overshoots, one inside the bracket at the vertex of the parabola through
    the three energies. A trial is kept only if it lowers the energy further (Nocedal and
    Wright, *Numerical Optimization*, 2nd ed., sec. 3.5: the bracketing phase of a line
    search, which first extrapolates). At most :data:`EXTRAP_TRIES` trials.

    Returns
    -------
    (alpha, x_new, curved) or None
        ``curved`` tells whether the curve was taken.
    """
    alpha = 1.0
    P = p.reshape(-1, 3)
    Q = None if q is None else q.reshape(-1, 3)
    for _ in range(MAX_HALVINGS):
        Et, xt, curved = _trial(system, x, P, Q, alpha)
        if np.isfinite(Et) and Et <= E0 + ARMIJO_C1 * alpha * slope:
            if extrapolate and alpha == 1.0:
                return _extrapolate(system, x, P, Q, E0, slope, (alpha, xt, curved), Et)
            return alpha, xt, curved
        if np.isfinite(Et) and flat_ok and Et <= E0 + FLAT_RTOL * abs(E0):
            return alpha, xt, curved
        alpha *= 0.5
    return None


def _trial(system: System, x: np.ndarray, P: np.ndarray, Q: np.ndarray | None, alpha: float
           ) -> tuple[float, np.ndarray, bool]:
    """Energy, point and ``curved`` flag of the lower of ``x + alpha P + alpha^2 Q`` and
    ``x + alpha P`` (the line when ``Q`` is None)."""
    # (the system's retraction: gauge freedoms back at rest, see solver.core.gauge)
    xt = system.retract(x + alpha * P)
    Et = system.energy(xt)
    if Q is not None:
        xc = system.retract(x + alpha * P + (alpha * alpha) * Q)
        Ec = system.energy(xc)
        if np.isfinite(Ec) and not Ec >= Et:  # also when the line's energy is NaN
            return Ec, xc, True
    return Et, xt, False


def _extrapolate(system: System, x: np.ndarray, P: np.ndarray, Q: np.ndarray | None,
                 E0: float, slope: float, found: tuple, Et: float) -> tuple:
    """Longer steps than the accepted ``found = (alpha, x_new, curved)`` of energy ``Et``,
    while the energy keeps falling (see :func:`backtrack_curve`). A trial that overshoots
    (higher energy) is followed by one between the accepted length and it, at the
    minimum of the parabola through the three energies (kept inside the interval)."""
    upper = None  # (length, energy) of the shortest trial that overshot
    for _ in range(EXTRAP_TRIES):
        alpha = found[0]
        if upper is None:
            c = 2.0 * (Et - E0 - slope * alpha) / (alpha * alpha)  # the parabola's curvature
            a_new = -slope / c if c > 0 else EXTRAP_MAX * alpha
            if not a_new >= EXTRAP_MIN * alpha:
                break
            a_new = min(a_new, EXTRAP_MAX * alpha)
        else:
            a_new = _parabola_min((0.0, E0), (alpha, Et), upper)
            a_new = min(max(a_new, alpha + 0.25 * (upper[0] - alpha)),
                        upper[0] - 0.25 * (upper[0] - alpha))
        E_new, x_new, curved = _trial(system, x, P, Q, a_new)
        if np.isfinite(E_new) and E_new < Et:
            found, Et = (a_new, x_new, curved), E_new
        elif upper is None or a_new < upper[0]:
            upper = (a_new, E_new if np.isfinite(E_new) else np.inf)
            if not np.isfinite(upper[1]):
                break
    return found


def _parabola_min(*pts) -> float:
    """Abscissa of the vertex of the parabola through three points ``(a, E)``; the middle
    abscissa when the parabola is not convex."""
    (a0, e0), (a1, e1), (a2, e2) = pts
    d1, d2 = (e1 - e0) / (a1 - a0), (e2 - e1) / (a2 - a1)
    c = (d2 - d1) / (a2 - a0)
    if not c > 0:
        return a1
    return 0.5 * (a0 + a1) - d1 / (2.0 * c)
