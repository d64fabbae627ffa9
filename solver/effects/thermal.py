"""Thermal effect: a uniform temperature change strains each ply by alpha * delta_T.

Composes with cure shrinkage as stretches: lambda = (1 - shrinkage) (1 + alpha delta_T),
along the fiber with alpha1 and across it with alpha2 (isotropic plies: alpha1 = alpha2).
"""

from __future__ import annotations

import numpy as np

from .base import Effect


class Thermal(Effect):
    name = "thermal"

    def stretch(self, fields):
        """Multiplicative stretches (P, m) along and across the fibers."""
        dT = float(self.spec.delta_T)
        return 1.0 + np.asarray(fields.alpha1) * dT, 1.0 + np.asarray(fields.alpha2) * dT
