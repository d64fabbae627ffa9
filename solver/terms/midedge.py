"""Mid-edge director kinematics of a triangle: membrane strain and bending measures.

One element per triangle, on six vertices (local slots)::

    slots 0, 1, 2 : the triangle (v0, v1, v2), counter-clockwise in the rest frame
    slot  3 + i   : the director vertex g_i of edge i (the edge opposite v_i, running
                    v_{i+1} -> v_{i+2}); one per mesh edge, shared by its two faces.

Local DOF order is vertex-major: DOF ``3 a + c`` is coordinate c of slot a (18 DOFs).

The measures are s = (eps, K), six per element, both engineering Voigt
(11, 22, 2 x 12) in the rest frame:

- ``eps``: Green strain 1/2 (F^T F - I) of the triangle (constant-strain triangle,
  :class:`~solver.terms.membrane.CSTKinematics`).
- ``K``: a discrete second fundamental form from mid-edge normals (Grinspun et al. 2006,
  "Computing discrete shape operators on general meshes"; Chen et al. 2018, "Physical
  simulation of environmentally induced thin shell deformation", libshell's MidedgeAngle
  family). The normal at edge i's midpoint is an independent director, perpendicular to
  the edge by construction: m_i = sigma_i normal(v_{i+1}, v_{i+2}, g_i), the
  right-hand-rule unit normal of the director triangle, with sigma_i = +1 when the edge
  runs from the lower to the higher mesh vertex index (so both faces of an edge see the
  same m_i). Interpolating m linearly between edge midpoints (Crouzeix-Raviart:
  phi_i = 1 - 2 lambda_i) over x = v0 + s e1 + t e2 (e1 = v1 - v0, e2 = v2 - v0) and
  taking II = -dm . dx gives

      II_ss = 2 (m1 - m0) . e1,   II_tt = 2 (m2 - m0) . e2,
      II_st = (m1 - m0) . e2 + (m2 - m0) . e1,

  and K = G^T II G in the rest frame (G = Dm^-1). Positive K bends toward the
  right-hand-rule normal of the faces (the top of the laminate); a sphere seen from
  outside, with outward directors, has K = -(1/r, 1/r, 0), r about R
  (the distance of the edge midpoints to the centre).

Derivatives are exact: the Jacobian ds/dx (m, 6, 18) and the Hessian contracted with
weights, sum_v w_v d^2 s_v / dx^2 (m, 18, 18). Second derivatives of the unit normals
are only formed contracted with a vector, never as 3 x 18 x 18 tensors.
"""

from __future__ import annotations

import numpy as np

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


# Sign of the (a, b) vertex block of d^2 (p . (xb - xa) x (xc - xa)), in units of [p]_x.
_CROSS_HESS_SIGN = {(0, 1): -1.0, (0, 2): 1.0, (1, 0): 1.0, (1, 2): -1.0, (2, 0): -1.0,
                    (2, 1): 1.0}


class _TriNormal:
    """Unit normal n = c / |c|, c = (xb - xa) x (xc - xa), of local slots (a, b, c).

    Attributes: ``n`` (m, 3), ``r`` = |c| (m,), and with ``derivatives``
    ``J9`` = dn/d(xa, xb, xc) (m, 3, 9).
    """

    def __init__(self, x, slots, derivatives=True):
        self.slots = slots
        self.idx = _dofs(slots)
        xa, xb, xc = (x[:, s] for s in slots)
        e1, e2 = xb - xa, xc - xa
        c = np.cross(e1, e2)
        r = np.linalg.norm(c, axis=1)
        self.r = np.where(r > 1e-300, r, 1e-300)
        self.n = c / self.r[:, None]
        if not derivatives:
            return
        # dc/d(xa, xb, xc) = ([e2]x - [e1]x, -[e2]x, [e1]x)
        S1, S2 = _skew(e1), _skew(e2)
        self.Jc = np.concatenate([S2 - S1, -S2, S1], axis=2)  # (m, 3, 9)
        self.P = _I3 - self.n[:, :, None] * self.n[:, None, :]
        self.J9 = np.matmul(self.P, self.Jc) / self.r[:, None, None]

    def jac(self):
        """dn/dx on all 18 local DOFs, (m, 3, 18)."""
        J = np.zeros((self.n.shape[0], 3, NDOF))
        J[:, :, self.idx] = self.J9
        return J

    def hess_into(self, H, q):
        """H += sum_k q_k d^2 n_k / dx^2 on the 3 x 3 vertex blocks of the three slots.

        ``H`` (m, 18, 18), ``q`` (m, 3).
        """
        H9 = self._hess9(q).reshape(-1, 3, 3, 3, 3)
        Hv = H.reshape(-1, 6, 3, 6, 3)
        for a, sa in enumerate(self.slots):
            for b, sb in enumerate(self.slots):
                Hv[:, sa, :, sb, :] += H9[:, a, :, b, :]

    def _hess9(self, q):
        """sum_k q_k d^2 n_k / d(xa, xb, xc)^2, (m, 9, 9)."""
        m = q.shape[0]
        # (P q / r) . d^2 c: c is bilinear in (e1, e2), so only off-diagonal vertex blocks
        p = np.einsum("mij,mj->mi", self.P, q) / self.r[:, None]
        S = _skew(p)
        Hc = np.zeros((m, 9, 9))
        for (a, b), sgn in _CROSS_HESS_SIGN.items():
            Hc[:, 3 * a : 3 * a + 3, 3 * b : 3 * b + 3] = sgn * S
        return Hc + _normalize_correction(self.Jc, self.n, q, self.r)


