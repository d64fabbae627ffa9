"""Ground: a horizontal plane z = z0 the mesh vertices cannot pass.

A smooth one-sided barrier (:class:`solver.terms.barrier.GroundBarrier`) with an
activation distance d_hat = 1e-3 of the panel's size and a stiffness that lets a vertex
carrying the mean vertex weight rest at about 0.1 d_hat above the plane. Without a
given ``z`` the plane sits d_hat / 2 below the lowest point of the start shape; a start
shape that would cut a given plane is lifted to d_hat / 2 above it.
"""

from __future__ import annotations

import numpy as np

from ..scene.errors import SceneError
from ..terms.barrier import GroundBarrier
from .base import Build, Effect
from .gravity import vertex_weights


class Ground(Effect):
    name = "ground"
    keep_start = True

    def check(self, scene) -> None:
        grav = scene.effects.gravity
        if grav is not None and not np.allclose(grav.direction, [0.0, 0.0, -1.0]):
            raise SceneError(("effects", "ground"), "The ground is the horizontal plane below "
                             "the panel: use it with gravity pointing down, direction [0, 0, -1].")

    def apply(self, build: Build) -> None:
        n = build.model.n_mesh
        grav = build.scene.effects.gravity
        g = grav.g if grav is not None else 0.0
        w = vertex_weights(build.model.faces, build.area, build.fields, build.length_m, g)
        d_hat = 1e-3 * build.span
        X0 = build.X0.copy()
        zmin = float(np.min(X0[:n, 2]))
        z0 = zmin - 0.5 * d_hat if self.spec.z is None else float(self.spec.z)
        if zmin - z0 < 0.5 * d_hat:
            X0[:, 2] += z0 + 0.5 * d_hat - zmin
        # b'(d) ~ kappa d_hat^2 / d for d << d_hat: rest gap 0.1 d_hat under the mean weight
        kappa = max(float(np.mean(w)), 1e-300) * 0.1 / d_hat
        build.model.system.add(GroundBarrier(np.arange(n), z0, d_hat, kappa))
        build.X0, build.start_moved = X0, True
