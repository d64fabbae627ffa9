"""The laminate lattice: a flat mesh plus CLT properties become a solvable System.

Vertex layout of the system: the panel's ``n`` mesh vertices first (indices 0..n-1),
then one director vertex per mesh edge (index n + e for edge e). A director vertex g
spans, with its edge (lo, hi), the triangle whose unit normal is the shell's normal
at the edge midpoint. Two springs hold g at its rest distances from lo and hi, which
leaves it exactly one freedom: rotating about the edge. The bending energy chooses
that rotation, so the mid-edge normals are free, as in libshell's MidedgeAngle
shells, and a free edge carries no moment (the natural boundary condition of a free
plate). The director springs are at rest in every equilibrium, so they store no
energy there; their stiffness only conditions the linear systems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.gauge import DirectorGauge
from ..core.system import System
from ..terms.shell import Shell
from ..terms.springs import Springs
from .clt import Laminate


@dataclass
class ShellModel:
    """A built laminate system.

    Attributes
    ----------
    system : System
    rest : (N, 2) rest positions of all system vertices (mesh vertices, then ghosts).
    n_mesh : int, number of real mesh vertices.
    faces : (m, 3) mesh faces.
    shell : the Shell term.
    edges : (E, 2) mesh edges (lo < hi); system vertex n + e is edge e's director.
    laminate : the per-face CLT data.
    free_edge : (E,) bool, edges on the outline or a hole.
    """

    system: System
    rest: np.ndarray
    n_mesh: int
    faces: np.ndarray
    shell: Shell
    edges: np.ndarray
    laminate: Laminate
    free_edge: np.ndarray


def edges_of(faces: np.ndarray, n: int):
    """Unique undirected edges and, per face edge, its edge index.

    Returns ``edges`` (E, 2) with lo < hi and ``face_edge`` (m, 3): edge i of a face is
    (f[i+1], f[i+2]), the edge opposite corner f[i]. Also ``count`` (E,) faces per edge.
    """
    a = faces[:, [1, 2, 0]].ravel().astype(np.int64)
    b = faces[:, [2, 0, 1]].ravel().astype(np.int64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n + hi
    uniq, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    if np.any(count > 2):
        raise ValueError("mesh is not manifold: an edge has more than two faces")
    edges = np.c_[uniq // n, uniq % n]
    return edges, inv.reshape(-1, 3), count


def build_shell_model(vertices: np.ndarray, faces: np.ndarray, lam: Laminate,
                      *, ghost_stiffness: float | None = None) -> ShellModel:
    """Assemble the shell System for a flat mesh.

    Parameters
    ----------
    vertices : (n, 2) rest positions.
    faces : (m, 3) counter-clockwise triangles.
    lam : per-face CLT properties (m faces).
    ghost_stiffness : spring stiffness holding director vertices (force/length);
        default: the mean membrane stiffness A11, which keeps their conditioning in
        line with the membrane's.
    """
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    n = V.shape[0]
    edges, face_edge, count = edges_of(F, n)
    E = edges.shape[0]
    # Director vertex of edge (lo, hi): apex of the equilateral triangle on its left, so
    # the triangle (lo, hi, g) is counter-clockwise and its rest normal is +z.
    pa, pb = V[edges[:, 0]], V[edges[:, 1]]
    t = pb - pa
    left = np.c_[-t[:, 1], t[:, 0]]
    g_rest = 0.5 * (pa + pb) + (np.sqrt(3.0) / 2.0) * left
    rest = np.vstack([V, g_rest])
    gid = n + np.arange(E)
    system = System(n + E)
    shell = Shell(np.c_[F, gid[face_edge]], V[F], lam.C, lam.s_star, lam.frustration,
                  edge_sign=np.where(F[:, [1, 2, 0]] < F[:, [2, 0, 1]], 1.0, -1.0))
    system.add(shell)
    if ghost_stiffness is None:
        # The springs only fix the director's two gauge freedoms (sliding in its own
        # plane), which do not change the normal; give them the stiffness scale of the
        # director's physical freedom, its rotation: about D / l^2.
        ell = np.linalg.norm(pb - pa, axis=1)
        k = float(np.mean(lam.D[:, 0, 0]) / np.mean(ell) ** 2)
    else:
        k = ghost_stiffness
    gi = np.r_[gid, gid]
    gj = np.r_[edges[:, 0], edges[:, 1]]
    L = np.linalg.norm(rest[gi] - rest[gj], axis=1)
    system.add(Springs(gi, gj, L, k, name="director"))
    # Newton steps in reduced coordinates: one unknown per director (solver.core.gauge)
    system.gauge = DirectorGauge(n, edges, L[:E], L[E:])
    return ShellModel(system, rest, n, F, shell, edges, lam, count == 1)
