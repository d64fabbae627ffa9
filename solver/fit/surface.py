"""Distances from target points to a triangle mesh, and the best rigid alignment.

Index layouts: target points ``Y`` (k, 3); mesh vertices ``X`` (n, 3) and faces ``F``
(m, 3). A closest point is reported by its face and its barycentric coordinates (k, 3) in
that face, so that it moves with the mesh: ``q = sum_a b_a X[F[face, a]]``.

The alignment moves the *target* onto the mesh: ``y -> R y + t``. It minimizes the mean
squared distance: point-to-point ICP with Kabsch's rotation from a few starts (the previous
alignment, the identity, the principal axes matched four ways), then Gauss-Newton on the
six rigid parameters with the exact distance directions (point-to-plane where a target
point projects inside a face), which converges to the stationary point itself, so that the
objective's derivative with respect to the mesh is the partial one at fixed alignment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Alignment", "Closest", "MeshQuery", "align", "closest_points", "kabsch"]

#: candidate faces per point found by the k-d tree of face centroids
_CANDIDATES = 12
#: points x faces per block of the brute-force fallback
_BLOCK = 2_000_000


@dataclass
class Closest:
    """Closest points on a mesh.

    Attributes
    ----------
    points : (k, 3) closest points.
    face : (k,) face index of each.
    bary : (k, 3) barycentric coordinates in that face.
    dist : (k,) distances.
    """

    points: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    dist: np.ndarray


def _closest_on_triangles(P, A, B, C):
    """Closest points on triangles (A, B, C) to P, all (k, 3); returns (q, bary).

    Ericson, *Real-Time Collision Detection* (2005), 5.1.5, vectorized: the Voronoi region
    of the closest feature is found with masks, the first that holds in Ericson's order.
    """
    ab, ac, ap = B - A, C - A, P - A
    bp, cp = P - B, P - C
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        den = va + vb + vc
        v_in, w_in = vb / den, vc / den
    conds = [(d1 <= 0) & (d2 <= 0), (d3 >= 0) & (d4 <= d3), (d6 >= 0) & (d5 <= d6),
             (vc <= 0) & (d1 >= 0) & (d3 <= 0), (vb <= 0) & (d2 >= 0) & (d6 <= 0),
             (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)]
    zero, one = 0.0, 1.0
    v = np.select(conds, [zero, one, zero, t_ab, zero, 1 - t_bc], default=v_in)
    w = np.select(conds, [zero, zero, one, zero, t_ac, t_bc], default=w_in)
    bary = np.stack([1.0 - v - w, v, w], axis=1)
    bad = ~np.all(np.isfinite(bary), axis=1)  # a degenerate triangle: take its vertex A
    bary[bad] = (1.0, 0.0, 0.0)
    q = bary[:, :1] * A + bary[:, 1:2] * B + bary[:, 2:] * C
    return q, bary


class MeshQuery:
    """Closest-point queries on one mesh (vertices (n, 3), faces (m, 3)): its triangles,
    a k-d tree of their centroids and the largest centroid-to-corner distance."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.X = np.asarray(vertices, dtype=float)
        self.F = np.asarray(faces, dtype=np.int64)
        self.T = self.X[self.F]
        self.cen = self.T.mean(axis=1)
        self.radius = float(np.max(np.linalg.norm(self.T - self.cen[:, None], axis=2)))
        self.tree = cKDTree(self.cen)

    def _best(self, P, nc):
        """Closest points among the nc nearest centroids' faces; also the nc-th distance."""
        k = P.shape[0]
        dc, cand = self.tree.query(P, k=nc)
        dc, cand = dc.reshape(k, nc), cand.reshape(k, nc)
        Pk = np.repeat(P, nc, axis=0)
        fc = cand.reshape(-1)
        q, b = _closest_on_triangles(Pk, self.T[fc, 0], self.T[fc, 1], self.T[fc, 2])
        d = np.linalg.norm(q - Pk, axis=1).reshape(k, nc)
        j = np.argmin(d, axis=1)
        rows = np.arange(k)
        flat = rows * nc + j
        return q[flat], cand[rows, j], b[flat], d[rows, j], dc[:, -1]

    def closest(self, points: np.ndarray, *, exact: bool = True) -> Closest:
        """The closest point on the mesh to each of ``points`` (k, 3). With ``exact``, a
        point whose candidates cannot be proven to hold the closest face (a face beyond
        them is at least its centroid distance minus the radius away) gets eight times the
        candidates, then every face."""
        P = np.asarray(points, dtype=float)
        m = self.F.shape[0]
        nc = min(_CANDIDATES, m)
        q, f, b, d, far = self._best(P, nc)
        if exact and nc < m:
            unsure = np.flatnonzero(far - self.radius < d)
            if unsure.size and 8 * nc < m:
                q2, f2, b2, d2, far2 = self._best(P[unsure], 8 * nc)
                q[unsure], f[unsure], b[unsure], d[unsure] = q2, f2, b2, d2
                unsure = unsure[far2 - self.radius < d2]
            step = max(1, _BLOCK // m)
            for s in range(0, unsure.size, step):  # blocks of points, all faces each
                idx = unsure[s:s + step]
                Pa = np.repeat(P[idx], m, axis=0)
                fa = np.tile(np.arange(m), idx.size)
                qa, ba = _closest_on_triangles(Pa, self.T[fa, 0], self.T[fa, 1], self.T[fa, 2])
                da = np.linalg.norm(qa - Pa, axis=1).reshape(idx.size, m)
                ja = np.argmin(da, axis=1)
                fl = np.arange(idx.size) * m + ja
                d[idx], f[idx] = da[np.arange(idx.size), ja], ja
                q[idx], b[idx] = qa[fl], ba[fl]
        return Closest(q, f, b, d)


def closest_points(*, points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                   exact: bool = True) -> Closest:
    """The closest point on the mesh (vertices (n, 3), faces (m, 3)) to each of ``points``
    (k, 3) (:meth:`MeshQuery.closest`)."""
    return MeshQuery(vertices, faces).closest(points, exact=exact)


def kabsch(*, source: np.ndarray, target: np.ndarray):
    """The rotation R (3, 3) and translation t (3,) minimizing sum |R source + t - target|^2
    for matched points (k, 3); a proper rotation (det +1)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    Hm = (source - cs).T @ (target - ct)
    U, _, Vt = np.linalg.svd(Hm)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, ct - R @ cs


@dataclass
class Alignment:
    """A rigid motion of the target, ``y -> R y + t``, and what it gives.

    Attributes
    ----------
    R : (3, 3); t : (3,).
    closest : the :class:`Closest` points of the moved target on the mesh.
    moved : (k, 3) the moved target points.
    mse : mean squared distance.
    """

    R: np.ndarray
    t: np.ndarray
    closest: Closest
    moved: np.ndarray
    mse: float


def _evaluate(R, t, Y, mq: MeshQuery, exact: bool = True) -> Alignment:
    Z = Y @ R.T + t
    c = mq.closest(Z, exact=exact)
    return Alignment(R, t, c, Z, float(np.mean(c.dist**2)))


def _rotation(w: np.ndarray) -> np.ndarray:
    """exp([w]_x), Rodrigues."""
    th = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * (K @ K)


def directions(al: Alignment, X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit directions (k, 3) from each closest point to its moved target point: the
    gradient of the distance; the face normal where the distance is (nearly) zero."""
    diff = al.moved - al.closest.points
    T = X[F[al.closest.face]]
    nrm = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    scale = np.max(np.ptp(X, axis=0))
    d = al.closest.dist
    small = d <= 1e-12 * scale
    u = diff / np.where(small, 1.0, d)[:, None]
    u[small] = nrm[small]
    return u


def rigid_columns(al: Alignment, u: np.ndarray) -> np.ndarray:
    """(k, 6) derivative of the distances along ``u`` with respect to a small translation
    and rotation (about the moved target's centroid) of the target."""
    z = al.moved - al.moved.mean(axis=0)
    return np.c_[u, np.cross(z, u)]


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]_x (k, 3, 3) of vectors v (k, 3)."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _newton_system(al: Alignment, X, F, scale: float):
    """Gradient g (6,) and Hessian H (6, 6) of sum_i d_i^2 / 2 in the rigid parameters
    (translation, rotation about the moved centroid times ``scale``), exact for the
    piecewise-flat mesh: a point closest to a face's interior sees a plane (no second
    derivative of its distance), one closest to an edge or a corner a cylinder or a sphere
    about it ((I - u u^T - e e^T) / d, (I - u u^T) / d); the rotation adds its own second
    derivative."""
    d = al.closest.dist
    u = directions(al, X, F)
    r = al.moved - al.moved.mean(axis=0)
    k = len(d)
    B = np.zeros((k, 3, 6))  # dz / d(t, w): [I, -[r]_x]
    B[:, :, :3] = np.eye(3)
    B[:, :, 3:] = -_skew(r) / scale
    a = np.einsum("kd,kdj->kj", u, B)  # rows of A
    g = a.T @ d
    H = a.T @ a
    bary = al.closest.bary
    zeros = np.sum(bary <= 1e-12, axis=1)
    curved = (zeros >= 1) & (d > 1e-12 * scale)
    if np.any(curved):
        idx = np.flatnonzero(curved)
        P = np.eye(3)[None] - np.einsum("ki,kj->kij", u[idx], u[idx])
        edge = zeros[idx] == 1
        if np.any(edge):  # the edge's direction is not curved either
            tri = X[F[al.closest.face[idx[edge]]]]
            opp = np.argmin(bary[idx[edge]], axis=1)  # the corner the edge is opposite to
            ends = (np.stack([(opp + 1) % 3, (opp + 2) % 3], axis=1))
            rows = np.arange(len(opp))
            e = tri[rows, ends[:, 1]] - tri[rows, ends[:, 0]]
            e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
            P[edge] -= np.einsum("ki,kj->kij", e, e)
        Bc = B[idx]
        H += np.einsum("kdi,kde,kej->ij", Bc, P, Bc)  # d_i * (B^T P B) / d_i
    # the rotation's second derivative: d_i u_i . d^2 z / dw^2
    ur = np.einsum("kd,kd->k", u, r)
    Srot = 0.5 * (np.einsum("ka,kb->kab", u, r) + np.einsum("ka,kb->kab", r, u))
    Srot -= ur[:, None, None] * np.eye(3)[None]
    H[3:, 3:] += np.einsum("k,kab->ab", d, Srot) / scale**2
    return g, H


