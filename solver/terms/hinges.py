"""Discrete-shells bending across interior edges (hinges).

Energy (Grinspun, Hirani, Desbrun & Schroeder, "Discrete Shells", SCA 2003)::

    E = sum_e 1/2 k_e (theta_e - rest_angle_e)^2

with ``theta_e`` the signed dihedral (bending) angle of hinge ``e``, zero when its two
triangles are coplanar.

Hinge layout. Each element is a quad of vertices ``(i, j, a, b)``: the hinge edge is
``(i, j)``; triangle 1 is ``(i, j, a)`` and triangle 2 is ``(j, i, b)``, i.e. both
triangles list the shared edge in the order they would in a consistently oriented
(counter-clockwise) mesh. With ``e = x_j - x_i``, ``u = x_a - x_i``, ``w = x_b - x_i``
the (unnormalized) face normals are ``n1 = e x u`` and ``n2 = w x e``; on a flat CCW
sheet in the xy plane both point to +z.

Angle. ``theta = atan2(S, C)`` with::

    S = (n2 x n1) . e/|e| = |e| det[e, u, w]      ( = |n1||n2| sin theta )
    C = n1 . n2 = (e.u)(e.w) - |e|^2 (u.w)       ( = |n1||n2| cos theta )

so ``theta`` is robust over the whole range (-pi, pi) (no arccos, no normalization);
it jumps by 2 pi only when the two triangles fold completely onto each other.

Sign convention. ``theta > 0`` when the hinge folds *toward the face normals*: the
wing vertex ``b`` (or ``a``) moves to the side that ``n1`` (or ``n2``) points to, so the
normal side becomes concave (a valley seen from the normal side). Example: flat sheet in
the xy plane, CCW faces (normals +z), lifting both wings in +z gives ``theta > 0``.

Derivatives. Exact gradient and exact Hessian, by our own derivation: ``S`` and ``C``
are polynomials in ``(e, u, w)`` (``det`` cubic, ``C`` quartic) apart from the factor
``|e|``, so their first and second derivatives have simple closed forms
(``d det/de = u x w``, ``d^2 det/de du = -[w]_x``, ...), chained through ``atan2``::

    grad theta = (C grad S - S grad C) / R2,                       R2 = S^2 + C^2
    Hess theta = (C Hess S - S Hess C) / R2
                 + 2 S C (grad C grad C^T - grad S grad S^T) / R2^2
                 + (S^2 - C^2) (grad S grad C^T + grad C grad S^T) / R2^2

then mapped to the 12 vertex DOFs by the linear map ``(x_i, x_j, x_a, x_b) -> (e, u, w)``.
The gradient reduces to the classical closed form used by Tamstorf & Grinspun,
"Discrete bending forces and their Jacobians", Graphical Models 75(6), 2013:
``d theta/d x_a = n1_hat / h_a`` and ``d theta/d x_b = n2_hat / h_b`` in this sign
convention (``h_a``, ``h_b`` the heights of the wing vertices over the edge); the tests
check this and the Hessian against finite differences. The energy Hessian is
``k (grad theta grad theta^T + (theta - rest) Hess theta)``; it is exact and may be
indefinite. Derivatives are undefined for a degenerate (zero-area) triangle.
"""

from __future__ import annotations

import numpy as np

from .base import Evaluation, Term, as_index, per_element


