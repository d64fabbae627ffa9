"""The common interface of every energy term.

A term is a sum of element energies. Each element touches ``k`` vertices, listed in
``elements`` (shape (m, k)). ``evaluate`` returns, vectorized over all elements:

- ``energy``: (m,) element energies,
- ``gradient``: (m, k, 3) element gradients (d e / d x_vertex),
- ``hessian``: (m, 3k, 3k) element Hessians, local DOF order (v0.x, v0.y, v0.z, v1.x, ...).

The :class:`~solver.core.system.System` scatters these into the global arrays through an
index map built once, so a term never touches sparse matrices itself.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class Evaluation:
    """Element-wise energy and derivatives of one term at one configuration.

    ``projected``, optional: a function of no arguments returning the element Hessians
    (m, 3k, 3k) with their negative eigenvalues clamped to zero, for a term that knows its
    elements' eigen-decomposition in closed form; computed only when the solver asks for
    the projection. None: :meth:`System.projected_hessian` uses ``numpy.linalg.eigh``.
    """

    energy: np.ndarray
    gradient: np.ndarray | None = None
    hessian: np.ndarray | None = None
    projected: Callable[[], np.ndarray] | None = None


class Term:
    """Base class: subclasses set ``elements`` and implement ``evaluate``.

    Attributes
    ----------
    name : str
        Key under which the term reports its energy.
    elements : ndarray of int, shape (m, k)
        Vertex indices of each element.
    invariance : {"rigid", "vertical", "none"}
        The rigid motions that leave the energy unchanged: all of them ("rigid", elastic
        terms), translations in x, y and rotations about z ("vertical": gravity along z,
        a horizontal ground), or none (anchors, general loads). The Newton solver removes
        exactly the zero modes that the whole system keeps.
    """

    name = "term"
    elements: np.ndarray
    invariance = "rigid"

    @property
    def breaks_rigid_invariance(self) -> bool:
        return self.invariance != "rigid"

    def evaluate(self, X: np.ndarray, order: int = 2) -> Evaluation:  # pragma: no cover
        """Element energies (order 0), plus gradients (1) and Hessians (2)."""
        raise NotImplementedError

    def energy(self, X: np.ndarray) -> float:
        """Total energy of the term at ``X`` (n, 3)."""
        return float(np.sum(self.evaluate(X, order=0).energy))

    def remainder_force(self, X: np.ndarray, P: np.ndarray) -> np.ndarray | None:
        """Element forces (m, k, 3) of the nonlinear remainder of the term's strain
        measures along the step ``P`` (n, 3), or None (the default: no correction).

        A term whose energy is psi(s(x)) with stiff measures s (a membrane strain)
        returns ``J^T C r`` with ``r = s(x + P) - s(x) - J P``, the part of the measures
        the Newton step's linear model misses, ``J = ds/dx`` and ``C`` the stiffness. The
        Newton solver turns it into a second-order correction of its step (see
        :func:`solver.core.newton.minimize`).
        """
        return None

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])


def per_element(value, m: int, name: str) -> np.ndarray:
    """Broadcast a scalar or per-element stiffness to shape (m,), validating it."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ValueError(f"{name} must be a scalar or have shape ({m},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def as_index(idx, name: str, k: int | None = None) -> np.ndarray:
    """Validate an integer index array (m,) or (m, k)."""
    arr = np.asarray(idx)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be integer indices")
    arr = arr.astype(np.int64)
    if k is not None:
        arr = arr.reshape(-1, k)
    return arr
