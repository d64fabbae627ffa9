"""Sparse Newton minimization with a stability check at the end.

:func:`minimize` iterates:

1. Converged? The residual (below) is under the tolerance or at the round-off floor.
   Such a point must also be stable: the exact Hessian with the held DOFs decoupled
   factors as positive definite. A saddle is left along its direction of most negative
   curvature and the iteration goes on (:mod:`solver.core.stability`).
2. Direction: the Newton step of the exact Hessian where that is positive definite,
   which gives quadratic convergence near a minimum; otherwise of the exact Hessian with
   a tiny shift (a soft mode near a bifurcation), of its element-wise PSD projection,
   then of the projection plus a growing diagonal shift (:mod:`solver.core.direction`). Dirichlet DOFs and the rigid modes of a free body are
   held fixed in every step (:mod:`solver.core.constraints`).
3. Line search: backtracking (Armijo) on the energy; a non-finite energy is a rejection,
   and a model whose step is rejected is replaced by the next one
   (:mod:`solver.core.linesearch`). A step cut to a quarter or less is also tried damped
   (the same model plus a diagonal shift), and the lower energy wins; a convexified
   model's full step that points the way of the previous step is extrapolated.
4. Update, and assemble energy, gradient and exact Hessian at the new iterate (the
   sparsity pattern is built once and reused).

Residual. ``residual = ||grad E||_2 / F`` where ``F`` is a force scale: by default the
root-sum-square of all element forces, sqrt(sum_e |g_e|^2), at the start configuration
(an internal force of the problem itself, so the ratio is free of units, and nearly
free of mesh size since both norms scale alike under refinement). A caller that knows a
better physical scale passes ``force_scale``. The gradient components of Dirichlet DOFs
are reactions, not out-of-balance forces, and are left out.

Round-off floor. Element forces carry round-off of about eps * |H_e| * diam_e; their
root-sum-square (times 100) is the smallest net force that means anything. A residual
at or below that floor also counts as converged (the message says so): stiffness
contrasts of 1e6 put the floor above a tolerance of 1e-8.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .certificate import Certificate, PrincipalBlocks
from .constraints import constrain, held_dofs, rigid_vertices
from .direction import EXACT_SHIFT_MAX, EXACT_SHIFT_MIN, descent_direction, model_hessians, shifted
from .gauge import ReducedFactorizer
from .linalg import Factorizer, NotPositiveDefinite
from .linesearch import backtrack_curve
from .stability import escape_saddle, is_positive_definite
from .system import Assembly, System
from .threads import with_solver_threads

STATUSES = ("converged", "max_iterations", "stalled", "cancelled")
MAX_MODELS = 25  # model Hessians tried per iteration before the solver gives up
MAX_ESCAPES = 5  # saddle escapes before a saddle is reported as the end point
FLOOR_FACTOR = 100.0  # round-off floor = FLOOR_FACTOR * the net-force noise of the assembly
# Damped retry of a cut step (_damped) and extrapolation of aligned steps (_aligned); the
# values were measured on bench/slender.py, bench/hanging_net.py and a family of 12
# hanging nets (45 x 45 at rest 0.97: 25 -> 18 iterations; see docs/model.md); ALIGN_COS
# 0.95 extrapolated too often on slender panels at the default mesh (plate100 13 -> 18):
DAMP_CUT = 0.25  # a step accepted at this length or shorter is also tried damped
DAMP_START = 1e-4  # first damping shift, times the mean |diagonal| of the model (1e-3: worse)
DAMP_TRIES = 3  # shifts tried, tenfold apart, while the damped step is cut too
ALIGN_COS = 0.98  # cosine to the previous step above which a step is "the same way"
# A crawl (minimize(max_crawl=...)): exact-Hessian steps cut this short. On bench/slender.py
# at preview the panels that converge in 5-19 iterations cut at most one such step; those
# that walk a curved valley for 41-338 iterations cut one every second iteration:
CRAWL_CUT = 0.125


@dataclass
class MinimizeResult:
    """Outcome of :func:`minimize`; field names follow ``scipy.optimize.OptimizeResult``.

    Lengths are in the unit of ``X0`` and energies in the unit of the system's terms;
    forces are energy per length.

    Attributes
    ----------
    x : ndarray, shape (n, 3)
        Final configuration, one row per vertex. On success the converged iterate;
        otherwise the lowest-energy iterate with finite energy and gradient.
    success : bool
        ``status == "converged"``.
    status : str
        One of :data:`STATUSES`: ``"converged"`` (residual within ``tol`` or the
        round-off floor, and stable unless ``check_stability=False``),
        ``"max_iterations"``, ``"stalled"`` (no descent step, a saddle that could not be
        left, a non-finite gradient, or stagnation at round-off) or ``"cancelled"``.
    message : str
        Human-readable account: a headline, then ``"; "``-separated notes (saddle
        escapes, round-off floor, cause of a stall).
    nit : int
        Iterations taken: Newton steps plus saddle-escape steps.
    fun : float
        Energy at ``x``, scipy's name; the same value as ``energy``.
    energy : float
        Total energy at ``x`` (nan if the start energy is not finite).
    residual : float
        Scaled residual ``||grad E||_2 / force_scale`` at ``x``, gradient components
        of the ``fixed`` DOFs left out; dimensionless (inf for a non-finite start).
    history : list of dict
        One entry per iteration, the start as iteration 0 (empty for a non-finite
        start): ``iteration`` (int), ``energy`` (float), ``residual`` (float), ``step``
        (float, line-search step length, above 1 when extrapolated, 1.0 for a saddle
        escape, 0.0 at the start) and ``regularization`` (str: the model Hessian of the
        step, ``"none"`` for the exact one, ``"psd"``, ``"psd+shift(mu)"``,
        ``"none+shift(mu)"`` (the exact one with a tiny shift, see
        :mod:`solver.core.direction`), ``"none+damped(mu)"`` or ``"psd+damped(mu)"`` (the
        damped retry of a cut step, see :func:`minimize`), or ``"saddle-escape"``).
    force_scale : float
        Force scale F of the residual (energy / length; 1.0 for a non-finite start).
    stable : bool or None
        Result of the last stability check: True if the exact Hessian (held DOFs and
        rigid modes removed) is positive definite or only semidefinite, False at a
        saddle; None if no check was made.
    n_factorizations : int
        Sparse factorizations attempted, including rejected models and stability checks.
    n_corrected : int
        Steps taken along the second-order corrected curve (see :func:`minimize`).
    n_certified : int
        Exact models not factored because a principal submatrix showed them indefinite
        (:mod:`solver.core.certificate`; tried after an iterate whose step was not the
        exact Hessian's).
    timing : dict of str to float
        Wall time in seconds: ``assembly_s``, ``factor_s`` (building and factoring
        models), ``solve_s``, ``line_search_s``, ``stability_s`` (checks and saddle
        escapes) and ``total_s`` (absent when the start is not finite).
    terms : dict
        Per energy term at ``x``: name -> ``{"energy": float, "elements": int,
        "time_s": float}`` (time of that term's last assembly, seconds).
    crawled : bool
        Stopped ("stalled") for crawling (``max_crawl``).
    """

    x: np.ndarray
    success: bool
    status: str
    message: str
    nit: int
    energy: float
    residual: float
    history: list = field(default_factory=list)
    force_scale: float = 1.0
    stable: bool | None = None
    n_factorizations: int = 0
    n_corrected: int = 0
    n_certified: int = 0
    timing: dict = field(default_factory=dict)
    terms: dict = field(default_factory=dict)
    crawled: bool = False

    @property
    def fun(self) -> float:
        """Energy at ``x`` (``scipy.optimize.OptimizeResult.fun``); equals ``energy``."""
        return self.energy


@with_solver_threads
def minimize(system: System, X0, *, tol: float = 1e-8, max_iter: int = 200, callback=None,
             force_scale: float | None = None, fixed=None, hessian: str = "exact",
             linear_solver: str = "auto", check_stability: bool = True,
             max_crawl: int | None = None) -> MinimizeResult:
    """Minimize the system's energy from ``X0`` with a globalized sparse Newton method.

    Parameters
    ----------
    system : System
    X0 : array (n, 3)
        Start configuration.
    tol : float
        Target for the scaled residual (see module docstring), default 1e-8.
    max_iter : int
        Newton iteration limit, default 200.
    callback : callable, optional
        ``callback(info)`` with a dict (``iteration``, ``energy``, ``residual``, ``x``, ...)
        after every iteration. Returning ``True`` or raising ``StopIteration`` cancels.
    force_scale : float, optional
        Force scale F of the residual; default: element-force norm at ``X0``.
    fixed : bool array (n, 3), optional
        DOFs held at their ``X0`` values (Dirichlet conditions).
    hessian : {"exact", "projected"}
        "exact" (default) uses the exact Hessian wherever it is positive definite;
        "projected" always projects element Hessians (for comparison benchmarks).
    linear_solver : {"auto", "cholmod", "superlu"}
    check_stability : bool
        Require a positive definite exact Hessian at the end (default True).
    max_crawl : int, optional
        Stop ("stalled") once this many steps of the exact Hessian (positive definite
        there) were cut to ``CRAWL_CUT`` or less: the iterates then zig-zag along a
        curved valley (a long path; a caller that can change the problem, e.g.
        :func:`solver.core.continuation.solve`, does better than following it). None
        (default) never stops for that.

    Returns
    -------
    MinimizeResult

    Notes
    -----
    Two step controls on top of the model sequence, both measured on the hanging net
    (``bench/hanging_net.py``) and the slender panels (``bench/slender.py``):

    - Damped retry. A step the line search cut to ``DAMP_CUT`` of the model's step or
      less says the model is poor that far out (soft modes of a hanging net, a panel
      turning). The same model plus ``mu I`` (Levenberg-Marquardt: the soft components
      shrink, the step turns toward the gradient) is factored and line-searched too,
      ``mu`` from ``DAMP_START`` times the mean diagonal (or a tenth of the last shift
      that won) up tenfold while its step is cut as well, and the lower energy of all is
      taken: a line search that falls back on a trust-region-like step when the model
      fails (Nocedal and Yuan, "Combining trust region and line search techniques",
      1998; More, "The Levenberg-Marquardt algorithm: implementation and theory", 1978).
      Costs factorizations only in cut iterations; a full step never triggers it, so the
      quadratic end is kept.
    - Extrapolation. A convexified model (projection or shift) is stiffer than the
      energy where elements are compressed, and its steps then crawl in one direction:
      on the net, consecutive projected steps had cosines 0.93-0.998 and lengths falling
      by 0.7 per step, the energy along each falling to 2-4 times its length. When such
      a step (cosine to the previous step above ``ALIGN_COS``) is accepted in full, the
      line search extrapolates (:func:`solver.core.linesearch.backtrack_curve`). Never
      for the exact Hessian's step, whose unit length gives quadratic convergence.
    """
    t_start = time.perf_counter()
    x, run = _setup(system, X0, fixed, hessian, linear_solver)
    asm = run.assemble(x)
    if not _finite(asm):
        return _nonfinite_start(x, asm, run.timing)
    run.F = _force_scale(force_scale, asm)
    r, g = run.residual(asm)
    history = [_entry(0, asm, r, 0.0, "none")]
    status, stable = None, None
    notes: list[str] = []
    nit = escapes = crawls = 0
    crawled = False
    mu_last = 0.0  # shift of the last accepted shifted step: where the next shifts start
    prev_step = None  # the last accepted Newton step (3n,); None at the start, after escapes
    watch = _Watch(best=(asm.energy, x.copy(), asm), stagnation=_Stagnation(r),
                   callback=callback)

    while True:
        if _converged(r, tol, run.floor(asm), notes):
            verdict = _check_stationary(run, x, asm, check_stability, escapes,
                                        escapes < MAX_ESCAPES and nit < max_iter, notes)
            stable, status = verdict.stable, verdict.status
            if status is not None:
                break
            assert verdict.x is not None  # no status: the verdict escaped a saddle
            x, escapes, nit = verdict.x, escapes + 1, nit + 1
            prev_step = None
            asm = run.assemble(x)
            r, g = run.residual(asm)
            history.append(_entry(nit, asm, r, 1.0, "saddle-escape"))
            continue
        if nit >= max_iter:
            status = "max_iterations"
            break
        step = _newton_step(run, x, asm, g, r < 1e3 * tol, mu_last, hessian == "exact",
                            prev_step)
        if step is None:
            status = "stalled"
            notes.append("no model Hessian gave a step that lowers the energy")
            break
        mu_last = _remember_shift(mu_last, step.mu, step.alpha)
        prev_step = (step.x - x).reshape(-1)
        E_prev, x = asm.energy, step.x
        asm = run.assemble(x)
        nit += 1
        if not _finite(asm):
            status = "stalled"
            notes.append("non-finite gradient after a step")
            _, x, asm = watch.best
            break
        r, g = run.residual(asm)
        history.append(_entry(nit, asm, r, step.alpha, step.regularization))
        stop = watch.after_step(x, asm, r, E_prev, history[-1])
        if stop is not None:
            status = stop[0]
            notes.append(stop[1])
            break
        crawls += step.regularization.startswith("none") and step.alpha <= CRAWL_CUT
        if max_crawl is not None and crawls >= max_crawl and r > max(tol, run.floor(asm)):
            status, crawled = "stalled", True
            notes.append(f"crawling: {crawls} exact Newton steps were cut to "
                         f"{CRAWL_CUT:g} or less (a curved valley)")
            break

    if status != "converged" and watch.best[0] < asm.energy:
        _, x, asm = watch.best
        r, g = run.residual(asm)
    run.timing["total_s"] = time.perf_counter() - t_start
    return MinimizeResult(x=x, success=status == "converged", status=status,
                          message=_message(status, stable, nit, r, tol, max_iter, notes),
                          nit=nit, energy=float(asm.energy), residual=r, history=history,
                          force_scale=run.F, stable=stable,
                          n_factorizations=run.fac.n_factorizations,
                          n_corrected=run.corrected, n_certified=run.certified,
                          timing=run.timing,
                          terms=asm.terms, crawled=crawled)


# -- setup ------------------------------------------------------------------------------


@dataclass
class _Run:
    """What stays fixed during one call of :func:`minimize`."""

    system: System
    fac: Factorizer
    fixed_mask: np.ndarray  # (3n,) bool, vertex-major (DOF 3*v + c): Dirichlet DOFs
    modes: str  # rigid modes removed by the step constraint: "rigid", "vertical", "none"
    rigid_verts: tuple[int, int, int] | None  # 3-2-1 vertices, None if no mode is removed
    timing: dict  # wall seconds per phase, see MinimizeResult.timing
    F: float = 1.0  # force scale of the residual
    damp: float = 0.0  # shift of the last damped retry that won (see _damped)
    exact_shift: float = EXACT_SHIFT_MIN  # the exact Hessian's next shift (_next_exact_shift)
    corrected: int = 0  # steps taken along the second-order corrected curve
    certify: bool = False  # the last step was not the exact Hessian's: certify it first
    certified: int = 0  # exact models ruled out by a certificate, not factored
    blocks: PrincipalBlocks | None = None  # the certificate's gather (one pattern per run)

    def certificate(self, fac: Factorizer | ReducedFactorizer, H) -> tuple[Certificate, float]:
        """The principal-submatrix certificate (:mod:`solver.core.certificate`) of the
        model ``H`` in the coordinates ``fac`` factors, and v^T M v for its vector v, where
        M is what a diagonal shift of ``H`` adds there (I, or T^T T in reduced ones)."""
        A = fac.reduced(H) if isinstance(fac, ReducedFactorizer) else H
        if self.blocks is None or self.blocks.key != (A.shape, A.nnz):
            gauge = self.system.gauge
            groups = (gauge.principal_groups() if isinstance(fac, ReducedFactorizer)
                      and gauge is not None else self.system.principal_groups())
            self.blocks = PrincipalBlocks(groups, A)
        cert = self.blocks.certify(A)
        if not isinstance(fac, ReducedFactorizer) or not np.isfinite(cert.lam):
            return cert, 1.0
        Tv = fac.reduction.lift(cert.v)
        return cert, float(Tv @ Tv)

    def factorizer(self, x: np.ndarray, held: np.ndarray, H) -> Factorizer | ReducedFactorizer:
        """The factorizer of the models at ``x``: ``fac`` itself, or, for a system with a
        gauge, ``fac`` in that iterate's reduced coordinates (:mod:`solver.core.gauge`;
        ``H`` gives the sparsity pattern of the full models)."""
        gauge = self.system.gauge
        if gauge is None:
            return self.fac
        return ReducedFactorizer(self.fac, gauge.basis(x, held, H))

    def assemble(self, x: np.ndarray) -> Assembly:
        """Energy, gradient and exact Hessian at ``x`` (n, 3), timed."""
        t0 = time.perf_counter()
        asm = self.system.assemble(x, order=2)
        self.timing["assembly_s"] += time.perf_counter() - t0
        return asm

    def residual(self, asm: Assembly) -> tuple[float, np.ndarray]:
        """Scaled residual and the flat gradient (3n,) with Dirichlet components zeroed."""
        g = asm.gradient.reshape(-1).copy()
        g[self.fixed_mask] = 0.0
        return float(np.linalg.norm(g)) / self.F, g

    def held(self, x: np.ndarray) -> np.ndarray:
        """Flat DOF indices held fixed in a step from ``x``: Dirichlet plus rigid modes."""
        return held_dofs(x, self.fixed_mask, self.rigid_verts, self.modes)

    def floor(self, asm: Assembly) -> float:
        """Round-off floor of the scaled residual at ``asm``."""
        return FLOOR_FACTOR * asm.roundoff_force / self.F


def _setup(system: System, X0, fixed, hessian: str, linear_solver: str
           ) -> tuple[np.ndarray, _Run]:
    """Validate the inputs; return the start (n, 3) as a float copy, and the run context."""
    x = np.array(X0, dtype=float, copy=True)
    if x.shape != (system.n, 3) or not np.all(np.isfinite(x)):
        raise ValueError(f"X0 must be a finite array of shape ({system.n}, 3)")
    if system.gauge is not None:  # reduced steps keep the gauge at rest: start there
        x = system.retract(x)
    if hessian not in ("exact", "projected"):
        raise ValueError("hessian must be 'exact' or 'projected'")
    fac = Factorizer(linear_solver)
    fixed_mask = np.zeros(3 * system.n, dtype=bool)
    if fixed is not None:
        fixed_mask[np.asarray(fixed, dtype=bool).reshape(-1)] = True
    # Dirichlet conditions already remove every rigid mode.
    modes = system.invariance if not fixed_mask.any() else "none"
    # with a gauge (directors after the mesh vertices) the 3-2-1 vertices are mesh
    # vertices: a held director could not turn, a partly held one not step consistently
    pick = x if system.gauge is None else x[: system.gauge.n]
    rigid_verts = rigid_vertices(pick) if modes != "none" and pick.shape[0] >= 3 else None
    timing = {"assembly_s": 0.0, "factor_s": 0.0, "solve_s": 0.0, "line_search_s": 0.0,
              "stability_s": 0.0}
    return x, _Run(system, fac, fixed_mask, modes, rigid_verts, timing)


def _finite(asm: Assembly) -> bool:
    return bool(np.isfinite(asm.energy) and np.all(np.isfinite(asm.gradient)))


def _nonfinite_start(x: np.ndarray, asm: Assembly, timing: dict) -> MinimizeResult:
    """The result for a start where energy or gradient is not finite: nothing to iterate."""
    energy = float("nan") if not np.isfinite(asm.energy) else asm.energy
    return MinimizeResult(x, False, "stalled", "energy or gradient is not finite at the start",
                          0, energy, float("inf"), timing=timing, terms=asm.terms)


def _force_scale(force_scale: float | None, asm: Assembly) -> float:
    """F: the caller's scale, else the element-force norm at the start, never below the
    round-off floor (a body at rest has no internal force to measure against)."""
    F = float(force_scale) if force_scale else asm.element_force_norm
    floor = FLOOR_FACTOR * asm.roundoff_force
    if not np.isfinite(F) or F <= floor:
        F = floor if floor > 0 else 1.0
    return F


# -- one iteration ----------------------------------------------------------------------


def _converged(r: float, tol: float, floor_r: float, notes: list) -> bool:
    """Residual test: ``r < tol``, or ``r`` at the round-off floor ``floor_r`` (the first
    time that decides it, a note saying so is appended to ``notes``)."""
    if not (r < tol or r <= floor_r):
        return False
    if r >= tol and not any("round-off floor" in n for n in notes):
        notes.append(f"this problem's round-off floor is a residual of {floor_r:.1e} "
                     "(net forces are resolved to machine precision)")
    return True


@dataclass
class _Verdict:
    """What a point with converged residual is: an end point (``status`` set) or a saddle
    left for ``x``."""

    status: str | None  # "converged", "stalled", or None: go on from x
    stable: bool | None  # None: not checked
    note: str | None = None
    x: np.ndarray | None = None  # (n, 3), the escaped configuration


def _check_stationary(run: _Run, x: np.ndarray, asm: Assembly, check: bool, escapes: int,
                      may_escape: bool, notes: list) -> _Verdict:
    """Stability check at a converged residual and, at a saddle, the escape step.

    Parameters
    ----------
    run : _Run
    x : ndarray, shape (n, 3)
    asm : Assembly
        Assembly at ``x``.
    check : bool
        ``check_stability``; False accepts ``x`` as converged, stability unknown.
    escapes : int
        Saddle escapes so far (for the message).
    may_escape : bool
        False when the escape or iteration budget is spent: a saddle is then the end.
    notes : list of str
        The verdict's note, if any, is appended.

    Returns
    -------
    _Verdict
    """
    verdict = _stationary_verdict(run, x, asm, escapes, may_escape) if check else (
        _Verdict("converged", None))
    if verdict.note:
        notes.append(verdict.note)
    return verdict


def _stationary_verdict(run: _Run, x: np.ndarray, asm: Assembly, escapes: int,
                        may_escape: bool) -> _Verdict:
    """:func:`_check_stationary` when stability is checked."""
    t0 = time.perf_counter()
    held = run.held(x)
    Hc = constrain(run.system, asm.hessian, held)
    stable = is_positive_definite(run.factorizer(x, held, asm.hessian), Hc)
    run.timing["stability_s"] += time.perf_counter() - t0
    if stable:
        return _Verdict("converged", True)
    if not may_escape:
        return _Verdict("stalled", False, "stopped at a saddle point (indefinite Hessian) "
                        f"after {escapes} escape attempts")
    t0 = time.perf_counter()
    kind, stepped, lam = escape_saddle(run.system, x, asm.energy, Hc, held)
    run.timing["stability_s"] += time.perf_counter() - t0
    if kind == "semidefinite":
        return _Verdict("converged", True, f"the Hessian is only semidefinite (lowest "
                        f"eigenvalue {lam:.2g}): a degenerate minimum with soft modes beyond "
                        "the rigid motions")
    if kind == "none":
        return _Verdict("stalled", False, "stationary point is not a minimum (lowest Hessian "
                        f"eigenvalue {lam:.3g}) and no descent along its direction was found")
    return _Verdict(None, False, f"left a saddle point (lowest Hessian eigenvalue {lam:.3g}) "
                    "along its negative-curvature direction", stepped)


@dataclass
class _Step:
    """An accepted Newton step."""

    x: np.ndarray  # (n, 3), the new iterate
    alpha: float  # line-search step length
    regularization: str  # model Hessian, see MinimizeResult.history
    mu: float  # its diagonal shift (0 for the exact Hessian and the plain projection)


def _newton_step(run: _Run, x: np.ndarray, asm: Assembly, g: np.ndarray, flat_ok: bool,
                 mu_last: float, exact: bool, prev_step: np.ndarray | None = None
                 ) -> _Step | None:
    """Direction and line search: models in turn until the line search accepts a step.

    Parameters
    ----------
    run : _Run
    x : ndarray, shape (n, 3)
        Current iterate.
    asm : Assembly
        Assembly at ``x``.
    g : ndarray, shape (3n,)
        Gradient at ``x``, Dirichlet components zeroed.
    flat_ok : bool
        The residual is near the tolerance: accept steps flat to round-off.
    mu_last : float
        Shift of the last accepted shifted step.
    exact : bool
        Try the exact Hessian first (``hessian="exact"``).
    prev_step : ndarray, shape (3n,), optional
        The previous accepted step (for the extrapolation of aligned steps).

    Returns
    -------
    _Step or None
        None when none of ``MAX_MODELS`` models gave an accepted step.
    """
    held = run.held(x)
    fac = run.factorizer(x, held, asm.hessian)
    models = model_hessians(run.system, asm, held, mu_last, exact, run.exact_shift)
    cert = None  # (Certificate, v^T M v) of the exact model, where it is certified
    for _ in range(MAX_MODELS):
        t0 = time.perf_counter()
        reg, mu, H = next(models)  # building a model (the projection) counts as factoring
        if reg.startswith("none") and run.certify:
            # after an indefinite exact model, rule the exact ones out before factoring
            cert = cert or run.certificate(fac, H)  # the first is the unshifted one
            if cert[0].rules_out(mu, cert[1]):
                run.certified += 1
                run.timing["factor_s"] += time.perf_counter() - t0
                continue
        run.timing["factor_s"] += time.perf_counter() - t0
        found = _model_step(run, fac, x, asm, g, held, H, flat_ok, reg != "none", prev_step)
        if found is None:
            continue
        if found[0] <= DAMP_CUT and not mu:  # a shifted model's own ladder does this
            found, reg = _damped(run, fac, x, asm, g, held, H, flat_ok, prev_step, found,
                                 reg)
        run.corrected += found[2]
        run.exact_shift = _next_exact_shift(run.exact_shift, reg)
        run.certify = not reg.startswith("none")
        # the exact Hessian's shift is not the projection's: mu_last keeps the latter's
        return _Step(found[1], found[0], reg, 0.0 if reg.startswith("none") else mu)
    return None


def _next_exact_shift(level: float, reg: str) -> float:
    """The exact Hessian's shift (relative to its mean |diagonal|) for the next iterate,
    after a step of model ``reg`` with the shift ``level`` on offer: back to the least
    after the exact Hessian's own step, a tenth after the shifted one's (it was enough),
    tenfold after another model's (it was not), within [EXACT_SHIFT_MIN, EXACT_SHIFT_MAX].
    One factorization more per iterate at most, where the exact Hessian is indefinite."""
    if reg.startswith("none+shift"):
        return max(EXACT_SHIFT_MIN, 0.1 * level)
    if reg.startswith("none"):
        return EXACT_SHIFT_MIN
    return min(10.0 * level, EXACT_SHIFT_MAX)


def _model_step(run: _Run, fac: Factorizer | ReducedFactorizer, x: np.ndarray, asm: Assembly,
                g: np.ndarray, held: np.ndarray, H, flat_ok: bool, convexified: bool,
                prev_step: np.ndarray | None
                ) -> tuple[float, np.ndarray, bool] | None:
    """Factor the model ``H``, take its step, correct it and line-search it.

    Parameters
    ----------
    run, x, asm, g, flat_ok
        As in :func:`_newton_step`.
    fac : Factorizer or ReducedFactorizer
        The iterate's factorizer (:meth:`_Run.factorizer`).
    held : ndarray of int
        Flat DOF indices held in the step.
    H : csr_matrix, shape (3n, 3n)
        The model, held DOFs decoupled.
    convexified : bool
        ``H`` is not the exact Hessian: its full step may be extrapolated when it points
        the way of ``prev_step`` (see :func:`minimize`).
    prev_step : ndarray, shape (3n,), or None

    Returns
    -------
    (alpha, x_new, curved) or None
        As :func:`solver.core.linesearch.backtrack_curve`; None if ``H`` is not positive
        definite, its step does not descend, or the line search fails.
    """
    t0 = time.perf_counter()
    try:
        solve = fac.factor(H)
    except NotPositiveDefinite:
        solve = None
    run.timing["factor_s"] += time.perf_counter() - t0
    if solve is None:
        return None
    t0 = time.perf_counter()
    direction = descent_direction(solve, g, held)
    run.timing["solve_s"] += time.perf_counter() - t0
    if direction is None:
        return None
    p, slope = direction
    t0 = time.perf_counter()
    q = _correction(run, x, p, solve, held)
    found = backtrack_curve(run.system, x, p, q, asm.energy, slope, flat_ok=flat_ok,
                            extrapolate=convexified and _aligned(p, prev_step))
    run.timing["line_search_s"] += time.perf_counter() - t0
    return found


def _damped(run: _Run, fac: Factorizer | ReducedFactorizer, x: np.ndarray, asm: Assembly,
            g: np.ndarray, held: np.ndarray, H, flat_ok: bool, prev_step: np.ndarray | None, found: tuple, reg: str
            ) -> tuple[tuple, str]:
    """The damped retry of a step cut to ``DAMP_CUT`` or less (see :func:`minimize`).

    ``H + mu I`` for ``mu`` from ``max(DAMP_START * mean|diag H|, run.damp / 10)`` up
    tenfold, at most ``DAMP_TRIES`` shifts, stopping at the first whose step is not cut
    too; the lowest energy among ``found`` (the model's own step) and the damped steps
    wins. ``run.damp`` remembers the winning shift.

    Returns
    -------
    (found, regularization)
        The winning line-search result and its history label (``reg`` unchanged when the
        model's own step won, else ``reg + "+damped(mu)"``).
    """
    best, best_reg = found, reg
    E_best = run.system.energy(found[1])
    dscale = float(np.mean(np.abs(H.diagonal()))) or 1.0
    mu = max(DAMP_START * dscale, 0.1 * run.damp)
    for _ in range(DAMP_TRIES):
        t0 = time.perf_counter()
        Hs = shifted(run.system, H, mu)
        run.timing["factor_s"] += time.perf_counter() - t0
        trial = _model_step(run, fac, x, asm, g, held, Hs, flat_ok, True, prev_step)
        if trial is not None:
            E = run.system.energy(trial[1])
            if E < E_best:
                best, best_reg, E_best, run.damp = trial, f"{reg}+damped({mu:.3g})", E, mu
            if trial[0] > DAMP_CUT:
                break
        mu *= 10.0
    return best, best_reg


def _aligned(p: np.ndarray, prev: np.ndarray | None) -> bool:
    """``p`` points the way of the previous step: cosine above ``ALIGN_COS``."""
    if prev is None:
        return False
    norms = float(np.linalg.norm(p) * np.linalg.norm(prev))
    return norms > 0 and float(p @ prev) > ALIGN_COS * norms


def _correction(run: _Run, x: np.ndarray, p: np.ndarray, solve: Callable,
                held: np.ndarray) -> np.ndarray | None:
    """Second-order correction ``q = -H^-1 f`` (3n,) of the step ``p``, or None.

    ``f`` is the force of the nonlinear remainder of the terms' strain measures along
    ``p`` (:meth:`System.remainder_force`), solved with the factorization of the step's
    own model: the same factor, one more triangular solve. The line search then follows
    ``x + a p + a^2 q``: for a thin shell the linearized step turns panels by straight
    lines and stretches them (by theta^2 / 2 for a turn theta); ``q`` takes most of that
    stretch back, so far fewer steps are cut short (Nocedal and Wright, *Numerical
    Optimization*, 2nd ed., sec. 18.3, second-order correction). Every step is corrected,
    even small ones: skipping steps that turn elements by less than 1e-2 rad saved 3 ms
    per iteration at preview but left a thin ribbon (L/t ~ 4000) crawling, 1587
    iterations against 30, since the membrane force of the remainder grows as (L/t)^2.
    """
    if not run.system.corrects_steps:
        return None
    f = run.system.remainder_force(x, p.reshape(-1, 3)).reshape(-1)
    f[run.fixed_mask] = 0.0
    f[held] = 0.0
    q = -np.asarray(solve(f), dtype=float).reshape(-1)
    q[held] = 0.0
    return q if np.all(np.isfinite(q)) else None


def _remember_shift(mu_last: float, mu: float, alpha: float) -> float:
    """Shift to start from next time: that of an accepted shifted step, raised 100x if
    the line search had to cut it short (the shifted model over-stepped)."""
    if not mu:
        return mu_last
    return mu * 100.0 if alpha < 0.1 else mu


@dataclass
class _Stagnation:
    """Stagnation at round-off: neither residual nor energy improves any more."""

    r_best: float  # residual when it last fell below half of r_best (at first: the start's)
    count: int = 0  # Newton steps since then

    def stuck(self, r: float, E_prev: float, E: float) -> bool:
        """Record residual ``r`` of a step from energy ``E_prev`` to ``E``; True when
        stagnated (8 steps without halving the residual and no energy change)."""
        if r < 0.5 * self.r_best:
            self.r_best, self.count = r, 0
        else:
            self.count += 1
        return self.count >= 8 and abs(E_prev - E) <= 1e-13 * max(abs(E), 1e-300)


@dataclass
class _Watch:
    """Bookkeeping after each Newton step: the best iterate, stagnation, the callback."""

    best: tuple  # (energy, x (n, 3), Assembly): lowest energy at a finite Newton iterate
    stagnation: _Stagnation
    callback: Callable | None  # the user's callback

    def after_step(self, x: np.ndarray, asm: Assembly, r: float, E_prev: float, entry: dict
                   ) -> tuple[str, str] | None:
        """Record the step to ``x`` (assembly ``asm``, residual ``r``, from energy
        ``E_prev``; ``entry`` its history record). Returns ``(status, note)`` to stop."""
        if self.stagnation.stuck(r, E_prev, asm.energy):
            return "stalled", (f"residual stagnated at {r:.2e}, the round-off floor of this "
                               "problem (lower the tolerance or rescale)")
        if asm.energy <= self.best[0]:
            self.best = (asm.energy, x.copy(), asm)
        if self.callback is not None and _cancelled(self.callback, dict(entry, x=x)):
            return "cancelled", "cancelled by the caller"
        return None


def _entry(nit: int, asm: Assembly, r: float, step: float, reg: str) -> dict:
    """One ``history`` record."""
    return dict(iteration=nit, energy=asm.energy, residual=r, step=step, regularization=reg)


def _cancelled(callback, info: dict) -> bool:
    """Call the user's callback; True (cancel) if it returns truthy or raises StopIteration."""
    try:
        stop = callback(info)
    except StopIteration:
        stop = True
    return bool(stop)


def _message(status: str, stable: bool | None, nit: int, r: float, tol: float,
             max_iter: int, notes: list) -> str:
    """Headline for ``status`` followed by the notes, ``"; "``-separated."""
    if status == "converged":
        cmp = f"< {tol:.0e}" if r < tol else f"within the round-off floor; tolerance {tol:.0e}"
        head = (f"converged to a stable equilibrium in {nit} iterations "
                f"(residual {r:.2e} {cmp})")
        if stable is None:
            head = f"converged in {nit} iterations (residual {r:.2e}; stability not checked)"
    elif status == "max_iterations":
        head = f"reached max_iterations={max_iter} with residual {r:.2e} (tolerance {tol:.0e})"
    elif status == "cancelled":
        head = f"cancelled after {nit} iterations at residual {r:.2e}"
    else:
        head = f"stalled after {nit} iterations at residual {r:.2e} (tolerance {tol:.0e})"
    return "; ".join([head] + notes)
