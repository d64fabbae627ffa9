"""Orthotropic constant-strain triangles ("triangle springs").

Each triangle has a rest shape in a 2D reference frame and an in-plane stiffness given
in its own material frame (fiber direction at ``angle`` from the reference x axis).
Because the strain is a tensor computed from the whole triangle, the response does not
depend on the directions of the mesh edges, only on the material angle.

Strain measure: Green-Lagrange E = 1/2 (F^T F - I) with F = Ds Dm^-1, in engineering
Voigt order (E11, E22, 2 E12) in the reference frame. Energy per triangle:
``area_rest * 1/2 (E - E0)^T C (E - E0)``, C in force per length (stiffness times
thickness), E0 an optional eigenstrain (the "rest metric" offset).
"""

from __future__ import annotations

import numpy as np

from ..laminate.clt import rotate_stiffness, rotate_strain_to_reference
from .base import Evaluation, Term, as_index


class CSTKinematics:
    """Rest-shape data of constant-strain triangles, shared by membrane and shell terms.

    Parameters
    ----------
    rest : ndarray, shape (m, 3, 2)
        Rest positions of each triangle's corners in its 2D reference frame.

    Attributes
    ----------
    area : (m,) rest areas.
    b : (m, 3, 2) shape-function gradients, b[:, a, alpha] = d(phi_a)/d(X_alpha).
    P : (m, 3, 3, 3) d^2 E_v / dx_a dx_c = P[:, v, a, c] * I3 (constant).
    P9 : (m, 3, 9) the same, (a, c) flattened: sum_v w_v P_v = w @ P9.
    Bc : (m, 9, 2) dE_v/dx_a = sum_alpha Bc[:, 3 v + a, alpha] F_alpha (F_alpha the
        columns of the deformation gradient).
    """

    def __init__(self, rest: np.ndarray):
        rest = np.asarray(rest, dtype=float)
        Dm = np.stack([rest[:, 1] - rest[:, 0], rest[:, 2] - rest[:, 0]], axis=2)  # (m,2,2)
        det = Dm[:, 0, 0] * Dm[:, 1, 1] - Dm[:, 0, 1] * Dm[:, 1, 0]
        if np.any(det <= 0):
            raise ValueError("rest triangles must be non-degenerate and counter-clockwise")
        self.area = 0.5 * det
        Ginv = np.linalg.inv(Dm)  # rows: gradients of barycentric coords 1 and 2
        # b[:, a, alpha]: d(phi_a)/d(X_alpha), shape-function gradients (m, 3, 2)
        b = np.empty((rest.shape[0], 3, 2))
        b[:, 1] = Ginv[:, 0]
        b[:, 2] = Ginv[:, 1]
        b[:, 0] = -(b[:, 1] + b[:, 2])
        self.b = b
        # Constant second derivatives of the Voigt strains w.r.t. corner positions:
        # P[v, a, c] so that d^2 E_v / dx_a dx_c = P[v, a, c] * I3.
        P = np.empty((rest.shape[0], 3, 3, 3))
        P[:, 0] = b[:, :, None, 0] * b[:, None, :, 0]
        P[:, 1] = b[:, :, None, 1] * b[:, None, :, 1]
        P[:, 2] = b[:, :, None, 0] * b[:, None, :, 1] + b[:, :, None, 1] * b[:, None, :, 0]
        self.P = P
        self.P9 = P.reshape(-1, 3, 9)
        # dE_0 = b_a0 F_0 . dx_a, dE_1 = b_a1 F_1 . dx_a, dE_2 = (b_a1 F_0 + b_a0 F_1) . dx_a
        Bc = np.zeros((rest.shape[0], 3, 3, 2))
        Bc[:, 0, :, 0] = b[:, :, 0]
        Bc[:, 1, :, 1] = b[:, :, 1]
        Bc[:, 2, :, 0] = b[:, :, 1]
        Bc[:, 2, :, 1] = b[:, :, 0]
        self.Bc = Bc.reshape(-1, 9, 2)

    def deformation_gradient(self, e: np.ndarray, rows=slice(None)) -> np.ndarray:
        """F (k, 3, 2) of the triangles ``rows`` from their edges e (k, 2, 3),
        e_j = x_{j+1} - x_0: F_alpha = sum_j e_j b_{j+1, alpha}."""
        return np.matmul(e.transpose(0, 2, 1), self.b[rows, 1:])

    @staticmethod
    def green_strain(F: np.ndarray, out: np.ndarray | None = None,
                     C: np.ndarray | None = None) -> np.ndarray:
        """Engineering-Voigt Green strain (k, 3) of deformation gradients F (k, 3, 2);
        ``C`` (k, 2, 2) an optional buffer for F^T F."""
        C = np.matmul(F.transpose(0, 2, 1), F, out=C)  # (k, 2, 2) right Cauchy-Green
        E = np.empty((F.shape[0], 3)) if out is None else out
        np.subtract(C[:, 0, 0], 1.0, out=E[:, 0])
        np.subtract(C[:, 1, 1], 1.0, out=E[:, 1])
        E[:, :2] *= 0.5
        E[:, 2] = C[:, 0, 1]
        return E

    def strain_jacobian(self, F: np.ndarray, rows=slice(None),
                        out: np.ndarray | None = None) -> np.ndarray:
        """dE/dx (k, 9 (v, corner), 3) of the triangles ``rows`` at F (k, 3, 2)."""
        return np.matmul(self.Bc[rows], F.transpose(0, 2, 1), out=out)

    def strain(self, x: np.ndarray):
        """Green strain and its Jacobian at corner positions ``x`` (m, 3, 3).

        Returns
        -------
        E : (m, 3) engineering-Voigt strain;  B : (m, 3, 9) dE/dx, local DOF order.
        """
        F = self.deformation_gradient(x[:, 1:] - x[:, :1])
        return self.green_strain(F), self.strain_jacobian(F).reshape(-1, 3, 9)

    def strain_hessian_contract(self, w: np.ndarray) -> np.ndarray:
        """sum_v w_v d^2E_v/dx^2 as (m, 9, 9), for weights ``w`` (m, 3)."""
        Pw = np.matmul(w[:, None], self.P9).reshape(-1, 3, 1, 3, 1)
        return (Pw * np.eye(3)[:, None, :]).reshape(-1, 9, 9)


