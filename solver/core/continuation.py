"""Load stepping: when plain Newton stalls, ramp the load and follow the path.

Generic: the caller's ``set_load(lam)`` scales whatever drives the system (for a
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


def solve(system, X0, *, set_load, tol, max_iter, callback=None, force_scale=None, fixed=None,
          linear_solver="auto", start_for_load=None, enabled=True) -> tuple[MinimizeResult, dict]:
    """Newton from ``X0``; if that fails (not cancelled), continuation in the load.

    ``set_load(lam)`` sets the load factor; ``start_for_load(lam)``, if given, is the start
    shape (N, 3) for the first load step at ``lam`` (default: ``X0``).

    Returns the result (the full-load one when continuation succeeds) and a dict with
    ``load_steps`` (0 when plain Newton sufficed), ``plain_status`` and ``load``. With load
    steps, the result describes the whole solve (plain attempt and every step): ``nit``
    and the iteration count in the message are the total, ``history`` has every
    iteration, ``timing`` sums each phase over the runs (``total_s`` is the wall time of
    the whole solve, ``plain_s`` that of the plain attempt), and ``n_factorizations``,
    ``n_corrected`` and ``n_certified`` are the totals.
    """
    t_start = time.perf_counter()
    kw = dict(callback=callback, force_scale=force_scale, fixed=fixed, linear_solver=linear_solver)
    set_load(1.0)
    plain = minimize(system, X0, tol=tol,
                     max_iter=min(max_iter, PLAIN_BUDGET) if enabled else max_iter, **kw)
    info = dict(load_steps=0, plain_status=plain.status, load=1.0)
    if plain.success or plain.status == "cancelled" or not enabled:
        return plain, info

    lam, inc = 0.0, 0.25
    X = X0 if start_for_load is None else start_for_load(0.0)
    history = list(plain.history)
    nit = plain.nit
    steps, last = 0, plain
    runs = [plain]
    while lam < 1.0 and steps < 64:
        target = min(1.0, lam + inc)
        set_load(target)
        start = X if start_for_load is None or lam > 0 else start_for_load(target)
        r = minimize(system, start, tol=tol,
                     max_iter=max(STEP_MIN, min(max_iter, STEP_BUDGET)), **kw)
        runs.append(r)
        steps += 1
        base = history[-1]["iteration"] if history else 0
        history += [dict(h, iteration=base + h["iteration"]) for h in r.history[1:]]
        nit += r.nit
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
    timing = merged_timing(runs, t_start)
    n_fact = sum(r.n_factorizations for r in runs)
    n_corr = sum(r.n_corrected for r in runs)
    n_cert = sum(r.n_certified for r in runs)
    plain_note = (f"plain Newton {plain.status} ({_headline(plain.message)}), so the "
                  f"eigenstrain was ramped in {steps} load steps")
    if lam >= 1.0 and last.success:
        msg = (f"{with_total(last.message, nit)}; {plain_note} "
               f"({nit - plain.nit} of the {nit} iterations)")
        return replace(last, message=msg, nit=nit, history=history, timing=timing,
                       n_factorizations=n_fact, n_corrected=n_corr, n_certified=n_cert), info
    # honest failure: the best iterate at full load is the plain attempt's unless the
    # continuation reached full load
    best = plain if lam < 1.0 else last
    status = "cancelled" if last.status == "cancelled" else best.status
    head = (f"cancelled after {nit} iterations at residual {best.residual:.2e}"
            if status == "cancelled" else with_total(best.message, nit))
    msg = (f"{head}; continuation reached only {lam:.3g} of the eigenstrain load in {steps} "
           f"load steps ({nit} iterations in all)")
    res = replace(best, message=msg, status=status, success=False, nit=nit, history=history,
                  timing=timing, n_factorizations=n_fact, n_corrected=n_corr,
                  n_certified=n_cert)
    if not np.all(np.isfinite(res.x)):  # pragma: no cover - minimize never returns these
        res = replace(res, x=np.asarray(X0, dtype=float))
    return res, info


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
