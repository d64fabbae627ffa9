"""A solve that needed load steps reports the whole solve: the iteration count in its
message and in ``iterations``, its history, its timings and factorizations are those of
the plain attempt plus every load step (it used to say "converged ... in 13 iterations"
with ``iterations`` 94, and a total time of 1.4 s of a 16.9 s solve).

The load steps are forced with an iteration limit of 1 for the plain attempt (a flat
start cannot reach a curled ribbon in one Newton step), so the tests do not depend on
which scenes plain Newton can solve.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

import solver
from solver import cases
from solver.core.continuation import solve, with_total
from solver.geometry.meshing import build_mesh
from solver.laminate.clt import laminate, plane_stress_Q
from solver.laminate.fields import eigenstrains, ply_fields
from solver.laminate.model import build_shell_model
from solver.scene.checks import parse_scene
from solver.simulate import STRESS_SCALE

SCENE = cases.bilayer_ribbon(thickness=0.1, shrinkage=0.03, mesh="preview")


@pytest.fixture(scope="module")
def model():
    sc = parse_scene(SCENE)
    mesh = build_mesh(sc)
    f = ply_fields(sc, mesh)
    Q = plane_stress_Q(f.E1, f.E2, f.G12, f.nu12) * STRESS_SCALE["cm"]
    lam = laminate(thickness=f.thickness, Q=Q, angle=np.deg2rad(f.angle),
                   eigenstrain=eigenstrains(f))
    return build_shell_model(mesh.vertices, mesh.faces, lam)


def _flat(model):
    return np.c_[model.rest, np.zeros(len(model.rest))]


def _count(message: str) -> int:
    m = re.match(r"(?:converged to a stable equilibrium in|stalled after|cancelled after) "
                 r"(\d+) iterations", message)
    assert m, message
    return int(m.group(1))


def test_load_steps_report_the_whole_solve(model):
    t0 = time.perf_counter()
    res, info = solve(model.system, _flat(model), set_load=model.shell.set_load, tol=1e-8,
                      max_iter=1)
    wall = time.perf_counter() - t0
    assert info["plain_status"] == "max_iterations" and info["load_steps"] >= 1
    assert res.status == "converged", res.message
    # iterations: the message's count, nit and the history all say the total
    assert _count(res.message) == res.nit
    assert len(res.history) == res.nit + 1
    assert [h["iteration"] for h in res.history] == list(range(res.nit + 1))
    assert f"of the {res.nit} iterations" in res.message
    assert f"ramped in {info['load_steps']} load steps" in res.message
    plain_nit = 1
    assert res.nit > plain_nit
    # timings: every phase summed over the runs; the total is the wall time of them all
    t = res.timing
    assert {"assembly_s", "factor_s", "solve_s", "line_search_s", "stability_s", "plain_s",
            "total_s"} <= set(t)
    phases = sum(v for k, v in t.items() if k not in ("total_s", "plain_s"))
    assert phases <= t["total_s"] <= wall
    assert t["total_s"] >= 0.9 * wall
    assert t["plain_s"] < 0.5 * t["total_s"]
    assert res.n_factorizations > info["load_steps"]


def test_cancel_during_load_steps_counts_everything(model):
    calls = []

    def cancel_at_8(info):
        calls.append(info["iteration"])
        return len(calls) >= 8

    res, info = solve(model.system, _flat(model), set_load=model.shell.set_load, tol=1e-8,
                      max_iter=1, callback=cancel_at_8)
    assert res.status == "cancelled" and info["load_steps"] >= 1
    assert _count(res.message) == res.nit == len(calls)
    assert f"({res.nit} iterations in all)" in res.message


def test_with_total_rewrites_only_the_headline():
    assert with_total("stalled after 3 iterations at residual 1e-3; x 3 iterations", 9) == \
        "stalled after 9 iterations at residual 1e-3; x 3 iterations"
    assert with_total("reached max_iterations=60 with residual 1e-3", 9) == \
        "reached max_iterations=60 with residual 1e-3"


def test_simulate_reports_the_whole_solve():
    """simulate tries the membrane ramp first (tests/convergence/test_membrane_ramp.py)."""
    scene = dict(SCENE, solver={"tolerance": 1e-8, "max_iterations": 1})
    r = solver.simulate(scene, initial_guess="flat")
    d = r.diagnostics
    assert d["membrane_steps"] >= 1 and d["plain_newton_status"] == "max_iterations"
    assert f"ramped in {d['membrane_steps']} steps" in r.message
    assert r.status == "converged"
    assert _count(r.message) == r.iterations == len(r.history) - 1
    st = d["solver_timing"]
    assert 0.9 * r.timing.solve_s <= st["total_s"] <= r.timing.solve_s


def test_a_failed_load_step_is_never_retried_unchanged(monkeypatch):
    """Newton is deterministic: a load step that failed fails again at the same load. A
    step whose target was clamped to the full load is retried at half its increment, not
    at 1.0 again (the +-45 strip once repeated one failed 50-iteration step three times)."""
    from solver.core import continuation
    from solver.core.newton import MinimizeResult

    load = {"lam": 1.0}
    tried = []

    def fake_minimize(system, X0, **kw):
        tried.append(load["lam"])
        ok = load["lam"] <= 0.95  # this "panel" cannot be solved beyond 0.95 of its load
        return MinimizeResult(x=np.asarray(X0), success=ok,
                              status="converged" if ok else "max_iterations",
                              message="converged in 1 iterations" if ok else "failed", nit=1,
                              energy=0.0, residual=0.0 if ok else 1.0)

    monkeypatch.setattr(continuation, "minimize", fake_minimize)
    res, info = continuation.solve(None, np.zeros((1, 3)), tol=1e-8, max_iter=10,
                                   set_load=lambda lam: load.update(lam=lam))
    assert not res.success and info["load"] <= 0.95
    steps, start, pairs = tried[1:], 0.0, []  # after the plain attempt at full load
    for t in steps:
        pairs.append((start, t))
        if t <= 0.95:
            start = t
    assert len(pairs) == len(set(pairs)), steps  # no step from one load to one target twice
