"""Step control on top of the model Hessians: extrapolation of full steps of a too-stiff
model, and the damped retry of cut steps (iteration counts are deterministic)."""

import numpy as np
import pytest

from solver import System, minimize
from solver.cases import hanging_net
from solver.core import newton
from solver.core.linesearch import backtrack_curve
from solver.terms import Anchors


def _quadratic():
    """E = 1/2 |x - t|^2 on one vertex: the exact minimizer along any line is known."""
    s = System(1)
    s.add(Anchors([0], [[1.0, 0.0, 0.0]], 1.0))
    return s, np.zeros((1, 3))


def test_extrapolation_reaches_the_minimum_of_a_too_stiff_models_step():
    """The step of a model 4x too stiff is accepted in full; extrapolating, the parabola
    through E0, the slope and E(1) is the energy itself, so one trial lands on the
    minimum (length 4). Without extrapolation the full step is returned."""
    s, x = _quadratic()
    g = s.gradient(x).reshape(-1)
    p = -0.25 * g
    E0, slope = s.energy(x), float(p @ g)
    alpha, xt, _ = backtrack_curve(s, x, p, None, E0, slope, extrapolate=True)
    assert alpha == 4.0
    np.testing.assert_allclose(xt, [[1.0, 0.0, 0.0]], atol=1e-12)
    alpha, _, _ = backtrack_curve(s, x, p, None, E0, slope)
    assert alpha == 1.0


def test_extrapolation_never_raises_the_energy():
    """A step already past the minimum along its line (model too soft) is not extended;
    one just short of it is extended by no more than EXTRAP_MAX."""
    s, x = _quadratic()
    g = s.gradient(x).reshape(-1)
    E0 = s.energy(x)
    for scale in (1.5, 0.9, 0.05):
        p = -scale * g
        a, xt, _ = backtrack_curve(s, x, p, None, E0, float(p @ g), extrapolate=True)
        assert s.energy(xt) <= s.energy(x + p.reshape(-1, 3)) + 1e-15
        assert a <= 4.0 ** 3


def test_hanging_net_damped_retries_and_extrapolation():
    """On the 45 x 45 hanging net (bench/hanging_net.py) the two step controls take
    25 -> 18 iterations to the same stable equilibrium, ending on exact Newton steps."""
    system, X0, fixed = hanging_net(45)
    r = minimize(system, X0, fixed=fixed)
    assert r.status == "converged" and r.stable
    assert r.nit <= 18, r.message
    regs = [h["regularization"] for h in r.history]
    assert any("damped" in reg for reg in regs)
    assert max(h["step"] for h in r.history) > 1.0  # some step was extrapolated
    assert r.history[-1]["regularization"] == "none"  # the quadratic end is kept


def test_step_controls_off_give_the_plain_iteration(monkeypatch):
    """DAMP_CUT = 0 and ALIGN_COS > 1 switch both controls off: same equilibrium."""
    system, X0, fixed = hanging_net(15)
    r = minimize(system, X0, fixed=fixed)
    monkeypatch.setattr(newton, "DAMP_CUT", 0.0)
    monkeypatch.setattr(newton, "ALIGN_COS", 2.0)
    plain = minimize(system, X0, fixed=fixed)
    assert r.status == plain.status == "converged"
    assert not any("damped" in h["regularization"] for h in plain.history)
    assert max(h["step"] for h in plain.history) <= 1.0
    np.testing.assert_allclose(r.x, plain.x, atol=1e-6)


def test_exact_shift_level_follows_the_models_and_stays_in_range():
    """The exact Hessian's shift: a tenth after its shifted step won, tenfold after the
    projection's, back to the least after the exact step; never outside its range."""
    from solver.core.direction import EXACT_SHIFT_MAX, EXACT_SHIFT_MIN

    lvl = EXACT_SHIFT_MIN
    for _ in range(5):
        lvl = newton._next_exact_shift(lvl, "psd")
    assert lvl == EXACT_SHIFT_MAX
    assert newton._next_exact_shift(lvl, "none+shift(0.1)") == pytest.approx(0.1 * lvl)
    assert newton._next_exact_shift(EXACT_SHIFT_MIN, "none+shift(0.1)") == EXACT_SHIFT_MIN
    assert newton._next_exact_shift(lvl, "none") == EXACT_SHIFT_MIN
    assert newton._next_exact_shift(lvl, "none+damped(1)") == EXACT_SHIFT_MIN
    assert newton._next_exact_shift(lvl, "psd+shift(3)") == EXACT_SHIFT_MAX
