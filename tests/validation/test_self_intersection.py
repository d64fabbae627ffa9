"""Self-intersection of a deformed mid-surface (:mod:`solver.geometry.intersection`), on
analytic surfaces: a plane, open and overlapping rolls, two crossing sheets."""

import numpy as np
import pytest

from solver.geometry.intersection import self_intersections
from tests.fd import grid_mesh


def rolled(turns, n=40, width=2.0, radius=1.0, twist=0.0):
    """A strip rolled ``turns`` times about the y axis. With ``twist`` the radius grows
    along the strip at y > 0 and shrinks at y < 0, so that past one turn the layers cross
    at y = 0 (without it they would lie on each other)."""
    V, F = grid_mesh(n, 5)
    V = V / [n, 5] * [2 * np.pi * turns * radius, width] - [0.0, width / 2]
    phi = V[:, 0] / radius
    R = radius * (1.0 + twist * V[:, 1] * (phi / (2 * np.pi) - 0.5))
    X = np.c_[R * np.sin(phi), V[:, 1], radius - R * np.cos(phi)]
    return X, F


def test_flat_and_gently_curved_sheets_do_not_cross():
    V, F = grid_mesh(10, 10)
    assert not self_intersections(vertices=np.c_[V, np.zeros(len(V))], faces=F)
    X, F = rolled(0.9)
    assert not self_intersections(vertices=X, faces=F)


@pytest.mark.parametrize("turns", [1.15, 1.5, 2.3])
def test_a_roll_past_one_turn_crosses_itself(turns):
    X, F = rolled(turns, n=int(40 * turns), twist=0.1)
    hit = self_intersections(vertices=X, faces=F)
    assert hit
    assert np.all(np.isfinite(hit.points))
    assert np.abs(hit.points[:, 1]).max() < 0.5  # near the line y = 0 where the layers cross


def test_a_spiral_past_one_turn_does_not_cross():
    """Layers kept apart (the radius grows with the turn everywhere): no crossing."""
    V, F = grid_mesh(80, 4)
    V = V / [80, 4] * [4 * np.pi, 2.0]
    phi = V[:, 0]
    R = 1.0 + 0.1 * phi / (2 * np.pi)
    X = np.c_[R * np.sin(phi), V[:, 1], 1.0 - R * np.cos(phi)]
    assert not self_intersections(vertices=X, faces=F)


def test_two_sheets_crossing_at_a_line():
    V, F = grid_mesh(6, 6)
    V = V / 6.0
    A = np.c_[V, np.zeros(len(V))]
    B = np.c_[V[:, 0] + 0.03, np.full(len(V), 0.45), V[:, 1] - 0.47]  # the plane y = 0.45
    X = np.vstack([A, B])
    hit = self_intersections(vertices=X, faces=np.vstack([F, F + len(V)]))
    assert hit
    np.testing.assert_allclose(hit.points[:, 1], 0.45, atol=1e-12)  # on the line y = 0.45
    np.testing.assert_allclose(hit.points[:, 2], 0.0, atol=1e-12)


def test_simulate_warns_when_the_panel_passes_through_itself():
    import solver
    from solver import cases

    coil = solver.simulate(cases.bilayer_ribbon(thickness=0.05, shrinkage=0.05, length=10.0,
                                                width=1.0, mesh="preview"))
    assert coil.summary.k1 * 10.0 > 2 * np.pi  # more than a full turn
    assert len(coil.warnings) == 1 and "passes through itself" in coil.warnings[0]
    assert coil.to_dict()["warnings"] == coil.warnings
    open_roll = solver.simulate(cases.bilayer_ribbon(thickness=0.1, shrinkage=0.05, length=7.0,
                                                     width=1.0, mesh="preview"))
    assert open_roll.summary.k1 * 7.0 < 2 * np.pi and open_roll.warnings == []
