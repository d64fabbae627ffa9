"""Gravity: each face's weight, from its plies' densities and thicknesses, lumped to its
three corners as dead loads on the mid-surface.

Units: lengths are in the scene's unit u, moduli are converted to N/u^2, so forces are
in newtons: weight = density [kg/m^3] * thickness * area [u^3] * (u in m)^3 * g [m/s^2].
"""

from __future__ import annotations

import numpy as np

from ..scene.errors import SceneError
from ..terms.loads import Loads
from .base import Build, Effect


class GravityLoads(Loads):
    """Dead loads along a fixed direction: invariant under motions perpendicular to it
    and rotations about it, i.e. "vertical" when the direction is +-z."""

    name = "gravity"

    def __init__(self, idx, forces, vertical: bool):
        super().__init__(idx, forces, name="gravity")
        self.invariance = "vertical" if vertical else "none"


def vertex_weights(faces, area, fields, length_m: float, g: float) -> np.ndarray:
    """Weight (N) carried by each mesh vertex, (n,)."""
    areal = np.sum(np.asarray(fields.density) * np.asarray(fields.thickness), axis=0)  # kg/m^3*u
    w_face = areal * area * length_m**3 * g
    n = int(faces.max()) + 1
    return np.bincount(faces.ravel(), weights=np.repeat(w_face / 3.0, 3), minlength=n)


class Gravity(Effect):
    name = "gravity"

    def check(self, scene) -> None:
        fx = scene.effects
        if not fx.supports and fx.ground is None and self.spec.g > 0:
            raise SceneError(("effects", "gravity"), "A free panel under gravity just falls: add "
                             "supports or a ground to effects.")

    def apply(self, build: Build) -> None:
        F = build.model.faces
        w = vertex_weights(F, build.area, build.fields, build.length_m, self.spec.g)
        d = np.asarray(self.spec.direction, dtype=float)
        vertical = bool(np.allclose(np.abs(d), [0.0, 0.0, 1.0]))
        build.model.system.add(GravityLoads(np.arange(len(w)), np.outer(w, d), vertical))
