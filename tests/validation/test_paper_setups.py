"""A few points of each figure of the paper's EVALUATION (docs/validation.md).

Light: preview/default presets and ~800-vertex plates, about 30 s in all. The figures
themselves come from ``docs/make_figures.py``; the tolerances below are stated per test
with the measured margin.
"""

import json
from pathlib import Path

import pytest

import solver
from solver import cases
from solver.cases import EPS

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run(scene):
    r = solver.simulate(scene)
    assert r.status == "converged", r.message
    return r


def _clt(scene):
    """CLT's (k1, k2, direction of k1) of the scene's laminate."""
    plies = cases.reference_plies(scene["plies"])
    return cases.principal_curvatures_2d(cases.clt_free_curvature(plies))


@pytest.mark.parametrize("factory,file", [(cases.setup1, "setup1_bilayer_ribbon.json"),
                                          (cases.setup2, "setup2_pixelized_ribbon.json"),
                                          (cases.setup3, "setup3_frustrated_ribbon.json"),
                                          (cases.setup4, "setup4_square_angle.json")])
def test_setup_factories_are_the_examples(factory, file):
    example = json.loads((EXAMPLES / file).read_text(encoding="utf-8"))
    example.pop("version")
    assert factory() == example


# -- Fig. 5a: setup 1 against Timoshenko, setup 2 = setup 1 --------------------------------------


@pytest.mark.parametrize("t", [0.2, 1.0])
def test_setup1_timoshenko(t):
    """Isotropic-stiffness plies: k1 = 1.5 eps / t within 2 % (measured +0.5 %, which is the
    finite-strain factor); against the model's finite-strain value within 0.3 % (measured
    0.03 % at the default preset)."""
    r = run(cases.bilayer_ribbon(thickness=t, shrinkage=EPS))
    assert r.summary.k1 == pytest.approx(1.5 * EPS / t, rel=0.02)
    assert r.summary.k1 == pytest.approx(cases.bilayer_finite_strain(EPS) * EPS / t, rel=0.003)
    assert abs(r.summary.k2) < 0.02 * r.summary.k1
    assert cases.angle_diff(r.summary.dir1_angle, 0.0) < 2.0


def test_setup2_pixelized_equals_setup1():
    """carbon_epoxy, t = 0.2: pixel matrices with every border forced into the mesh (values
    alternating 0/180 and 90/-90: the same fibers) give setup 1's k1 within 1 % (measured
    0.01 %), and setup 1 matches CLT within 1 % (measured 0.01 %)."""
    a = run(cases.setup1(mesh="default"))
    b = run(cases.setup2(pattern="checkerboard", mesh="default"))
    assert b.diagnostics["vertices"] != a.diagnostics["vertices"]  # the borders are in the mesh
    assert b.summary.k1 == pytest.approx(a.summary.k1, rel=0.01)
    K = cases.clt_free_curvature(cases.reference_plies(cases.setup1()["plies"]))
    # linear CLT per reference length; the geometric curvature is ~0.5 % higher (stretch)
    assert a.summary.k1 == pytest.approx(K[0], rel=0.01)


# -- Fig. 5b: setup 3, frustrated ribbons ---------------------------------------------------------


def test_setup3_thick_ribbon_reaches_linear_theory():
    """w^2 k / t = 0.14 (t = 1): both principal curvatures within 2 % of CLT's saddle
    (measured +0.5 %, the finite-strain stretch)."""
    sc = cases.setup3(thickness=1.0, mesh="default")
    r = run(sc)
    k1, k2, _ = _clt(sc)
    assert r.summary.k1 == pytest.approx(k1, rel=0.02)
    assert r.summary.k2 == pytest.approx(k2, rel=0.02)


def test_setup3_thin_ribbon_is_frustrated():
    """w^2 k / t = 13.7 (t = 0.1): the saddle cannot form; k1 is 18 % and k2 70 % below
    CLT (measured): assert more than 10 % and 50 %."""
    sc = cases.setup3(thickness=0.1, mesh="default")
    r = run(sc)
    k1, k2, _ = _clt(sc)
    assert 0.5 * k1 < r.summary.k1 < 0.9 * k1
    assert 0.0 > r.summary.k2 > 0.5 * k2


# -- Fig. 7: setup 4 --------------------------------------------------------------------------------


#: setup 4 (10 x 10 x 0.4 cm) on the finest mesh, h = 10/136 cm (23,512 vertices), tolerance
#: 1e-10: (k1, k2, dir1). Recorded with bench/accuracy_vs_time.py's run().
SETUP4_FINEST = {45.0: (0.016420, -0.016522, 157.19), 90.0: (0.018207, -0.018207, 0.0)}


