"""The membrane ramp (solver.core.continuation): plain Newton stops when it crawls along a
curved valley, and the panel is solved with its membrane stiffness softened, then at full
stiffness, each stage from the last one's equilibrium.

The panel is a 25 cm plate of 0.2 mm plies whose top ply is a 5 x 5 pixel matrix of mixed
angles, meshed coarsely (size 3 cm, 117 vertices) so that it is quick: plain Newton takes
189 iterations there (no continuation), the ramp 86 in all.
"""

from __future__ import annotations

import numpy as np
import pytest

import solver
from solver import cases
from solver.core.continuation import MEMBRANE_STAGES, solve
from solver.core.newton import CRAWL_CUT, minimize
from solver.simulate import prepare

SCENE = dict(cases.pixel_plate(5, 5), mesh={"size": 3.0})


@pytest.fixture(scope="module")
def setup():
    return prepare(SCENE)


def _cut_exact(history):
    return [h["iteration"] for h in history
            if h["regularization"].startswith("none") and 0 < h["step"] <= CRAWL_CUT]


def test_plain_newton_stops_at_the_third_crawling_step(setup):
    sys_, X0 = setup.model.system, setup.build.X0
    r = minimize(sys_, X0, tol=1e-8, max_iter=200, force_scale=setup.force_scale, max_crawl=3)
    assert r.status == "stalled" and "crawling: 3 exact Newton steps" in r.message
    cuts = _cut_exact(r.history)
    assert len(cuts) == 3 and cuts[-1] == r.nit  # it stopped right at the third


def test_ramp_reaches_a_stable_state_of_the_full_panel():
    r = solver.simulate(SCENE)
    d = r.diagnostics
    assert r.status == "converged" and d["stable"], r.message
    assert d["plain_newton_status"] == "stalled" and d["load_steps"] == 0
    assert d["membrane_steps"] == len(MEMBRANE_STAGES)
    assert r.iterations <= 95, r.message  # 86 measured (plain Newton: 189)
    assert f"membrane stiffness was ramped in {d['membrane_steps']} steps" in r.message
    assert r.message.startswith(f"converged to a stable equilibrium in {r.iterations} ")
    assert len(r.history) == r.iterations + 1
    assert [h.iteration for h in r.history] == list(range(r.iterations + 1))


def test_ramp_leaves_the_membrane_at_full_stiffness(setup):
    """Also when it is cancelled in a softened stage; the equilibrium it returns is one of
    the full panel (Newton from it at full stiffness has nothing left to do)."""
    model, mat = setup.model, setup.model.shell.material
    kw = dict(set_load=model.shell.set_load, set_membrane=model.shell.set_membrane,
              tol=1e-8, max_iter=150, force_scale=setup.force_scale)
    calls = []

    def cancel_late(info):
        calls.append(info["iteration"])
        return len(calls) >= 40  # plain Newton crawls out at ~10, so inside the ramp

    res, info = solve(model.system, setup.build.X0, callback=cancel_late, **kw)
    assert res.status == "cancelled" and info["membrane_steps"] >= 1
    assert mat.membrane == 1.0 and mat.C is mat.C_full
    res, info = solve(model.system, setup.build.X0, **kw)
    assert res.success and info["membrane_steps"] == len(MEMBRANE_STAGES)
    assert mat.membrane == 1.0 and mat.C is mat.C_full
    again = minimize(model.system, res.x, tol=1e-8, force_scale=setup.force_scale)
    assert again.success and again.nit <= 1
    np.testing.assert_allclose(again.energy, res.energy, rtol=1e-12)


@pytest.mark.parametrize("plain, ramped", [
    (dict(status="stalled", crawled=True), True),
    (dict(status="max_iterations"), True),
    (dict(status="stalled"), False),  # no descent, or stagnation at the round-off floor
])
def test_which_stops_of_plain_newton_get_the_ramp(plain, ramped, monkeypatch):
    """The ramp shortens a long path: after a crawl or at the iteration limit. A stall of
    another kind goes to the load ramp directly (at the round-off floor the ramp's last
    stage would stall again)."""
    import solver.core.continuation as cont
    from solver.core.newton import MinimizeResult

    X0 = np.zeros((3, 3))
    calls = []

    def fake_minimize(system, X, **kw):
        first = not calls
        calls.append(kw.get("max_crawl"))
        if first:
            return MinimizeResult(x=X, success=False, message=plain["status"], nit=5,
                                  energy=1.0, residual=1e-3, **plain)
        return MinimizeResult(x=X, success=True, status="converged", message="converged",
                              nit=2, energy=1.0, residual=1e-9)

    membrane, loads = [], []
    monkeypatch.setattr(cont, "minimize", fake_minimize)
    res, info = cont.solve(None, X0, set_load=loads.append, set_membrane=membrane.append,
                           tol=1e-8, max_iter=200)
    assert res.success and calls[0] == cont.MAX_CRAWL
    if ramped:
        assert membrane == [*MEMBRANE_STAGES, 1.0] and info["membrane_steps"] == 3
        assert info["load_steps"] == 0 and loads == [1.0]
    else:
        assert membrane == [] and info["membrane_steps"] == 0 and info["load_steps"] >= 1
