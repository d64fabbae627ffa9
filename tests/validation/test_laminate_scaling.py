"""Thickness in physical range, and laminate numerics free of units and magnitudes.

- A ply (or a region's thickness override) must be at least 1e-6 of the panel's diagonal
  and thinner than it, the laminate at least 1e-5 of it and thinner than it: 1e-200 used
  to be a LinAlgError, 1e-300 a flat panel, 1e-30 nonsense curvatures.
- CLT is reduced in units of the laminate thickness and a modulus scale: scaling every
  length by 1e-4 or 1e4, or every modulus by 1e-6 or 1e6, gives the same curvature times
  length (natural state to round-off; the solved shape to 1e-9); the thinnest accepted
  ply still gives Timoshenko's curvature.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import solver
from solver import cases
from solver.core.continuation import solve
from solver.geometry.meshing import build_mesh
from solver.geometry.panel import panel_polygon
from solver.laminate.clt import laminate, plane_stress_Q
from solver.laminate.fields import eigenstrains, ply_fields
from solver.laminate.model import build_shell_model
from solver.scene.checks import parse_scene
from solver.scene.schema import MIN_LAMINATE_RATIO, MIN_THICKNESS_RATIO
from solver.simulate import STRESS_SCALE, _guess

RIBBON = cases.bilayer_ribbon(thickness=0.2, shrinkage=0.01, bottom="carbon_epoxy",
                              top="carbon_epoxy", mesh="preview")
DIAG = float(np.hypot(10.0, 4.0))


def _with_thickness(t_bottom, t_top=None):
    s = copy.deepcopy(RIBBON)
    s["plies"][0]["thickness"] = t_bottom
    s["plies"][1]["thickness"] = t_bottom if t_top is None else t_top
    return s


@pytest.mark.parametrize("t", [1e-300, 1e-200, 1e-30, 1e-9, 0.99 * MIN_THICKNESS_RATIO * DIAG])
def test_too_thin_plies_are_refused(t):
    with pytest.raises(solver.SceneError) as info:
        parse_scene(_with_thickness(0.1, t))
    assert info.value.path == ("plies", 1, "thickness")
    assert "thinner than 1e-06 of the panel's diagonal" in info.value.message


def test_too_thick_plies_and_laminates_are_refused():
    with pytest.raises(solver.SceneError) as info:
        parse_scene(_with_thickness(0.1, 1.01 * DIAG))
    assert info.value.path == ("plies", 1, "thickness")
    with pytest.raises(solver.SceneError) as info:  # each ply fits, the laminate does not
        parse_scene(_with_thickness(0.6 * DIAG))
    assert info.value.path == ("plies",) and "together" in info.value.message


def test_region_thickness_overrides_are_checked():
    s = _with_thickness(0.1)
    s["plies"][1]["fibers"] = {"kind": "regions", "cutters": [[[0, -3], [0, 3]]],
                               "regions": [{"point": [1, 0], "angle": 90, "thickness": 1e-30}]}
    with pytest.raises(solver.SceneError) as info:
        parse_scene(s)
    assert info.value.path == ("plies", 1, "fibers", "regions", 0, "thickness")
    s["plies"][1]["fibers"]["regions"][0]["thickness"] = 0.2
    parse_scene(s)


def _natural(h, E=1.0):
    """CLT natural state of the ribbon's two carbon plies (0 and 90 deg, the top shrinking
    1 %) at thicknesses h (2,) and moduli scaled by E, for three faces."""
    m = cases.CARBON_EPOXY
    Q = plane_stress_Q(m["E1"] * E, m["E2"] * E, m["G12"] * E, m["nu12"])
    Q = np.broadcast_to(Q, (2, 3, 3, 3))
    angle = np.deg2rad(np.array([[0.0] * 3, [90.0] * 3]))
    e = np.zeros((2, 3, 3))
    e[1, :, 1] = cases.green_strain(0.01)
    thick = np.array([[h[0]] * 3, [h[1]] * 3], dtype=float)
    return laminate(thickness=thick, Q=Q, angle=angle, eigenstrain=e)


@pytest.mark.parametrize("L", [1e-4, 1e4, 1e-12, 1e12])
@pytest.mark.parametrize("E", [1e-6, 1.0, 1e6])
def test_clt_is_free_of_units_and_moduli(L, E):
    h = np.array([0.1, 0.07])
    ref = _natural(h)
    lam = _natural(h * L, E)
    H = ref.thickness[0]
    # natural curvature times length, natural strain, frustration per (modulus x length)
    np.testing.assert_allclose(lam.s_star[:, 3:] * L, ref.s_star[:, 3:], rtol=1e-12, atol=0)
    np.testing.assert_allclose(lam.s_star[:, :3], ref.s_star[:, :3], rtol=1e-12,
                               atol=1e-15 * np.abs(ref.s_star[:, :3]).max())
    np.testing.assert_allclose(lam.frustration / (E * L), ref.frustration, rtol=1e-12)
    # stiffness blocks scale as E L, E L^2, E L^3
    np.testing.assert_allclose(lam.A / (E * L), ref.A, rtol=1e-12, atol=1e-12 * ref.A.max())
    np.testing.assert_allclose(lam.D / (E * L**3), ref.D, rtol=1e-12, atol=1e-12 * ref.D.max())
    np.testing.assert_allclose(lam.B / (E * L**2), ref.B, rtol=1e-12,
                               atol=1e-12 * H * ref.A.max())


@pytest.mark.parametrize("t", [1e-200, 1e-300])
def test_clt_stays_finite_where_the_old_reduction_was_singular(t):
    lam = _natural(np.array([t, t]))
    ref = _natural(np.array([0.1, 0.1]))
    np.testing.assert_allclose(lam.s_star[:, 3:] * t, ref.s_star[:, 3:] * 0.1, rtol=1e-12)


def _timoshenko_case(t_bottom, t_top, kl=0.75):
    """Isotropic bilayer ribbon (10 x 4) whose top ply shrinks just enough to bend it by
    ``kl`` radians over its length; (scene, Timoshenko's curvature)."""
    k1 = cases.timoshenko_curvature(1.0, t_bottom, t_top, 1.0, 1.0)  # per unit strain
    e = kl / 10.0 / k1
    eps = 1.0 - np.sqrt(1.0 - 2.0 * e)  # the shrinkage whose Green strain is -e
    s = cases.bilayer_ribbon(thickness=t_bottom + t_top, h_bottom=t_bottom, shrinkage=eps,
                             mesh="default")
    return s, k1 * e


def _natural_curvature(scene):
    sc = parse_scene(scene)  # accepted
    fields = ply_fields(sc, build_mesh(sc))
    Q = plane_stress_Q(fields.E1, fields.E2, fields.G12, fields.nu12) * STRESS_SCALE["cm"]
    lam = laminate(thickness=fields.thickness, Q=Q, angle=np.deg2rad(fields.angle),
                   eigenstrain=eigenstrains(fields))
    return lam.s_star[:, 3]


@pytest.mark.parametrize("t_bottom, t_top", [
    (9 * MIN_THICKNESS_RATIO * DIAG, 1.000001 * MIN_THICKNESS_RATIO * DIAG),  # thinnest ply
    (0.500001 * MIN_LAMINATE_RATIO * DIAG, 0.500001 * MIN_LAMINATE_RATIO * DIAG),  # laminate
], ids=["thinnest ply", "thinnest laminate"])
def test_thinnest_accepted_plies_match_timoshenko(t_bottom, t_top):
    """At the lower limits, CLT's natural curvature is Timoshenko's (1925) to round-off,
    and the solved ribbon follows it (within 2 %, the mesh's and finite strain's share)."""
    s, k_tim = _timoshenko_case(t_bottom, t_top)
    np.testing.assert_allclose(_natural_curvature(s), k_tim, rtol=1e-10)
    r = solver.simulate(s)
    assert r.status == "converged", r.message
    assert abs(r.summary.k1 / k_tim - 1) < 0.02, (r.summary.k1, k_tim)


def test_thinner_laminates_are_refused():
    with pytest.raises(solver.SceneError) as info:
        parse_scene(_with_thickness(0.45 * MIN_LAMINATE_RATIO * DIAG))
    assert info.value.path == ("plies",) and "beyond the solver" in info.value.message


def _solve_scaled(sc, mesh, L, E):
    """The ribbon's shell on ``mesh`` scaled by L (lengths) and E (moduli), solved to
    1e-12 from the linear-theory start; returns the mid-surface (n, 3) / L."""
    fields = ply_fields(sc, mesh)
    fields.thickness = fields.thickness * L
    Q = plane_stress_Q(fields.E1 * E, fields.E2 * E, fields.G12 * E, fields.nu12)
    lam = laminate(thickness=fields.thickness, Q=Q, angle=np.deg2rad(fields.angle),
                   eigenstrain=eigenstrains(fields))
    model = build_shell_model(mesh.vertices * L, mesh.faces, lam)
    X0 = _guess(model, lam)
    res, _ = solve(model.system, X0, set_load=model.shell.set_load, tol=1e-12, max_iter=200)
    assert res.status == "converged", res.message
    return res.x[: model.n_mesh] / L, model, panel_polygon(sc)


@pytest.mark.parametrize("L, E", [(1e-4, 1.0), (1e4, 1.0), (1.0, 1e-6), (1.0, 1e6)])
def test_solved_shape_is_free_of_units_and_moduli(L, E):
    """Same mesh (scaled exactly), every length times L, every modulus times E: the same
    shape in proportion, hence the same curvature times length, to 1e-9."""
    from solver.analysis import analyze

    sc = parse_scene(RIBBON)
    mesh = build_mesh(sc)
    x_ref, model, panel = _solve_scaled(sc, mesh, 1.0, 1.0)
    x, _, _ = _solve_scaled(sc, mesh, L, E)
    assert np.abs(x - x_ref).max() <= 1e-9 * np.ptp(x_ref, axis=0).max()
    k_ref = analyze(x_ref, model, panel).summary
    k = analyze(x, model, panel).summary  # x is in the reference's length unit
    assert abs(k["k1"] - k_ref["k1"]) <= 1e-9 * abs(k_ref["k1"])