class Membrane(Term):
    """Orthotropic membrane of constant-strain triangles.

    Parameters
    ----------
    faces : array of int, shape (m, 3)
        Triangle corners (counter-clockwise in the rest frame).
    rest : array, shape (n, 2) or (m, 3, 2)
        Rest positions: per vertex (a compatible flat sheet) or per face corner.
    C : array, shape (3, 3) or (m, 3, 3)
        In-plane stiffness in the material frame (force per length, Voigt with
        engineering shear), e.g. the plane-stress Q times thickness.
    angle : float or array, shape (m,)
        Material (fiber) angle in radians from the rest x axis, counter-clockwise.
    eigenstrain : array, shape (3,) or (m, 3), optional
        Rest Green strain in the material frame (negative = shrinks).
    """

    name = "membrane"

    def __init__(self, faces, rest, C, angle=0.0, eigenstrain=None, *, name: str | None = None):
        self.elements = as_index(faces, "faces", 3)
        m = self.elements.shape[0]
        rest = np.asarray(rest, dtype=float)
        if rest.ndim == 2:
            rest = rest[self.elements]
        self.kin = CSTKinematics(rest)
        C = np.broadcast_to(np.asarray(C, dtype=float), (m, 3, 3))
        angle = np.broadcast_to(np.asarray(angle, dtype=float), (m,))
        self.C = rotate_stiffness(C, angle)
        E0 = np.zeros((m, 3)) if eigenstrain is None else np.broadcast_to(eigenstrain, (m, 3))
        self.E0 = rotate_strain_to_reference(np.asarray(E0, dtype=float), angle)
        if name:
            self.name = name

    def evaluate(self, X, order=2):
        x = X[self.elements]
        E, B = self.kin.strain(x)
        d = E - self.E0
        S = np.einsum("mij,mj->mi", self.C, d)  # stress resultant (force/length)
        A = self.kin.area
        e = 0.5 * A * np.einsum("mi,mi->m", d, S)
        if order == 0:
            return Evaluation(e)
        g = (A[:, None] * np.einsum("mvi,mv->mi", B, S)).reshape(-1, 3, 3)
        if order == 1:
            return Evaluation(e, g)
        H = np.matmul(np.matmul(B.transpose(0, 2, 1), self.C), B)
        H += self.kin.strain_hessian_contract(S)
        H *= A[:, None, None]
        return Evaluation(e, g, H)