def _normalize_correction(Ju, n, q, r):
    """Second-order terms of q . d^2(u/|u|) beyond (P q / r) . d^2 u.

    With alpha = Ju^T q, beta = Ju^T n, G = Ju^T Ju and n = u / r:
    (1/r^2) [ -alpha beta^T - beta alpha^T - (q.n) G + 3 (q.n) beta beta^T ],
    formed as one congruence V M V^T with V = [alpha, beta, Ju^T] (m, 9, 5) and
    M = [[0, -1], [-1, 3 q.n]] (+) (-q.n) I_3.
    """
    alpha = np.einsum("mik,mi->mk", Ju, q)
    beta = np.einsum("mik,mi->mk", Ju, n)
    qn = np.einsum("mi,mi->m", q, n)
    V = np.concatenate([alpha[:, :, None], beta[:, :, None], Ju.transpose(0, 2, 1)], axis=2)
    M = np.zeros((Ju.shape[0], 5, 5))
    M[:, 0, 1] = M[:, 1, 0] = -1.0
    M[:, 1, 1] = 3.0 * qn
    M[:, 2, 2] = M[:, 3, 3] = M[:, 4, 4] = -qn
    M /= (r * r)[:, None, None]
    return np.matmul(np.matmul(V, M), V.transpose(0, 2, 1))


class _EdgeDirector:
    """Mid-edge normal m_i = sigma_i normal(v_{i+1}, v_{i+2}, g_i) of edge i.

    Attributes: ``m`` (m, 3) and, with ``derivatives``, its Jacobian ``J`` (m, 3, 18).
    """

    def __init__(self, x, i, sign, derivatives=True):
        self.tri = _TriNormal(x, ((i + 1) % 3, (i + 2) % 3, 3 + i), derivatives)
        self.sign = sign[:, None]
        self.m = self.sign * self.tri.n
        if derivatives:
            self.J = self.sign[:, :, None] * self.tri.jac()

    def hess_into(self, H, q):
        """H += sum_k q_k d^2 (m_i)_k / dx^2."""
        self.tri.hess_into(H, self.sign * q)


# Z[ab, i, j]: II_ab = sum_ij Z (m_i . e_j); ab in (ss, tt, st), i the edge, j in (e1, e2).
_Z = np.zeros((3, 3, 2))
_Z[0, 1, 0], _Z[0, 0, 0] = 2.0, -2.0
_Z[1, 2, 1], _Z[1, 0, 1] = 2.0, -2.0
_Z[2, 1, 1], _Z[2, 0, 1], _Z[2, 2, 0], _Z[2, 0, 0] = 1.0, -1.0, 1.0, -1.0


class MidedgeState:
    """Intermediate results of :meth:`MidedgeKinematics.measures` for the Hessian.

    Attributes
    ----------
    cst : CSTKinematics of the evaluated rows.
    W : (k, 3, 3, 2) map (m_i . e_j) -> K of the evaluated rows.
    directors : the three ``_EdgeDirector`` of edges 0, 1, 2.
    edges : (k, 2, 3) e1 = v1 - v0, e2 = v2 - v0.
    Jm : (k, 3, 3, 18) dm_i/dx, indexed [element, edge i, component, DOF].
    """

    __slots__ = ("cst", "W", "directors", "edges", "Jm")

    def __init__(self, cst, W, directors, edges, Jm):
        self.cst, self.W, self.directors, self.edges, self.Jm = cst, W, directors, edges, Jm


