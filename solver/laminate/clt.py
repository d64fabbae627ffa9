"""Classical lamination theory (CLT) with eigenstrains, vectorized over faces.

Conventions (they fix the signs of the shell model):

- Plies are listed bottom first; ``z`` runs from the bottom face (-H/2) to the top face
  (+H/2) of the laminate, measured from its geometric mid-plane, toward the top ply.
- The shell's curvature ``K`` is its second fundamental form in the rest frame,
  positive where the surface bends toward the top normal (docs/wire-format.md). The strain at
  height ``z`` is then ``eps(z) = eps - z K`` (CLT's usual ``kappa`` is ``-K``).
- Voigt vectors use engineering shear: (e11, e22, 2 e12) and (K11, K22, 2 K12).

With ply stiffness ``Qbar(z)`` (reference frame) and eigenstrain ``e(z)``, the energy
per area, ``1/2 int (eps - zK - e)^T Qbar (eps - zK - e) dz``, equals
``1/2 (s - s*)^T C (s - s*) + W_frustration`` with ``s = (eps, K)``,
``C = [[A, -B], [-B, D]]``, ``s* = C^-1 (N*, -M*)``, ``N* = int Qbar e dz``,
``M* = int Qbar e z dz``. ``W_frustration >= 0`` is the energy no shape can release
(the through-thickness incompatibility). Reference: Jones, *Mechanics of Composite
Materials* (2nd ed., 1999), ch. 4; Hyer, *Stress Analysis of Fiber-Reinforced
Composite Materials* (1998), ch. 7 and 10 (thermal/hygral resultants).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def strain_rotation(angle: np.ndarray) -> np.ndarray:
    """T (m, 3, 3) mapping engineering-Voigt strain from the reference frame to the
    material frame rotated by ``angle`` (radians, counter-clockwise)."""
    c, s = np.cos(angle), np.sin(angle)
    T = np.empty(np.shape(angle) + (3, 3))
    T[..., 0, 0] = c * c
    T[..., 0, 1] = s * s
    T[..., 0, 2] = c * s
    T[..., 1, 0] = s * s
    T[..., 1, 1] = c * c
    T[..., 1, 2] = -c * s
    T[..., 2, 0] = -2 * c * s
    T[..., 2, 1] = 2 * c * s
    T[..., 2, 2] = c * c - s * s
    return T


def rotate_stiffness(C_mat: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Stiffness (m, 3, 3) in the reference frame from ``C_mat`` in the material frame."""
    T = strain_rotation(angle)
    return np.einsum("...ki,...kl,...lj->...ij", T, C_mat, T)