def _cross(a, b):
    """Row-wise cross product of (m, 3) arrays (faster than np.cross for small rows)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _dot(a, b):
    return np.einsum("mi,mi->m", a, b)


def _add_skew(H, r0, c0, v, sign):
    """H[:, r0:r0+3, c0:c0+3] += sign * [v]_x (the cross-product matrix of v)."""
    H[:, r0 + 0, c0 + 1] -= sign * v[:, 2]
    H[:, r0 + 0, c0 + 2] += sign * v[:, 1]
    H[:, r0 + 1, c0 + 0] += sign * v[:, 2]
    H[:, r0 + 1, c0 + 2] -= sign * v[:, 0]
    H[:, r0 + 2, c0 + 0] -= sign * v[:, 1]
    H[:, r0 + 2, c0 + 1] += sign * v[:, 0]


def _add_identity(H, r0, c0, s):
    for c in range(3):
        H[:, r0 + c, c0 + c] += s


def dihedral_angle(x: np.ndarray) -> np.ndarray:
    """Signed dihedral angles (m,) of hinges with corner positions ``x`` (m, 4, 3)."""
    e = x[:, 1] - x[:, 0]
    u = x[:, 2] - x[:, 0]
    w = x[:, 3] - x[:, 0]
    L = np.sqrt(_dot(e, e))
    S = L * _dot(_cross(e, u), w)
    C = _dot(e, u) * _dot(e, w) - _dot(e, e) * _dot(u, w)
    return np.arctan2(S, C)


def dihedral_derivatives(x: np.ndarray, order: int = 2, hess_weight=None, outer_weight=None):
    """Angle, and its gradient / Hessian in the reduced variables (e, u, w).

    Returns ``theta`` (m,), ``g`` (m, 9) or None, ``H`` (m, 9, 9) or None, with the
    reduced variable order (e.x, e.y, e.z, u.x, ..., w.z). With per-element weights
    ``hess_weight`` (a) and ``outer_weight`` (b), ``H = a Hess theta + b g g^T``
    (default a = 1, b = 0), which is how the energy Hessian is formed in one pass.
    """
    e = x[:, 1] - x[:, 0]
    u = x[:, 2] - x[:, 0]
    w = x[:, 3] - x[:, 0]
    m = e.shape[0]
    exu = _cross(e, u)
    D = _dot(exu, w)  # det[e, u, w]
    E2 = _dot(e, e)
    L = np.sqrt(E2)
    p = _dot(e, u)
    q = _dot(e, w)
    r = _dot(u, w)
    S = L * D
    C = p * q - E2 * r
    theta = np.arctan2(S, C)
    if order == 0:
        return theta, None, None
    R2 = S * S + C * C
    safeL = np.where(L > 0, L, 1.0)
    ehat = e / safeL[:, None]
    # gradients in (e, u, w):  grad S = D grad L + L grad D,
    # grad C = q grad p + p grad q - r grad E - E grad r  (p = e.u, q = e.w, E = e.e, r = u.w)
    gD = np.empty((m, 9))
    gD[:, 0:3] = _cross(u, w)
    gD[:, 3:6] = _cross(w, e)
    gD[:, 6:9] = exu
    gS = L[:, None] * gD
    gS[:, 0:3] += D[:, None] * ehat
    gC = np.empty((m, 9))
    gC[:, 0:3] = q[:, None] * u + p[:, None] * w - (2.0 * r)[:, None] * e
    gC[:, 3:6] = q[:, None] * e - E2[:, None] * w
    gC[:, 6:9] = p[:, None] * e - E2[:, None] * u
    inv = 1.0 / R2
    ts = C * inv  # d theta / dS
    tc = -S * inv  # d theta / dC
    g = ts[:, None] * gS + tc[:, None] * gC
    if order == 1:
        return theta, g, None

    a = np.ones(m) if hess_weight is None else np.broadcast_to(hess_weight, (m,))
    b = np.zeros(m) if outer_weight is None else np.broadcast_to(outer_weight, (m,))
    # Hess theta = ts HS + tc HC + tSS gS gS^T + tCC gC gC^T + tSC (gS gC^T + gC gS^T),
    #   tSS = -2SC/R2^2 = -tCC,  tSC = (S^2 - C^2)/R2^2,
    #   HS = D HL + gL gD^T + gD gL^T + L HD,  HL = (I - ehat ehat^T)/|e| on the ee block,
    #   HC = gp gq^T + gq gp^T - gr gE^T - gE gr^T + q Hp + p Hq - r HE - E Hr.
    # All outer products are collected as A B^T + B A^T (one batched matmul); the rest
    # are identity and cross-product-matrix blocks, added below.
    inv2 = inv * inv
    a_sc = 2.0 * S * C * inv2
    a_x = (S * S - C * C) * inv2
    cD = ts * D / safeL  # coefficient of (I - ehat ehat^T) on the ee block
    K = 6
    A = np.zeros((m, 9, K))
    Bm = np.zeros((m, 9, K))
    A[:, 0:3, 0] = ehat  # gL
    A[:, 0:3, 1] = u  # gp = (u, e, 0)
    A[:, 3:6, 1] = e
    A[:, 3:6, 2] = w  # gr = (0, w, u)
    A[:, 6:9, 2] = u
    A[:, :, 3] = gC
    A[:, :, 4] = gS
    A[:, :, 5] = g
    Bm[:, :, 0] = (a * ts)[:, None] * gD
    Bm[:, 0:3, 0] -= (0.5 * a * cD)[:, None] * ehat
    atc = (a * tc)[:, None]
    Bm[:, 0:3, 1] = atc * w  # tc gq, gq = (w, 0, e)
    Bm[:, 6:9, 1] = atc * e
    Bm[:, 0:3, 2] = -2.0 * atc * e  # -tc gE, gE = (2e, 0, 0)
    Bm[:, :, 3] = (0.5 * a * a_sc)[:, None] * gC
    Bm[:, :, 4] = (a * a_x)[:, None] * gC - (0.5 * a * a_sc)[:, None] * gS
    Bm[:, :, 5] = (0.5 * b)[:, None] * g
    H = np.matmul(A, Bm.transpose(0, 2, 1))
    H += H.transpose(0, 2, 1)
    # ts L HD:  eu = -[w]x, ue = [w]x, ew = [u]x, we = -[u]x, uw = -[e]x, wu = [e]x
    tL = (a * ts * L)[:, None]
    tw, tu, te = tL * w, tL * u, tL * e
    _add_skew(H, 0, 3, tw, -1.0)
    _add_skew(H, 3, 0, tw, 1.0)
    _add_skew(H, 0, 6, tu, 1.0)
    _add_skew(H, 6, 0, tu, -1.0)
    _add_skew(H, 3, 6, te, -1.0)
    _add_skew(H, 6, 3, te, 1.0)
    # identity blocks: ts D/|e| I (ee) and tc (q Hp + p Hq - r HE - E Hr) with
    # Hp: eu = ue = I, Hq: ew = we = I, HE: ee = 2I, Hr: uw = wu = I
    at = a * tc
    cq, cp, cE = at * q, at * p, -at * E2
    _add_identity(H, 0, 0, a * cD - 2.0 * at * r)
    _add_identity(H, 0, 3, cq)
    _add_identity(H, 3, 0, cq)
    _add_identity(H, 0, 6, cp)
    _add_identity(H, 6, 0, cp)
    _add_identity(H, 3, 6, cE)
    _add_identity(H, 6, 3, cE)
    return theta, g, H


def _expand_gradient(g9: np.ndarray) -> np.ndarray:
    """(m, 9) in (e, u, w) -> (m, 4, 3) per vertex (i, j, a, b)."""
    g = np.empty((g9.shape[0], 4, 3))
    g[:, 1:] = g9.reshape(-1, 3, 3)
    g[:, 0] = -g[:, 1:].sum(axis=1)
    return g


def _expand_hessian(H9: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(m, 9, 9) in (e, u, w) -> (m, 12, 12) in (x_i, x_j, x_a, x_b): J^T H9 J."""
    m = H9.shape[0]
    H = np.empty((m, 12, 12)) if out is None else out
    H[:, 3:, 3:] = H9
    R = H9.reshape(m, 3, 3, 9).sum(axis=1)  # sum of block rows: (m, 3, 9)
    H[:, 0:3, 3:] = -R
    H[:, 3:, 0:3] = -R.transpose(0, 2, 1)
    H[:, 0:3, 0:3] = R.reshape(m, 3, 3, 3).sum(axis=2)
    return H


