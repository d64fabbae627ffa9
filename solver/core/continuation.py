"""Continuation: when plain Newton stalls, ramp the membrane stiffness or the load and
follow the path.

Membrane ramp (when the caller gives ``set_membrane``; for a laminate,
:meth:`solver.terms.Shell.set_membrane`): plain Newton on a slender panel of mixed fiber
angles can crawl along a curved valley of near-isometric shapes for hundreds of
iterations (docs/model.md, "Slender panels"); it is stopped at the crawl's signature, and
the same panel is solved with its membrane stiffness softened a hundredfold, then tenfold,
then at full stiffness, each from the last equilibrium, all at full load.

Load ramp. Generic: the caller's ``set_load(lam)`` scales whatever drives the system (for a
laminate, the eigenstrain: :meth:`solver.terms.Shell.set_load`) by lam in (0, 1]; each
step is solved by Newton from the previous step's equilibrium. Step control is adaptive: a
step that converges grows the next increment by 1.5x; one that fails is retried at
half the increment, down to 1/1024. The user tunes nothing; the result's message says
how many load steps were needed, and its iteration count, history, timings and
factorization count are those of the whole solve (plain attempt and every step).
"""

from __future__ import annotations

import re
import time
from dataclasses import replace

import numpy as np

from .newton import MinimizeResult, minimize

# Newton budgets. Plain Newton gets at most PLAIN_BUDGET iterations when continuation is
# on, each load step at most STEP_BUDGET (never fewer than STEP_MIN). Measured on six
# 25 cm pixel plates of mixed angles at preview (3 x 3 to 6 x 6 pixels, the only panels of
# the benches that need load steps): with 60 and 50 they took 42-304 iterations in all
# (up to 7 load steps; mean 186), with 150 and 150 42-143 (no load steps; mean 97). Plain
# Newton there converges in 60-150 iterations along a long, shallow path; stopping it at
# 60 and ramping the load made it walk most of that path again in every step, and steps
# that stopped at 50 iterations were at residuals of 1e-4 to 1e-5, nearly converged.
PLAIN_BUDGET = 150
STEP_BUDGET = 150
STEP_MIN = 40
# Membrane ramp (solve(set_membrane=...)). Plain Newton stops after MAX_CRAWL crawling
# steps (solver.core.newton.CRAWL_CUT); the ramp then solves at membrane factors
# MEMBRANE_STAGES from the start. Measured on pixels_mixed at preview (25 cm, plies
# 0.2 mm, 5 x 5 pixels), Newton iterations of the ramp from the linear start:
# (0.01, 0.1, 1) 48 + 10 + 12, (0.001, 0.01, 0.1, 1) 33 + 8 + 10 + 12, (0.0001, ...)
# 38 + 18 + 30 + 9 + 11, (0.03, 0.3, 1) 140 + 15 + 8, (0.1, 1) 259 + 14, (0.01, 1) 48 + 30.
MAX_CRAWL = 3
MEMBRANE_STAGES = (0.01, 0.1, 1.0)
MEMBRANE_MIN = 1e-4
MEMBRANE_MAX_STEPS = 8


