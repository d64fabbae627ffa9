"""``fit(problem)``: the values of some scene fields that make the scenes match their targets.

The outer loop is scipy's: ``least_squares`` (trust-region reflective, bounded
Gauss-Newton; the default) on the residual vector of every target, its Jacobian from one
tangent solve per varied number with each equilibrium's factored Hessian
(:mod:`solver.fit.adjoint`), or ``minimize(method="L-BFGS-B")`` on the objective with the
adjoint gradient (one solve per scene). ``bench/fit.py`` measures both.

Each forward solve is :func:`solver.simulate` warm-started from the last accepted
equilibrium of its scene. A trial whose solve does not converge, whose values make the
scene invalid, or that lands on another branch (the warm start's ``branch`` is
``"switched"``: the dominant curvature changed sign or turned by more than 45 degrees) is
rejected: least_squares shrinks its trust region, L-BFGS-B's line search backs off. The
fit thus stays on the branch it started on.

Fixed mesh. Every forward solve of a scene must have the mesh of the first (warm starts
and the field map need it). A preset's size follows the plies' curvature, so each scene's
mesh size is frozen at its start's (a ``target_error`` mesh is the error model's size,
not refined). Pixel matrices change a mesh (the mesher follows borders
between pixels of different angle): a ply whose pixel angles are varied is meshed with
every pixel border, by keeping neighbouring pixels distinct (equal neighbours are moved
apart by 1e-9 degree steps, far below anything physical).
"""

from __future__ import annotations

import copy
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize

from .. import pointer
from ..analysis import analyze
from ..result import Result
from ..scene.errors import SceneError
from ..simulate import Setup, prepare, simulate
from ..warm_start import branch_report
from .adjoint import FieldMap, Sensitivity, field_map
from .objective import CurvatureObjective, SurfaceEval, SurfaceObjective
from .problem import FitProblem, Parameter, SurfaceTarget, load_problem
from .result import FitResult

__all__ = ["FitRun", "fit"]

#: residual RMS below which the targets count as matched (0.5 % of L, or of k_ref)
MATCHED = 5e-3
#: scale of angles in the optimizer's variables, degrees (the first trust region's size)
ANGLE_SCALE = 10.0
#: scale of other values, relative to their start magnitude
RELATIVE_SCALE = 0.1
#: Newton iterations a trial solve (warm, no load steps) may take before it is rejected
TRIAL_ITERATIONS = 25
#: converged when the objective falls by less than STALL_DROP over STALL_WINDOW iterations
STALL_WINDOW = 5
STALL_DROP = 0.01
#: residual RMS below which a minimum is not worth leaving (0.01 % of L, or of k_ref)
EXACT = 1e-4
#: sweeps of 90-degree angle flips after local minima (see FitRun.escape)
MAX_ESCAPES = 3
_PIXELS = re.compile(r"/plies/(0|[1-9][0-9]*)/fibers/angles(/.*)?")


class _Cancelled(Exception):
    pass


class _Stop(Exception):
    def __init__(self, why: str):
        self.why = why


class _Converged(_Stop):
    pass


@dataclass
class _Scene:
    """One scene of the fit and what is kept between its forward solves."""

    raw: dict
    objective: SurfaceObjective | CurvatureObjective
    pixel_plies: list
    anchor: Result | None = None  # the last accepted one (warm start, branch reference)
    fmap: FieldMap | None = None
    mesh: tuple | None = None  # (rest, faces) of the first solve


@dataclass
class _Eval:
    """The forward solves of all scenes at one parameter vector."""

    p: np.ndarray
    ok: bool = True
    reason: str = ""
    scenes: list = field(default_factory=list)
    results: list = field(default_factory=list)
    setups: list = field(default_factory=list)
    parts: list = field(default_factory=list)  # SurfaceEval or summary residuals
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    objective: float = math.inf
    shape_errors: list = field(default_factory=list)
    jacobian: np.ndarray | None = None


