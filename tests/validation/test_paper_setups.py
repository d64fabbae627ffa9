"""A few points of each figure of the paper's EVALUATION (docs/validation.md), issue 4.

Light: preview/default presets and ~800-vertex plates, about 30 s in all. The figures
themselves come from ``docs/make_figures.py``; the tolerances below are stated per test
with the measured margin.
"""

import math

import pytest

import solver
from tests.reference import (
    angle_diff,
    clt_free_curvature,
    principal_curvatures_2d,
)

EPS = 0.01
RESIN = {"E1": 3500.0, "E2": 3500.0, "G12": 3500.0 / 2.6, "nu12": 0.3, "density": 1200.0}
CARBON = {"E1": 142000.0, "E2": 10300.0, "G12": 7200.0, "nu12": 0.27}  # solver's carbon_epoxy


def green(s):
    return ((1.0 - s) ** 2 - 1.0) / 2.0


def _ply(t, mat, angle, shrink, fibers=None):
    return {"thickness": t, "material": mat,
            "fibers": fibers or {"kind": "uniform", "angle": angle}, "shrinkage": shrink}


def ribbon(t, bot, top, mesh="default", width=4.0, fibers=(None, None)):
    return {"units": "cm", "surface": {"kind": "ribbon", "length": 10, "width": width},
            "plies": [_ply(t / 2, *bot, fibers=fibers[0]), _ply(t / 2, *top, fibers=fibers[1])],
            "mesh": {"preset": mesh}}


def run(scene):
    r = solver.simulate(scene)
    assert r.status == "converged", r.message
    return r


# -- Fig. 5a: setup 1 against Timoshenko, setup 2 = setup 1 --------------------------------------


@pytest.mark.parametrize("t", [0.2, 1.0])
def test_setup1_timoshenko(t):
    """Isotropic-stiffness plies: k1 = 1.5 eps / t within 2 % (measured +0.5 %, which is the
    finite-strain factor); against the model's finite-strain value within 0.3 % (measured
    0.03 % at the default preset)."""
    r = run(ribbon(t, (RESIN, 0.0, 0.0), (RESIN, 90.0, {"transverse": EPS, "fiber": 0.0})))
    assert r.summary.k1 == pytest.approx(1.5 * EPS / t, rel=0.02)
    exact = 1.5 * EPS / t * (1 - EPS / 2) / (1 - EPS + EPS**2 / 2)
    assert r.summary.k1 == pytest.approx(exact, rel=0.003)
    assert abs(r.summary.k2) < 0.02 * r.summary.k1
    assert angle_diff(r.summary.dir1_angle, 0.0) < 2.0


def test_setup2_pixelized_equals_setup1():
    """carbon_epoxy, t = 0.2: pixel matrices with every border forced into the mesh (values
    alternating 0/180 and 90/-90: the same fibers) give setup 1's k1 within 1 % (measured
    0.01 %), and setup 1 matches CLT within 1 % (measured 0.01 %)."""
    t = 0.2
    chk = [{"kind": "pixels", "angles": [[0.0 if (i + j) % 2 else 180.0 for j in range(10)]
                                         for i in range(4)]},
           {"kind": "pixels", "angles": [[90.0 if (i + j) % 2 else -90.0 for j in range(10)]
                                         for i in range(4)]}]
    a = run(ribbon(t, ("carbon_epoxy", 0.0, 0.0), ("carbon_epoxy", 90.0, EPS)))
    b = run(ribbon(t, ("carbon_epoxy", 0.0, 0.0), ("carbon_epoxy", 90.0, EPS), fibers=chk))
    assert b.diagnostics["vertices"] != a.diagnostics["vertices"]  # the borders are in the mesh
    assert b.summary.k1 == pytest.approx(a.summary.k1, rel=0.01)
    K = clt_free_curvature([dict(CARBON, theta=0.0, h=t / 2, e1=0.0, e2=0.0),
                            dict(CARBON, theta=90.0, h=t / 2, e1=0.0, e2=green(EPS))])
    # linear CLT per reference length; the geometric curvature is ~0.5 % higher (stretch)
    assert a.summary.k1 == pytest.approx(K[0], rel=0.01)


# -- Fig. 5b: setup 3, frustrated ribbons ---------------------------------------------------------


