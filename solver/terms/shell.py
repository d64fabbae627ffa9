"""Kirchhoff-Love laminate shell: membrane and bending of a mid-surface, coupled.

One element per triangle, on six vertices (local slots, index layout fixed here)::

    slots 0, 1, 2 : the triangle (v0, v1, v2), counter-clockwise in the rest frame
    slot  3 + i   : the director vertex g_i of edge i (the edge opposite v_i, running
                    v_{i+1} -> v_{i+2}); one per mesh edge, shared by its two faces
                    (see solver.model).

Strain ``eps``: Green strain of the triangle (constant-strain triangle).
Curvature ``K``: a discrete second fundamental form from mid-edge normals
(Grinspun et al. 2006, "Computing discrete shape operators on general meshes";
Chen et al. 2018, "Physical simulation of environmentally induced thin shell
deformation", libshell's MidedgeAngle family). The normal at edge i's midpoint is an
independent director, perpendicular to the edge by construction: the unit normal of
the triangle (lo, hi, g_i) spanned by the edge (lower vertex index first) and its
director vertex, so m_i = sigma_i normal(v_{i+1}, v_{i+2}, g_i), sigma_i = +1 when
v_{i+1} < v_{i+2}. Averaging the two face normals instead (libshell's MidedgeAverage,
no extra freedom) is cheaper but not consistent on irregular meshes: measured here
on a cylinder, per-face errors of 100 % and more. Interpolating
m linearly between edge midpoints (Crouzeix-Raviart: phi_i = 1 - 2 lambda_i) over
x = v0 + s e1 + t e2 and taking II = -dn . dx gives

    II_ss = 2 (m1 - m0) . e1,   II_tt = 2 (m2 - m0) . e2,
    II_st = (m1 - m0) . e2 + (m2 - m0) . e1,

and K = G^T II G in the rest frame (G = Dm^-1). Positive K bends toward the
right-hand-rule normal of the faces (the top of the laminate).

Material: the energy per rest area is 1/2 (s - s*)^T C (s - s*) with s = (eps, K),
C and s* from classical lamination theory (:mod:`solver.clt`); the membrane/bending
coupling B needs both measures in one element, which is why they share this term.

Derivatives are exact. The Hessian needs sum_v w_v d^2 s_v for the weights
w = C (s - s*); second derivatives of the unit normals are only ever formed
contracted with a vector (``_normalize_hess``), never as 3 x 18 x 18 tensors.
"""

from __future__ import annotations

import numpy as np

from .base import Evaluation, Term, as_index
from .membrane import CSTKinematics

NDOF = 18
_I3 = np.eye(3)


