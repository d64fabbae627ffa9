"""Effects on demand: only what a scene names is assembled, and each effect
changes the answer as theory says."""

import numpy as np
import pytest

import solver
from solver.cases import isotropic
from solver.scene.errors import SceneError

NU0 = isotropic(3500.0, nu=0.0)


def strip(effects=None, shrink=0.0, mesh=None, material=NU0, alpha_top=0.0):
    top = dict(material, alpha1=alpha_top, alpha2=alpha_top)
    return {
        "units": "cm",
        "surface": {"kind": "ribbon", "length": 10, "width": 2},
        "plies": [
            {"thickness": 0.1, "material": material, "fibers": {"kind": "isotropic"}},
            {"thickness": 0.1, "material": top, "fibers": {"kind": "isotropic"},
             "shrinkage": shrink},
        ],
        "effects": effects or {},
        "mesh": mesh or {"size": 0.4},
    }


def cantilever_tip(q, L, D):
    """Tip deflection of a clamped strip under uniform load q: q L^4 / (8 D)
    (Timoshenko & Gere, Mechanics of Materials, Table G-1, case 1)."""
    return q * L**4 / (8 * D)


CLAMP = [{"segment": [[-5, -1], [-5, 1]], "fix": "clamp"}]


def test_no_effects_no_terms():
    r = solver.simulate(strip(shrink=0.01))
    assert set(r.energy.terms) == {"membrane", "bending", "coupling", "frustration", "director"}
    assert "gravity" not in r.diagnostics["assembled_terms"]
    assert "ground" not in r.diagnostics["assembled_terms"]


def test_clamped_strip_sags_like_a_cantilever():
    r = solver.simulate(strip({"gravity": {"g": 9.81}, "supports": CLAMP}))
    assert r.status == "converged", r.message
    assert "gravity" in r.energy.terms and r.energy.terms["gravity"] < 0
    V = np.asarray(r.to_dict()["mesh"]["vertices"])
    rest = np.asarray(r.to_dict()["mesh"]["rest"])
    t_m, rho, E = 0.002, 1200.0, 3500.0 * 100  # E in N/cm^2
    q = rho * 9.81 * t_m * 1e-4  # N/cm^2
    D = E * 0.2**3 / 12  # nu = 0: plate and beam stiffness agree
    tip = -V[np.isclose(rest[:, 0], 5.0), 2].mean()
    assert tip == pytest.approx(cantilever_tip(q, 10.0, D), rel=0.03)
    # the clamped edge does not move
    np.testing.assert_allclose(V[np.isclose(rest[:, 0], -5.0), 2], 0.0, atol=1e-12)


def test_pinned_ends_sag_like_a_simply_supported_strip():
    """Pins hold positions only (rotation free): 5 q L^4 / (384 D) at mid-span
    (Timoshenko & Gere, Table G-2, case 1), against q L^4 / (8 D) clamped."""
    pins = [{"segment": [[-5, -1], [-5, 1]], "fix": "pin"},
            {"segment": [[5, -1], [5, 1]], "fix": "pin"}]
    r = solver.simulate(strip({"gravity": {"g": 9.81}, "supports": pins}))
    assert r.status == "converged", r.message
    V = np.asarray(r.to_dict()["mesh"]["vertices"])
    rest = np.asarray(r.to_dict()["mesh"]["rest"])
    q = 1200.0 * 9.81 * 0.002 * 1e-4
    D = 3500.0 * 100 * 0.2**3 / 12
    mid = np.abs(rest[:, 0]) < 0.25
    sag = -V[mid, 2].mean()
    assert sag == pytest.approx(5 * q * 10.0**4 / (384 * D), rel=0.05)


def test_thermal_cooling_curls_like_the_equivalent_shrinkage():
    """Top ply alpha = 1e-4 / K cooled by 100 K: stretch 0.99, as 1 % shrinkage."""
    a = solver.simulate(strip({"thermal": {"delta_T": -100.0}}, alpha_top=1e-4))
    b = solver.simulate(strip(shrink=0.01))
    assert a.status == b.status == "converged"
    assert a.summary.k1 == pytest.approx(b.summary.k1, rel=1e-6)
    assert a.summary.k1 > 0


def test_ground_holds_the_panel_up():
    r = solver.simulate(strip({"gravity": {"g": 9.81}, "ground": {"z": -1.0}}, shrink=0.01))
    assert r.status == "converged", r.message
    z = np.asarray(r.to_dict()["mesh"]["vertices"])[:, 2]
    assert z.min() > -1.0  # never through the plane
    assert z.min() < -1.0 + 0.02  # resting on it (within the barrier's reach, 1e-3 x size)
    assert "ground" in r.energy.terms


def test_pinned_points_stay():
    pts = [[-4.0, 0.0], [4.0, 0.5]]
    r = solver.simulate(strip({"supports": [{"points": pts, "fix": "pin"}]}, shrink=0.01))
    assert r.status == "converged", r.message
    V = np.asarray(r.to_dict()["mesh"]["vertices"])
    rest = np.asarray(r.to_dict()["mesh"]["rest"])
    for p in pts:
        i = np.argmin(np.linalg.norm(rest - p, axis=1))
        np.testing.assert_allclose(V[i], [*p, 0.0], atol=1e-12)


def test_gravity_without_support_is_a_scene_error():
    with pytest.raises(SceneError) as err:
        solver.simulate(strip({"gravity": {}}))
    assert err.value.path == ("effects", "gravity")


def test_unknown_effect_is_a_scene_error():
    with pytest.raises(SceneError) as err:
        solver.simulate(strip({"magnetism": {"B": 1}}))
    assert err.value.path[:2] == ("effects", "magnetism")
