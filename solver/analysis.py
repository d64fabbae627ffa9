"""From an equilibrium to the result's fields: curvature, ply sheets, summary, energy split.

Index layouts: ``x`` (n, 3) mesh vertices of the deformed mid-surface (system vertices
0..n-1, see :mod:`solver.laminate.model`), ``faces`` (m, 3), per-face arrays (m, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from .geometry.curvature import CurvatureField, principal_curvatures

__all__ = ["Analysis", "analyze", "axial_median", "energy_terms", "vertex_average"]


def vertex_average(values: np.ndarray, faces: np.ndarray, weights: np.ndarray, n: int):
    """Area-weighted average of per-face values (m, ...) at the n vertices."""
    flat = values.reshape(values.shape[0], -1)
    idx = faces.ravel()
    wts = np.repeat(weights, 3)
    den = np.bincount(idx, weights=wts, minlength=n)
    out = np.stack([np.bincount(idx, weights=np.repeat(flat[:, j], 3) * wts, minlength=n)
                    for j in range(flat.shape[1])], axis=1)
    return (out / np.where(den > 0, den, 1.0)[:, None]).reshape((n,) + values.shape[1:])


def axial_median(angles_deg: np.ndarray) -> float:
    """Median of axial angles (mod 180), robust to the wrap at 0/180."""
    if angles_deg.size == 0:
        return 0.0
    t = np.deg2rad(angles_deg) * 2.0
    mean = np.arctan2(np.mean(np.sin(t)), np.mean(np.cos(t)))
    d = np.angle(np.exp(1j * (t - mean)))
    a = float(np.mod(np.rad2deg(0.5 * (mean + np.median(d))), 180.0))
    return 0.0 if a > 180.0 - 1e-3 else a  # 179.9999 is the x axis too: report it as 0


@dataclass
class Analysis:
    """Per-vertex curvature and the derived result parts.

    Attributes
    ----------
    curvature : the :class:`CurvatureField` of the mid-surface.
    plies : (P, n, 3) each ply's mid-plane sheet, same faces as the mesh.
    summary : dict ``k1``, ``k2``, ``dir1_angle`` (medians over interior vertices).
    """

    curvature: CurvatureField
    plies: np.ndarray
    summary: dict


def analyze(x: np.ndarray, model, panel) -> Analysis:
    """Curvature fields, ply sheets and summary of the mid-surface ``x`` (n, 3).

    ``model`` is the :class:`solver.laminate.model.ShellModel`, ``panel`` the flat panel's
    shapely polygon. The summary uses interior vertices: rest distance to the outline at
    least a quarter of the largest such distance; ``dir1_angle`` is dir1 pulled back to the
    flat panel through the vertex-averaged deformation gradient, in [0, 180) degrees.
    """
    F = model.faces
    n = x.shape[0]
    V = model.rest[:n]
    area = model.shell.kin.area
    curv = principal_curvatures(vertices=x, faces=F)
    # ply sheets: offsets of the mid-surface along the normal, at each ply's mid-plane
    lam = model.laminate
    zmid = 0.5 * (lam.z[:-1] + lam.z[1:])  # (P, m)
    zv = vertex_average(zmid.T, F, area, n)  # (n, P)
    plies = x[None] + zv.T[:, :, None] * curv.normals[None]
    dist = shapely.distance(panel.boundary, shapely.points(V))
    interior = dist >= 0.25 * float(np.max(dist))
    Fd = np.einsum("mac,mad->mcd", x[F], model.shell.kin.b)  # (m, 3, 2)
    Fv = vertex_average(Fd, F, area, n)
    rhs = np.einsum("ncd,nc->nd", Fv, curv.dir1)
    FtF = np.einsum("ncd,nce->nde", Fv, Fv) + 1e-300 * np.eye(2)
    d_rest = np.linalg.solve(FtF, rhs[..., None])[..., 0]
    ang = np.mod(np.rad2deg(np.arctan2(d_rest[:, 1], d_rest[:, 0])), 180.0)
    summary = dict(k1=float(np.median(curv.k1[interior])), k2=float(np.median(curv.k2[interior])),
                   dir1_angle=axial_median(ang[interior]))
    return Analysis(curv, plies, summary)


def energy_terms(model, X) -> dict:
    """Split the laminate energy into membrane, bending, coupling and frustration; add the
    other terms of the system by name."""
    sh = model.shell
    s = sh._measures(X[sh.elements], 0)[0]
    d = s - sh.s_star
    A = sh.kin.area
    de, dk = d[:, :3], d[:, 3:]
    C = sh.C
    mem = 0.5 * np.einsum("mi,mij,mj->m", de, C[:, :3, :3], de)
    ben = 0.5 * np.einsum("mi,mij,mj->m", dk, C[:, 3:, 3:], dk)
    cou = np.einsum("mi,mij,mj->m", de, C[:, :3, 3:], dk)
    out = dict(membrane=float(A @ mem), bending=float(A @ ben), coupling=float(A @ cou),
               frustration=float(A @ sh.frustration))
    for t in model.system.terms[1:]:
        out[t.name] = out.get(t.name, 0.0) + t.energy(X)
    return out
