"""Each face's CLT laminate from its ply fields, with the effects' stretches composed in."""

from __future__ import annotations

import numpy as np

from ..scene.errors import SceneError
from ..scene.schema import Scene
from .clt import Laminate, laminate, plane_stress_Q
from .fields import PlyFields, eigenstrains

__all__ = ["STRESS_SCALE", "build_laminate"]

STRESS_SCALE = {"mm": 1.0, "cm": 100.0, "m": 1.0e6}  # N/unit^2 per MPa


def build_laminate(sc: Scene, fields: PlyFields, active) -> Laminate:
    """Each face's CLT stiffness and natural state, from its plies and the stretches of the
    ``active`` effects (objects with ``stretch(fields)``, :mod:`solver.effects`)."""
    stretch = None
    for fx in active:
        s = fx.stretch(fields)
        if s is not None:
            stretch = s if stretch is None else (stretch[0] * s[0], stretch[1] * s[1])
    angle = np.deg2rad(np.nan_to_num(fields.angle, nan=0.0))
    # moduli: MPa = N/mm^2 -> N/unit^2, so forces are newtons in every unit system
    Q = plane_stress_Q(fields.E1, fields.E2, fields.G12, fields.nu12) * STRESS_SCALE[sc.units]
    eig = eigenstrains(fields, stretch)
    P, m = angle.shape
    # Faces with the same stack share one CLT reduction (a uniform panel has one stack:
    # 1.6 -> 0.4 ms at preview, and the faces' stacks are the same bits as before). Stacks
    # are told apart by their bytes, so -0.0 and 0.0 or two NaNs are never merged.
    rows = np.ascontiguousarray(np.concatenate(
        [fields.thickness, angle, Q.reshape(P, m, 9).transpose(0, 2, 1).reshape(-1, m),
         eig.transpose(0, 2, 1).reshape(-1, m)], axis=0).T)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    u = laminate(thickness=fields.thickness[:, first], Q=Q[:, first], angle=angle[:, first],
                 eigenstrain=eig[:, first])
    lam = Laminate(u.C[inv], u.s_star[inv], u.frustration[inv], u.z[:, inv],
                   u.thickness[inv], u.N_star[inv], u.M_star[inv])
    if not (np.all(np.isfinite(lam.C)) and np.all(np.isfinite(lam.s_star))):
        raise SceneError(("plies",), "The plies' stiffness or thickness is too large to "
                         "compute with (the laminate stiffness overflows); check the units "
                         "and magnitudes of thickness and moduli.")
    return lam
