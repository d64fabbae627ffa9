"""Presets bounded by curvature (``solver.mesh_size``) and ``mesh.target_error``.

The curvature error is about 0.65 (k h)^2 (docs/validation.md), so a preset keeps the
expected curvature times the edge length below 0.25 / 0.16 / 0.08 (preview / default /
accurate). The true error is known on the bilayer ribbons: finite-strain Timoshenko
(:func:`solver.cases.bilayer_finite_strain`, docs/model.md).
"""

import math

import pytest

import solver
from solver import cases
from solver.cases import bilayer_finite_strain, bilayer_ribbon
from solver.geometry.meshing import KH_BOUND, PRESET_FRACTIONS
from solver.mesh_size import expected_curvature, mesh_size
from solver.scene.errors import SceneError


def true_error(r, eps, t):
    exact = bilayer_finite_strain(eps) * eps / t
    return max(abs(r.summary.k1 - exact), abs(r.summary.k2)) / exact


def test_expected_curvature_is_clt_natural_curvature():
    """Equal isotropic-stiffness bilayer: k = 1.5 |e| / t per rest length (Timoshenko with
    the Green eigenstrain e, docs/model.md)."""
    eps, t = 0.01, 0.2
    e = 0.5 * ((1 - eps) ** 2 - 1)
    k = expected_curvature(bilayer_ribbon(thickness=t, shrinkage=eps))
    assert k == pytest.approx(1.5 * abs(e) / t, rel=1e-9)


@pytest.mark.parametrize("preset", ["preview", "default", "accurate"])
def test_preset_keeps_kh_below_its_bound(preset):
    """The 20 cm plate of 0.15 mm plies (k L ~ 6): the area alone would give k h = 0.48 at
    preview; the curvature bound takes over and says so."""
    sc = cases.slender_panel("plate20_0_90_top", mesh=preset)
    ms = mesh_size(sc)
    assert ms.bound == "curvature"
    assert ms.curvature * ms.size <= KH_BOUND[preset] + 1e-12
    assert ms.size < PRESET_FRACTIONS[preset] * 20.0
    # the ladder: h is the area size times 2^(-j/4), the coarsest such that meets the bound
    j = 4 * math.log2(PRESET_FRACTIONS[preset] * 20.0 / ms.size)
    assert j == pytest.approx(round(j), abs=1e-9)
    assert ms.curvature * ms.size * 2 ** 0.25 > KH_BOUND[preset]


def test_gently_curved_panel_keeps_the_area_size():
    sc = cases.setup1(mesh="preview")
    ms = mesh_size(sc)
    assert ms.bound in ("area", "width")
    r = solver.simulate(sc)
    assert r.diagnostics["mesh_size"]["bound"] == ms.bound
    assert r.diagnostics["mesh_size"]["size"] == pytest.approx(ms.size)


def test_nearby_curvatures_share_a_mesh():
    """A slider drag changes the curvature a little: the stepped size keeps the mesh (and the
    warm start's key)."""
    a = cases.slender_panel("plate20_0_90_top", mesh="preview")
    b = cases.slender_panel("plate20_0_90_top", mesh="preview")
    b["plies"][1]["shrinkage"] = a["plies"][1]["shrinkage"] * 1.03
    assert expected_curvature(b) > expected_curvature(a)
    assert mesh_size(a).size == mesh_size(b).size
    assert solver.mesh_key(a) == solver.mesh_key(b)


def test_vertex_estimate_knows_the_curvature_bound():
    sc = cases.slender_panel("plate20_0_90_top", mesh="preview")
    r = solver.simulate(sc)
    est = solver.estimate_vertices(sc)
    assert r.diagnostics["mesh_size"]["bound"] == "curvature"
    assert r.diagnostics["vertices"] <= est < 2.0 * r.diagnostics["vertices"]
    # the area alone would have given a quarter of the vertices
    assert r.diagnostics["vertices"] > 3.0 * 204


