"""Reference formulas from theory, written independently of the solver's own code.

Sources
-------
- Timoshenko, S. (1925), "Analysis of bi-metal thermostats", J. Opt. Soc. Am. 11(3),
  233-255, eq. (4): curvature of a free bilayer strip.
- Jones, R. M. (1999), *Mechanics of Composite Materials*, 2nd ed., Taylor & Francis:
  eq. 2.84-2.85 (transformed reduced stiffness Q_bar), eq. 4.22-4.28 (A, B, D).
"""

from __future__ import annotations

import numpy as np


def timoshenko_curvature(eps, h_bottom, h_top, E_bottom, E_top):
    """Curvature of a bilayer whose top layer shrinks by ``eps`` relative to the bottom.

    kappa = 6 eps (1 + m)^2 / (h [3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n))]),
    m = h_bottom / h_top, n = E_bottom / E_top, h = h_bottom + h_top (Timoshenko 1925,
    eq. 4). Equal layers give kappa = 1.5 eps / h. Positive: bends toward the top.
    """
    m = h_bottom / h_top
    n = E_bottom / E_top
    h = h_bottom + h_top
    return 6 * eps * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m * m + 1 / (m * n))))


def Q_bar(E1, E2, G12, nu12, theta_deg):
    """Transformed reduced stiffness (Jones eq. 2.85), engineering shear."""
    nu21 = nu12 * E2 / E1
    d = 1 - nu12 * nu21
    Q11, Q22, Q12, Q66 = E1 / d, E2 / d, nu12 * E2 / d, G12
    t = np.deg2rad(theta_deg)
    c, s = np.cos(t), np.sin(t)
    Qb11 = Q11 * c**4 + 2 * (Q12 + 2 * Q66) * s * s * c * c + Q22 * s**4
    Qb12 = (Q11 + Q22 - 4 * Q66) * s * s * c * c + Q12 * (s**4 + c**4)
    Qb22 = Q11 * s**4 + 2 * (Q12 + 2 * Q66) * s * s * c * c + Q22 * c**4
    Qb16 = (Q11 - Q12 - 2 * Q66) * s * c**3 + (Q12 - Q22 + 2 * Q66) * s**3 * c
    Qb26 = (Q11 - Q12 - 2 * Q66) * s**3 * c + (Q12 - Q22 + 2 * Q66) * s * c**3
    Qb66 = (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s * s * c * c + Q66 * (s**4 + c**4)
    return np.array([[Qb11, Qb12, Qb16], [Qb12, Qb22, Qb26], [Qb16, Qb26, Qb66]])


def clt_abd(plies):
    """CLT stiffness and eigenstrain resultants of a ply stack (Jones eq. 4.22-4.28).

    ``plies``: bottom first, dicts with E1, E2, G12, nu12, theta (deg), h, and the
    eigenstrain along/across the fiber ``e1``, ``e2`` (negative = shrink).
    Returns (A, B, D, N, M): N = A eps + B kappa - N_eig in the standard convention, with
    the eigenstrain force and moment resultants N, M (engineering shear).
    """
    H = sum(p["h"] for p in plies)
    z = -H / 2
    A = np.zeros((3, 3))
    B = np.zeros((3, 3))
    D = np.zeros((3, 3))
    N = np.zeros(3)
    M = np.zeros(3)
    for p in plies:
        z0, z1 = z, z + p["h"]
        Q = Q_bar(p["E1"], p["E2"], p["G12"], p["nu12"], p["theta"])
        t = np.deg2rad(p["theta"])
        c, s = np.cos(t), np.sin(t)
        # eigenstrain to x-y axes (tensor rotation, engineering shear)
        e1, e2 = p["e1"], p["e2"]
        ex = e1 * c * c + e2 * s * s
        ey = e1 * s * s + e2 * c * c
        gxy = 2 * (e1 - e2) * s * c
        e = np.array([ex, ey, gxy])
        A += Q * (z1 - z0)
        B += Q * (z1**2 - z0**2) / 2
        D += Q * (z1**3 - z0**3) / 3
        N += Q @ e * (z1 - z0)
        M += Q @ e * (z1**2 - z0**2) / 2
        z = z1
    return A, B, D, N, M


def clt_free_state(plies):
    """(mid-plane strain (3,), curvature (3,)) of the free laminate, small strain (CLT).

    The curvature has the product's sign convention: positive bends toward the top ply
    (minus CLT's kappa = -w_xx). See :func:`clt_abd` for ``plies``.
    """
    A, B, D, N, M = clt_abd(plies)
    sol = np.linalg.solve(np.block([[A, B], [B, D]]), np.r_[N, M])
    return sol[:3], -sol[3:]


def clt_free_curvature(plies):
    """Free curvature (kx, ky, kxy engineering) of a laminate with ply eigenstrains (CLT);
    positive bends toward the top ply. See :func:`clt_abd` for ``plies``."""
    return clt_free_state(plies)[1]


def bilayer_finite_strain(eps):
    """k t / eps of two equal isotropic layers, the top one shrinking by the stretch 1 - eps.

    This model's exact answer (docs/model.md): CLT with the Green eigenstrain
    e = ((1 - eps)^2 - 1) / 2 gives K = 1.5 |e| / t per reference length^2, and the
    mid-surface is stretched by e / 2, so k t / eps = 1.5 (1 - eps/2) / (1 - eps + eps^2/2);
    Timoshenko's 1.5 (1925) to first order in eps.
    """
    return 1.5 * (1 - eps / 2) / (1 - eps + eps * eps / 2)


def principal_curvatures_2d(k):
    """(k1, k2, angle of k1 in degrees [0, 180)) of a curvature (kx, ky, kxy engineering)."""
    kx, ky, kxy = k
    mean = 0.5 * (kx + ky)
    r = np.hypot(0.5 * (kx - ky), 0.5 * kxy)
    ang = np.rad2deg(0.5 * np.arctan2(kxy, kx - ky)) % 180.0
    return mean + r, mean - r, ang


def angle_diff(a, b):
    """Difference of two axial angles in degrees, in [0, 90]."""
    d = abs((a - b) % 180.0)
    return min(d, 180.0 - d)