# Elements per block in the Hessian evaluation: the temporaries (about ten (c, 9, 9)
# arrays) then stay in cache and are recycled by the allocator instead of being
# page-faulted in afresh.
_CHUNK = 2048


class Hinges(Term):
    """Bending hinges with the discrete-shells energy ``1/2 k (theta - rest_angle)^2``.

    Parameters
    ----------
    quads : array of int, shape (m, 4)
        Vertices ``(i, j, a, b)`` of each hinge: edge ``(i, j)`` is shared by triangle
        ``(i, j, a)`` and triangle ``(j, i, b)`` (see the module docstring for the angle
        and its sign: positive when folding toward the triangles' normals).
    k : float or array, shape (m,)
        Stiffness weights (energy per radian^2); see :meth:`from_mesh` for the
        discrete-shells weight ``3 D |e|^2 / (A1 + A2)``.
    rest_angle : float or array, shape (m,)
        Rest dihedral angles (radians), default 0 (flat).
    """

    name = "hinges"

    def __init__(self, quads, k, rest_angle=0.0, *, name: str | None = None):
        self.elements = as_index(quads, "quads", 4)
        m = self.elements.shape[0]
        self.k = per_element(k, m, "k")
        self.rest_angle = per_element(rest_angle, m, "rest_angle")
        if name:
            self.name = name

    @classmethod
    def from_mesh(cls, rest_vertices, faces, bending_stiffness, rest_angle=0.0, *,
                  name: str | None = None) -> "Hinges":
        """Hinges on every interior edge of a consistently oriented triangle mesh.

        Parameters
        ----------
        rest_vertices : array, shape (n, 2) or (n, 3)
            Rest positions (2D rest sheets are taken in the z = 0 plane).
        faces : array of int, shape (f, 3)
            Triangles, counter-clockwise (consistently oriented).
        bending_stiffness : float or array, shape (h,)
            Bending rigidity ``D`` (per hinge if an array, in the order of the returned
            ``elements``: interior edges sorted by ``(min vertex, max vertex)``). The
            weight is ``k_e = D * 3 |e|^2 / (A1 + A2)`` with the rest edge length and
            rest triangle areas (Grinspun et al. 2003: ``|e| / h_e`` with ``h_e`` a sixth
            of the summed triangle heights). Calibration caveat: this weight does not
            reproduce the plate energy ``D/2 kappa^2`` per area of a cylindrical bend.
            Measured, the discrete energy of an exactly sampled cylinder is about 3x
            the plate energy: on a square grid split by one diagonal 2.81 (16 x 16
            squares), 2.95 (64 x 64), limit 3 (only the edges across the bend carry an
            angle, ``kappa h``); on equilateral triangles 2.95-2.97 (60 x 60, any bend
            direction; the edges along the bend also carry an O(h) angle from the
            chord sagitta). Divide ``D`` by about 3 to model a physical plate.
        rest_angle : float, array shape (h,), or "rest"
            Rest dihedral angles; ``"rest"`` measures them on ``rest_vertices``.

        Raises
        ------
        ValueError
            For an edge shared by more than two faces, two faces that list a shared edge
            in the same direction (inconsistent orientation), or a degenerate hinge.
        """
        V = np.asarray(rest_vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] not in (2, 3):
            raise ValueError("rest_vertices must have shape (n, 2) or (n, 3)")
        if V.shape[1] == 2:
            V = np.c_[V, np.zeros(len(V))]
        F = as_index(faces, "faces", 3)
        n = V.shape[0]
        if F.size and (F.min() < 0 or F.max() >= n):
            raise ValueError("faces refer to vertices outside rest_vertices")
        quads, f1, f2 = interior_edges(F, n)
        if quads.shape[0] == 0:
            k = np.zeros(0)
        else:
            X = V[quads]
            L2 = np.sum((X[:, 1] - X[:, 0]) ** 2, axis=1)
            fv = V[F]
            area = 0.5 * np.linalg.norm(np.cross(fv[:, 1] - fv[:, 0], fv[:, 2] - fv[:, 0]),
                                        axis=1)
            Asum = area[f1] + area[f2]
            if np.any(Asum <= 0):
                raise ValueError("degenerate rest triangles at an interior edge")
            D = per_element(bending_stiffness, quads.shape[0], "bending_stiffness")
            k = D * 3.0 * L2 / Asum
        if isinstance(rest_angle, str):
            if rest_angle != "rest":
                raise ValueError("rest_angle must be a number, an array, or 'rest'")
            rest_angle = dihedral_angle(V[quads]) if quads.shape[0] else 0.0
        return cls(quads, k, rest_angle, name=name)

    def angles(self, X) -> np.ndarray:
        """Dihedral angles (m,) at configuration ``X`` (n, 3)."""
        return dihedral_angle(np.asarray(X, dtype=float)[self.elements])

    def evaluate(self, X, order=2):
        x = X[self.elements]
        if order < 2:
            theta, g9, _ = dihedral_derivatives(x, order)
            d = theta - self.rest_angle
            kd = self.k * d
            e = 0.5 * kd * d
            if order == 0:
                return Evaluation(e)
            return Evaluation(e, _expand_gradient(kd[:, None] * g9))
        theta = dihedral_angle(x)
        d = theta - self.rest_angle
        kd = self.k * d
        e = 0.5 * kd * d
        m = x.shape[0]
        g = np.empty((m, 4, 3))
        H = np.empty((m, 12, 12))
        for s in range(0, m, _CHUNK):  # blocks of elements, each one vectorized
            sl = slice(s, s + _CHUNK)
            # k (theta - rest) Hess theta + k g g^T, formed in one pass
            _, g9, H9 = dihedral_derivatives(x[sl], 2, hess_weight=kd[sl],
                                             outer_weight=self.k[sl])
            g[sl] = _expand_gradient(kd[sl, None] * g9)
            _expand_hessian(H9, out=H[sl])
        return Evaluation(e, g, H)


