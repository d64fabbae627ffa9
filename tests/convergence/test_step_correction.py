"""Second-order corrected Newton steps: the same equilibria in fewer iterations on
large-rotation problems (iteration counts are deterministic)."""

import numpy as np

from solver import minimize
from solver.cases import hanging_net
from solver.terms.base import Term
from solver.terms.springs import Springs


def test_hanging_net_converges_faster_with_corrected_steps(monkeypatch):
    system, X0, fixed = hanging_net(15)
    r = minimize(system, X0, fixed=fixed)
    assert r.status == "converged" and r.stable
    assert r.n_corrected > 0
    monkeypatch.setattr(Springs, "remainder_force", Term.remainder_force)
    system, X0, fixed = hanging_net(15)
    assert not system.corrects_steps
    plain = minimize(system, X0, fixed=fixed)
    assert plain.status == "converged" and plain.n_corrected == 0
    assert r.nit < plain.nit
    np.testing.assert_allclose(r.x, plain.x, atol=1e-6)
    assert abs(r.energy - plain.energy) <= 1e-9 * abs(plain.energy)