def _diagonal(raw: dict) -> float:
    from ..geometry.panel import panel_polygon
    from ..scene.checks import parse_scene

    x0, y0, x1, y1 = panel_polygon(parse_scene(raw)).bounds
    return float(math.hypot(x1 - x0, y1 - y0))


def _freeze_mesh_size(raw: dict) -> None:
    """Give ``raw`` the explicit mesh size its start gets: a preset's (or target_error's)
    size follows the plies' curvature (:mod:`solver.mesh_size`), which a fit changes."""
    from ..mesh_size import mesh_size

    try:
        h = mesh_size(raw).size
    except SceneError:  # the first forward solve reports it
        return
    mesh = dict(raw.get("mesh") or {})
    for k in ("preset", "target_error"):
        mesh.pop(k, None)
    raw["mesh"] = dict(mesh, size=h)


def _distinct(a: np.ndarray) -> np.ndarray:
    """``a`` with equal neighbours (rows or columns) moved apart by 1e-9 degree steps."""
    if a.ndim != 2:
        return a
    eq = np.any(a[:, 1:] == a[:, :-1]) or np.any(a[1:] == a[:-1])
    if not eq:
        return a
    return a + 1e-9 * np.arange(1, a.size + 1, dtype=float).reshape(a.shape)


class FitRun:
    """State of one fit: the scenes, counters, the cache of evaluations, the history.

    :func:`fit` drives it; tests and benches probe it: ``evaluate(p)`` (forward solves at
    the flat parameter vector ``p``), ``gradient(ev)`` (adjoint), ``jacobian(ev)``
    (tangents), ``accept(ev, None)`` (make ``ev`` the warm start of what follows).
    """

    def __init__(self, problem: FitProblem, params: list[Parameter], *, progress, cancel,
                 limits, max_vertices):
        self.problem, self.params = problem, params
        self.opts = problem.options
        self.progress, self.cancel = progress, cancel
        self.limits, self.max_vertices = limits, max_vertices
        self.t0 = time.perf_counter()
        self.n = sum(p.size for p in params)
        self.p0 = np.concatenate([p.start for p in params])
        self.scale = np.concatenate([np.full(p.size, self._scale(p)) for p in params])
        self.scenes: list[_Scene] = []
        for raw, target in zip(problem.raw_scenes, problem.targets, strict=True):
            raw = copy.deepcopy(raw)
            if isinstance(raw.get("mesh"), dict) and raw["mesh"].get("estimate_error"):
                raw["mesh"]["estimate_error"] = False  # no companion solves inside a fit
            diag = _diagonal(raw)
            obj = (SurfaceObjective(target, diag) if isinstance(target, SurfaceTarget)
                   else CurvatureObjective(target, diag))
            plies = sorted({int(m.group(1)) for p in params
                            if (m := _PIXELS.fullmatch(p.path))})
            self.scenes.append(_Scene(raw, obj, plies))
        self.n_residuals = sum(s.objective.n_residuals for s in self.scenes)
        self.forward_solves = 0
        self.tangent_solves = 0
        self.adjoint_solves = 0
        self.rejected = 0
        self.rejected_since = 0
        self.reasons: list[str] = []
        self.iterations = -1
        self.history: list[dict] = []
        self.best: _Eval | None = None
        self._accepted: _Eval | None = None
        self.window = 0  # history index where the current inner run began
        self.escapes = 0
        self._cache: dict[bytes, _Eval] = {}

    @staticmethod
    def _scale(p: Parameter) -> float:
        if p.quantity == "angle":
            return ANGLE_SCALE
        mag = float(np.max(np.abs(p.start)))
        if mag > 0:
            return RELATIVE_SCALE * mag
        width = float(p.upper[0] - p.lower[0])
        return RELATIVE_SCALE * 0.5 * width if math.isfinite(width) else 1.0

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the optimizer's variables z = (p - p0) / scale (periodic angles: none)."""
        lo = np.concatenate([np.where(p.periodic, -np.inf, p.lower) for p in self.params])
        hi = np.concatenate([np.where(p.periodic, np.inf, p.upper) for p in self.params])
        return (lo - self.p0) / self.scale, (hi - self.p0) / self.scale

    def z0(self) -> np.ndarray:
        """The start in the optimizer's variables, strictly inside finite bounds (the
        trust-region reflective method needs it): 0 unless the start is on a bound."""
        lo, hi = self.bounds()
        pad = 1e-10
        return np.clip(np.zeros(self.n), lo + pad, hi - pad)

    def p_of(self, z: np.ndarray) -> np.ndarray:
        return self.p0 + np.asarray(z, dtype=float) * self.scale

    # -- values and scenes --------------------------------------------------------------
    def values(self, p: np.ndarray) -> dict:
        return {prm.path: prm.value(p) for prm in self.params}

    def scene_at(self, s: _Scene, p: np.ndarray) -> dict:
        sc = copy.deepcopy(s.raw)
        for prm in self.params:
            pointer.set(sc, prm.path, prm.value(p))
        for ply in s.pixel_plies:
            fib = sc["plies"][ply]["fibers"]
            fib["angles"] = _distinct(np.asarray(fib["angles"], dtype=float)).tolist()
        return sc

    # -- forward ------------------------------------------------------------------------
    def evaluate(self, p: np.ndarray, *, trial: bool = True) -> _Eval:
        """Forward solves of every scene at ``p``; a ``trial`` solve is plain Newton from
        the anchor with at most TRIAL_ITERATIONS iterations (else load steps are allowed)."""
        key = np.asarray(p, dtype=float).tobytes()
        if key in self._cache:
            return self._cache[key]
        ev = _Eval(np.array(p, dtype=float))
        res_parts: list[np.ndarray] = []
        shape_errors: list[float | None] = []
        for k, s in enumerate(self.scenes):
            if self.cancel is not None and self.cancel():
                raise _Cancelled
            if self.forward_solves >= self.opts.max_forward_solves:
                raise _Stop(f"the forward-solve limit ({self.opts.max_forward_solves}) is "
                            "reached")
            sc = self.scene_at(s, p)
            ev.scenes.append(sc)
            quick = trial and s.anchor is not None
            if quick:  # a trial: plain Newton from the anchor, or rejected
                solver_opts = sc.setdefault("solver", {})
                solver_opts["max_iterations"] = min(int(solver_opts.get("max_iterations", 200)),
                                                    TRIAL_ITERATIONS)
            try:
                res = simulate(sc, start=s.anchor, cancel=self.cancel,
                               max_vertices=self.max_vertices, limits=self.limits,
                               continuation=not quick)
            except SceneError as exc:
                ev.ok, ev.reason = False, f"scenes[{k}] is not valid there ({exc.message})"
                break
            self.forward_solves += 1
            if res.status == "cancelled":
                raise _Cancelled
            ev.results.append(res)
            if res.status != "converged":
                ev.ok = False
                ev.reason = f"scenes[{k}] did not converge ({res.message})"
            elif s.anchor is not None and self._curved(s):
                # the warm start may pick the cold start: judge the branch here, always
                branch = branch_report(s.anchor.warm_start(), res.summary.model_dump())
                if branch["branch"] == "switched":
                    ev.ok = False
                    ev.reason = (f"scenes[{k}] landed on another branch (its dominant "
                                 f"curvature turned {branch['dominant_turn_deg']:.0f} degrees "
                                 "or changed sign)")
            xm = res.mesh.vertices
            faces = res.mesh.faces
            if s.mesh is None:
                s.mesh = (res.mesh.rest.copy(), faces.copy())
            elif not (np.array_equal(s.mesh[0], res.mesh.rest)
                      and np.array_equal(s.mesh[1], faces)):
                raise RuntimeError(f"the mesh of scenes[{k}] changed during the fit")
            if isinstance(s.objective, SurfaceObjective):
                part = s.objective.evaluate(vertices=xm, faces=faces)
                res_parts.append(part.residuals)
                shape_errors.append(part.shape_error)
                ev.parts.append(part)
            else:
                summ = res.summary.model_dump()
                r = s.objective.residuals(summ)
                res_parts.append(r)
                shape_errors.append(None)
                ev.parts.append(r)
            if not ev.ok:
                break
        if ev.ok:
            ev.residuals = np.concatenate(res_parts)
            ev.objective = float(ev.residuals @ ev.residuals)
            ev.shape_errors = shape_errors
        else:
            self.rejected += 1
            self.rejected_since += 1
            self.reasons.append(ev.reason)
            if len(ev.parts) == len(self.scenes):
                r = np.concatenate(res_parts)
                ev.objective = float(r @ r)
        self._cache[key] = ev
        while len(self._cache) > 8:
            self._cache.pop(next(iter(self._cache)))
        return ev

    def exact(self) -> bool:
        """The best residual is negligible: no other minimum can be better."""
        return self.best is not None and math.sqrt(self.best.objective) <= EXACT

    def escape(self) -> bool:
        """Leave a local minimum of the periodic angles: at a fiber angle 90 degrees off
        its target the objective's slope in it vanishes (the ply's natural curvature is
        a function of twice the angle, and that one is at the far side of its circle), so
        a gradient method stays there. Try each angle turned by 90 degrees (one forward
        trial solve each), keep the flips that lower the objective (all of
        them together if that is better than the best one alone) and restart from there.
        Returns False when no flip helps (or after MAX_ESCAPES sweeps)."""
        best = self.best
        angles = [j for prm in self.params if prm.periodic
                  for j in range(prm.offset, prm.offset + prm.size)]
        if best is None or not angles or self.escapes >= MAX_ESCAPES:
            return False
        self.escapes += 1
        gains = []
        for j in angles:
            p = best.p.copy()
            p[j] += 90.0
            ev = self.evaluate(p)
            if ev.ok and ev.objective < best.objective * (1.0 - 1e-3):
                gains.append((ev.objective, j, ev))
        if not gains:
            return False
        gains.sort(key=lambda g: g[0])
        chosen = gains[0][2]
        if len(gains) > 1:
            p = best.p.copy()
            p[[j for _, j, _ in gains]] += 90.0
            ev = self.evaluate(p)
            if ev.ok and ev.objective < chosen.objective:
                chosen = ev
        self.p0 = chosen.p.copy()
        self.window = len(self.history)
        self.accept(chosen, None)
        return True

    @staticmethod
    def _curved(s: _Scene) -> bool:
        """Whether the anchor is curved enough for its branch to mean something: a
        dominant curvature of at least 1 / L (bistable panels are far more curved; a
        nearly flat panel's principal direction turns freely)."""
        if s.anchor is None:
            return False
        summ = s.anchor.summary
        k = max(abs(summ.k1), abs(summ.k2))
        return k * s.objective.diagonal >= 1.0

    def setups(self, ev: _Eval) -> list[Setup]:
        """The models of an evaluation's scenes (for the derivatives), built once."""
        if not ev.setups:
            for s, sc in zip(self.scenes, ev.scenes, strict=True):
                st = prepare(sc, max_vertices=self.max_vertices, limits=self.limits)
                if s.fmap is None:
                    s.fmap = field_map(scene=sc, params=self.params, values=ev.p,
                                       mesh=st.mesh, fields=st.fields)
                ev.setups.append(st)
        return ev.setups

    def accept(self, ev: _Eval, gradient_norm: float | None) -> None:
        """An accepted iterate: the warm starts and alignments follow it; history."""
        if ev is self._accepted:  # a restart's start, accepted already
            return
        self._accepted = ev
        self.iterations += 1
        self.rejected_since = 0
        for s, res, part in zip(self.scenes, ev.results, ev.parts, strict=True):
            s.anchor = res
            if isinstance(s.objective, SurfaceObjective):
                s.objective.accept(part)
        if self.best is None or ev.objective <= self.best.objective:
            self.best = ev
        se = [e for e in ev.shape_errors if e is not None]
        item = dict(iteration=self.iterations, objective=ev.objective,
                    gradient_norm=None if gradient_norm is None else float(gradient_norm),
                    forward_solves=self.forward_solves,
                    shape_error=max(se) if se else None)
        self.history.append(item)
        if self.progress is not None:
            self.progress(dict(item, elapsed_s=time.perf_counter() - self.t0))
        if self.iterations >= self.opts.max_iterations:
            raise _Stop(f"the iteration limit ({self.opts.max_iterations}) is reached")
        if len(self.history) - self.window > STALL_WINDOW:
            before = self.history[-1 - STALL_WINDOW]["objective"]
            if before - ev.objective <= STALL_DROP * before:
                raise _Converged(f"the objective fell by less than {100 * STALL_DROP:g} % "
                                 f"over the last {STALL_WINDOW} iterations")

    # -- derivatives --------------------------------------------------------------------
    def _tangents(self, s: _Scene, st: Setup, res) -> np.ndarray:
        sens = Sensitivity(st, res.warm_start().x)
        assert s.fmap is not None
        self.tangent_solves += self.n
        return sens.tangents(s.fmap)[:, : st.model.n_mesh]

    def jacobian(self, ev: _Eval) -> np.ndarray:
        """d residuals / dp (n_residuals, n), computed once per evaluation."""
        if ev.jacobian is not None:
            return ev.jacobian
        blocks = []
        for s, st, res, part in zip(self.scenes, self.setups(ev), ev.results, ev.parts,
                                    strict=True):
            T = self._tangents(s, st, res)
            xm = res.mesh.vertices
            if isinstance(s.objective, SurfaceObjective):
                blocks.append(s.objective.jacobian(part, vertices=xm, faces=res.mesh.faces,
                                                   tangents=T))
            else:
                def summary_of(x, st=st):
                    return analyze(x, st.model, st.panel).summary
                blocks.append(s.objective.jacobian(summary_of, vertices=xm, tangents=T))
        ev.jacobian = np.vstack(blocks)
        return ev.jacobian

    def gradient(self, ev: _Eval) -> np.ndarray:
        """d objective / dp (n,): the adjoint for surface targets, tangents for curvature."""
        g = np.zeros(self.n)
        for s, st, res, part in zip(self.scenes, self.setups(ev), ev.results, ev.parts,
                                    strict=True):
            xm = res.mesh.vertices
            if isinstance(s.objective, SurfaceObjective):
                sens = Sensitivity(st, res.warm_start().x)
                dJ = np.zeros((st.model.system.n, 3))
                dJ[: st.model.n_mesh] = s.objective.gradient(part, faces=res.mesh.faces,
                                                             n=st.model.n_mesh)
                assert s.fmap is not None
                g += sens.adjoint_gradient(dJ, s.fmap)
                self.adjoint_solves += 1
            else:
                T = self._tangents(s, st, res)

                def summary_of(x, st=st):
                    return analyze(x, st.model, st.panel).summary
                Jc = s.objective.jacobian(summary_of, vertices=xm, tangents=T)
                g += 2.0 * Jc.T @ part
        return g