@pytest.mark.parametrize("angle", [45.0, 90.0])
def test_setup4_against_finest(angle):
    """The paper's 10 cm plate has L^2 k / t ~ 4.6 (not small deflection: 13 % below CLT at
    45 deg), so it is checked against the recorded finest run: the preview preset within
    1.5 % (measured 0.45 % at 45 deg in bench/accuracy_vs_time.py; the margin covers a
    different triangulation), direction within 1 deg."""
    r = run(cases.setup4(angle=angle))
    k1, k2, d = SETUP4_FINEST[angle]
    big = max(abs(k1), abs(k2))
    assert abs(r.summary.k1 - k1) < 0.015 * big
    assert abs(r.summary.k2 - k2) < 0.015 * big
    assert cases.angle_diff(r.summary.dir1_angle, d) < 1.0


@pytest.mark.parametrize("angle", [30.0, 60.0])
def test_setup4_small_plate_matches_clt(angle):
    """The same laminate as a 2 x 2 cm plate (L^2 k / t < 0.25): CLT within 2 % (measured
    < 1 %: the finite-strain stretch) and direction within 1 deg."""
    sc = cases.setup4(angle=angle, side=2.0, mesh="default")
    r = run(sc)
    k1, k2, ang = _clt(sc)
    big = max(abs(k1), abs(k2))
    assert abs(r.summary.k1 - k1) < 0.02 * big
    assert abs(r.summary.k2 - k2) < 0.02 * big
    assert cases.angle_diff(r.summary.dir1_angle, ang) < 1.0


# -- finite strain ---------------------------------------------------------------------------------


def test_finite_strain_ten_percent():
    """Setup 1 at 10 % shrinkage (t = 1): k t / eps within 2 % of 1.5 / (1 - eps/2) = 1.579
    (measured 1.576; the model's exact value is 1.5746), i.e. clearly above 1.5."""
    eps, t = 0.1, 1.0
    r = run(cases.bilayer_ribbon(thickness=t, shrinkage=eps))
    ratio = r.summary.k1 * t / eps
    assert ratio == pytest.approx(cases.bilayer_finite_strain_estimate(eps), rel=0.02)
    assert ratio > 1.55


# -- geometric nonlinearity: the cross-ply transition -------------------------------------------


def test_crossply_saddle_below_transition():
    """L sqrt(k/t) = 4.5, below the simulated bifurcation at ~5.9: a symmetric saddle
    (|k2|/|k1| = 0.98 .. 1.02 measured; assert within 5 %) reduced to ~0.53 k."""
    sc = cases.crossply_square(x=4.5)
    k = cases.clt_natural_curvature(sc["plies"])  # k_xx = -k_yy = 1.5 |e| / t for these plies
    r = run(sc)
    k1, k2 = r.summary.k1, r.summary.k2
    assert k1 > 0 > k2
    assert abs(k2) / k1 == pytest.approx(1.0, abs=0.05)
    assert 0.4 * k < k1 < 0.7 * k


def test_crossply_cylinder_above_transition():
    """L sqrt(k/t) = 8: a near-cylinder (|k_small|/|k_big| = 0.08 measured; assert < 0.2)
    whose curvature approaches k (0.66 k measured; assert > 0.55 k)."""
    sc = cases.crossply_square(x=8.0)
    k = cases.clt_natural_curvature(sc["plies"])
    r = run(sc)
    big, small = sorted((abs(r.summary.k1), abs(r.summary.k2)), reverse=True)
    assert small / big < 0.2
    assert big > 0.55 * k


# -- narrow twist, wide coil: +-45 strips (Armon et al. 2011) -----------------------------------


def test_narrow_strip_twists():
    """w sqrt(k/t) = 2, well below the simulated transition at ~4.5 (uniform theory 5.14):
    a helicoid, k1 = -k2 with directions at 45 deg to the strip (measured at h = w/12:
    k1 = 0.817 k, asymmetry 0.000; assert |k2|/k1 within 5 % of 1)."""
    sc = cases.strip(x=2.0)
    k = cases.clt_natural_curvature(sc["plies"])  # principal curvatures +-1.5 |e| / t
    r = run(sc)
    k1, k2 = r.summary.k1, r.summary.k2
    assert abs(k2) / k1 == pytest.approx(1.0, abs=0.05)
    assert 0.7 * k < k1 < 0.95 * k
    assert cases.angle_diff(r.summary.dir1_angle, 135.0) < 5.0


def test_wide_strip_coils():
    """w sqrt(k/t) = 8: one principal curvature survives (measured at h = w/12: 0.746 k and
    -0.028 k, asymmetry 0.93; assert asymmetry > 0.8 and the big one > 0.6 k)."""
    sc = cases.strip(x=8.0)
    k = cases.clt_natural_curvature(sc["plies"])
    r = run(sc)
    big, small = sorted((abs(r.summary.k1), abs(r.summary.k2)), reverse=True)
    assert (big - small) / (big + small) > 0.8
    assert big > 0.6 * k
