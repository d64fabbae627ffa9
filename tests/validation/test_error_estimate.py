"""``scene.mesh.estimate_error``: the Richardson estimate against known errors.

The true error is known on the bilayer ribbon (finite-strain Timoshenko,
:func:`solver.cases.bilayer_finite_strain`). Measured (bench/accuracy_vs_time.py,
docs/validation.md): estimate / true error = 0.94-1.07 at h/sqrt(A) = 1/24..1/96 at 1 %
shrinkage, 0.97-1.06 on the 10 %-shrinkage rolled ribbon. Asserted: within 0.6-1.6x.
"""

import pytest

import solver
from solver.cases import bilayer_finite_strain, bilayer_ribbon


def true_error(r, eps, t):
    exact = bilayer_finite_strain(eps) * eps / t
    return max(abs(r.summary.k1 - exact), abs(r.summary.k2)) / exact


@pytest.mark.parametrize("eps,preset", [(0.01, "default"),
                                        (0.1, "preview"), (0.1, "default")])
def test_estimate_tracks_the_known_error(eps, preset):
    t = 0.2
    sc = bilayer_ribbon(thickness=t, shrinkage=eps, mesh=preset)
    sc["mesh"]["estimate_error"] = True
    r = solver.simulate(sc)
    assert r.status == "converged", r.message
    est = r.error_estimate
    assert est is not None and est.reliable, est
    err = true_error(r, eps, t)
    assert 0.6 * err < est.relative < 1.6 * err, (est.relative, err)
    # the extrapolated curvature is closer to the exact one than the solve itself
    exact = bilayer_finite_strain(eps) * eps / t
    assert abs(est.k1 - exact) < 0.5 * abs(r.summary.k1 - exact)
    assert est.coarse_size == pytest.approx(2 * est.size)
    assert est.coarse_vertices < 0.4 * r.diagnostics["vertices"]


def test_no_estimate_unless_asked():
    r = solver.simulate(bilayer_ribbon(thickness=0.2, shrinkage=0.01, mesh="preview"))
    assert r.error_estimate is None
    assert "error_estimate" in r.to_dict()  # present in the wire format, as null


def test_too_coarse_companion_is_flagged_unreliable():
    sc = bilayer_ribbon(thickness=0.2, shrinkage=0.01)
    sc["mesh"] = {"size": 2.0, "estimate_error": True}
    r = solver.simulate(sc)
    est = r.error_estimate
    assert not est.reliable
    assert "vertices" in est.message
