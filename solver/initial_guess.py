"""The start of Newton's method: the flat panel bent to the shape linear theory predicts.

The natural curvature of every face is known before any solve (CLT); :func:`linear_guess`
rolls the flat panel onto the surface of the area-mean natural curvature, relaxed for the
panel's size by :func:`relaxed_curvatures` (a doubly curved natural shape cannot be reached
without stretching). Index layout of the vertices it places: see
:mod:`solver.laminate.model` (mesh vertices, then one director vertex per edge).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .laminate.clt import principal

__all__ = ["RELAX_BETA", "cylinder_direction", "linear_guess", "relaxed_curvatures"]


def linear_guess(rest: np.ndarray, s_star: np.ndarray, area: np.ndarray,
                 thickness: float | None = None, *, n_mesh: int | None = None,
                 edges: np.ndarray | None = None, stiffness: np.ndarray | None = None
                 ) -> np.ndarray:
    """The flat panel bent to the area-mean natural curvature, relaxed for its size.

    Rolls the panel isometrically onto a cylinder about the principal direction of the
    larger |curvature| (ties: the first principal direction, deterministically), and
    stretches the rest coordinates by the mean natural in-plane strain. The other
    principal curvature is added as a parabolic term; a saddle on a panel longest along
    a bisector of its principal axes is a helicoid about that bisector instead (a
    twisted strip). A doubly curved natural shape is
    incompatible (a saddle or a dome cannot be reached without stretching): with
    ``thickness`` given, both curvatures come from :func:`relaxed_curvatures`, a
    uniform-curvature model of that trade-off, which shrinks a saddle on large panels and
    turns it into a near-cylinder past the saddle-to-cylinder transition (Hyer 1981).

    With ``stiffness`` (m, 6, 6), the faces' laminate stiffness C of s = (eps, K), and
    ``thickness``, the axis is turned toward the cylinder the laminate prefers
    (:func:`cylinder_direction`), in proportion to how far the relaxation went from the
    natural shape toward a cylinder (all the way for a near-cylinder, not at all for a
    saddle that stays one, whose axes linear theory gives); only for a panel of one
    laminate. With bend-twist coupling (D16,
    D26) that axis is not a principal direction of the natural curvature: on the 60 cm
    ribbon of six plies 11 degrees off, which Newton then turned in 35 iterations; from
    the preferred axis 16.

    ``rest`` (N, 2) -> (N, 3). With ``n_mesh`` and ``edges`` (E, 2) given (the layout of
    :mod:`solver.laminate.model`: mesh vertices, then one director vertex per edge), the
    directors are placed so that each mid-edge normal is the guessed surface's normal at
    the edge midpoint; mapping their flat rest positions instead tilts every mid-edge
    normal by O(k h), an O(1) error in the discrete curvature.
    """
    n = len(rest) if n_mesh is None else n_mesh
    surf = _guess_surface(rest[:n], s_star, area, thickness, edges, stiffness)
    X = surf(rest)
    if edges is not None and len(rest) > n and surf.curved:
        lo, hi = edges[:, 0], edges[:, 1]
        mid = 0.5 * (rest[lo] + rest[hi])
        d = 1e-6 * surf.span
        du = surf(mid + [d, 0.0]) - surf(mid - [d, 0.0])
        dv = surf(mid + [0.0, d]) - surf(mid - [0.0, d])
        place_directors(X, rest, n, edges, np.cross(du, dv))
    return X


def place_directors(X: np.ndarray, rest: np.ndarray, n: int, edges: np.ndarray,
                    normal: np.ndarray) -> None:
    """Set the directors of ``X`` (N, 3; mesh vertices first, then one director per edge,
    :mod:`solver.laminate.model`) in place so that each mid-edge normal is ``normal``
    (E, 3, any length; only its part across the edge's chord counts)."""
    lo, hi = edges[:, 0], edges[:, 1]
    chord = X[hi] - X[lo]
    t = chord / np.linalg.norm(chord, axis=1, keepdims=True)
    nrm = normal - np.sum(normal * t, axis=1, keepdims=True) * t
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    ell = np.linalg.norm(rest[hi] - rest[lo], axis=1)
    # the rest apex is on the left of lo -> hi (solver.laminate.model): z x t there, n x t here
    X[n + np.arange(len(edges))] = (0.5 * (X[lo] + X[hi])
                                    + (np.sqrt(3.0) / 2.0) * ell[:, None] * np.cross(nrm, t))


def _one_stack(C: np.ndarray, s_star: np.ndarray) -> bool:
    """Every face has the same laminate: a panel of regions or pixels of other angles has
    no one preferred axis (measured: its area-mean axis sent the free-form panel of
    bench/slender.py from 54 to 255 iterations)."""
    return bool(np.all(C == C[:1]) and np.all(s_star == s_star[:1]))


def _toward_preferred_axis(u_dir, v_dir, Kbar, C, k_nat, k_rel):
    """``(u_dir, v_dir)`` turned toward :func:`cylinder_direction` by the fraction
    1 - (|k_small| / |k_big|) / (natural ratio) of the way: 1 for a near-cylinder, 0 for
    an unrelaxed saddle or dome (see :func:`linear_guess`)."""
    ratio_nat = abs(k_nat[1]) / abs(k_nat[0])
    ratio = abs(k_rel[1]) / abs(k_rel[0]) if k_rel[0] else ratio_nat
    frac = 1.0 if ratio_nat == 0.0 else float(np.clip(1.0 - ratio / ratio_nat, 0.0, 1.0))
    near = float(np.arctan2(u_dir[1], u_dir[0]))
    turn = frac * (cylinder_direction(Kbar, C, near) - near)
    if turn == 0.0:
        return u_dir, v_dir
    c, s = np.cos(turn), np.sin(turn)
    R = np.array([[c, -s], [s, c]])
    return R @ u_dir, R @ v_dir


def cylinder_direction(K: np.ndarray, C: np.ndarray, near: float) -> float:
    """The axis of the cylinder a laminate prefers: the direction theta (radians, within
    45 degrees of ``near``) whose cylinder K = kappa n n^T, n = (cos, sin), has the least
    energy (K - K*)^T D_r (K - K*), kappa optimal, in-plane strain free.

    ``K`` (3,) natural curvature (Voigt, engineering twist), ``C`` (6, 6) stiffness of
    s = (eps, K); D_r = D - C_Ke A^-1 C_eK is the bending stiffness with the in-plane strain
    relaxed (a cylinder is developable: any uniform mid-plane strain fits it). For an
    isotropic D_r it is the principal direction of K* (``near``) exactly. On a grid of 0.25
    degrees: a start needs no more."""
    Dr = C[3:, 3:] - C[3:, :3] @ np.linalg.solve(C[:3, :3], C[:3, 3:])
    off = np.radians(np.arange(-180, 181) * 0.25)  # offsets from ``near``, 0 included
    th = near + off
    u = np.stack([np.cos(th) ** 2, np.sin(th) ** 2, 2.0 * np.cos(th) * np.sin(th)], axis=1)
    uD = u @ Dr
    kappa = (uD @ K) / np.einsum("ti,ti->t", uD, u)
    r = kappa[:, None] * u - K
    energy = np.einsum("ti,ij,tj->t", r, Dr, r)
    i = int(np.argmin(energy))
    # a tie with the principal direction keeps it (no round-off turn of the start)
    return near if energy[i] >= energy[180] * (1.0 - 1e-12) else float(th[i])


@dataclass(frozen=True)
class _Surface:
    """A map (P, 2) -> (P, 3); ``curved`` False: the flat identity; ``span`` the panel's
    largest extent."""

    map: Callable[[np.ndarray], np.ndarray]
    curved: bool
    span: float

    def __call__(self, P) -> np.ndarray:
        return self.map(P)


def _guess_surface(rest: np.ndarray, s_star: np.ndarray, area: np.ndarray,
                   thickness: float | None, edges: np.ndarray | None = None,
                   stiffness: np.ndarray | None = None) -> _Surface:
    """The map (P, 2) -> (P, 3) of :func:`linear_guess`, its parameters from the mesh
    vertices ``rest``; attributes ``curved`` (False: the flat identity) and ``span``."""
    w = area / area.sum()
    Kbar = w @ s_star[:, 3:]
    ebar = w @ s_star[:, :3]
    k1, k2, ang = (float(v) for v in principal(Kbar))
    c = rest.mean(axis=0)
    u_dir = np.array([np.cos(ang), np.sin(ang)])
    v_dir = np.array([-u_dir[1], u_dir[0]])
    k_big, k_small = (k1, k2) if abs(k1) >= abs(k2) else (k2, k1)
    if abs(k2) > abs(k1):
        u_dir, v_dir = v_dir, -u_dir
    E = np.array([[ebar[0], 0.5 * ebar[2]], [0.5 * ebar[2], ebar[1]]])
    span = float(np.max(np.ptp(rest, axis=0))) or 1.0

    def stretched(P):  # rest positions about the centre, stretched by the natural strain
        return (np.asarray(P, dtype=float) - c) @ (np.eye(2) + E).T

    if abs(k_big) * span < 1e-9:
        def flat(P):
            P = np.asarray(P, dtype=float)
            return np.c_[P, np.zeros(len(P))]
        return _Surface(flat, curved=False, span=span)
    if thickness is not None:
        # the panel's narrowest extent over all directions (a +-45 strip's principal axes
        # are its diagonals: along them it looks wide)
        th = np.linspace(0.0, np.pi, 90, endpoint=False)
        narrow = float(np.ptp(rest @ np.stack([np.cos(th), np.sin(th)]), axis=0).min())
        k_nat = (k_big, k_small)
        k_big, k_small = relaxed_curvatures(k_big, k_small, width=narrow, thickness=thickness)
        if stiffness is not None and _one_stack(stiffness, s_star):
            # one stack: every face's C is stiffness[0]
            u_dir, v_dir = _toward_preferred_axis(u_dir, v_dir, Kbar, stiffness[0], k_nat,
                                                  (k_big, k_small))
    # K is the second fundamental form per reference length^2; along the stretched
    # coordinate u the cylinder turns by K / lambda_u^2 per length, lambda_u^2 = 1 + 2 E_uu
    # (a 6 % difference at 5 % shrinkage, a radian of end rotation on a rolled ribbon).
    k_big = k_big / (1.0 + 2.0 * float(u_dir @ E @ u_dir))
    k_small = k_small / (1.0 + 2.0 * float(v_dir @ E @ v_dir))

    H, d = 0.5 * (k_big + k_small), 0.5 * (k_big - k_small)  # mean, twist in (s, r) axes
    s_dir, r_dir = (u_dir + v_dir) / np.sqrt(2.0), (u_dir - v_dir) / np.sqrt(2.0)
    Q = stretched(rest)
    ext_s, ext_r = np.ptp(Q @ s_dir), np.ptp(Q @ r_dir)
    if (k_big * k_small < 0.0 and abs(k_small) >= 0.5 * abs(k_big)
            and max(ext_s, ext_r) > max(np.ptp(Q @ u_dir), np.ptp(Q @ v_dir))):
        # a saddle on a panel longest along a bisector of its principal axes: in the
        # bisector axes s, r it is mostly a twist d s r; roll it into a helicoid about the
        # longer bisector (the shape of a twisted strip) instead of a cylinder along a
        # principal direction, which a long twisted strip is far from. (A panel longest
        # along a principal axis, like the paper's setup 3, keeps the cylinder.)
        if ext_s < ext_r:  # twist about r instead: the same saddle with (s, r) -> (r, -s)
            s_dir, r_dir, d = r_dir, -s_dir, -d

        def helicoid(P):
            Q = stretched(P)
            s_, r_ = Q @ s_dir, Q @ r_dir
            X = np.empty((len(Q), 3))
            X[:, :2] = c + np.outer(s_, s_dir) + np.outer(r_ * np.cos(d * s_), r_dir)
            X[:, 2] = r_ * np.sin(d * s_) + 0.5 * H * (s_**2 + r_**2)
            return X

        return _Surface(helicoid, curved=True, span=span)

    radius = (1.0 + _chord_stretch(Q, edges, u_dir, k_big)) / k_big

    def surface(P):
        # cylinder of curvature k_big along u; its axis is along v; centre on the +z side
        Q = stretched(P)
        u, v = Q @ u_dir, Q @ v_dir
        phi = k_big * u
        X = np.empty((len(u), 3))
        X[:, :2] = c + np.outer(np.sin(phi) * radius, u_dir) + np.outer(v, v_dir)
        X[:, 2] = (1.0 - np.cos(phi)) * radius + 0.5 * k_small * v**2 * np.cos(phi)
        return X

    return _Surface(surface, curved=True, span=span)


def _chord_stretch(Q: np.ndarray, edges: np.ndarray | None, u_dir: np.ndarray,
                   k: float) -> float:
    """Relative radius increase that keeps the mesh edges at their rest lengths on a
    cylinder of curvature ``k`` rolled along ``u_dir``.

    Rolled isometrically, an edge spanning du along u becomes a chord shorter by
    (k du)^2 / 24 of du: at k h = 0.5 a compression of 1 %, far above the natural strains
    of a slender laminate, so the start would carry a membrane energy many times the
    equilibrium's (and Newton would spend its first iterations removing it). A radius
    larger by delta lengthens those chords by delta (du / l)^2 of their length l; delta is
    the least-squares fit over the mesh edges ``edges`` (E, 2) of the stretched rest
    positions ``Q`` (n, 2). The turning angle per length, the curvature, is unchanged.
    """
    if edges is None:
        return 0.0
    edges = edges[(edges < len(Q)).all(axis=1)]
    d = Q[edges[:, 1]] - Q[edges[:, 0]]
    ell2 = np.sum(d * d, axis=1)
    du = d @ u_dir
    a = du * du / np.where(ell2 > 0, ell2, 1.0)  # (du / l)^2: how much of the edge rolls
    b = (k * du) ** 2 / 24.0  # the chord's relative shortening along u
    den = float(a @ a)
    return float((a * a) @ b / den) if den > 0 else 0.0


#: Stretching constant of :func:`relaxed_curvatures`, fitted to the simulated free
#: [0/90] squares (docs/validation.md): |k| = 0.85 k at L sqrt(k/t) = 2.3, 0.48 k at 5.
RELAX_BETA = 0.0075


def relaxed_curvatures(k1: float, k2: float, *, width: float, thickness: float):
    """Curvatures (a, b) a free panel of ``width`` takes for natural ones (k1, k2).

    Minimizes the uniform-curvature energy (per D, isotropic, Poisson terms dropped)
    f = (a - k1)^2 + (b - k2)^2 + beta (w^2 / t)^2 (a b)^2: bending toward the natural
    curvature against the stretching a Gaussian curvature a b costs (Gauss's theorema
    egregium; the w^4 scaling is that of Mansfield's and Hyer's plates). For a saddle
    k1 = -k2 = k it gives a = r k with r + beta W^4 r^3 = 1, W = w sqrt(k / t), and loses
    stability at W = (4 / beta)^(1/4) = 4.8, where the minimizer becomes a near-cylinder
    (b -> 0), the larger curvature kept. Used only for the start of Newton's method.
    """
    if k1 == 0.0:
        return k1, k2
    rho = k2 / k1
    x = width * width * abs(k1) / thickness  # W^2 (float products overflow to inf, not raise)
    if not np.isfinite(x) or x > 1e7:  # far past the transition: the cylinder
        return k1, 0.0
    g = RELAX_BETA * x * x  # beta W^4

    def f(z):
        return (z[0] - 1) ** 2 + (z[1] - rho) ** 2 + g * (z[0] * z[1]) ** 2

    def grad_hess(z):
        al, be = z
        p = al * be
        gr = np.array([2 * (al - 1) + 2 * g * p * be, 2 * (be - rho) + 2 * g * p * al])
        H = np.array([[2 + 2 * g * be * be, 4 * g * p], [4 * g * p, 2 + 2 * g * al * al]])
        return gr, H

    # start at the cylinder so that past the transition the minimizer lands on the
    # near-cylinder, not on the (then unstable) symmetric saddle; shifted Newton with
    # backtracking (f is a quartic polynomial: this converges in a few steps)
    z = np.array([1.0, 0.0])
    for _ in range(100):
        gr, H = grad_hess(z)
        lo = float(np.linalg.eigvalsh(H)[0])
        dz = -np.linalg.solve(H + max(0.0, 1e-6 * (1 + g) - lo) * np.eye(2), gr)
        step, f0 = 1.0, f(z)
        while f(z + step * dz) > f0 + 1e-14 * (1.0 + f0) and step > 1e-8:  # round-off slack
            step *= 0.5
        z = z + step * dz
        if float(np.abs(step * dz).max()) < 1e-12:
            break
    if not np.all(np.isfinite(z)):  # cannot happen for finite input; never start from NaN
        return k1, k2
    return float(z[0] * k1), float(z[1] * k1)
