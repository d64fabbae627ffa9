"""Kirchhoff-Love laminate shell: a kinematics composed with a material law.

Energy of element e: A_e psi(s_e), with A_e its rest area, s_e = (eps, K) the mid-edge
director measures of :mod:`solver.terms.midedge` (element layout and sign conventions
there: slots 0-2 the triangle, slot 3 + i the director vertex of edge i) and psi a
:class:`~solver.terms.material.ShellMaterial`, by default the quadratic CLT law
1/2 (s - s*)^T C (s - s*) + f of :class:`~solver.terms.material.QuadraticLaminate`. The
membrane/bending coupling B needs both measures in one element, which is why strain and
curvature share this term.

Derivatives by the chain rule: gradient A J^T psi', Hessian
A (J^T psi'' J + sum_v psi'_v d^2 s_v) with J = ds/dx.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np

from .base import Evaluation, Term, as_index
from .material import QuadraticLaminate, ShellMaterial
from .midedge import NDOF, MidedgeKinematics, MidedgeState

#: elements evaluated together in one vectorized block
_CHUNK = 512

#: chunk buffers (MidedgeState) by chunk length, shared by every Shell. A re-solve builds
#: a new Shell (a new model), and allocating a chunk's derivative buffers afresh costs
#: page faults about as large as the arithmetic (2.7 against 1.0 ms for the Jacobian at
#: preview, measured). A state holds no result past its call (a buffer of scratch values;
#: its zero pattern and constant rows are the same for every Shell), so one set serves
#: all shells, one caller at a time (_POOL_LOCK; a concurrent caller gets buffers of its
#: own). Bounded: the _POOL_SIZE chunk lengths used last, each at most _CHUNK elements
#: (~3.5 MB).
_POOL: OrderedDict[int, MidedgeState] = OrderedDict()
_POOL_LOCK = threading.Lock()
_POOL_SIZE = 4

#: elements up to which a Shell keeps the measures and Jacobian of its last evaluation of
#: order >= 1, for the step correction at the same point (:meth:`Shell.remainder_force`,
#: called right after the assembly at that iterate): 114 floats an element, 36 MB here
_KEEP_MAX_ELEMENTS = 40_000


def _state(states: dict, k: int) -> MidedgeState:
    """The buffers of a k-element chunk from ``states``, made if missing."""
    state = states.get(k)
    if state is None:
        state = states[k] = MidedgeState(k)
    elif isinstance(states, OrderedDict):
        states.move_to_end(k)
    return state


def _with_states(fn):
    """``fn(states)`` with the shared buffers if they are free, else with fresh ones."""
    if not _POOL_LOCK.acquire(blocking=False):
        return fn({})
    try:
        return fn(_POOL)
    finally:
        while len(_POOL) > _POOL_SIZE:
            _POOL.popitem(last=False)
        _POOL_LOCK.release()


class Shell(Term):
    """Laminate shell elements (membrane + bending, coupled).

    Parameters
    ----------
    elements : array of int, shape (m, 6)
        (v0, v1, v2, g0, g1, g2); see :mod:`solver.terms.midedge` for the layout.
    rest : array, shape (m, 3, 2)
        Rest positions of each triangle's corners (the flat panel).
    C : array, shape (m, 6, 6) or (6, 6)
        Stiffness of s = (eps, K) per unit rest area (CLT's [[A, -B], [-B, D]]).
    s_star : array, shape (m, 6) or (6,)
        Natural strain and curvature; the energy density is minimal at s = s*.
    frustration : array, shape (m,), optional
        Constant energy per area that no shape releases; added to the energy only.
    edge_sign : array, shape (m, 3), optional
        Director orientation sigma_i per face edge; by default +1 where edge i runs from
        the lower to the higher vertex index, -1 otherwise.
    material : ShellMaterial, optional
        A material law to use instead of the quadratic one built from C, s_star and
        frustration (which are then left as None).
    name : str, optional
    """

    name = "laminate"

    def __init__(self, elements, rest, C=None, s_star=None, frustration=None, *,
                 edge_sign=None, material: ShellMaterial | None = None,
                 name: str | None = None):
        self.elements = as_index(elements, "elements", 6)
        m = self.elements.shape[0]
        if edge_sign is None:
            el = self.elements
            edge_sign = np.where(el[:, [1, 2, 0]] < el[:, [2, 0, 1]], 1.0, -1.0)
        self.kinematics = MidedgeKinematics(rest, edge_sign)
        if material is None:
            if C is None or s_star is None:
                raise ValueError("Shell needs C and s_star, or a material")
            material = QuadraticLaminate(C, s_star, frustration, n_elements=m)
        self.material = material
        self.load = 1.0
        # the last order >= 1 evaluation's point X (n, 3), s (m, 6) and J (m, 6, 18), or None
        self._kept: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        if name:
            self.name = name

    # -- parts and the attributes other modules read ------------------------------------
    @property
    def kin(self):
        """CSTKinematics of the triangles (``area``, ``b``)."""
        return self.kinematics.cst

    @property
    def edge_sign(self) -> np.ndarray:
        return self.kinematics.edge_sign

    @property
    def W(self) -> np.ndarray:
        return self.kinematics.W

    @property
    def laminate(self) -> QuadraticLaminate:
        """The material law as the CLT laminate it is unless another law was given."""
        if not isinstance(self.material, QuadraticLaminate):
            raise TypeError(f"the shell's material is a {type(self.material).__name__}, "
                            "not a QuadraticLaminate")
        return self.material

    @property
    def C(self) -> np.ndarray:
        return self.laminate.C

    @property
    def s_star(self) -> np.ndarray:
        return self.laminate.s_star

    @property
    def frustration(self) -> np.ndarray:
        return self.laminate.frustration

    @property
    def _full(self):
        """(s*, frustration) at full load."""
        return self.laminate.s_star_full, self.laminate.frustration_full

    def set_load(self, lam: float) -> None:
        """Scale the eigenstrain load: s* -> lam s*, frustration -> lam^2 frustration.

        s* is linear in the ply eigenstrains (CLT), so this ramps them uniformly."""
        self.load = float(lam)
        self.material.set_load(self.load)

    def set_membrane(self, s: float) -> None:
        """Soften the membrane stiffness by ``s`` in (0, 1] (the membrane ramp of
        :func:`solver.core.continuation.solve`; 1 restores it)."""
        self.material.set_membrane(s)

    # -- evaluation -------------------------------------------------------------------
    def _measures(self, x, order):
        """s (m, 6), J (m, 6, 18) and the state for the Hessian, at x = X[elements]."""
        return self.kinematics.measures(x, order)

    def evaluate(self, X, order=2):
        # the chunks' buffers are kept across calls and shells (_POOL)
        return _with_states(lambda states: self._evaluate(X, order, states))

    def _evaluate(self, X, order, states):
        m = self.elements.shape[0]
        A = self.kinematics.area
        e = np.empty(m)
        g = np.empty((m, NDOF))  # left unfilled at order 0
        H = np.empty((m, NDOF, NDOF)) if order >= 2 else np.empty((0, NDOF, NDOF))
        keep = self._keep_buffers(order)
        for start in range(0, m, _CHUNK):
            sl = slice(start, min(start + _CHUNK, m))
            state = _state(states, sl.stop - sl.start)
            s, J, state = self.kinematics.measures(X[self.elements[sl]], order, rows=sl,
                                                   state=state)
            if keep is not None:
                keep[1][sl], keep[2][sl] = s, J
            psi, S, D = self.material.evaluate(s, order, rows=sl)
            a = A[sl]
            np.multiply(a, psi, out=e[sl])
            if order == 0:
                continue
            # the area enters the weights: gradient J^T (a S), Hessian
            # J^T (a D) J + sum_v a S_v d^2 s_v, in one pass (MidedgeKinematics.hessian)
            w = a[:, None] * S
            np.matmul(w[:, None, :], J, out=g[sl, None, :])
            if order == 1:
                continue
            self.kinematics.hessian(state, w, a[:, None, None] * D, out=H[sl])
        if keep is not None:
            keep[0][...] = X[: keep[0].shape[0]]  # the rows the elements read
            self._kept = keep
        if order == 0:
            return Evaluation(e)
        return Evaluation(e, g.reshape(m, 6, 3), H if order >= 2 else None)

    def _keep_buffers(self, order):
        """Buffers (X, s, J) to keep this evaluation's measures in (the last kept ones,
        invalidated until this evaluation completes), or None: order 0, or too many
        elements."""
        m = self.elements.shape[0]
        if order < 1 or m > _KEEP_MAX_ELEMENTS:
            return None
        kept, self._kept = self._kept, None
        if kept is None:
            n = int(self.elements.max()) + 1 if m else 0
            kept = (np.empty((n, 3)), np.empty((m, 6)), np.empty((m, 6, NDOF)))
        return kept

    def _kept_at(self, X):
        """The kept (s, J) if the last evaluation of order >= 1 was at ``X``, else None."""
        kept = self._kept
        if kept is None:
            return None
        Xk = kept[0]
        if X.shape[0] < Xk.shape[0] or not np.array_equal(X[: Xk.shape[0]], Xk):
            return None
        return kept[1], kept[2]

    def remainder_force(self, X, P):
        """Element forces (m, 6, 3) ``A J^T D r`` of the measures' nonlinear remainder
        ``r = s(x + P) - s(x) - J P`` along the step ``P`` (see :meth:`Term.remainder_force`).

        ``D`` is the material's d^2 psi / ds^2 (the CLT stiffness C). For a thin shell the
        remainder is mostly membrane strain: a step that turns part of the panel by an
        angle theta, linearized in the positions, stretches it by about theta^2 / 2.
        """
        return _with_states(lambda states: self._remainder_force(X, P, states))

    def _remainder_force(self, X, P, states):
        m = self.elements.shape[0]
        A = self.kinematics.area
        out = np.empty((m, NDOF))
        kept = self._kept_at(X)  # the assembly at X (the iterate) computed s and J already
        for start in range(0, m, _CHUNK):
            sl = slice(start, min(start + _CHUNK, m))
            xe, pe = X[self.elements[sl]], P[self.elements[sl]]
            state = _state(states, sl.stop - sl.start)
            if kept is not None:
                s0, J = kept[0][sl], kept[1][sl]
            else:
                s0, J, _ = self.kinematics.measures(xe, 1, rows=sl, state=state)
                # the order-0 call below rewrites the state's measures but not J
                # (MidedgeState)
                s0 = s0.copy()
            s1 = self.kinematics.measures(xe + pe, 0, rows=sl, state=state)[0]
            r = s1 - s0 - np.einsum("mvd,md->mv", J, pe.reshape(len(pe), NDOF))
            D = self.material.evaluate(s0, 2, rows=sl)[2]
            w = A[sl, None] * np.einsum("mij,mj->mi", D, r)
            out[sl] = np.einsum("mvd,mv->md", J, w)
        return out.reshape(m, 6, 3)

    def curvature(self, X) -> np.ndarray:
        """Per-face curvature Voigt vectors (m, 3) in the rest frame."""
        return self._measures(X[self.elements], 0)[0][:, 3:]

    def strain(self, X) -> np.ndarray:
        """Per-face Green strain Voigt vectors (m, 3) in the rest frame."""
        return self._measures(X[self.elements], 0)[0][:, :3]
