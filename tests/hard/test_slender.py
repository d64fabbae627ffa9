"""Slender panels, the realistic regime (``solver.cases.SLENDER_CASES``: 0.1-0.5 mm plies on
10 cm - 1 m panels): a stable state within 40 Newton iterations in all (load steps
included; iteration counts are deterministic), no load steps, and Timoshenko's curvature
for the thin bilayer (L/t = 3333)."""

import pytest

import solver
from solver import cases


@pytest.mark.parametrize("name", ["plate20_0_45", "plate20_0_90_top", "ribbon40_m30_30",
                                  "libshell_thin", "iso_bilayer_thin", "plate50_3ply_15"])
def test_slender_panel_converges_within_40_iterations(name):
    r = solver.simulate(cases.slender_panel(name, mesh="preview"))
    assert r.status == "converged" and r.diagnostics["stable"], r.message
    assert r.iterations <= 40, r.message
    assert r.diagnostics["load_steps"] == 0


def test_thin_bilayer_matches_timoshenko_at_preview():
    """10 x 2 cm ribbon, plies 0.001 + 0.002 cm (E 3000 / 1000 MPa), top shrinking 0.1 %."""
    r = solver.simulate(cases.slender_panel("iso_bilayer_thin", mesh="preview"))
    k = cases.timoshenko_curvature(0.001, 0.001, 0.002, 3000.0, 1000.0)
    assert r.summary.k1 == pytest.approx(k, rel=0.05)
