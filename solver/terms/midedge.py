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
weights, sum_v w_v d^2 s_v / dx^2 (m, 18, 18).

How they are computed (all three directors at once, every step one batched numpy call;
no 3 x 18 x 18 tensor is ever formed). Director i's triangle has vertices (a, b, g) =
(v_{i+1}, v_{i+2}, g_i) and edge vectors v_rho opposite each vertex rho
(v_a = g - b, v_b = a - g, v_g = b - a). Its area normal u_i = (b - a) x (g - a) is
bilinear in the positions with du_i/dx_rho = [v_rho]_x, so the Jacobian ``Ju`` (9, 18)
of the three u_i is a constant-pattern matrix of skew blocks. With n = u / r, r = |u|,
Q_i = sigma_i (I - n n^T) / r_i and weights c_ij = sum_v w_v W_vij, q_i = sum_j c_ij e_j:

- dm_i = Q_i Ju_i, so ds/dx = (CST rows; sum_ij W_vij (e_j^T Q_i Ju_i + m_i^T de_j)).
- q_i . d^2 m_i = p_i . d^2 u_i + Ju_i^T N_i Ju_i with p_i = Q_i q_i and
  N_i = -[(p_i n_i^T + n_i p_i^T) + (q_i . n_i) Q_i] / r_i (the second derivative of
  the normalization); p . d^2 u has +-[p]_x blocks on the vertex pairs of the triangle.
- The membrane/bending cross terms 2 c_ij dm_i . de_j and the CST term
  sum_v w_v d^2 eps_v only touch the triangle's rows and columns.

So the material term J^T D J plus the contracted Hessian is one batched product
Z^T R with Z = [J; Ju; X] and R = [D J; N Ju; E] (24 x 18 each), where X (9, 18) holds
the triangle's rows of p . d^2 u, of the cross terms and of the CST term (with the
triangle-triangle blocks of the symmetric ones at half weight), D J and N Ju are the
partners of J and Ju, and E selects the triangle's nine DOFs (so X^T E puts X^T on the
triangle's columns); then E^T X, X on the triangle's rows, is added
(:meth:`MidedgeKinematics.hessian`).

