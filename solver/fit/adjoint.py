"""Derivatives through the equilibrium: the adjoint gradient and the tangent solves.

At an equilibrium x*(p) the gradient of the energy vanishes, g(x*, p) = dE/dx = 0, so

    H dx/dp = -dg/dp                       (tangents: one solve per parameter)
    dJ/dp = dJ/dp|_x - lambda^T dg/dp,  H lambda = dJ/dx   (adjoint: one solve per objective)

with H the exact Hessian at x*, its held DOFs and the free panel's rigid modes removed as
the Newton step removes them (:mod:`solver.core.constraints`); the objectives are rigid-
invariant and dg/dp is a self-equilibrated force, so both are orthogonal to the rigid modes.

The parameters reach g only through the shell's per-face law: the shell's energy is
sum_f A_f psi_f with psi_f = 1/2 (s_f - s*_f)^T C_f (s_f - s*_f) + const
(:mod:`solver.terms.material`), so g = sum_f A_f J_f^T S_f with the stress
S_f = C_f (s_f - s*_f) and J_f = ds_f/dx, and

    lambda^T dg/dp = sum_f A_f (J_f lambda_f) . dS_f/dp.

dS_f/dp at fixed x needs only the derivatives of C_f and s*_f, which come from CLT
(:func:`solver.simulate.build_laminate`, the build of the forward model itself, effects' stretches
included): central differences of that vectorized build in one ply quantity at a time
(a fiber angle, a thickness, a modulus, a shrinkage of one ply, at every face at once),
because face f's laminate depends only on face f's plies. A scene number reaches the ply
fields as a copy (a pixel's angle is the angle of the faces whose centroid it holds, a
ply's thickness that of its faces not overridden by a region label): :func:`field_map`
finds which (quantity, ply, face) each varied number feeds, once per scene, on the fit's
fixed mesh. The director springs do not enter: they are at rest in every equilibrium
(:mod:`solver.laminate.model`), so their stiffness has no first-order effect.
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from .. import pointer
from ..core.constraints import constrain, held_dofs, rigid_vertices
from ..core.linalg import Factorizer, NotPositiveDefinite
from ..laminate.fields import ply_fields
from ..scene.checks import parse_scene
from ..scene.errors import SceneError
from ..simulate import Setup, build_laminate

__all__ = ["FieldMap", "Sensitivity", "field_map"]

#: the PlyFields arrays a scene number can feed
QUANTITIES = ("angle", "thickness", "shrink_transverse", "shrink_fiber", "E1", "E2", "G12",
              "nu12", "density", "alpha1", "alpha2")
#: laminate-free quantities (only gravity reads density)
_NO_LAMINATE = {"density"}
_CHUNK = 512


@dataclass
class FieldMap:
    """Which ply-field entries each varied number feeds (all with coefficient 1).

    Attributes
    ----------
    pairs : list of (quantity, ply) touched by some number.
    param, pair, face : (e,) COO entries: number ``param`` feeds ``pairs[pair]`` at ``face``.
    n_params : size of the flat parameter vector.
    """

    pairs: list
    param: np.ndarray
    pair: np.ndarray
    face: np.ndarray
    n_params: int


def field_map(*, scene: dict, params, values: np.ndarray, mesh, fields, limits=None) -> FieldMap:
    """Find what each varied number of ``scene`` (a dict with ``values`` written in) feeds.

    One marked copy of the scene per varied value (``params``, :class:`Parameter` list):
    its numbers are shifted by distinct small amounts, the ply fields are computed on
    ``mesh`` and compared with ``fields`` (the unshifted ones); each changed entry names
    the number by its shift.
    """
    pairs: list = []
    where: dict = {}
    ent_p, ent_q, ent_f = [], [], []
    for prm in params:
        v = np.asarray(values[prm.slice], dtype=float)
        n = v.size
        unit = 1.0 if prm.quantity == "angle" else 1e-3 * max(float(np.max(np.abs(v))), 1e-3)
        shift = unit * (np.arange(n) + 1.0) / (n + 1.0)
        marked = copy.deepcopy(scene)
        new = (v + shift).reshape(prm.shape).tolist() if prm.shape else float(v[0] + shift[0])
        pointer.set(marked, prm.path, new)
        try:
            sc = parse_scene(marked)
        except SceneError as exc:
            raise SceneError(("vary", prm.index, "path"), f"vary[{prm.index}].path "
                             f"{prm.path!r}: the scene is not valid once this value changes "
                             f"({exc.message})") from None
        f2 = ply_fields(sc, mesh)
        for q in QUANTITIES:
            a0, a1 = getattr(fields, q), getattr(f2, q)
            with np.errstate(invalid="ignore"):
                d = a1 - a0
            if q == "angle":
                d = np.mod(d + 90.0, 180.0) - 90.0
            d = np.nan_to_num(d, nan=0.0)
            ply, face = np.nonzero(np.abs(d) > 0.25 * unit / (n + 1.0))
            if not ply.size:
                continue
            k = np.rint(d[ply, face] / unit * (n + 1.0)).astype(np.int64) - 1
            ok = (k >= 0) & (k < n)
            ok &= np.abs(d[ply, face] - shift[np.clip(k, 0, n - 1)]) <= 1e-6 * unit
            if not np.all(ok):
                raise SceneError(("vary", prm.index, "path"), f"vary[{prm.index}].path "
                                 f"{prm.path!r} does not reach the plies as a plain value; "
                                 "a fit cannot vary it.")
            for p in np.unique(ply):
                key = (q, int(p))
                if key not in where:
                    where[key] = len(pairs)
                    pairs.append(key)
            ent_p.append(prm.offset + k)
            ent_q.append(np.array([where[(q, int(p))] for p in ply], dtype=np.int64))
            ent_f.append(face)
    def cat(a: list) -> np.ndarray:
        return np.concatenate(a) if a else np.zeros(0, dtype=np.int64)

    n_params = max((p.offset + p.size for p in params), default=0)
    return FieldMap(pairs, cat(ent_p), cat(ent_q), cat(ent_f), n_params)


def _step(quantity: str, a: np.ndarray) -> float:
    """Central-difference step of one ply quantity (values ``a`` over the faces)."""
    mag = float(np.max(np.abs(a))) if a.size else 0.0
    if quantity == "angle":
        return 1e-3  # degrees
    if quantity in ("shrink_transverse", "shrink_fiber"):
        return 1e-4  # the eigenstrain is quadratic in it: central differences are exact
    if quantity in ("alpha1", "alpha2"):
        return 1e-3 * max(mag, 1e-6)
    if quantity == "nu12":
        return 1e-5
    return 1e-5 * max(mag, 1e-300)


class Sensitivity:
    """The constrained Hessian of one equilibrium, factored, and the derivative pieces.

    Parameters
    ----------
    setup : the scene's :class:`~solver.simulate.Setup` (its mesh is the fit's).
    x : (N, 3) the equilibrium's full state (mesh vertices, then directors).
    """

    def __init__(self, setup: Setup, x: np.ndarray):
        self.setup = setup
        model = setup.model
        self.system = model.system
        self.shell = model.shell
        self.x = np.asarray(x, dtype=float)
        N = self.system.n
        fixed = np.zeros(3 * N, dtype=bool)
        if setup.build.fixed is not None:
            fixed[np.asarray(setup.build.fixed, dtype=bool).reshape(-1)] = True
        modes = self.system.invariance if not fixed.any() else "none"
        rv = rigid_vertices(self.x[: model.n_mesh]) if modes != "none" else None
        self.held = held_dofs(self.x, fixed, rv, modes)
        asm = self.system.assemble(self.x, order=2)
        Hc = constrain(self.system, asm.hessian, self.held)
        try:
            self._solve = Factorizer("auto").factor(Hc)
        except NotPositiveDefinite:  # a semidefinite equilibrium (soft modes): plain LU
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._solve = spla.splu(Hc.tocsc()).solve
        el = self.shell.elements
        m = el.shape[0]
        self.s = np.empty((m, 6))
        self.J = np.empty((m, 6, 18))
        for a in range(0, m, _CHUNK):
            sl = slice(a, min(a + _CHUNK, m))
            s, J, _ = self.shell.kinematics.measures(self.x[el[sl]], 1, rows=sl)
            self.s[sl], self.J[sl] = s, J
        self.area = self.shell.kinematics.area
        self._dS: dict = {}

    # -- linear algebra -----------------------------------------------------------------
    def solve(self, B: np.ndarray) -> np.ndarray:
        """H^-1 B for B (N, 3) or (r, N, 3), held DOFs zero in and out."""
        B = np.asarray(B, dtype=float)
        one = B.ndim == 2
        Bf = B.reshape(1 if one else B.shape[0], -1).T.copy()  # (3N, r)
        Bf[self.held] = 0.0
        Xf = np.asarray(self._solve(Bf)).reshape(Bf.shape)
        Xf[self.held] = 0.0
        out = Xf.T.reshape((-1, self.system.n, 3))
        return out[0] if one else out

    # -- parameter derivatives of the stress ----------------------------------------------
    def stress_derivatives(self, pairs: list) -> np.ndarray:
        """dS_f / dq (len(pairs), m, 6) for each (quantity, ply) of ``pairs``."""
        st = self.setup
        d = self.s
        out = np.zeros((len(pairs), d.shape[0], 6))
        for i, (q, p) in enumerate(pairs):
            key = (q, p)
            if key not in self._dS:
                if q in _NO_LAMINATE:
                    self._dS[key] = np.zeros((d.shape[0], 6))
                else:
                    base = getattr(st.fields, q)
                    h = _step(q, base[p])
                    S = []
                    for sign in (1.0, -1.0):
                        arr = base.copy()
                        arr[p] = arr[p] + sign * h
                        f2 = dataclasses.replace(st.fields, **{q: arr})
                        lam = build_laminate(st.scene, f2, st.active)
                        C = 0.5 * (lam.C + lam.C.transpose(0, 2, 1))
                        S.append(np.einsum("mij,mj->mi", C, d - lam.s_star))
                    self._dS[key] = (S[0] - S[1]) / (2.0 * h)
            out[i] = self._dS[key]
        return out

    # -- the two modes ------------------------------------------------------------------
    def adjoint_gradient(self, dJdx: np.ndarray, fmap: FieldMap) -> np.ndarray:
        """dJ/dp (n_params,) of an objective of the state alone, from dJ/dx (N, 3)."""
        lam = self.solve(dJdx)
        el = self.shell.elements
        u = np.einsum("mvd,md->mv", self.J, lam[el].reshape(el.shape[0], 18))  # (m, 6)
        dS = self.stress_derivatives(fmap.pairs)
        v = np.einsum("f,fv,qfv->qf", self.area, u, dS)  # (pairs, m)
        contrib = v[fmap.pair, fmap.face]
        return -np.bincount(fmap.param, weights=contrib, minlength=fmap.n_params)

    def tangents(self, fmap: FieldMap, *, block: int = 64) -> np.ndarray:
        """dx/dp (n_params, N, 3): one solve per parameter, in blocks."""
        n = fmap.n_params
        el = self.shell.elements
        m = el.shape[0]
        N = self.system.n
        dS = self.stress_derivatives(fmap.pairs)
        out = np.zeros((n, N, 3))
        for a in range(0, n, block):
            b = min(a + block, n)
            sel = (fmap.param >= a) & (fmap.param < b)
            W = np.zeros(((b - a) * m, 6))
            np.add.at(W, (fmap.param[sel] - a) * m + fmap.face[sel],
                      dS[fmap.pair[sel], fmap.face[sel]])
            W = W.reshape(b - a, m, 6) * self.area[None, :, None]
            ge = np.einsum("mvd,rmv->rmd", self.J, W).reshape(b - a, m * 6, 3)  # element forces
            G = np.zeros((b - a, N, 3))
            idx = (np.arange(b - a)[:, None] * N + el.reshape(-1)[None]).reshape(-1)
            for c in range(3):
                G[:, :, c] = np.bincount(idx, weights=ge[:, :, c].reshape(-1),
                                         minlength=(b - a) * N).reshape(b - a, N)
            out[a:b] = -self.solve(G)
        return out