def _setup3_clt(t):
    K = clt_free_curvature([dict(CARBON, theta=0.0, h=t / 2, e1=0.0, e2=green(EPS)),
                            dict(CARBON, theta=90.0, h=t / 2, e1=0.0, e2=green(EPS))])
    return principal_curvatures_2d(K)[:2]


def test_setup3_thick_ribbon_reaches_linear_theory():
    """w^2 k / t = 0.14 (t = 1): both principal curvatures within 2 % of CLT's saddle
    (measured +0.5 %, the finite-strain stretch)."""
    r = run(ribbon(1.0, ("carbon_epoxy", 0.0, EPS), ("carbon_epoxy", 90.0, EPS)))
    k1, k2 = _setup3_clt(1.0)
    assert r.summary.k1 == pytest.approx(k1, rel=0.02)
    assert r.summary.k2 == pytest.approx(k2, rel=0.02)


def test_setup3_thin_ribbon_is_frustrated():
    """w^2 k / t = 13.7 (t = 0.1): the saddle cannot form; k1 is 18 % and k2 70 % below
    CLT (measured): assert more than 10 % and 50 %."""
    r = run(ribbon(0.1, ("carbon_epoxy", 0.0, EPS), ("carbon_epoxy", 90.0, EPS)))
    k1, k2 = _setup3_clt(0.1)
    assert 0.5 * k1 < r.summary.k1 < 0.9 * k1
    assert 0.0 > r.summary.k2 > 0.5 * k2


# -- Fig. 7: setup 4 --------------------------------------------------------------------------------


def setup4(angle, side=10.0, mesh=None):
    return {"units": "cm", "surface": {"kind": "plate", "length": side, "width": side},
            "plies": [_ply(0.2, "carbon_epoxy", 0.0, EPS), _ply(0.2, "carbon_epoxy", angle, EPS)],
            "mesh": mesh or {"preset": "preview"}}


#: setup 4 (10 x 10 x 0.4 cm) on the finest mesh, h = 10/136 cm (23,512 vertices), tolerance
#: 1e-10: (k1, k2, dir1). Recorded with bench/accuracy_vs_time.py's run().
SETUP4_FINEST = {45.0: (0.016420, -0.016522, 157.19), 90.0: (0.018207, -0.018207, 0.0)}


@pytest.mark.parametrize("angle", [45.0, 90.0])
def test_setup4_against_finest(angle):
    """The paper's 10 cm plate has L^2 k / t ~ 4.6 (not small deflection: 13 % below CLT at
    45 deg), so it is checked against the recorded finest run: the preview preset within
    1.5 % (measured 0.45 % at 45 deg in bench/accuracy_vs_time.py; the margin covers a
    different triangulation), direction within 1 deg."""
    r = run(setup4(angle))
    k1, k2, d = SETUP4_FINEST[angle]
    big = max(abs(k1), abs(k2))
    assert abs(r.summary.k1 - k1) < 0.015 * big
    assert abs(r.summary.k2 - k2) < 0.015 * big
    assert angle_diff(r.summary.dir1_angle, d) < 1.0


@pytest.mark.parametrize("angle", [30.0, 60.0])
def test_setup4_small_plate_matches_clt(angle):
    """The same laminate as a 2 x 2 cm plate (L^2 k / t < 0.25): CLT within 2 % (measured
    < 1 %: the finite-strain stretch) and direction within 1 deg."""
    r = run(setup4(angle, side=2.0, mesh={"preset": "default"}))
    K = clt_free_curvature([dict(CARBON, theta=0.0, h=0.2, e1=0.0, e2=green(EPS)),
                            dict(CARBON, theta=angle, h=0.2, e1=0.0, e2=green(EPS))])
    k1, k2, ang = principal_curvatures_2d(K)
    big = max(abs(k1), abs(k2))
    assert abs(r.summary.k1 - k1) < 0.02 * big
    assert abs(r.summary.k2 - k2) < 0.02 * big
    assert angle_diff(r.summary.dir1_angle, ang) < 1.0


# -- finite strain ---------------------------------------------------------------------------------