def fit(problem, *, progress=None, cancel=None, limits=None,
        max_vertices: int | None = None) -> FitResult:
    """Fit scene values (fiber angles, shrinkages, moduli, thicknesses) to targets.

    Parameters
    ----------
    problem : dict or FitProblem
        ``{"version": 1, "scenes": [...], "targets": [...], "vary": [...], "options":
        {...}}`` (docs/fit.md).
    progress : callable, optional
        ``progress(info)`` after every accepted iteration; ``info`` has ``iteration``,
        ``objective``, ``gradient_norm``, ``forward_solves``, ``shape_error``,
        ``elapsed_s``.
    cancel : callable, optional
        Polled before every forward solve and inside each; True stops the fit (status
        "cancelled", the best values so far).
    limits : solver.scene.limits.Limits, optional
        Size limits of every scene.
    max_vertices : int, optional
        Vertex limit of every scene's mesh.

    Returns
    -------
    FitResult

    Raises
    ------
    SceneError
        For a bad problem, with the path from the problem's top level.
    """
    prob, params = load_problem(problem, limits=limits)
    run = FitRun(prob, params, progress=progress, cancel=cancel, limits=limits,
               max_vertices=max_vertices)
    method = prob.options.method
    status, why = "converged", ""
    ev0 = None
    try:
        ev0 = run.evaluate(run.p_of(run.z0()))
        if not ev0.ok:
            return _finish(run, ev0, "stalled", f"the start is not usable: {ev0.reason}")
        inner = _least_squares if method == "least_squares" else _lbfgsb
        while True:
            try:
                status, why = inner(run)
            except _Converged as stop:
                status, why = "converged", stop.why
            if status != "converged" or run.exact() or not run.escape():
                break
    except _Cancelled:
        status, why = "cancelled", "cancelled"
    except _Stop as stop:
        status, why = "max_iterations", stop.why
    best = run.best if run.best is not None else ev0
    if best is None:  # stopped before the start's solves ended
        best = _Eval(run.p0.copy(), ok=False, reason=why,
                     scenes=[run.scene_at(s, run.p0) for s in run.scenes])
    return _finish(run, best, status, why)


