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
    lam = laminate(thickness=fields.thickness, Q=Q, angle=angle,
                   eigenstrain=eigenstrains(fields, stretch))
    if not (np.all(np.isfinite(lam.C)) and np.all(np.isfinite(lam.s_star))):
        raise SceneError(("plies",), "The plies' stiffness or thickness is too large to "
                         "compute with (the laminate stiffness overflows); check the units "
                         "and magnitudes of thickness and moduli.")
    return lam
