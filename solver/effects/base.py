"""The interface every optional effect implements, and the build it acts on.

:func:`solver.simulate` knows no effect by name: it asks each active one (see
:func:`solver.effects.active`) for its part at each step of the pipeline, and an effect
that has nothing to say about a step keeps the default, which does nothing.

Order of the hooks in the pipeline::

    check(scene)              the scene's effects, before any geometry (SceneError)
    mesh_constraints()        points and segments the mesh must have as vertices / edges
    stretch(fields)           eigenstrain stretches composed with the cure shrinkage
    apply(build)              terms added to build.system, held DOFs, the start shape
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: the effects are imported before the model
    from ..laminate.fields import PlyFields
    from ..laminate.model import ShellModel
    from ..scene.schema import Scene

__all__ = ["Build", "Effect"]


@dataclass
class Build:
    """What the effects may read and change while the system is built.

    Attributes
    ----------
    scene : the parsed :class:`solver.scene.schema.Scene`.
    model : the :class:`solver.laminate.model.ShellModel` (its ``system`` takes terms).
    fields : the :class:`solver.laminate.fields.PlyFields` of the mesh faces.
    area : (m,) rest area of each face.
    length_m : metres per scene unit.
    span : the panel's largest extent (scene units).
    X0 : (N, 3) start shape of every system vertex; an effect may replace it.
    fixed : (N, 3) bool mask of held DOFs, or None when nothing is held.
    start_moved : True once an effect has moved the start off the initial guess.
    """

    scene: Scene
    model: ShellModel
    fields: PlyFields
    area: np.ndarray
    length_m: float
    span: float
    X0: np.ndarray
    fixed: np.ndarray | None = None
    start_moved: bool = False


class Effect:
    """One optional effect of a scene. Subclasses override the hooks they need.

    Class attributes
    ----------------
    name : the key in ``scene.effects``.
    flat_start : the solve must start from the flat panel (held DOFs keep their rest
        positions).
    keep_start : load steps restart from ``Build.X0`` instead of a fresh initial guess
        for the reduced load.
    """

    name = ""
    flat_start = False
    keep_start = False

    def __init__(self, spec):
        self.spec = spec

    def check(self, scene) -> None:
        """Raise :class:`solver.scene.errors.SceneError` for a combination with no solution."""

    def mesh_constraints(self) -> tuple[np.ndarray, list]:
        """Points (k, 2) and segments ``[((x0, y0), (x1, y1)), ...]`` to mesh exactly."""
        return np.zeros((0, 2)), []

    def stretch(self, fields) -> tuple[np.ndarray, np.ndarray] | None:
        """Multiplicative stretches (P, m) along and across the fibers, or None."""
        return None

    def apply(self, build: Build) -> None:
        """Add terms to ``build.model.system``; set ``build.fixed`` or ``build.X0``."""
