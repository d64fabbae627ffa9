"""A system of energy terms over ``n`` vertices, with a sparsity pattern built once.

DOF layout is vertex-major: DOF ``3*v + c`` is coordinate ``c`` (x, y, z) of vertex ``v``.
The Hessian pattern is the union of every term's element blocks plus the diagonal (so a
shift can always be added); it is computed on first use and cached, on the system and, by
the terms' element arrays, across systems (a re-solve of the same mesh, e.g. a warm start,
builds a new System with the same pattern: a small cache of recent patterns skips the
sort that builds it, ~40 % of a preview solve's set-up). Each assembly then only scatters
element values with one ``bincount`` through a precomputed index map.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..terms.base import Evaluation, Term
from .gauge import DirectorGauge

#: recent patterns by the systems' element arrays; only patterns of at most
#: _PATTERN_CACHE_MAX_ENTRIES index-map entries are kept (~2k-vertex shells and smaller)
_PATTERN_CACHE: OrderedDict = OrderedDict()
_PATTERN_CACHE_SIZE = 4
_PATTERN_CACHE_MAX_ENTRIES = 2_000_000


@dataclass
class Assembly:
    """Energy, gradient and (optionally) Hessian of a system at one configuration."""

    energy: float
    gradient: np.ndarray  # (n, 3)
    hessian: sp.csr_matrix | None
    terms: dict = field(default_factory=dict)  # name -> {"energy", "elements", "time_s"}
    element_force_norm: float = 0.0  # sqrt(sum_e |g_e|^2), the internal force scale
    roundoff_force: float = 0.0  # eps * sqrt(sum_e (|H_e| diam_e)^2): net-force noise floor
    evaluations: list = field(default_factory=list)  # per-term Evaluation (for projection)


class System:
    """Sum of energy terms acting on ``n_vertices`` points in 3D.

    Parameters
    ----------
    n_vertices : int
        Number of vertices; configurations are arrays of shape (n_vertices, 3).
    """

    def __init__(self, n_vertices: int):
        if int(n_vertices) <= 0:
            raise ValueError("n_vertices must be positive")
        self.n = int(n_vertices)
        self.terms: list[Term] = []
        self._pattern: dict | None = None
        #: reduced coordinates for gauge freedoms (:class:`solver.core.gauge.DirectorGauge`
        #: for a laminate's directors), or None: Newton then steps in all 3n coordinates
        self.gauge: DirectorGauge | None = None

    # -- building -------------------------------------------------------------------
    def add(self, term: Term) -> Term:
        """Add a term and return it. Invalidates the cached sparsity pattern."""
        el = np.asarray(term.elements)
        if el.size and (el.min() < 0 or el.max() >= self.n):
            raise ValueError(f"term {term.name!r} refers to vertices outside 0..{self.n - 1}")
        self.terms.append(term)
        self._pattern = None
        return term

    @property
    def invariance(self) -> str:
        """Rigid motions every term is invariant under: "rigid", "vertical" or "none"."""
        kinds = {t.invariance for t in self.terms}
        if "none" in kinds:
            return "none"
        return "vertical" if "vertical" in kinds else "rigid"

    @property
    def is_free_floating(self) -> bool:
        """True if every term is invariant under all rigid motions (no anchors or loads)."""
        return self.invariance == "rigid"

    # -- pattern ----------------------------------------------------------------------
    def _pattern_key(self) -> str:
        h = hashlib.blake2b(str(self.n).encode(), digest_size=16)
        for t in self.terms:
            el = np.ascontiguousarray(t.elements, dtype=np.int64)
            h.update(str(el.shape).encode())
            h.update(el.tobytes())
        return h.hexdigest()

    def _build_pattern(self):
        size = sum(t.elements.size * 9 * t.elements.shape[1] for t in self.terms
                   if t.elements.size)
        key = self._pattern_key() if size <= _PATTERN_CACHE_MAX_ENTRIES else None
        if key is not None and key in _PATTERN_CACHE:
            _PATTERN_CACHE.move_to_end(key)
            self._pattern = _PATTERN_CACHE[key]
            return
        self._compute_pattern()
        if key is not None:
            _PATTERN_CACHE[key] = self._pattern
            while len(_PATTERN_CACHE) > _PATTERN_CACHE_SIZE:
                _PATTERN_CACHE.popitem(last=False)

    def _compute_pattern(self):
        """The CSR pattern of the Hessian and each term's map into its data.

        Built at the level of vertex pairs, then expanded: every term couples all three
        coordinates of its vertices, so the pattern is made of dense 3 x 3 blocks (plus the
        diagonal of a vertex no term touches). Sorting the k^2 vertex pairs of each
        element instead of its 9 k^2 DOF pairs is what makes this fast (measured in one
        process: 352 -> 75 ms at 1,747 vertices, 26 -> 7.5 ms at setup 1's preview; the
        same arrays, ``tests/invariance/test_pattern.py``).

        Layout: block row i (vertex i) has ``cb[i]`` blocks, sorted by column; DOF row
        3 i + c holds, for each block (i, j) in turn, the columns 3 j, 3 j + 1, 3 j + 2. So
        entry (3 i + c, 3 j + c') of the t-th block of row i sits at
        ``start[i] + 3 cb[i] c + 3 t + c'``, with ``start[i]`` = 9 x the blocks of the rows
        before i.
        """
        n, N = self.n, 3 * self.n
        pairs, counts = [], []
        touched = np.zeros(n, dtype=bool)
        for t in self.terms:
            el = np.asarray(t.elements, dtype=np.int64)
            counts.append(el.size * el.shape[1] if el.size else 0)
            if el.size:
                pairs.append((el[:, :, None] * n + el[:, None, :]).ravel())
                touched[el.ravel()] = True
        # a vertex in no term still gets its three diagonal entries, as a full block
        # would add explicit off-diagonal zeros: those rows are built apart (below)
        lone = np.flatnonzero(~touched)
        allpairs = np.concatenate(pairs) if pairs else np.zeros(0, dtype=np.int64)
        ublk, inv = np.unique(allpairs, return_inverse=True)
        br, bc = ublk // n, ublk % n
        cb = np.bincount(br, minlength=n)  # blocks per block row
        first = np.concatenate([[0], np.cumsum(cb)[:-1]])  # first block of each row
        rank = np.arange(len(ublk)) - first[br]  # position of a block in its row
        # entries per DOF row: 3 per block, or 1 for a lone vertex's diagonal
        row_len = np.repeat(np.where(touched, 3 * cb, 1), 3)
        indptr = np.concatenate([[0], np.cumsum(row_len)]).astype(np.int64)
        base = indptr[3 * br] + 3 * rank  # position of block u's (c = 0, c' = 0) entry
        stride = 3 * cb[br]  # from one row of a block to the next
        c = np.arange(3)
        # columns: row 3 i + c of a touched vertex lists 3 j + c' over its blocks (i, j)
        nnz = int(indptr[-1])
        cols = np.empty(nnz, dtype=np.int64)
        pos = base[:, None, None] + stride[:, None, None] * c[None, :, None] + c[None, None, :]
        cols[pos.ravel()] = np.broadcast_to(3 * bc[:, None, None] + c[None, None, :],
                                            pos.shape).ravel()
        lone_pos = indptr[3 * lone[:, None] + c].ravel()
        cols[lone_pos] = (3 * lone[:, None] + c).ravel()
        rows = np.repeat(np.arange(N, dtype=np.int64), row_len)
        maps, start = [], 0
        for t, cnt in zip(self.terms, counts, strict=True):
            if not cnt:
                maps.append(np.zeros(0, dtype=np.int64))
                continue
            m, k = t.elements.shape
            U = inv[start:start + cnt].reshape(m, k, 1, k, 1)
            # entry (e, 3 a + c, 3 b + c') of the term's (m, 3k, 3k) blocks
            maps.append((base[U] + stride[U] * c[None, None, :, None, None]
                         + c[None, None, None, None, :]).ravel())
            start += cnt
        diag_pos = np.empty(N, dtype=np.int64)
        dblk = np.flatnonzero(br == bc)  # the diagonal block of every touched vertex
        diag_pos[(3 * br[dblk][:, None] + c).ravel()] = (
            base[dblk][:, None] + (stride[dblk][:, None] + 1) * c).ravel()
        diag_pos[(3 * lone[:, None] + c).ravel()] = lone_pos
        # a cached pattern is shared by every system of the same mesh: never written to
        self._pattern = dict(
            indptr=indptr, indices=cols.astype(np.int32 if N < 2**31 else np.int64),
            rows=rows, nnz=nnz, maps=maps, diag_pos=diag_pos,
        )

    @property
    def pattern(self):
        if self._pattern is None:
            self._build_pattern()
        return self._pattern

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """CSR matrix with the cached pattern and the given ``data`` (nnz,)."""
        p = self.pattern
        N = 3 * self.n
        return sp.csr_matrix((data, p["indices"], p["indptr"]), shape=(N, N))

    def scatter(self, blocks: list) -> np.ndarray:
        """Sum element Hessian blocks (one (m, 3k, 3k) array per term) into CSR data."""
        p = self.pattern
        data = None
        for mp, H in zip(p["maps"], blocks, strict=True):
            if H is not None and mp.size:
                part = np.bincount(mp, weights=H.ravel(), minlength=p["nnz"])
                if data is None:  # the first term's sums are the array (no zeros + add)
                    data = part
                else:
                    data += part
        return np.zeros(p["nnz"]) if data is None else data

    # -- evaluation -------------------------------------------------------------------
    def _check(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.shape != (self.n, 3):
            raise ValueError(f"X must have shape ({self.n}, 3), got {X.shape}")
        return X

    def assemble(self, X, order: int = 2) -> Assembly:
        """Energy, gradient (order >= 1) and Hessian (order 2) in one pass over the terms."""
        X = self._check(X)
        total = 0.0
        G = np.zeros((self.n, 3))
        blocks, evs = [], []
        info: dict[str, dict] = {}
        fnorm2 = 0.0
        floor2 = 0.0
        for t in self.terms:
            t0 = time.perf_counter()
            ev: Evaluation = t.evaluate(X, order=order)
            e = float(np.sum(ev.energy))
            total += e
            if order >= 1 and ev.gradient is not None:
                g = ev.gradient
                _add_rows(G, t.elements, g)
                fnorm2 += float(np.sum(g * g))
            if order >= 2 and ev.hessian is not None and ev.hessian.size:
                # Round-off in an element force is ~ eps * stiffness * size: the net
                # force cannot be resolved below the sum of these.
                # gathered slot-major (k, m, 3): reductions over the leading axis are
                # contiguous, ~3x faster than over axis 1 of X[elements]
                xe = X[t.elements.T]
                diam = np.max(xe.max(axis=0) - xe.min(axis=0), axis=1) \
                    if t.elements.shape[1] > 1 else np.max(np.abs(xe[0]), axis=1)
                hn = np.sqrt(np.einsum("mij,mij->m", ev.hessian, ev.hessian))
                floor2 += float(np.sum((hn * diam) ** 2))
            blocks.append(ev.hessian if order >= 2 else None)
            evs.append(ev)
            rec = info.setdefault(t.name, {"energy": 0.0, "elements": 0, "time_s": 0.0})
            rec["energy"] += e
            rec["elements"] += t.n_elements
            rec["time_s"] += time.perf_counter() - t0
        H = self.matrix(self.scatter(blocks)) if order >= 2 else None
        eps = np.finfo(float).eps
        return Assembly(total, G, H, info, float(np.sqrt(fnorm2)), float(eps * np.sqrt(floor2)),
                        evs)

    def energy(self, X) -> float:
        """Total energy at ``X`` (n, 3)."""
        return self.assemble(X, order=0).energy

    def retract(self, X) -> np.ndarray:
        """``X`` (n, 3) with the gauge freedoms put back where they rest (the
        :attr:`gauge`'s retraction); ``X`` itself when there is no gauge."""
        return X if self.gauge is None else self.gauge.retract(X)

    @property
    def corrects_steps(self) -> bool:
        """Some term implements :meth:`Term.remainder_force`."""
        return any(type(t).remainder_force is not Term.remainder_force for t in self.terms)

    def remainder_force(self, X, P) -> np.ndarray:
        """Sum (n, 3) of the terms' :meth:`Term.remainder_force` along the step ``P``."""
        X, P = self._check(X), np.asarray(P, dtype=float).reshape(self.n, 3)
        F = np.zeros((self.n, 3))
        for t in self.terms:
            f = t.remainder_force(X, P)
            if f is not None:
                _add_rows(F, t.elements, f)
        return F

    def principal_groups(self) -> list[np.ndarray]:
        """DOF groups whose principal submatrices certify indefiniteness
        (:mod:`solver.core.certificate`): every vertex's 3 DOFs, and the 6 of the two
        vertices of every two-vertex element (springs)."""
        vert = 3 * np.arange(self.n)[:, None] + np.arange(3)
        groups = [vert]
        pairs = [np.asarray(t.elements, dtype=np.int64) for t in self.terms
                 if t.elements.size and t.elements.shape[1] == 2]
        if pairs:
            e = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
            e = e[e[:, 0] != e[:, 1]]
            groups.append(np.concatenate([vert[e[:, 0]], vert[e[:, 1]]], axis=1))
        return groups

    def gradient(self, X) -> np.ndarray:
        """Gradient (n, 3) at ``X``."""
        return self.assemble(X, order=1).gradient

    def hessian(self, X) -> sp.csr_matrix:
        """Exact Hessian, (3n, 3n) CSR, vertex-major DOF order."""
        return self.assemble(X, order=2).hessian

    def projected_hessian(self, assembly: Assembly) -> sp.csr_matrix:
        """Hessian with every element block projected to its PSD part (eigenvalues
        clamped at zero); a convex model used only where the exact one is indefinite.
        A term's closed-form projection (``Evaluation.projected``) is used where given."""
        blocks = []
        for ev in assembly.evaluations:
            H = ev.hessian
            if H is None or H.size == 0:
                blocks.append(H)
                continue
            if ev.projected is not None:
                blocks.append(ev.projected())
                continue
            w, V = np.linalg.eigh(H)
            if np.all(w >= 0):
                blocks.append(H)
                continue
            np.maximum(w, 0.0, out=w)
            blocks.append(np.einsum("mij,mj,mkj->mik", V, w, V))
        return self.matrix(self.scatter(blocks))


def _add_rows(G: np.ndarray, elements: np.ndarray, g: np.ndarray) -> None:
    """G[elements[e, a]] += g[e, a] for all e, a, vectorized with bincount per coordinate."""
    idx = elements.ravel()
    gg = g.reshape(-1, 3)
    n = G.shape[0]
    for c in range(3):  # three coordinates, not a per-element loop
        G[:, c] += np.bincount(idx, weights=gg[:, c], minlength=n)
