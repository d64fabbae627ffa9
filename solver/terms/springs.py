"""Two-point springs: E = sum 1/2 k (|x_i - x_j| - rest)^2."""

from __future__ import annotations

import numpy as np

from .base import Evaluation, Term, as_index, per_element


class Springs(Term):
    """Linear springs between vertex pairs.

    Parameters
    ----------
    i, j : array of int, shape (m,)
        End vertices.
    rest : float or array, shape (m,)
        Rest lengths (>= 0).
    k : float or array, shape (m,)
        Stiffnesses (force per length).
    """

    name = "springs"

    def __init__(self, i, j, rest, k, *, name: str | None = None):
        i = as_index(i, "i")
        j = as_index(j, "j")
        if i.shape != j.shape or i.ndim != 1:
            raise ValueError("i and j must be 1-D arrays of equal length")
        m = i.shape[0]
        self.elements = np.stack([i, j], axis=1)
        self.rest = per_element(rest, m, "rest")
        self.k = per_element(k, m, "k")
        if name:
            self.name = name

    def evaluate(self, X, order=2):
        d = X[self.elements[:, 1]] - X[self.elements[:, 0]]  # (m, 3), from i to j
        L = np.linalg.norm(d, axis=1)
        s = L - self.rest
        e = 0.5 * self.k * s**2
        if order == 0:
            return Evaluation(e)
        # Guard zero length: the direction is undefined there; use +x (any unit vector
        # gives a valid subgradient, and the energy is smooth if rest == 0).
        safe = L > 1e-300
        u = np.where(safe[:, None], d / np.where(safe, L, 1.0)[:, None], [1.0, 0.0, 0.0])
        f = (self.k * s)[:, None] * u  # dE/dx_j
        g = np.stack([-f, f], axis=1)
        if order == 1:
            return Evaluation(e, g)
        # d^2E/dx_j^2 = k u u^T + k s / L (I - u u^T); exact, may be indefinite in compression.
        uu = u[:, :, None] * u[:, None, :]
        ratio = np.where(safe, s / np.where(safe, L, 1.0), 0.0)
        K = self.k[:, None, None] * (uu + ratio[:, None, None] * (np.eye(3) - uu))

        def projected():
            # The 6x6 block [[K, -K], [-K, K]] has eigenvalues 2k (along u), 2 k s / L
            # (twice, across u) and zero, so clamping its spectrum is clamping these two
            # coefficients: the same blocks as eigh would give, without a 6x6
            # eigen-decomposition per spring (the net's projected Hessian, 7.7k springs:
            # 37 -> 6 ms, scatter included).
            axial = np.maximum(self.k, 0.0)[:, None, None]
            across = np.maximum(self.k * ratio, 0.0)[:, None, None]
            return _blocks(axial * uu + across * (np.eye(3) - uu))

        return Evaluation(e, g, _blocks(K), projected)

    def remainder_force(self, X, P):
        """Element forces (m, 2, 3) ``k r J^T`` of the length's nonlinear remainder
        ``r = |d + dp| - |d| - u . dp`` along the step ``P`` (:meth:`Term.remainder_force`);
        ``d`` the spring's vector, ``u`` its direction, ``J = [-u, u]``."""
        d = X[self.elements[:, 1]] - X[self.elements[:, 0]]
        dp = P[self.elements[:, 1]] - P[self.elements[:, 0]]
        L = np.linalg.norm(d, axis=1)
        safe = L > 1e-300
        u = np.where(safe[:, None], d / np.where(safe, L, 1.0)[:, None], 0.0)
        r = np.linalg.norm(d + dp, axis=1) - L - np.einsum("mi,mi->m", u, dp)
        f = (self.k * np.where(safe, r, 0.0))[:, None] * u
        return np.stack([-f, f], axis=1)


def _blocks(K: np.ndarray) -> np.ndarray:
    """Element Hessians (m, 6, 6) ``[[K, -K], [-K, K]]`` of the 3x3 blocks K (m, 3, 3)."""
    H = np.empty((K.shape[0], 6, 6))
    H[:, :3, :3] = K
    H[:, 3:, 3:] = K
    H[:, :3, 3:] = -K
    H[:, 3:, :3] = -K
    return H