def test_refusal_says_the_curvature_set_the_size():
    sc = cases.slender_panel("plate20_0_90_top", mesh="accurate")
    with pytest.raises(SceneError) as exc:
        solver.simulate(sc, max_vertices=3000)
    msg = exc.value.detail[0]["msg"]
    assert "curvature" in msg and "choose a coarser mesh" in msg


@pytest.mark.parametrize("eps,preset,target", [(0.1, "preview", 0.05), (0.1, "default", 0.02)])
def test_rolled_ribbon_keeps_the_preset_promise(eps, preset, target):
    """At 10 % shrinkage (k = 0.79 1/cm, 1.26 turns) the area-sized preview missed by 10 %."""
    t = 0.2
    r = solver.simulate(bilayer_ribbon(thickness=t, shrinkage=eps, mesh=preset))
    assert r.status == "converged", r.message
    assert true_error(r, eps, t) < target


@pytest.mark.parametrize("eps,target", [(0.01, 0.005), (0.1, 0.02), (0.1, 0.01)])
def test_target_error_is_met_on_the_ribbons(eps, target):
    t = 0.2
    sc = bilayer_ribbon(thickness=t, shrinkage=eps)
    sc["mesh"] = {"target_error": target}
    r = solver.simulate(sc)
    assert r.status == "converged", r.message
    est = r.error_estimate
    assert est.met and est.target == target and est.relative <= target
    assert true_error(r, eps, t) < target
    rows = est.refinements
    assert len(rows) >= 2 and rows[-1].size == pytest.approx(est.size)
    assert rows[0].relative is None and rows[-1].relative == pytest.approx(est.relative)
    sizes = [row.size for row in rows]
    assert sizes == sorted(sizes, reverse=True)
    assert not any("target_error" in w for w in r.warnings)  # (the rolled one rolls past a turn)


def test_target_error_not_reached_says_so(monkeypatch):
    """The Timoshenko ribbon at 0.2 % needs three solves; allowed two, the result says so."""
    import solver.target_error

    monkeypatch.setattr(solver.target_error, "MAX_SOLVES", 2)
    sc = bilayer_ribbon(thickness=0.2, shrinkage=0.01)
    sc["mesh"] = {"target_error": 0.002}
    r = solver.simulate(sc)
    assert r.status == "converged"
    assert not r.error_estimate.met and r.error_estimate.relative > 0.002
    assert len(r.error_estimate.refinements) == 2
    assert any("target_error 0.2 % was not reached: 2 solves" in w for w in r.warnings)


def test_target_error_over_the_vertex_limit_is_refused():
    """The error model's mesh for 0.05 % on the rolled ribbon is over 3,000 vertices: refused
    before solving, like a preset, with a coarser mesh that fits."""
    sc = bilayer_ribbon(thickness=0.2, shrinkage=0.1)
    sc["mesh"] = {"target_error": 0.0005}
    assert solver.estimate_vertices(sc) > 3000
    with pytest.raises(SceneError) as exc:
        solver.simulate(sc, max_vertices=3000)
    msg = exc.value.detail[0]["msg"]
    assert "more than the limit of 3,000" in msg and "choose a coarser mesh" in msg


@pytest.mark.parametrize("mesh,field", [
    ({"target_error": 0.01, "preset": "default"}, "'preset' and 'target_error'"),
    ({"target_error": 0.01, "size": 0.5}, "'size' and 'target_error'"),
    ({"target_error": 0.0}, "target_error"),
    ({"target_error": 0.7}, "target_error"),
])
def test_target_error_validation(mesh, field):
    sc = bilayer_ribbon(thickness=0.2, shrinkage=0.01)
    sc["mesh"] = mesh
    with pytest.raises(SceneError) as exc:
        solver.simulate(sc)
    text = str(exc.value.detail)
    assert field in text and "mesh" in text