def interior_edges(faces: np.ndarray, n_vertices: int | None = None):
    """Hinge quads of a consistently oriented triangle mesh, vectorized.

    Returns ``(quads (h, 4), face1 (h,), face2 (h,))``: for each interior edge, the quad
    ``(i, j, a, b)`` with face1 = ``(i, j, a)`` (in its own cyclic order) and face2
    containing ``(j, i, b)``. Edges are sorted by ``(min, max)`` vertex.
    """
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    nf = F.shape[0]
    if nf == 0:
        return np.zeros((0, 4), dtype=np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    n = int(n_vertices) if n_vertices is not None else int(F.max()) + 1
    # half-edges (start, end, opposite vertex, face)
    hs = F.reshape(-1)
    he = F[:, [1, 2, 0]].reshape(-1)
    ho = F[:, [2, 0, 1]].reshape(-1)
    hf = np.repeat(np.arange(nf, dtype=np.int64), 3)
    lo = np.minimum(hs, he)
    hi = np.maximum(hs, he)
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    if np.any(same[1:] & same[:-1]):
        raise ValueError("non-manifold mesh: an edge is shared by more than two faces")
    first = order[:-1][same]
    second = order[1:][same]
    if np.any(hs[first] == hs[second]):
        raise ValueError("inconsistently oriented faces: a shared edge has the same "
                         "direction in both faces")
    quads = np.stack([hs[first], he[first], ho[first], ho[second]], axis=1)
    return quads, hf[first], hf[second]
