"""Accuracy targets of the laminate model against theory.

Each test runs full ``solver.simulate`` scenes and compares the interior medians
(``result.summary``) with the reference formulas in :mod:`solver.cases`.
"""

import numpy as np
import pytest

import solver
from solver.cases import (
    RESIN,
    angle_diff,
    bilayer_ribbon,
    clt_free_curvature,
    clt_small_plate,
    isotropic,
    pixel_fibers,
    principal_curvatures_2d,
    reference_plies,
    timoshenko_curvature,
)


@pytest.mark.parametrize("t", [0.1, 0.4, 1.0])
def test_timoshenko_equal_isotropic_plies(t):
    """Setup 1 with an isotropic-stiffness material: k1 = 1.5 eps / t within 2 %."""
    r = solver.simulate(bilayer_ribbon(thickness=t, shrinkage=0.01))
    assert r.status == "converged", r.message
    ref = 1.5 * 0.01 / t
    assert r.summary.k1 == pytest.approx(ref, rel=0.02)
    assert abs(r.summary.k2) < 0.05 * ref
    assert angle_diff(r.summary.dir1_angle, 0.0) < 3.0  # bends along the ribbon (x)


@pytest.mark.parametrize("h_bot,E_bot", [(0.1, 7000.0), (0.25, 1000.0)])
def test_timoshenko_unequal_thickness_and_moduli(h_bot, E_bot):
    t, eps = 0.4, 0.01
    r = solver.simulate(bilayer_ribbon(thickness=t, shrinkage=eps, bottom=isotropic(E_bot),
                                       h_bottom=h_bot))
    assert r.status == "converged", r.message
    ref = timoshenko_curvature(eps, h_bot, t - h_bot, E_bot, RESIN["E1"])
    assert r.summary.k1 == pytest.approx(ref, rel=0.03)


@pytest.mark.parametrize("angles", [(0.0, 30.0), (-20.0, 50.0, 10.0), (15.0, 105.0)])
def test_small_deflection_orthotropic_plies_match_clt(angles):
    """Free small-deflection plate (L^2 k / t << 1): the panel takes CLT's free curvature.
    Principal curvatures within 5 % of the larger CLT value, direction within 3 deg."""
    eps, h, L = 1e-4, 0.1, 4.0
    scene = clt_small_plate(angles=angles, shrinkage=eps, ply_thickness=h, side=L)
    r = solver.simulate(scene)
    assert r.status == "converged", r.message
    k1, k2, ang = principal_curvatures_2d(clt_free_curvature(reference_plies(scene["plies"])))
    big = max(abs(k1), abs(k2))
    assert L * L * big / (h * len(angles)) < 0.1  # really small deflection
    assert abs(r.summary.k1 - k1) < 0.05 * big
    assert abs(r.summary.k2 - k2) < 0.05 * big
    assert angle_diff(r.summary.dir1_angle, ang) < 3.0


def test_pixelized_equals_uniform():
    """The paper's second setup: a pixel matrix of identical angles = the uniform input."""
    a = solver.simulate(bilayer_ribbon(thickness=0.2, shrinkage=0.01))
    b = solver.simulate(bilayer_ribbon(thickness=0.2, shrinkage=0.01, fibers=pixel_fibers()))
    assert b.status == "converged", b.message
    assert b.summary.k1 == pytest.approx(a.summary.k1, rel=0.01)


def _rotated_plate(deg, pattern="random"):
    th = np.deg2rad(deg)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    box = np.array([[-4, -2], [4, -2], [4, 2], [-4, 2]], dtype=float) @ R.T
    return {
        "surface": {"kind": "freeform", "boundary": box.tolist()},
        "plies": [
            {"thickness": 0.15, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": 10.0 + deg}, "shrinkage": 0.0},
            {"thickness": 0.15, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": 70.0 + deg}, "shrinkage": 0.01},
        ],
        "mesh": {"preset": "default", "pattern": pattern},
    }


def test_rotation_rotates_the_answer():
    a = solver.simulate(_rotated_plate(0.0))
    b = solver.simulate(_rotated_plate(30.0))
    assert a.status == b.status == "converged"
    assert b.summary.k1 == pytest.approx(a.summary.k1, rel=0.02)
    assert abs(b.summary.k2 - a.summary.k2) < 0.02 * abs(a.summary.k1)
    assert angle_diff(b.summary.dir1_angle, a.summary.dir1_angle + 30.0) < 3.0


def test_regular_and_random_triangulations_agree():
    a = solver.simulate(_rotated_plate(0.0, "random"))
    b = solver.simulate(_rotated_plate(0.0, "regular"))
    assert a.status == b.status == "converged"
    assert b.summary.k1 == pytest.approx(a.summary.k1, rel=0.02)
    assert abs(b.summary.k2 - a.summary.k2) < 0.02 * abs(a.summary.k1)