class MidedgeKinematics:
    """Measures s = (eps, K) of mid-edge director triangles, with exact derivatives.

    Parameters
    ----------
    rest : array, shape (m, 3, 2)
        Rest positions of each triangle's corners (counter-clockwise, non-degenerate).
    edge_sign : array, shape (m, 3)
        sigma_i of each face edge, +1 or -1 (see the module docstring).

    Attributes
    ----------
    cst : CSTKinematics
        Rest data of the triangles (``area``, shape-function gradients ``b``).
    W : ndarray, shape (m, 3, 3, 2)
        K_v = sum_ij W[:, v, i, j] (m_i . e_j).
    """

    n_measures = 6

    def __init__(self, rest, edge_sign):
        self.rest = np.asarray(rest, dtype=float)
        self.cst = CSTKinematics(self.rest)
        m = self.rest.shape[0]
        self.edge_sign = np.asarray(edge_sign, dtype=float).reshape(m, 3)
        b = self.cst.b
        Gs, Gt = b[:, 1], b[:, 2]  # rows of Dm^-1: ds/dX, dt/dX
        # L[v, ab]: K_v = sum_ab L II_ab, v in (11, 22, 2 x 12), ab in (ss, tt, st)
        L = np.empty((m, 3, 3))
        for v, (al, be, f) in enumerate(((0, 0, 1.0), (1, 1, 1.0), (0, 1, 2.0))):
            L[:, v, 0] = f * Gs[:, al] * Gs[:, be]
            L[:, v, 1] = f * Gt[:, al] * Gt[:, be]
            L[:, v, 2] = f * (Gs[:, al] * Gt[:, be] + Gt[:, al] * Gs[:, be])
        self.W = np.einsum("mva,aij->mvij", L, _Z)
        self._cst_rows = {}

    @property
    def area(self) -> np.ndarray:
        """Rest areas (m,)."""
        return self.cst.area

    @property
    def n_elements(self) -> int:
        return int(self.W.shape[0])

    def _rows(self, rows):
        """(CSTKinematics, W, edge_sign) of the element rows ``rows`` (a slice or None)."""
        if rows is None or rows == slice(None):
            return self.cst, self.W, self.edge_sign
        key = rows.indices(self.n_elements)
        cst = self._cst_rows.get(key)
        if cst is None:
            cst = self._cst_rows[key] = CSTKinematics(self.rest[rows])
        return cst, self.W[rows], self.edge_sign[rows]

    def measures(self, x, order=1, rows=None):
        """Measures and their Jacobian at element coordinates ``x``.

        Parameters
        ----------
        x : ndarray, shape (k, 6, 3)
            Positions of the six slots of the elements ``rows``.
        order : int
            0: s only; 1 or more: also J and the state for :meth:`hessian_contract`.
        rows : slice, optional
            The elements ``x`` belongs to; all of them by default.

        Returns
        -------
        s : (k, 6) measures (eps, K).
        J : (k, 6, 18) ds/dx, or None at order 0.
        state : MidedgeState, or None at order 0.
        """
        cst, W, sign = self._rows(rows)
        k = x.shape[0]
        eps, Beps = cst.strain(x[:, :3])
        mids = [_EdgeDirector(x, i, sign[:, i], order >= 1) for i in range(3)]
        mm = np.stack([md.m for md in mids], axis=1)  # (k, 3 edges, 3)
        ee = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=1)  # (k, 2, 3)
        dots = np.einsum("mic,mjc->mij", mm, ee)  # m_i . e_j
        K = np.einsum("mvij,mij->mv", W, dots)
        s = np.concatenate([eps, K], axis=1)
        if order == 0:
            return s, None, None
        # d(m_i . e_j) = e_j^T Jm_i + m_i^T Je_j, Je_j = -I on v0's DOFs, +I on v_{j+1}'s
        Jm = np.stack([md.J for md in mids], axis=1)  # (k, 3, 3, 18)
        Jdots = np.matmul(ee[:, None], Jm)  # (k, 3, 2, 18)
        Jdots[..., 0:3] -= mm[:, :, None, :]
        Jdots[:, :, 0, 3:6] += mm
        Jdots[:, :, 1, 6:9] += mm
        J = np.zeros((k, 6, NDOF))
        J[:, :3, :9] = Beps
        J[:, 3:] = np.matmul(W.reshape(k, 3, 6), Jdots.reshape(k, 6, NDOF))
        return s, J, MidedgeState(cst, W, mids, ee, Jm)

    def hessian_contract(self, state, w, out=None):
        """sum_v w_v d^2 s_v / dx^2 for weights ``w`` (k, 6).

        Parameters
        ----------
        state : MidedgeState
            From :meth:`measures` at the same configuration and rows.
        w : ndarray, shape (k, 6)
            Weights of (eps, K).
        out : ndarray, shape (k, 18, 18), optional
            Added to in place and returned; a new zero array by default.
        """
        k = w.shape[0]
        H = np.zeros((k, NDOF, NDOF)) if out is None else out
        H[:, :9, :9] += state.cst.strain_hessian_contract(w[:, :3])
        # K = sum_ij W_vij (m_i . e_j): with c_ij = sum_v w_v W_vij,
        # d^2 = sum_ij c_ij [e_j . d^2 m_i + Jm_i^T Je_j + Je_j^T Jm_i]
        c = np.einsum("mv,mvij->mij", w[:, 3:], state.W)  # (k, 3, 2)
        q = np.matmul(c, state.edges)  # q_i = sum_j c_ij e_j, (k, 3, 3)
        for i in range(3):
            state.directors[i].hess_into(H, q[:, i])
        # P_j = sum_i c_ij Jm_i (k, 2, 3, 18); Jm_i^T Je_j puts -Jm_i^T on v0's columns
        # and +Jm_i^T on v_{j+1}'s
        P = np.matmul(c.transpose(0, 2, 1), state.Jm.reshape(k, 3, 3 * NDOF))
        P = P.reshape(k, 2, 3, NDOF)
        P0, P1 = P[:, 0], P[:, 1]
        for cols, B in ((slice(0, 3), -(P0 + P1)), (slice(3, 6), P0), (slice(6, 9), P1)):
            H[:, cols, :] += B
            H[:, :, cols] += B.transpose(0, 2, 1)
        return H