def rotate_strain_to_reference(E_mat: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Engineering-Voigt strain (m, 3) from the material frame to the reference frame."""
    return np.einsum("...ij,...j->...i", strain_rotation(-np.asarray(angle)), E_mat)


def plane_stress_Q(E1, E2, G12, nu12) -> np.ndarray:
    """Reduced stiffness (..., 3, 3) in the material frame from engineering constants."""
    E1, E2, G12, nu12 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (E1, E2, G12, nu12)))
    nu21 = nu12 * E2 / E1
    d = 1.0 - nu12 * nu21
    Q = np.zeros(E1.shape + (3, 3))
    Q[..., 0, 0] = E1 / d
    Q[..., 1, 1] = E2 / d
    Q[..., 0, 1] = Q[..., 1, 0] = nu12 * E2 / d
    Q[..., 2, 2] = G12
    return Q


@dataclass
class Laminate:
    """Per-face laminate properties (m faces).

    Attributes
    ----------
    C : (m, 6, 6) stiffness of s = (eps, K); A, B, D blocks as in the module docstring.
    s_star : (m, 6) natural strain and curvature (the stress-free target of the shell).
    frustration : (m,) energy per area left at s = s* (through-thickness mismatch).
    z : (P+1, m) ply interfaces from the mid-plane; thickness : (m,) total.
    N_star, M_star : (m, 3) eigenstrain force and moment resultants.
    """

    C: np.ndarray
    s_star: np.ndarray
    frustration: np.ndarray
    z: np.ndarray
    thickness: np.ndarray
    N_star: np.ndarray
    M_star: np.ndarray

    @property
    def A(self):
        return self.C[:, :3, :3]

    @property
    def B(self):
        return -self.C[:, :3, 3:]

    @property
    def D(self):
        return self.C[:, 3:, 3:]


def laminate(*, thickness, Q, angle, eigenstrain) -> Laminate:
    """CLT of a stack of P plies at m faces.

    Parameters
    ----------
    thickness : (P, m) ply thicknesses.
    Q : (P, m, 3, 3) reduced stiffness of each ply in its material frame.
    angle : (P, m) fiber angle in radians from the reference x axis (CCW).
    eigenstrain : (P, m, 3) Green eigenstrain of each ply in its material frame,
        engineering Voigt (e11 along the fiber, e22 across, 2 e12).

    Scale-free: each face's stack is reduced in units of its own laminate thickness H and
    modulus scale E0 (the largest entry of its plies' reduced stiffnesses), i.e. with the
    dimensionless height zeta = z / H and stiffness Qbar / E0, so the 6 x 6 system that
    gives the natural state has O(1) entries whatever the units and magnitudes (a 1e-12 cm
    laminate or moduli of 1e-6 MPa are as well conditioned as 0.2 cm and 1e5 MPa); the
    results are scaled back: A = E0 H a, B = E0 H^2 b, D = E0 H^3 d, K* = k* / H.
    """
    h = np.asarray(thickness, dtype=float)
    P, m = h.shape
    Q = np.asarray(Q, dtype=float)
    angle = np.asarray(angle, dtype=float)
    eig = np.asarray(eigenstrain, dtype=float)
    H = h.sum(axis=0)
    z = np.concatenate([np.zeros((1, m)), np.cumsum(h, axis=0)], axis=0) - 0.5 * H
    with np.errstate(all="ignore"):  # a zero or non-finite stack gives nan, checked by callers
        zeta = np.concatenate([np.zeros((1, m)), np.cumsum(h / H, axis=0)], axis=0) - 0.5
    # modulus scale per face: the largest stiffness entry of its plies (rotation-invariant
    # up to a factor of 2, so the material-frame Q serves)
    E0 = np.max(np.abs(Q), axis=(0, 2, 3))
    a = np.zeros((m, 3, 3))
    b = np.zeros((m, 3, 3))
    d = np.zeros((m, 3, 3))
    n_star = np.zeros((m, 3))
    m_star = np.zeros((m, 3))
    w0 = np.zeros(m)
    with np.errstate(all="ignore"):
        for p in range(P):  # one ply at a time: no (P, m, 3, 3) temporaries
            q = rotate_stiffness(Q[p] / E0[:, None, None], angle[p])
            e_ref = rotate_strain_to_reference(eig[p], angle[p])
            z0, z1 = zeta[p], zeta[p + 1]
            d1, d2, d3 = z1 - z0, 0.5 * (z1 * z1 - z0 * z0), (z1**3 - z0**3) / 3.0
            a += q * d1[:, None, None]
            b += q * d2[:, None, None]
            d += q * d3[:, None, None]
            qe = np.einsum("mij,mj->mi", q, e_ref)
            n_star += qe * d1[:, None]
            m_star += qe * d2[:, None]
            w0 += 0.5 * np.einsum("mi,mi->m", qe, e_ref) * d1
    c = np.zeros((m, 6, 6))
    c[:, :3, :3] = a
    c[:, :3, 3:] = -b
    c[:, 3:, :3] = -b
    c[:, 3:, 3:] = d
    f = np.concatenate([n_star, -m_star], axis=1)
    if np.all(np.isfinite(c)) and np.all(np.isfinite(f)):
        sol = np.linalg.solve(c, f[..., None])[..., 0]  # (eps*, H K*): dimensionless
    else:  # garbage in (overflowed moduli): nan out, callers check finiteness
        sol = np.full((m, 6), np.nan)
    frustration = np.maximum(w0 - 0.5 * np.einsum("mi,mi->m", sol, f), 0.0) * (E0 * H)
    with np.errstate(all="ignore"):
        s_star = np.concatenate([sol[:, :3], sol[:, 3:] / H[:, None]], axis=1)
        EH = (E0 * H)[:, None, None]
        C = np.zeros((m, 6, 6))
        C[:, :3, :3] = EH * a
        C[:, :3, 3:] = -(EH * H[:, None, None]) * b
        C[:, 3:, :3] = C[:, :3, 3:]
        C[:, 3:, 3:] = (EH * (H * H)[:, None, None]) * d
        N_star = (E0 * H)[:, None] * n_star
        M_star = (E0 * H * H)[:, None] * m_star
    return Laminate(C, s_star, frustration, z, H, N_star, M_star)


def green_from_stretch(stretch) -> np.ndarray:
    """Green strain 1/2 (lambda^2 - 1) of a stretch ratio lambda."""
    lam = np.asarray(stretch, dtype=float)
    return 0.5 * (lam * lam - 1.0)


def principal(K: np.ndarray):
    """Principal values (k1 >= k2) and the angle (radians in [0, pi)) of k1 for
    curvature Voigt vectors (..., 3) = (K11, K22, 2 K12)."""
    K = np.asarray(K, dtype=float)
    a, b, c = K[..., 0], K[..., 1], 0.5 * K[..., 2]
    mean = 0.5 * (a + b)
    r = np.sqrt((0.5 * (a - b)) ** 2 + c**2)
    ang = np.mod(0.5 * np.arctan2(2 * c, a - b), np.pi)
    return mean + r, mean - r, ang