def solve(system, X0, *, set_load, tol, max_iter, callback=None, force_scale=None, fixed=None,
          linear_solver="auto", start_for_load=None, enabled=True, set_membrane=None,
          coarse_start=None) -> tuple[MinimizeResult, dict]:
    """Newton from ``X0``; if that fails (not cancelled), continuation: first in the
    membrane stiffness (when ``set_membrane`` is given), then in the load.

    ``set_load(lam)`` sets the load factor; ``start_for_load(lam)``, if given, is the start
    shape (N, 3) for the first load step at ``lam`` (default: ``X0``). ``set_membrane(s)``,
    if given, softens the membrane stiffness by ``s`` in (0, 1]: plain Newton then stops
    early when it crawls (``minimize(max_crawl=MAX_CRAWL)``), and the membrane ramp
    (:data:`MEMBRANE_STAGES`, each stage from the last one's equilibrium, the first from
    ``X0``, all at full load) is tried before the load ramp when plain Newton crawled or
    reached its iteration limit. ``coarse_start()``, if given, is tried first after a
    crawl: a start (N, 3) from a coarser mesh's equilibrium (:mod:`solver.prolong`), or
    None; Newton from it either converges or hands over to the membrane ramp.

    Returns the result (the full-load one when continuation succeeds) and a dict with
    ``load_steps`` and ``membrane_steps`` (0 when plain Newton sufficed), ``plain_status``
    and ``load``. With continuation, the result describes the whole solve (plain attempt
    and every step): ``nit`` and the iteration count in the message are the total,
    ``history`` has every iteration, ``timing`` sums each phase over the runs
    (``total_s`` is the wall time of the whole solve, ``plain_s`` that of the plain
    attempt), and ``n_factorizations``, ``n_corrected`` and ``n_certified`` are the totals.
    """
    t_start = time.perf_counter()
    kw = dict(callback=callback, force_scale=force_scale, fixed=fixed, linear_solver=linear_solver)
    ramp = enabled and set_membrane is not None
    set_load(1.0)
    plain = minimize(system, X0, tol=tol,
                     max_iter=min(max_iter, PLAIN_BUDGET) if enabled else max_iter,
                     max_crawl=MAX_CRAWL if ramp else None, **kw)
    info = dict(load_steps=0, membrane_steps=0, coarse_start=False, plain_status=plain.status,
                load=1.0)
    if plain.success or plain.status == "cancelled" or not enabled:
        return plain, info
    budget = max(STEP_MIN, min(max_iter, STEP_BUDGET))
    runs = [plain]
    why = _headline(plain.message) + (", crawling along a curved valley"
                                      if plain.crawled else "")
    plain_note = f"plain Newton {plain.status} ({why})"
    Xc = coarse_start() if plain.crawled and coarse_start is not None else None
    if Xc is not None:
        r = minimize(system, Xc, tol=tol, max_iter=budget, **kw)
        runs.append(r)
        info["coarse_start"] = True
        note = f"{plain_note}, so Newton started again from the coarser mesh's equilibrium"
        if r.success or r.status == "cancelled":
            return _finish(runs, t_start, r, r.success, note), info
        plain_note += f"; from the coarser mesh's equilibrium {_headline(r.message)}"
    # the ramp shortens a long path; a stall at round-off or without descent is not one
    if ramp and (plain.crawled or plain.status == "max_iterations"):
        last, steps, reached = _membrane_ramp(system, X0, set_membrane, runs, tol, budget, kw)
        info["membrane_steps"] = steps
        note = f"the membrane stiffness was ramped in {steps} steps"
        if reached or last.status == "cancelled":
            return _finish(runs, t_start, last, reached, f"{plain_note}, so {note}"), info
        plain_note += f"; {note}, which did not converge ({_headline(last.message)})"

    lam, inc = 0.0, 0.25
    X = X0 if start_for_load is None else start_for_load(0.0)
    steps, last = 0, plain
    while lam < 1.0 and steps < 64:
        target = min(1.0, lam + inc)
        set_load(target)
        start = X if start_for_load is None or lam > 0 else start_for_load(target)
        r = minimize(system, start, tol=tol, max_iter=budget, **kw)
        runs.append(r)
        steps += 1
        last = r
        if r.status == "cancelled":
            break
        if r.success:
            lam, X = target, r.x
            inc = min(1.5 * inc, 1.0)
        else:
            # half the increment that failed (not of inc: a target clamped to 1 would be
            # retried unchanged, and a deterministic solve fails the same way again)
            inc = 0.5 * (target - lam)
            if inc < 1.0 / 1024:
                break
    set_load(1.0)
    info.update(load_steps=steps, load=lam)
    note = f"{plain_note}, so the eigenstrain was ramped in {steps} load steps"
    return _finish(runs, t_start, last, lam >= 1.0 and last.success, note, lam=lam), info