def test_finite_strain_ten_percent():
    """Setup 1 at 10 % shrinkage (t = 1): k t / eps within 2 % of 1.5 / (1 - eps/2) = 1.579
    (measured 1.576; the model's exact value is 1.5746), i.e. clearly above 1.5."""
    eps, t = 0.1, 1.0
    r = run(ribbon(t, (RESIN, 0.0, 0.0), (RESIN, 90.0, {"transverse": eps, "fiber": 0.0})))
    ratio = r.summary.k1 * t / eps
    assert ratio == pytest.approx(1.5 / (1 - eps / 2), rel=0.02)
    assert ratio > 1.55


# -- geometric nonlinearity: the cross-ply transition -------------------------------------------


def crossply(x, t=0.2):
    """[0/90] isotropic-stiffness square of side L = x sqrt(t / k), both plies 1 %."""
    k = 1.5 * abs(green(EPS)) / t  # CLT: k_xx = -k_yy = 1.5 |e| / t for these plies
    L = x * math.sqrt(t / k)
    sh = {"transverse": EPS, "fiber": 0.0}
    return {"units": "cm", "surface": {"kind": "plate", "length": L, "width": L},
            "plies": [_ply(t / 2, RESIN, 0.0, sh), _ply(t / 2, RESIN, 90.0, sh)],
            "mesh": {"size": L / 24}}, k


def test_crossply_saddle_below_transition():
    """L sqrt(k/t) = 4.5, below the simulated bifurcation at ~5.9: a symmetric saddle
    (|k2|/|k1| = 0.98 .. 1.02 measured; assert within 5 %) reduced to ~0.53 k."""
    sc, k = crossply(4.5)
    r = run(sc)
    k1, k2 = r.summary.k1, r.summary.k2
    assert k1 > 0 > k2
    assert abs(k2) / k1 == pytest.approx(1.0, abs=0.05)
    assert 0.4 * k < k1 < 0.7 * k


def test_crossply_cylinder_above_transition():
    """L sqrt(k/t) = 8: a near-cylinder (|k_small|/|k_big| = 0.08 measured; assert < 0.2)
    whose curvature approaches k (0.66 k measured; assert > 0.55 k)."""
    sc, k = crossply(8.0)
    r = run(sc)
    big, small = sorted((abs(r.summary.k1), abs(r.summary.k2)), reverse=True)
    assert small / big < 0.2
    assert big > 0.55 * k


# -- narrow twist, wide coil: +-45 strips (Armon et al. 2011) -----------------------------------


def strip(x, t=0.2, aspect=4.0, div=8):
    """Strip of width w = x sqrt(t / k), length 4 w, isotropic-stiffness plies at -45/+45,
    both shrinking 1 % across the fibers: a natural saddle +-k along the diagonals."""
    k = 1.5 * abs(green(EPS)) / t  # CLT: principal curvatures +-1.5 |e| / t for these plies
    w = x * math.sqrt(t / k)
    sh = {"transverse": EPS, "fiber": 0.0}
    return {"units": "cm", "surface": {"kind": "ribbon", "length": aspect * w, "width": w},
            "plies": [_ply(t / 2, RESIN, -45.0, sh), _ply(t / 2, RESIN, 45.0, sh)],
            "mesh": {"size": w / div}}, k


def test_narrow_strip_twists():
    """w sqrt(k/t) = 2, well below the simulated transition at ~4.5 (uniform theory 5.14):
    a helicoid, k1 = -k2 with directions at 45 deg to the strip (measured at h = w/12:
    k1 = 0.817 k, asymmetry 0.000; assert |k2|/k1 within 5 % of 1)."""
    sc, k = strip(2.0)
    r = run(sc)
    k1, k2 = r.summary.k1, r.summary.k2
    assert abs(k2) / k1 == pytest.approx(1.0, abs=0.05)
    assert 0.7 * k < k1 < 0.95 * k
    assert angle_diff(r.summary.dir1_angle, 135.0) < 5.0


def test_wide_strip_coils():
    """w sqrt(k/t) = 8: one principal curvature survives (measured at h = w/12: 0.746 k and
    -0.028 k, asymmetry 0.93; assert asymmetry > 0.8 and the big one > 0.6 k)."""
    sc, k = strip(8.0)
    r = run(sc)
    big, small = sorted((abs(r.summary.k1), abs(r.summary.k2)), reverse=True)
    assert (big - small) / (big + small) > 0.8
    assert big > 0.6 * k
