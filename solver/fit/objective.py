"""The targets of a fit as residual vectors of an equilibrium's mesh.

Every target gives dimensionless residuals r whose sum of squares is its part of the fit's
objective:

- surface: ``r_i = d_i / (L sqrt(k))`` for the k target points, d_i the distance of point i
  (after the best rigid alignment, :mod:`solver.fit.surface`) to the mid-surface and L the
  flat panel's diagonal; so ``sum r^2 = (RMS distance / L)^2 = shape_error^2``.
- curvature: ``(k1 - k1*) / k_ref``, ``(k2 - k2*) / k_ref`` and the dir1 angle difference,
  modulo 180 degrees, in radians, weighted by ``|k1* - k2*| / k_ref`` when both are given
  (the direction of a nearly umbilic target means little); ``k_ref`` is the larger target
  curvature magnitude (1 / L if both are 0 or absent). Only the given parts count.

Derivatives with respect to the state: the surface objective's gradient is the partial one
at the optimal alignment and closest points (both are minimizers, so they drop out); its
Jacobian along tangent directions dx/dp projects out the alignment's six directions
(variable projection). The summary curvature is a median of jet-fit curvatures
(:mod:`solver.analysis`): its derivative along a tangent is a central difference of the
analysis along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .problem import CurvatureTarget, SurfaceTarget
from .surface import Alignment, align, directions, rigid_columns

__all__ = ["CurvatureObjective", "SurfaceEval", "SurfaceObjective", "angle_difference"]


def angle_difference(a, b):
    """a - b in degrees reduced to [-90, 90): fiber and principal directions are axial."""
    return np.mod(np.asarray(a, dtype=float) - b + 90.0, 180.0) - 90.0


@dataclass
class SurfaceEval:
    """A surface target evaluated on one mesh."""

    alignment: Alignment
    residuals: np.ndarray
    value: float
    shape_error: float


class SurfaceObjective:
    """Mean squared distance of the target points to the mesh, over L^2.

    Parameters
    ----------
    target : the :class:`SurfaceTarget`.
    diagonal : L, the flat panel's bounding-box diagonal (scene units).
    """

    kind = "surface"

    def __init__(self, target: SurfaceTarget, diagonal: float):
        self.points = np.asarray(target.vertices, dtype=float)
        self.diagonal = float(diagonal)
        self.last: Alignment | None = None
        self.n_residuals = self.points.shape[0]

    def evaluate(self, *, vertices: np.ndarray, faces: np.ndarray, search: bool = False
                 ) -> SurfaceEval:
        """Residuals at the mesh (vertices (n, 3), faces (m, 3)); the alignment starts from
        the last one (and searches all starts the first time, or with ``search``)."""
        al = align(target=self.points, vertices=vertices, faces=faces, start=self.last,
                   search=search or self.last is None)
        k = self.points.shape[0]
        r = al.closest.dist / (self.diagonal * math.sqrt(k))
        value = float(r @ r)
        return SurfaceEval(al, r, value, math.sqrt(value))

    def accept(self, ev: SurfaceEval) -> None:
        """Start the next alignments from this one."""
        self.last = ev.alignment

    def gradient(self, ev: SurfaceEval, *, faces: np.ndarray, n: int) -> np.ndarray:
        """d(value)/dx (n, 3) at fixed alignment and closest points."""
        al = ev.alignment
        k = self.points.shape[0]
        w = (-2.0 / (k * self.diagonal**2)) * (al.moved - al.closest.points)  # (k, 3)
        idx = faces[al.closest.face]  # (k, 3)
        G = np.zeros((n, 3))
        for c in range(3):
            G[:, c] = np.bincount(idx.reshape(-1), weights=(al.closest.bary[:, :, None]
                                  * w[:, None, :])[:, :, c].reshape(-1), minlength=n)
        return G

    def jacobian(self, ev: SurfaceEval, *, vertices: np.ndarray, faces: np.ndarray,
                 tangents: np.ndarray) -> np.ndarray:
        """dr/dp (k, P) along ``tangents`` (P, n, 3), the alignment projected out."""
        al = ev.alignment
        u = directions(al, vertices, faces)  # (k, 3)
        idx = faces[al.closest.face]
        dq = np.einsum("ka,pkad->pkd", al.closest.bary, tangents[:, idx])  # (P, k, 3)
        scale = 1.0 / (self.diagonal * math.sqrt(self.points.shape[0]))
        Jr = -np.einsum("kd,pkd->kp", u, dq) * scale
        A = rigid_columns(al, u) * scale
        coef = np.linalg.lstsq(A, Jr, rcond=1e-10)[0]
        return Jr - A @ coef


class CurvatureObjective:
    """Summary curvatures against the target's (module docstring)."""

    kind = "curvature"

    def __init__(self, target: CurvatureTarget, diagonal: float):
        self.target = target
        ks = [abs(v) for v in (target.k1, target.k2) if v is not None]
        self.k_ref = max(ks) if ks and max(ks) > 0 else 1.0 / diagonal
        t = target
        self.angle_weight = (abs(t.k1 - t.k2) / self.k_ref if t.k1 is not None
                             and t.k2 is not None else 1.0)
        self.n_residuals = sum(v is not None for v in (t.k1, t.k2, t.dir1_angle))
        self.diagonal = float(diagonal)

    def residuals(self, summary: dict) -> np.ndarray:
        """(c,) residuals of a summary ``{"k1", "k2", "dir1_angle"}``."""
        t = self.target
        r = []
        if t.k1 is not None:
            r.append((summary["k1"] - t.k1) / self.k_ref)
        if t.k2 is not None:
            r.append((summary["k2"] - t.k2) / self.k_ref)
        if t.dir1_angle is not None:
            r.append(math.radians(float(angle_difference(summary["dir1_angle"], t.dir1_angle)))
                     * self.angle_weight)
        return np.asarray(r, dtype=float)

    def jacobian(self, summary_of, *, vertices: np.ndarray, tangents: np.ndarray
                 ) -> np.ndarray:
        """dr/dp (c, P): central differences of ``summary_of(vertices)`` along each
        tangent (P, n, 3), with steps moving the mesh by 1e-5 of L at most."""
        t = self.target
        P = tangents.shape[0]
        out = np.zeros((self.n_residuals, P))
        for j in range(P):  # one analysis pair per parameter (few: calibration)
            d = tangents[j]
            size = float(np.max(np.abs(d)))
            if size == 0.0:
                continue
            h = 1e-5 * self.diagonal / size
            sp, sm = summary_of(vertices + h * d), summary_of(vertices - h * d)
            col = []
            if t.k1 is not None:
                col.append((sp["k1"] - sm["k1"]) / self.k_ref)
            if t.k2 is not None:
                col.append((sp["k2"] - sm["k2"]) / self.k_ref)
            if t.dir1_angle is not None:
                col.append(math.radians(float(angle_difference(sp["dir1_angle"],
                                                               sm["dir1_angle"])))
                           * self.angle_weight)
            out[:, j] = np.asarray(col) / (2.0 * h)
        return out