def _skew(v):
    """[v]_x such that [v]_x w = v x w; v (m, 3) -> (m, 3, 3)."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _dofs(slots):
    return np.concatenate([np.arange(3 * s, 3 * s + 3) for s in slots])


class _TriNormal:
    """Unit normal of the triangle on local slots (a, b, c) with exact derivatives."""

    def __init__(self, x, slots):
        self.slots = slots
        self.idx = _dofs(slots)
        xa, xb, xc = (x[:, s] for s in slots)
        e1, e2 = xb - xa, xc - xa
        c = np.cross(e1, e2)
        self.r = np.linalg.norm(c, axis=1)
        self.r = np.where(self.r > 1e-300, self.r, 1e-300)
        self.n = c / self.r[:, None]
        # dc/d(xa, xb, xc): ([e2]x - [e1]x, -[e2]x, [e1]x)
        S1, S2 = _skew(e1), _skew(e2)
        self.Jc = np.concatenate([S2 - S1, -S2, S1], axis=2)  # (m, 3, 9)
        P = _I3 - self.n[:, :, None] * self.n[:, None, :]
        self.P = P
        self.J9 = np.matmul(P, self.Jc) / self.r[:, None, None]  # batched BLAS, not einsum

    def jac(self):
        J = np.zeros((self.n.shape[0], 3, NDOF))
        J[:, :, self.idx] = self.J9
        return J

    def hess_into(self, H, q):
        """H[:, idx, idx] += sum_k q_k d^2 n_k / dx^2 (the 9 x 9 block), q (m, 3)."""
        # block-wise add (3 x 3 vertex blocks): much faster than one fancy-indexed add
        H9 = self._hess9(q).reshape(-1, 3, 3, 3, 3)
        Hv = H.reshape(-1, 6, 3, 6, 3)
        for a, sa in enumerate(self.slots):
            for b, sb in enumerate(self.slots):
                Hv[:, sa, :, sb, :] += H9[:, a, :, b, :]

    def _hess9(self, q):
        m = q.shape[0]
        p = np.einsum("mij,mj->mi", self.P, q) / self.r[:, None]
        # d^2 (p . c): blocks [[0, S, -S], [-S, 0, S], [S, -S, 0]] with S = -[p]x
        S = -_skew(p)
        Hc = np.zeros((m, 9, 9))
        for (a, b), sgn in {(0, 1): 1, (0, 2): -1, (1, 0): -1, (1, 2): 1, (2, 0): 1, (2, 1): -1}.items():
            Hc[:, 3 * a : 3 * a + 3, 3 * b : 3 * b + 3] = sgn * S
        return Hc + _normalize_correction(self.Jc, self.n, q, self.r)


def _normalize_correction(Ju, m_, q, r):
    """Second-order terms of q . d^2(u/|u|) beyond (P q / r) . d^2 u.

    With alpha = Ju^T q, beta = Ju^T m, G = Ju^T Ju and m = u/r:
    (1/r^2) [ -alpha beta^T - beta alpha^T - (q.m) G + 3 (q.m) beta beta^T ],
    formed as one congruence V M V^T with V = [alpha, beta, Ju^T] (m, 9, 5) and
    M = [[0, -1], [-1, 3 q.m]] (+) (-q.m) I_3, which is 6x faster than the five
    (m, 9, 9) temporaries of the written-out sum.
    """
    alpha = np.einsum("mik,mi->mk", Ju, q)
    beta = np.einsum("mik,mi->mk", Ju, m_)
    qm = np.einsum("mi,mi->m", q, m_)
    V = np.concatenate([alpha[:, :, None], beta[:, :, None], Ju.transpose(0, 2, 1)], axis=2)
    M = np.zeros((Ju.shape[0], 5, 5))
    M[:, 0, 1] = M[:, 1, 0] = -1.0
    M[:, 1, 1] = 3.0 * qm
    M[:, 2, 2] = M[:, 3, 3] = M[:, 4, 4] = -qm
    M /= (r * r)[:, None, None]
    return np.matmul(np.matmul(V, M), V.transpose(0, 2, 1))


class _EdgeDirector:
    """Mid-edge normal m_i = sigma_i * normal(v_{i+1}, v_{i+2}, g_i) of edge i."""

    def __init__(self, x, i, sign):
        self.tri = _TriNormal(x, ((i + 1) % 3, (i + 2) % 3, 3 + i))
        self.sign = sign[:, None]
        self.m = self.sign * self.tri.n
        self.J = self.sign[:, :, None] * self.tri.jac()

    def hess_into(self, H, q):
        self.tri.hess_into(H, self.sign * q)


# Z[ab, i, j]: II_ab = sum_ij Z (m_i . e_j); ab in (ss, tt, st), j in (e1, e2).
_Z = np.zeros((3, 3, 2))
_Z[0, 1, 0], _Z[0, 0, 0] = 2.0, -2.0
_Z[1, 2, 1], _Z[1, 0, 1] = 2.0, -2.0
_Z[2, 1, 1], _Z[2, 0, 1], _Z[2, 2, 0], _Z[2, 0, 0] = 1.0, -1.0, 1.0, -1.0


class Shell(Term):
    """Laminate shell elements (membrane + bending, coupled).

    Parameters
    ----------
    elements : array of int, shape (m, 6)
        (v0, v1, v2, p0, p1, p2); see the module docstring for the layout.
    rest : array, shape (m, 3, 2)
        Rest positions of each triangle's corners (the flat panel).
    C : array, shape (m, 6, 6) or (6, 6)
        Stiffness of s = (eps, K) per unit rest area (CLT's [[A, -B], [-B, D]]).
    s_star : array, shape (m, 6) or (6,)
        Natural strain and curvature; the energy vanishes at s = s*.
    frustration : array, shape (m,), optional
        Constant energy per area that no shape releases; added to the energy only.
    """

    name = "laminate"

    def __init__(self, elements, rest, C, s_star, frustration=None, *, edge_sign=None,
                 name: str | None = None):
        self.elements = as_index(elements, "elements", 6)
        m = self.elements.shape[0]
        if edge_sign is None:  # canonical orientation: lower vertex index first
            el = self.elements
            edge_sign = np.where(el[:, [1, 2, 0]] < el[:, [2, 0, 1]], 1.0, -1.0)
        self.edge_sign = np.asarray(edge_sign, dtype=float).reshape(m, 3)
        self.kin = CSTKinematics(np.asarray(rest, dtype=float))
        self.C = np.broadcast_to(np.asarray(C, dtype=float), (m, 6, 6)).copy()
        self.s_star = np.broadcast_to(np.asarray(s_star, dtype=float), (m, 6)).copy()
        self.frustration = np.zeros(m) if frustration is None else np.asarray(frustration, float)
        self._full = (self.s_star.copy(), self.frustration.copy())
        self.load = 1.0
        b = self.kin.b
        Gs, Gt = b[:, 1], b[:, 2]  # rows of Dm^-1: d s / dX, d t / dX
        # L[v, ab]: K_v = sum_ab L II_ab (Voigt with 2 K12)
        L = np.empty((m, 3, 3))
        for v, (al, be, f) in enumerate(((0, 0, 1.0), (1, 1, 1.0), (0, 1, 2.0))):
            L[:, v, 0] = f * Gs[:, al] * Gs[:, be]
            L[:, v, 1] = f * Gt[:, al] * Gt[:, be]
            L[:, v, 2] = f * (Gs[:, al] * Gt[:, be] + Gt[:, al] * Gs[:, be])
        self.W = np.einsum("mva,aij->mvij", L, _Z)  # (m, 3, 3, 2)
        if name:
            self.name = name

    def set_load(self, lam: float) -> None:
        """Scale the eigenstrain load: s* -> lam s*, frustration -> lam^2 frustration.

        s* is linear in the ply eigenstrains (CLT), so this ramps them uniformly."""
        self.load = float(lam)
        self.s_star = self.load * self._full[0]
        self.frustration = self.load**2 * self._full[1]

    # -- measures -------------------------------------------------------------------
    def _measures(self, x, order):
        """s (m, 6), J (m, 6, 18) and the objects needed for the Hessian."""
        m = x.shape[0]
        eps, Beps = self.kin.strain(x[:, :3])
        mids = [_EdgeDirector(x, i, self.edge_sign[:, i]) for i in range(3)]
        e = [x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]]
        mm = np.stack([md.m for md in mids], axis=1)  # (m, 3, 3)
        ee = np.stack(e, axis=1)  # (m, 2, 3)
        dots = np.einsum("mic,mjc->mij", mm, ee)  # m_i . e_j
        K = np.einsum("mvij,mij->mv", self.W, dots)
        s = np.concatenate([eps, K], axis=1)
        if order == 0:
            return s, None, None
        Je = np.zeros((2, 3, NDOF))
        Je[0, :, 0:3], Je[0, :, 3:6] = -_I3, _I3
        Je[1, :, 0:3], Je[1, :, 6:9] = -_I3, _I3
        # d(m_i . e_j) = e_j^T Jm_i + m_i^T Je_j
        Jm = np.stack([md.J for md in mids], axis=1)  # (m, 3, 3, 18)
        Jdots = np.matmul(ee[:, None], Jm)  # (m, 3, 2, 18): e_j^T Jm_i
        # m_i^T Je_j: Je_j is -I on v0's columns and +I on v_{j+1}'s (written out, no einsum)
        Jdots[..., 0:3] -= mm[:, :, None, :]
        Jdots[:, :, 0, 3:6] += mm
        Jdots[:, :, 1, 6:9] += mm
        J = np.zeros((m, 6, NDOF))
        J[:, :3, :9] = Beps
        J[:, 3:] = np.matmul(self.W.reshape(m, 3, 6), Jdots.reshape(m, 6, NDOF))
        return s, J, (mids, ee, Jm, Je)

    def evaluate(self, X, order=2):
        x = X[self.elements]
        s, J, extra = self._measures(x, order)
        d = s - self.s_star
        S = np.einsum("mij,mj->mi", self.C, d)
        A = self.kin.area
        e = A * (0.5 * np.einsum("mi,mi->m", d, S) + self.frustration)
        if order == 0:
            return Evaluation(e)
        g = (A[:, None] * np.einsum("mvd,mv->md", J, S)).reshape(-1, 6, 3)
        if order == 1:
            return Evaluation(e, g)
        mids, ee, Jm, Je = extra
        H = np.matmul(np.matmul(J.transpose(0, 2, 1), self.C), J)
        H[:, :9, :9] += self.kin.strain_hessian_contract(S[:, :3])
        c = np.einsum("mv,mvij->mij", S[:, 3:], self.W)  # (m, 3, 2)
        q = np.einsum("mij,mjc->mic", c, ee)  # q_i = sum_j c_ij e_j
        for i in range(3):  # three mid-edge normals, not a loop over elements
            mids[i].hess_into(H, q[:, i])
        # cross terms c_ij (Jm_i^T Je_j + Je_j^T Jm_i)
        Y = np.einsum("mij,jce->mice", c, Je).reshape(-1, 9, NDOF)
        X_ = np.matmul(Jm.reshape(-1, 9, NDOF).transpose(0, 2, 1), Y)
        H += X_ + X_.transpose(0, 2, 1)
        H *= A[:, None, None]
        return Evaluation(e, g, H)

    def curvature(self, X) -> np.ndarray:
        """Per-face curvature Voigt vectors (m, 3) in the rest frame."""
        return self._measures(X[self.elements], 0)[0][:, 3:]

    def strain(self, X) -> np.ndarray:
        return self._measures(X[self.elements], 0)[0][:, :3]
