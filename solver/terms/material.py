"""Shell material laws: energy per unit rest area as a function of the shell measures.

The measures are s = (eps, K) per element, shape (m, 6): membrane Green strain and
curvature, both engineering Voigt (11, 22, 2 x 12) in the rest frame (see
:mod:`solver.terms.midedge`). A material returns the density psi(s) (m,), its gradient
dpsi/ds (m, 6) and Hessian d^2 psi/ds^2 (m, 6, 6); the shell term multiplies by the rest
area and chains through the kinematics.
"""

from __future__ import annotations

import numpy as np


class ShellMaterial:
    """Interface of a shell material law.

    Subclasses implement :meth:`evaluate`; :meth:`set_load` scales whatever load (e.g.
    eigenstrain) the law carries, and does nothing by default.
    """

    def evaluate(self, s, order=2, rows=None):  # pragma: no cover
        """psi (k,), plus dpsi/ds (k, 6) at order >= 1 and d^2psi/ds^2 (k, 6, 6) at order 2.

        ``s`` (k, 6) are the measures of the elements ``rows`` (a slice; all by default).
        Derivatives not asked for are returned as None.
        """
        raise NotImplementedError

    def set_load(self, lam: float) -> None:
        """Scale the load of the law by ``lam`` in [0, 1]."""

    def set_membrane(self, s: float) -> None:
        """Soften the law's membrane stiffness by ``s`` in (0, 1] (for continuation; see
        :meth:`QuadraticLaminate.set_membrane`). Does nothing by default."""


class QuadraticLaminate(ShellMaterial):
    """Quadratic laminate law psi(s) = 1/2 (s - s*)^T C (s - s*) + f.

    C and s* come from classical lamination theory (:mod:`solver.laminate.clt`):
    C = [[A, -B], [-B, D]] (the minus sign because positive K bends toward the top), s*
    the natural strain and curvature of the ply eigenstrains, f the frustration (the
    energy that no shape releases).

    Parameters
    ----------
    C : array, shape (m, 6, 6) or (6, 6)
        Stiffness of s per unit rest area (symmetrized).
    s_star : array, shape (m, 6) or (6,)
        Natural measures; psi is minimal, equal to f, at s = s*.
    frustration : array, shape (m,), optional
        Constant energy per area f; zero by default.
    n_elements : int, optional
        m, when neither C nor s_star has an element axis.

    Attributes
    ----------
    s_star, frustration : the current (load-scaled) values.
    s_star_full, frustration_full : their values at full load.
    C_full : C at full membrane stiffness (``C`` is softened by :meth:`set_membrane`).
    """

    def __init__(self, C, s_star, frustration=None, n_elements=None):
        C = np.asarray(C, dtype=float)
        s_star = np.asarray(s_star, dtype=float)
        if n_elements is None:
            n_elements = C.shape[0] if C.ndim == 3 else s_star.shape[0] if s_star.ndim == 2 else 1
        m = int(n_elements)
        C = np.broadcast_to(C, (m, 6, 6))
        self.C_full = 0.5 * (C + C.transpose(0, 2, 1))  # psi sees only the symmetric part
        self.C = self.C_full
        self.membrane = 1.0
        self.s_star_full = np.broadcast_to(s_star, (m, 6)).copy()
        f = np.zeros(m) if frustration is None else np.asarray(frustration, dtype=float)
        self.frustration_full = np.broadcast_to(f, (m,)).copy()
        self.set_load(1.0)

    def set_load(self, lam: float) -> None:
        """s* -> lam s*, f -> lam^2 f (s* is linear in the ply eigenstrains, f quadratic)."""
        self.load = float(lam)
        self.s_star = self.load * self.s_star_full
        self.frustration = self.load**2 * self.frustration_full

    def set_membrane(self, s: float) -> None:
        """C -> W C W with W = diag(sqrt(s) I3, I3): A -> s A, B -> sqrt(s) B, D kept.

        s* stays the minimizer (psi - f is still a positive semidefinite form in
        s - s*), so only the cost of stretching away from the natural strain falls: the
        laminate behaves as one 1/sqrt(s) times thicker in membrane-to-bending ratio with
        the same natural curvature. ``s = 1`` restores ``C_full`` exactly."""
        if not 0.0 < s <= 1.0:
            raise ValueError("the membrane factor must be in (0, 1]")
        self.membrane = float(s)
        if s == 1.0:
            self.C = self.C_full
            return
        w = np.r_[np.full(3, np.sqrt(s)), np.ones(3)]
        self.C = self.C_full * w[:, None] * w[None, :]

    def evaluate(self, s, order=2, rows=None):
        """psi, C (s - s*) and C (a view: do not modify) of the elements ``rows``."""
        sl = slice(None) if rows is None else rows
        C = self.C[sl]
        d = s - self.s_star[sl]
        S = np.matmul(C, d[:, :, None])[:, :, 0]
        psi = 0.5 * np.einsum("mi,mi->m", d, S) + self.frustration[sl]
        return psi, (S if order >= 1 else None), (C if order >= 2 else None)