Speed (issue 13): a few dozen batched numpy calls per block of elements, each on
stacked small matrices (``np.matmul``; einsum is 5x slower on them) or whole arrays.
The buffers of a block are kept across calls (:class:`MidedgeState`): allocating them
afresh page-faults on every call, about as costly as the arithmetic at 400 elements.
"""

from __future__ import annotations

import numpy as np

from .membrane import CSTKinematics

NDOF = 18

# -- local layout constants ------------------------------------------------------------

#: _ROLE_SLOT[i, rho]: local slot of vertex rho in (a, b, g) of director i's triangle
_ROLE_SLOT = np.array([[1, 2, 3], [2, 0, 4], [0, 1, 5]])
#: the nine (director i, slot) pairs of the skew blocks of Ju, in (i, rho) order
_JU_BLOCKS = [(i, int(_ROLE_SLOT[i, rho])) for i in range(3) for rho in range(3)]


def _difference_matrix() -> np.ndarray:
    """(11, 6) map from the slot positions to the element's difference vectors.

    ``y = _DIFF @ x`` (x (k, 6, 3)) gives y[:, 0:2] = (e1, e2) = (v1 - v0, v2 - v0) and
    y[:, 2 + 3 i + rho] = v_{i, rho}, the edge of director i's triangle opposite its
    vertex rho: v_a = g - b, v_b = a - g, v_g = b - a.
    """
    D = np.zeros((11, 6))
    D[0, 0], D[0, 1] = -1.0, 1.0
    D[1, 0], D[1, 2] = -1.0, 1.0
    for i in range(3):
        a, b, g = _ROLE_SLOT[i]
        for rho, (plus, minus) in enumerate(((g, b), (a, g), (b, a))):
            D[2 + 3 * i + rho, plus] += 1.0
            D[2 + 3 * i + rho, minus] -= 1.0
    return D


_DIFF = _difference_matrix()

#: [v]_x = (v @ _EPS9).reshape(3, 3): _EPS9[l, 3 c + c'] = epsilon_{c l c'}
_EPS9 = np.zeros((3, 9))
for _c, _l, _d in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS9[_l, 3 * _c + _d], _EPS9[_l, 3 * _d + _c] = 1.0, -1.0

#: (3 t, 2 j): de_j/dx on triangle slot t in units of I (e_j = v_{j+1} - v0)
_JE_T = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])

# Sign of the (rho, rho') vertex block of d^2 (p . (x_b - x_a) x (x_g - x_a)) in units of
# [p]_x, vertices rho in (a, b, g) = (0, 1, 2).
_CROSS_HESS_SIGN = {(0, 1): -1.0, (0, 2): 1.0, (1, 0): 1.0, (1, 2): -1.0, (2, 0): -1.0,
                    (2, 1): 1.0}


def _linear_block_map() -> np.ndarray:
    """(18, 162) map from (p (3 directors x 3), Pw (3 x 3)) to their part of X (9, 18).

    The Hessian terms p_i . d^2 u_i (skew blocks +-[p_i]_x on director i's vertex pairs)
    and sum_v w_v d^2 eps_v = Pw (x) I_3 (on the triangle's slot pairs, Pw = sum_v w_v P_v
    of :class:`~solver.terms.membrane.CSTKinematics`) are linear in these 18 numbers with
    a fixed pattern. Both are symmetric, vanish between director slots, and are added as
    X on rows 0-8 plus X^T on columns 0-8: blocks between two triangle slots enter X at
    half weight, blocks (triangle slot, director slot) at full weight.
    """
    L = np.zeros((18, 3, 3, 6, 3))  # [input, row slot t < 3, c, column slot, c']
    for i in range(3):
        for comp in range(3):
            skew = _EPS9[comp].reshape(3, 3)  # [e_comp]_x
            for (ra, rb), sign in _CROSS_HESS_SIGN.items():
                sa, sb = _ROLE_SLOT[i, ra], _ROLE_SLOT[i, rb]
                if sa < 3:  # rows of X; (director slot, triangle slot) comes from X^T
                    L[3 * i + comp, sa, :, sb, :] += sign * (0.5 if sb < 3 else 1.0) * skew
    for st in range(9):
        L[9 + st, st // 3, :, st % 3, :] += 0.5 * np.eye(3)
    return L.reshape(18, 9 * NDOF)


_LX = _linear_block_map()

# Z[ab, i, j]: II_ab = sum_ij Z (m_i . e_j); ab in (ss, tt, st), i the edge, j in (e1, e2).
_Z = np.zeros((3, 3, 2))
_Z[0, 1, 0], _Z[0, 0, 0] = 2.0, -2.0
_Z[1, 2, 1], _Z[1, 0, 1] = 2.0, -2.0
_Z[2, 1, 1], _Z[2, 0, 1], _Z[2, 2, 0], _Z[2, 0, 0] = 1.0, -1.0, 1.0, -1.0


def _cross(a, b, out):
    """a x b over the last axis (length 3) into ``out``, as whole-array products.

    For many short vectors this is several times faster than a stacked matmul with
    [a]_x, which calls BLAS once per 3 x 3 product."""
    np.multiply(a[..., 1], b[..., 2], out=out[..., 0])
    out[..., 0] -= a[..., 2] * b[..., 1]
    np.multiply(a[..., 2], b[..., 0], out=out[..., 1])
    out[..., 1] -= a[..., 0] * b[..., 2]
    np.multiply(a[..., 0], b[..., 1], out=out[..., 2])
    out[..., 2] -= a[..., 1] * b[..., 0]
    return out


class MidedgeState:
    """Buffers and intermediate results of :meth:`MidedgeKinematics.measures` for a block
    of k elements, reused by :meth:`MidedgeKinematics.hessian`.

    The buffers can be reused for the next block of the same length (pass the state back
    to :meth:`MidedgeKinematics.measures`): fresh large temporaries on every call cost
    page faults (glibc returns freed memory to the system), and the fixed zero pattern of
    ``Z`` and the constant rows of ``R`` are then written once.

    Attributes (i the director, rho its vertex, c a coordinate)
    ----------
    rows : slice of the elements.
    s : (k, 6) measures.
    e : (k, 2, 3) e1 = v1 - v0, e2 = v2 - v0 (a view of ``y``).
    n, m : (k, 3 i, 3) unit normals of the director triangles and directors sigma n.
    r : (k, 3 i) |u_i|.
    F : (k, 3, 2) deformation gradient of the triangle.
    Z : (k, 24, 18) rows 0-5 ds/dx (``J``), rows 6-14 du_i/dx (``Ju``, row 6 + 3 i + c),
        rows 15-23 the Hessian's block X (``X``; see :meth:`MidedgeKinematics.hessian`).
    R : (k, 24, 18) rows 0-14 the partners of Z's rows in the Hessian product, rows
        15-23 the constant selector of the triangle's nine DOFs.
    Q : (k, 3 i, 3, 3) dm_i/du_i = sigma_i (I - n n^T) / r_i.
    Jm : (k, 3 i, 3, 18) dm_i/dx = Q_i Ju_i.
    """

    # the derivatives' buffers, made on first use (an order-0 state does without them)
    Z: np.ndarray
    R: np.ndarray
    Q: np.ndarray
    Jm: np.ndarray

    def __init__(self, k: int):
        self.k = k
        self.rows = slice(None)
        self.y = np.empty((k, 11, 3))  # e1, e2, then v_{i, rho} (see _DIFF)
        self.e = self.y[:, :2]
        self.skew = np.empty((k, 9, 9))  # [v_{i, rho}]_x, row 3 i + rho, (c, c') flattened
        self.u = np.empty((k, 3, 3))
        self.r = np.empty((k, 3))
        self.n = np.empty((k, 3, 3))
        self.m = np.empty((k, 3, 3))
        self.dots = np.empty((k, 3, 2))
        self.s = np.empty((k, 6))
        self.F = np.empty((k, 3, 2))
        self.C = np.empty((k, 2, 2))

    def _derivative_buffers(self) -> None:
        if hasattr(self, "Z"):
            return
        k = self.k
        self.Z = np.zeros((k, 24, NDOF))
        self.R = np.zeros((k, 24, NDOF))
        self.R[:, 15:, :9] = np.eye(9)
        self.Q = np.empty((k, 3, 3, 3))
        self.Jm = np.empty((k, 3, 3, NDOF))
        self.B = np.empty((k, 9, 3))
        self.t = np.empty((k, 9, 3))
        self.hs = np.empty((k, 3, 3, 3))
        self.c = np.empty((k, 1, 6))
        self.q = np.empty((k, 3, 3))
        self.p = np.empty((k, 3, 3))
        self.sr = np.empty((k, 3))
        self.N = np.empty((k, 3, 3, 3))
        self.gamma = np.empty((k, 3, 3))
        self.lin = np.empty((k, 18))
        self.xlin = np.empty((k, 9 * NDOF))

    @property
    def J(self) -> np.ndarray:
        """ds/dx (k, 6, 18)."""
        return self.Z[:, :6]

    @property
    def Ju(self) -> np.ndarray:
        """du/dx (k, 9, 18), row 3 i + c: component c of director i's u."""
        return self.Z[:, 6:15]


#: rows per product with the constant (18, 162) map: small enough that OpenBLAS keeps
#: them on one thread (M N K below its threshold of 2^18); a multithreaded gemm of a few
#: thousand rows costs 5x more on a busy 2-core machine
_LIN_ROWS = 64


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
        # the layouts of W the batched products below need, made once
        self._W6 = self.W.reshape(m, 3, 6)  # K = W6 (m . e), (v, (i, j))
        self._W9 = self.W.reshape(m, 9, 2)  # t_vi = sum_j W_vij e_j, ((v, i), j)
        # (v, slot t, i): the de_j part of dK_v on triangle slot t, sum_i _WJ[v, t, i] m_i
        self._WJ = np.matmul(_JE_T, self.W.transpose(0, 1, 3, 2))

    @property
    def area(self) -> np.ndarray:
        """Rest areas (m,)."""
        return self.cst.area

    @property
    def n_elements(self) -> int:
        return int(self.W.shape[0])

    # -- measures and Jacobian ------------------------------------------------------------
    def measures(self, x, order=1, rows=None, state: MidedgeState | None = None):
        """Measures and their Jacobian at element coordinates ``x``.

        Parameters
        ----------
        x : ndarray, shape (k, 6, 3)
            Positions of the six slots of the elements ``rows``.
        order : int
            0: s only; 1 or more: also J and the state for :meth:`hessian_contract`.
        rows : slice, optional
            The elements ``x`` belongs to; all of them by default.
        state : MidedgeState, optional
            Buffers of k elements to reuse (their previous contents are overwritten);
            new ones by default.

        Returns
        -------
        s : (k, 6) measures (eps, K); a view of the state's buffer.
        J : (k, 6, 18) ds/dx, or None at order 0.
        state : MidedgeState, or None at order 0.
        """
        x = np.asarray(x, dtype=float)
        st = MidedgeState(x.shape[0]) if state is None else state
        if st.k != x.shape[0]:
            raise ValueError(f"state holds {st.k} elements, x {x.shape[0]}")
        st.rows = slice(None) if rows is None else rows
        self._geometry(x, st)
        if order == 0:
            return st.s, None, None
        self._jacobian(st)
        return st.s, st.J, st

    def _geometry(self, x, st: MidedgeState) -> None:
        """Measures st.s and the order-0 state (no derivatives)."""
        k, rows = st.k, st.rows
        y = np.matmul(_DIFF, x, out=st.y)  # (k, 11, 3): e1, e2, then v_{i, rho}
        v = y[:, 2:].reshape(k, 3, 3, 3)  # [elem, i, rho, c]
        u = _cross(v[:, :, 1], v[:, :, 2], st.u)  # u_i = (b - a) x (g - a) = v_b x v_g
        r = np.sqrt(np.einsum("kic,kic->ki", u, u), out=st.r)
        np.maximum(r, 1e-300, out=r)
        n = np.divide(u, r[:, :, None], out=st.n)
        m = np.multiply(self.edge_sign[rows, :, None], n, out=st.m)
        np.matmul(m, st.e.transpose(0, 2, 1), out=st.dots)  # (k, 3 i, 2 j): m_i . e_j
        np.matmul(self._W6[rows], st.dots.reshape(k, 6, 1), out=st.s[:, 3:, None])
        F = np.matmul(st.e.transpose(0, 2, 1), self.cst.b[rows, 1:], out=st.F)
        self.cst.green_strain(F, out=st.s[:, :3], C=st.C)

    def _jacobian(self, st: MidedgeState) -> None:
        """Fill J and Ju (st.Z), st.Q and st.Jm; Z's other entries keep their zeros."""
        k, rows = st.k, st.rows
        st._derivative_buffers()
        Z5 = st.Z.reshape(k, 8, 3, 6, 3)  # [elem, row group, row in group, slot, c]
        # skew block [v_{i, rho}]_x of director i on slot(i, rho): Z5[elem, 2 + i, c, slot, c']
        # (nine slice copies: 20 % faster than one fancy-indexed assignment)
        skew = np.matmul(st.y[:, 2:], _EPS9, out=st.skew).reshape(k, 9, 3, 3)
        for j, (i, slot) in enumerate(_JU_BLOCKS):
            Z5[:, 2 + i, :, slot, :] = skew[:, j]
        n, Q = st.n, st.Q
        np.multiply(n[:, :, :, None], n[:, :, None, :], out=Q)
        np.subtract(np.eye(3), Q, out=Q)
        np.divide(self.edge_sign[rows], st.r, out=st.sr)
        Q *= st.sr[:, :, None, None]  # sigma_i (I - n n^T) / r_i
        Jm = np.matmul(Q, st.Ju.reshape(k, 3, 3, NDOF), out=st.Jm)  # (k, 3 i, 3, 18)
        # CST rows: dE_v/dx_a = sum_alpha Bc[v, a, alpha] F_alpha, on slots 0-2
        B = self.cst.strain_jacobian(st.F, rows, out=st.B)  # (k, 9 (v, a), 3)
        Z5[:, 0, :, :3] = B.reshape(k, 3, 3, 3)
        # dK_v = sum_i t_vi^T dm_i + sum_j h_vj^T de_j with t_vi = sum_j W_vij e_j and
        # h_vj = sum_i W_vij m_i; de_j is -I on v0 and +I on v_{j+1} (_JE_T)
        t = np.matmul(self._W9[rows], st.e, out=st.t)  # (k, 9 (v, i), 3)
        J = st.J
        np.matmul(t.reshape(k, 3, 9), Jm.reshape(k, 9, NDOF), out=J[:, 3:])
        # sum_j h_vj^T de_j on triangle slot t = sum_i (sum_j JE[t, j] W_vij) m_i
        Z5[:, 1, :, :3] += np.matmul(self._WJ[rows], st.m[:, None], out=st.hs)

    # -- Hessian ----------------------------------------------------------------------------
    def hessian(self, state: MidedgeState, w, D=None, out=None) -> np.ndarray:
        """``J^T D J + sum_v w_v d^2 s_v / dx^2`` (k, 18, 18), written into ``out``.

        Parameters
        ----------
        state : MidedgeState
            From :meth:`measures` (order >= 1) at the same configuration and rows.
        w : ndarray, shape (k, 6)
            Weights of (eps, K).
        D : ndarray, shape (k, 6, 6), optional
            Symmetric; without it only the contracted second derivatives.
        out : ndarray, shape (k, 18, 18), optional
            Overwritten; a new array by default.

        The result is one product Z^T R over the row pairs (J, D J), (Ju, N Ju) and
        (X, E), plus X added to the triangle's rows (E^T X): N_i is the normalization's
        second derivative, X (9, 18) the triangle rows of the cross terms, of p . d^2 u
        and of the CST term, E (9, 18) the selector of the triangle's DOFs. Folding X^T E
        into the product costs less than adding a transposed view.
        """
        st, k = state, state.k
        H = np.empty((k, NDOF, NDOF)) if out is None else out
        n, Q, Ju = st.n, st.Q, st.Ju
        # K = sum_ij W_vij (m_i . e_j): c_ij = sum_v w_v W_vij, q_i = sum_j c_ij e_j
        c = np.matmul(w[:, None, 3:], self._W6[st.rows], out=st.c).reshape(k, 3, 2)
        q = np.matmul(c, st.e, out=st.q)  # (k, 3 i, 3)
        qn = np.einsum("kic,kic->ki", q, n)
        # p_i = Q_i q_i = sigma_i (q_i - (q_i . n_i) n_i) / r_i
        p = np.multiply(qn[:, :, None], n, out=st.p)
        np.subtract(q, p, out=p)
        p *= st.sr[:, :, None]
        # N_i = -[(p n^T + n p^T) + (q . n) Q] / r: the normalization's second derivative
        N = np.multiply(p[..., :, None], n[..., None, :], out=st.N)
        N += N.transpose(0, 1, 3, 2)
        N += qn[:, :, None, None] * Q
        N *= (-1.0 / st.r)[:, :, None, None]
        R5 = st.R.reshape(k, 8, 3, NDOF)
        if D is not None:
            np.matmul(D, st.J, out=st.R[:, :6])
        np.matmul(N, Ju.reshape(k, 3, 3, NDOF), out=R5[:, 2:5])
        # X (9, 18): the rows of triangle slot t of the cross terms
        # sum_ij c_ij (dm_i^T de_j + de_j^T dm_i), X_t = sum_i gamma_it dm_i with
        # gamma_i = (-(c_i0 + c_i1), c_i0, c_i1), of p . d^2 u and of the CST term; the
        # latter two are linear in (p, Pw) with a fixed pattern (_LX, at half weight
        # where X and X^T overlap)
        gamma = st.gamma  # (k, 3 t, 3 i)
        np.add(c[:, :, 0], c[:, :, 1], out=gamma[:, 0])
        np.negative(gamma[:, 0], out=gamma[:, 0])
        gamma[:, 1:] = c.transpose(0, 2, 1)
        X = st.Z[:, 15:]
        np.matmul(gamma, st.Jm.reshape(k, 3, 3 * NDOF), out=st.Z.reshape(k, 8, 3 * NDOF)[:, 5:])
        lin = st.lin
        lin[:, :9] = p.reshape(k, 9)
        np.matmul(w[:, None, :3], self.cst.P9[st.rows], out=lin[:, None, 9:])
        for a in range(0, k, _LIN_ROWS):
            np.matmul(lin[a:a + _LIN_ROWS], _LX, out=st.xlin[a:a + _LIN_ROWS])
        X += st.xlin.reshape(k, 9, NDOF)
        # H = sum over row pairs of Z^T R: J^T D J + Ju^T N Ju + X^T E, then + E^T X
        first = 0 if D is not None else 6
        np.matmul(st.Z[:, first:].transpose(0, 2, 1), st.R[:, first:], out=H)
        H[:, :9] += X
        return H

    def hessian_contract(self, state, w, out=None):
        """sum_v w_v d^2 s_v / dx^2 for weights ``w`` (k, 6).

        Parameters
        ----------
        state : MidedgeState
            From :meth:`measures` at the same configuration and rows.
        w : ndarray, shape (k, 6)
            Weights of (eps, K).
        out : ndarray, shape (k, 18, 18), optional
            Added to in place and returned; a new array by default.
        """
        H = self.hessian(state, w)
        if out is None:
            return H
        out += H
        return out
