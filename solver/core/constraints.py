"""DOFs held fixed in a Newton step: Dirichlet conditions and the rigid-mode constraint.

DOF layout is vertex-major (as in :mod:`solver.core.system`): DOF ``3*v + c`` is
coordinate ``c`` (0, 1, 2 for x, y, z) of vertex ``v``, so a configuration ``X`` of shape
(n, 3) and its flat vector ``X.reshape(-1)`` of shape (3n,) index the same DOFs.

Rigid modes. An energy invariant under rigid motions (a free-floating panel) has a
Hessian with six zero eigenvalues. They are removed exactly by a 3-2-1 constraint on
the Newton step: all three coordinates of a vertex ``a`` near the centroid, the two
coordinates of a far vertex ``b`` that are most transverse to ``b - a``, and the one
coordinate of a third vertex ``c`` most normal to the plane ``abc`` are held fixed in
the step (vertices chosen once from the start shape, axes re-chosen every iteration so
the constraint stays well-posed however the panel rotates). Vertex ``a`` never moves.
A system that is only invariant under x/y translation and rotation about z (gravity
plus a ground, see ``Term.invariance``) gets the matching 2-1 constraint instead. Because
the energy is rigid-invariant, an equilibrium of the other DOFs has zero net force and
moment, so the held components of the gradient vanish too: nothing is lost and nothing
drifts.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .system import System


def rigid_vertices(X: np.ndarray) -> tuple[int, int, int]:
    """Choose the three vertices of the 3-2-1 constraint.

    Parameters
    ----------
    X : ndarray, shape (n, 3)
        Configuration (the start shape).

    Returns
    -------
    a, b, c : int
        The vertex nearest the centroid, the vertex farthest from ``a``, and the vertex
        farthest from the line ``ab``.
    """
    c = X.mean(axis=0)
    a = int(np.argmin(np.sum((X - c) ** 2, axis=1)))
    da = X - X[a]
    b = int(np.argmax(np.sum(da**2, axis=1)))
    u = da[b] / max(np.linalg.norm(da[b]), 1e-300)
    perp = da - np.outer(da @ u, u)
    cc = int(np.argmax(np.sum(perp**2, axis=1)))
    return a, b, cc


def vertical_constraint(X: np.ndarray, verts: tuple[int, int, int]) -> np.ndarray:
    """DOFs held to remove x/y translation and rotation about z (the 2-1 constraint).

    Parameters
    ----------
    X : ndarray, shape (n, 3)
        Current configuration.
    verts : tuple of int
        ``(a, b, c)`` from :func:`rigid_vertices`; ``c`` is not used.

    Returns
    -------
    ndarray of int64, shape (3,)
        Flat DOF indices: x and y of ``a``, and the in-plane coordinate of ``b`` most
        transverse to ``b - a``.
    """
    a, b, _ = verts
    d = X[b, :2] - X[a, :2]
    axis = int(np.argmin(np.abs(d)))
    return np.asarray([3 * a, 3 * a + 1, 3 * b + axis], dtype=np.int64)


def rigid_constraint(X: np.ndarray, verts: tuple[int, int, int]) -> np.ndarray:
    """DOFs held to remove all six rigid modes (the 3-2-1 constraint).

    Parameters
    ----------
    X : ndarray, shape (n, 3)
        Current configuration: the held axes of ``b`` and ``c`` follow it, so the
        constraint never becomes degenerate as the panel rotates.
    verts : tuple of int
        ``(a, b, c)`` from :func:`rigid_vertices`, chosen once at the start.

    Returns
    -------
    ndarray of int64, shape (6,)
        Sorted flat DOF indices.
    """
    a, b, cc = verts
    da = X - X[a]
    u = da[b] / max(np.linalg.norm(da[b]), 1e-300)
    nrm = np.cross(da[b], da[cc])
    nrm = nrm / max(np.linalg.norm(nrm), 1e-300)
    b_axes = np.argsort(np.abs(u))[:2]  # the two axes most transverse to ab
    c_axis = int(np.argmax(np.abs(nrm)))
    dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b + b_axes[0], 3 * b + b_axes[1], 3 * cc + c_axis]
    return np.unique(np.asarray(dofs, dtype=np.int64))


def held_dofs(x: np.ndarray, fixed_mask: np.ndarray, rigid_verts, modes: str = "rigid"
              ) -> np.ndarray:
    """All DOFs held fixed in a step at ``x``.

    Parameters
    ----------
    x : ndarray, shape (n, 3)
        Current configuration.
    fixed_mask : ndarray of bool, shape (3n,)
        Dirichlet DOFs (flat, vertex-major).
    rigid_verts : tuple of int or None
        From :func:`rigid_vertices`; None when no rigid mode is to be removed.
    modes : {"rigid", "vertical"}
        Which rigid modes the energy keeps (``System.invariance``).

    Returns
    -------
    ndarray of int64
        Sorted flat DOF indices.
    """
    held = np.flatnonzero(fixed_mask)
    if rigid_verts is not None:
        pick = rigid_constraint if modes == "rigid" else vertical_constraint
        held = np.union1d(held, pick(x, rigid_verts))
    return held


def constrain(system: System, H: sp.csr_matrix, held: np.ndarray) -> sp.csr_matrix:
    """Decouple held DOFs from a Hessian.

    Parameters
    ----------
    system : System
        Owner of the sparsity pattern of ``H``.
    H : csr_matrix, shape (3n, 3n)
        Hessian in the system's pattern.
    held : ndarray of int
        Flat DOF indices to hold.

    Returns
    -------
    csr_matrix, shape (3n, 3n)
        ``H`` with the rows and columns of ``held`` zeroed and their diagonal set to the
        mean absolute diagonal of the free DOFs (1 if that is 0). The held block is then
        positive and of the matrix's own scale, so it neither hides nor creates an
        indefinite direction and does not spoil the conditioning.
    """
    if held.size == 0:
        return H
    p = system.pattern
    mask = np.zeros(H.shape[0], dtype=bool)
    mask[held] = True
    data = H.data.copy()
    hit = mask[p["rows"]] | mask[p["indices"]]
    data[hit] = 0.0
    diag = H.diagonal()
    scale = float(np.mean(np.abs(diag[~mask]))) if np.any(~mask) else 1.0
    data[system.pattern["diag_pos"][held]] = scale if scale > 0 else 1.0
    return system.matrix(data)