def _least_squares(run: FitRun) -> tuple[str, str]:
    tol = run.opts.tolerance
    scale = run.scale
    lo, hi = run.bounds()
    z0 = run.z0()
    # scipy's gtol is absolute: make it relative to the start's gradient
    ev0 = run.evaluate(run.p_of(z0))
    g0 = float(np.max(np.abs((run.jacobian(ev0) * scale[None, :]).T @ ev0.residuals)))

    def fun(z):
        ev = run.evaluate(run.p_of(z))
        return ev.residuals if ev.ok else np.full(run.n_residuals, np.nan)

    def jac(z):
        ev = run.evaluate(run.p_of(z))
        Jz = run.jacobian(ev) * scale[None, :]
        run.accept(ev, float(np.linalg.norm(2.0 * Jz.T @ ev.residuals)))
        return Jz

    sol = least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                        ftol=tol, xtol=tol, gtol=max(tol * g0, 1e-300),
                        max_nfev=max(2, run.opts.max_forward_solves // len(run.scenes) + 1))
    if sol.status > 0:
        if run.rejected_since >= 3:
            return "stalled", ("the steps kept failing: " + run.reasons[-1])
        return "converged", {1: "the gradient vanished", 2: "the objective stopped falling",
                             3: "the step became negligible",
                             4: "the objective and the step stopped changing"}[sol.status]
    if sol.status == 0:
        return "max_iterations", "the evaluation limit is reached"
    return "stalled", sol.message


def _lbfgsb(run: FitRun) -> tuple[str, str]:
    tol = run.opts.tolerance
    scale = run.scale
    lo, hi = run.bounds()
    bounds = [(a if math.isfinite(a) else None, b if math.isfinite(b) else None)
              for a, b in zip(lo, hi, strict=True)]
    z0 = run.z0()
    last: dict = {"f": math.inf, "g": np.zeros(run.n)}
    # scipy's ftol and gtol are absolute below 1: the objective is divided by its start
    # value, and the gradient tolerance is relative to the start's gradient
    ev0 = run.evaluate(run.p_of(z0))
    f0 = max(ev0.objective, 1e-300)
    g0 = float(np.max(np.abs(run.gradient(ev0) * scale))) / f0

    def fg(z):
        ev = run.evaluate(run.p_of(z))
        if not ev.ok:  # rejected: a value above the anchor's makes the line search back off
            return 4.0 * last["f"] + 1.0, last["g"]
        g = run.gradient(ev) * scale
        if run.iterations < 0:
            run.accept(ev, float(np.linalg.norm(g)))
        last["f"], last["g"] = ev.objective / f0, g / f0
        return last["f"], last["g"]

    def callback(intermediate_result):
        ev = run.evaluate(run.p_of(intermediate_result.x))
        run.accept(ev, float(np.linalg.norm(last["g"]) * f0))

    sol = minimize(fg, z0, jac=True, method="L-BFGS-B", bounds=bounds, callback=callback,
                   options=dict(maxiter=run.opts.max_iterations, ftol=tol,
                                gtol=max(tol * g0, 1e-300),
                                maxfun=run.opts.max_forward_solves))
    if sol.success:
        return "converged", str(sol.message).lower()
    if run.rejected_since >= 3:
        return "stalled", ("the steps kept failing: " + run.reasons[-1])
    msg = str(sol.message)
    if "LIMIT" in msg.upper() or "MAX" in msg.upper():
        return "max_iterations", msg.lower()
    return "stalled", msg.lower()


def _realign(run: FitRun, ev: _Eval) -> None:
    """The returned shapes' alignments searched afresh from every start (the fit's own
    followed its last one and may sit in a worse local optimum): the reported shape errors
    and objective are then the best alignment's."""
    if not ev.ok:
        return
    changed = False
    for k, (s, res) in enumerate(zip(run.scenes, ev.results, strict=True)):
        if isinstance(s.objective, SurfaceObjective):
            fresh = s.objective.evaluate(vertices=res.mesh.vertices, faces=res.mesh.faces,
                                         search=True)
            if fresh.value < ev.parts[k].value:
                ev.parts[k], ev.shape_errors[k] = fresh, fresh.shape_error
                changed = True
    if changed:
        ev.residuals = np.concatenate([p.residuals if isinstance(p, SurfaceEval) else p
                                       for p in ev.parts])
        ev.objective = float(ev.residuals @ ev.residuals)


def _finish(run: FitRun, ev: _Eval, status: str, why: str) -> FitResult:
    _realign(run, ev)
    se = [e for e in ev.shape_errors if e is not None] if ev.ok else []
    worst = math.sqrt(max(ev.objective, 0.0)) if math.isfinite(ev.objective) else math.inf
    matched = ev.ok and worst <= MATCHED
    its = max(run.iterations, 0)
    head = {"converged": f"converged in {its} iterations ({why})",
            "max_iterations": f"stopped after {its} iterations: {why}",
            "stalled": f"stalled after {its} iterations: {why}",
            "cancelled": f"cancelled after {its} iterations"}[status]
    parts = [head, f"{run.forward_solves} forward solves"]
    if se:
        parts.append(f"shape error {100 * max(se):.3g} % of the panel diagonal")
    if math.isfinite(ev.objective):
        parts.append(f"objective {ev.objective:.3g}")
    if ev.ok:
        parts.append("the target is matched" if matched else
                     "the target is not reached (the best values found are returned)")
    if run.rejected:
        parts.append(f"{run.rejected} trial steps rejected (last: {run.reasons[-1]})")
    return FitResult(
        status=status, message="; ".join(parts), iterations=its,
        forward_solves=run.forward_solves,
        objective=float(ev.objective) if math.isfinite(ev.objective) else None,
        shape_error=max(se) if se else None, values=run.values(ev.p), scenes=ev.scenes,
        results=ev.results, history=run.history, shape_errors=ev.shape_errors,
        method=run.opts.method, elapsed_s=time.perf_counter() - run.t0,
        diagnostics=dict(tangent_solves=run.tangent_solves, adjoint_solves=run.adjoint_solves,
                         rejected_steps=run.rejected, parameters=run.n,
                         residuals=run.n_residuals),
        x=np.array(ev.p))