def _membrane_ramp(system, X0, set_membrane, runs: list, tol: float, budget: int, kw: dict
                   ) -> tuple[MinimizeResult, int, bool]:
    """Newton at each membrane factor of :data:`MEMBRANE_STAGES` in turn, at full load.

    A stage that fails is retried from the last equilibrium at the geometric mean of
    its factor and the last one reached (the first stage ten times softer, down to
    :data:`MEMBRANE_MIN`), at most :data:`MEMBRANE_MAX_STEPS` stages in all. Every run is
    appended to ``runs``; the membrane is back at full stiffness on return.

    Returns
    -------
    (last, steps, reached)
        The last run, the number of stages solved, and whether the full stiffness was
        reached converged.
    """
    targets, done, X, steps = list(MEMBRANE_STAGES), None, X0, 0
    last = runs[-1]
    try:
        while targets and steps < MEMBRANE_MAX_STEPS:
            s = targets[0]
            set_membrane(s)
            last = minimize(system, X, tol=tol, max_iter=budget, **kw)
            runs.append(last)
            steps += 1
            if last.status == "cancelled":
                break
            if last.success:
                done, X = targets.pop(0), last.x
                continue
            retry = s / 10.0 if done is None else float(np.sqrt(done * s))
            if retry < MEMBRANE_MIN or (done is not None and s / done < 1.5):
                break
            targets.insert(0, retry)
    finally:
        set_membrane(1.0)
    return last, steps, not targets and last.success


def _finish(runs: list, t_start: float, last: MinimizeResult, reached: bool, note: str,
            lam: float | None = None) -> MinimizeResult:
    """One result for the whole solve (plain attempt, then every continuation run): the
    last run's when the continuation ``reached`` full load and stiffness converged, else
    an honest failure at the best full-problem iterate. ``lam``: the load the load ramp
    reached (None after a restart or the membrane ramp, which run at full load)."""
    plain = runs[0]
    history = list(plain.history)
    for r in runs[1:]:
        base = history[-1]["iteration"] if history else 0
        history += [dict(h, iteration=base + h["iteration"]) for h in r.history[1:]]
    nit = sum(r.nit for r in runs)

    def whole(res: MinimizeResult, **changes) -> MinimizeResult:
        return replace(res, timing=merged_timing(runs, t_start), nit=nit, history=history,
                       n_factorizations=sum(r.n_factorizations for r in runs),
                       n_corrected=sum(r.n_corrected for r in runs),
                       n_certified=sum(r.n_certified for r in runs), **changes)

    if reached:
        msg = f"{with_total(last.message, nit)}; {note} ({nit - plain.nit} of the {nit} iterations)"
        return whole(last, message=msg)
    # honest failure: the best iterate of the full problem is the plain attempt's unless
    # the load ramp reached full load (a softened membrane's iterate is not one)
    best = last if lam is not None and lam >= 1.0 else plain
    status = "cancelled" if last.status == "cancelled" else best.status
    head = (f"cancelled after {nit} iterations at residual {best.residual:.2e}"
            if status == "cancelled" else with_total(best.message, nit))
    reach = (f"{note}, and continuation reached only {lam:.3g} of the eigenstrain load"
             if lam is not None else f"{note}, and did not converge")
    msg = f"{head}; {reach} ({nit} iterations in all)"
    res = whole(best, message=msg, status=status, success=False)
    if not np.all(np.isfinite(res.x)):  # pragma: no cover - minimize never returns these
        res = replace(res, x=np.asarray(runs[0].x, dtype=float))
    return res


def _headline(message: str) -> str:
    return message.split(";")[0]


_COUNT = re.compile(r"^((?:converged to a stable equilibrium|converged) in |stalled after "
                    r"|cancelled after )(\d+)( iterations)")


def with_total(message: str, nit: int) -> str:
    """``message`` of one Newton run with its iteration count replaced by ``nit``."""
    return _COUNT.sub(lambda m: f"{m.group(1)}{nit}{m.group(3)}", message, count=1)


def merged_timing(runs, t_start: float) -> dict:
    """Each timing phase summed over ``runs``; ``total_s`` the wall time since ``t_start``,
    ``plain_s`` the first (plain) run's total."""
    out: dict = {}
    for r in runs:
        for k, v in r.timing.items():
            if k != "total_s":
                out[k] = out.get(k, 0.0) + float(v)
    out["plain_s"] = float(runs[0].timing.get("total_s", 0.0))
    out["total_s"] = time.perf_counter() - t_start
    return out