def _polish(al: Alignment, Y, mq: MeshQuery, iterations: int = 40) -> Alignment:
    """Newton on the six rigid parameters with the exact Hessian of the piecewise-flat
    mesh's distances (:func:`_newton_system`), damped (Levenberg-Marquardt) where it is not
    positive or a step does not lower the mean squared distance, until the gradient is
    under 1e-11 of its scale or no step lowers it: a stationary point of the alignment."""
    X, F = mq.X, mq.F
    scale = max(float(np.max(np.ptp(X, axis=0))), 1e-300)
    al = _evaluate(al.R, al.t, Y, mq)
    mu = 1e-9
    for _ in range(iterations):
        g, H = _newton_system(al, X, F, scale)
        d = al.closest.dist
        a_norm = np.sqrt(np.trace(H).clip(min=0.0) + 1e-300)
        if np.linalg.norm(g) <= 1e-11 * (a_norm * np.linalg.norm(d) + 1e-300):
            break
        c = al.moved.mean(axis=0)
        dm = np.maximum(np.abs(np.diag(H)), 1e-30 * max(float(np.max(np.abs(np.diag(H)))),
                                                         1e-300))
        for _ in range(20):
            try:
                step = -np.linalg.solve(H + mu * np.diag(dm), g)
            except np.linalg.LinAlgError:
                mu = max(mu * 10.0, 1e-9)
                continue
            w = step[3:] / scale
            dR = _rotation(w)
            new = _evaluate(dR @ al.R, dR @ (al.t - c) + c + step[:3], Y, mq)
            if new.mse < al.mse:
                mu = max(mu / 10.0, 1e-12)
                break
            mu = max(mu * 10.0, 1e-9)
        else:
            break
        al = new
    return al


def _icp(R, t, Y, mq: MeshQuery, iterations: int) -> Alignment:
    al = _evaluate(R, t, Y, mq, exact=False)
    for _ in range(iterations):
        R2, t2 = kabsch(source=Y, target=al.closest.points)
        new = _evaluate(R2, t2, Y, mq, exact=False)
        if new.mse >= al.mse * (1 - 1e-6):
            if new.mse < al.mse:
                al = new
            break
        al = new
    return al


def _principal_starts(Y, X):
    """Rotations matching the principal axes of the target to those of the mesh (4 ways)."""
    def axes(P):
        w, V = np.linalg.eigh(np.cov((P - P.mean(axis=0)).T))
        V = V[:, ::-1]
        if np.linalg.det(V) < 0:
            V[:, 2] *= -1
        return V

    Vy, Vx = axes(Y), axes(X)
    out = []
    for s in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)):
        R = Vx @ np.diag(s) @ Vy.T
        out.append((R, X.mean(axis=0) - R @ Y.mean(axis=0)))
    # a square panel's in-plane axes are arbitrary: also quarter turns about the normal
    n = Vx[:, 2]
    for q in (1, 3):
        Q = _rotation(0.5 * np.pi * q * n)
        for R0, _ in out[:2]:
            R = Q @ R0
            out.append((R, X.mean(axis=0) - R @ Y.mean(axis=0)))
    return out


def align(*, target: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
          start: Alignment | None = None, search: bool = True) -> Alignment:
    """The best rigid alignment of ``target`` (k, 3) to the mesh (vertices (n, 3), faces).

    ``start``: a previous alignment to begin from (a fit moves the mesh a little at a time).
    ``search``: also try the identity and the principal-axis starts, keeping the best.
    """
    Y = np.asarray(target, dtype=float)
    X = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    starts = []
    if start is not None:
        starts.append((start.R, start.t))
    if search or start is None:
        starts.append((np.eye(3), np.zeros(3)))
        if Y.shape[0] >= 3:
            starts += _principal_starts(Y, X[np.unique(F)])
    mq = MeshQuery(X, F)
    if start is not None and not search:  # near the last alignment: Gauss-Newton alone
        return _polish(start, Y, mq)
    icp = [_icp(R, t, Y, mq, iterations=30) for R, t in starts]
    lowest = min(a.mse for a in icp)
    best = None
    for al in icp:  # the promising ones to their own stationary points; the best of them
        if al.mse <= 2.0 * lowest + 1e-300:
            al = _polish(al, Y, mq)
            if best is None or al.mse < best.mse:
                best = al
    assert best is not None
    return best
