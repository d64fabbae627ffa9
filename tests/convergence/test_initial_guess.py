"""The start of Newton's method (``solver.initial_guess.linear_guess``).

Measured with bench/initial_guess.py over 24 scenes: 466 Newton iterations from the old
start (saddle amplitude kept up to w^2 k/t = 20, width along the principal axes,
directors mapped flat), 224 from this one; same equilibria.
"""

import numpy as np
import pytest

import solver
from solver import initial_guess as sim
from solver.cases import strip
from solver.laminate.clt import laminate, plane_stress_Q
from solver.laminate.model import build_shell_model

# -- the uniform-curvature relaxation ---------------------------------------------------------


@pytest.mark.parametrize("W", [0.5, 2.0, 3.0, 4.5])
def test_saddle_amplitude_solves_the_cubic(W):
    """Below the transition a saddle keeps its symmetry and shrinks by r, the real root of
    r + beta W^4 r^3 = 1 (written here from the model's energy, not from the code)."""
    a, b = sim.relaxed_curvatures(1.0, -1.0, width=W, thickness=1.0)
    roots = np.roots([sim.RELAX_BETA * W**4, 0.0, 1.0, -1.0])
    r = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert a == pytest.approx(r, rel=1e-9) and b == pytest.approx(-r, rel=1e-9)


def test_saddle_becomes_a_near_cylinder_past_the_transition():
    """The symmetric saddle loses stability at W = (4 / beta)^(1/4) (4.8): beyond it the
    larger curvature survives and the other collapses, as for Hyer's squares."""
    Wc = (4.0 / sim.RELAX_BETA) ** 0.25
    a, b = sim.relaxed_curvatures(1.0, -1.0, width=0.98 * Wc, thickness=1.0)
    assert a == pytest.approx(-b, rel=1e-6)
    a, b = sim.relaxed_curvatures(1.0, -1.0, width=8.0, thickness=1.0)
    assert a > 0.95 and abs(b) < 0.05


@pytest.mark.parametrize("k1,k2", [(1.0, 0.0), (-2.0, 0.0), (0.0, 0.0)])
def test_a_developable_natural_shape_is_kept(k1, k2):
    a, b = sim.relaxed_curvatures(k1, k2, width=50.0, thickness=1.0)
    assert a == pytest.approx(k1, abs=1e-12) and b == pytest.approx(k2, abs=1e-12)


def test_units_do_not_matter():
    """Only w^2 k / t enters: scaling lengths by 10 (curvatures by 1/10) scales the answer."""
    a, b = sim.relaxed_curvatures(0.3, -0.2, width=4.0, thickness=0.2)
    a10, b10 = sim.relaxed_curvatures(0.03, -0.02, width=40.0, thickness=2.0)
    assert (a10, b10) == pytest.approx((a / 10, b / 10), rel=1e-9)


# -- the guessed shape ------------------------------------------------------------------------


def _ribbon_model(k, n=(21, 6), size=(10.0, 2.0)):
    """A regular ribbon mesh whose faces have natural curvature K_xx = k, nothing else."""
    xs, ys = np.linspace(0, size[0], n[0]), np.linspace(0, size[1], n[1])
    V = np.array([[x, y] for y in ys for x in xs])
    idx = np.arange(len(V)).reshape(n[1], n[0])
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    F = np.r_[np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]]
    m = len(F)
    Q = plane_stress_Q(np.full((1, m), 100.0), np.full((1, m), 100.0), np.full((1, m), 40.0),
                       np.full((1, m), 0.25))
    lam = laminate(thickness=np.full((1, m), 0.1), Q=Q, angle=np.zeros((1, m)),
                   eigenstrain=np.zeros((1, m, 3)))
    s_star = np.zeros((m, 6))
    s_star[:, 3] = k
    return build_shell_model(V, F, lam), s_star


def test_directors_carry_the_guessed_curvature():
    """With the directors placed on the guessed surface's normals, the shell's discrete
    curvature at the start is the guessed cylinder's k (within 1 %); mapping their flat
    rest positions instead is off by O(1)."""
    k = 0.2
    model, s_star = _ribbon_model(k)
    area = model.shell.kin.area
    X = sim.linear_guess(model.rest, s_star, area, None, n_mesh=model.n_mesh,
                         edges=model.edges)
    K = model.shell.curvature(X)
    np.testing.assert_allclose(K[:, 0], k, rtol=0.01)
    np.testing.assert_allclose(K[:, 1:], 0.0, atol=0.01 * k)
    X_flat_dirs = sim.linear_guess(model.rest, s_star, area, None)
    K_old = model.shell.curvature(X_flat_dirs)
    assert np.max(np.abs(K_old[:, 0] / k - 1.0)) > 0.3


def test_narrow_twisted_strip_starts_as_a_helicoid():
    """A +-45 strip of width w sqrt(k/t) = 2 is a twisted helicoid: the start (relaxed by
    the strip's true width, rolled into a helicoid about its length) converges in 8 Newton
    iterations (44 when the width was measured along the diagonals, 22 from flat); assert
    at most 15."""
    r = solver.simulate(strip(x=2.0))
    assert r.status == "converged", r.message
    assert r.iterations <= 15, r.iterations
    assert r.summary.k1 == pytest.approx(-r.summary.k2, rel=0.02)


@pytest.mark.parametrize("W", [1e4, 1e200])
def test_extreme_sizes_give_a_finite_cylinder(W):
    a, b = sim.relaxed_curvatures(1.0, -1.0, width=W, thickness=1.0)
    assert np.isfinite([a, b]).all() and a == pytest.approx(1.0, abs=1e-6) and abs(b) < 1e-6


def _stack(angles_deg, shrink):
    """One face of plies 0.1 thick, carbon-like, each shrinking ``shrink`` across its fibers."""
    P = len(angles_deg)
    Q = np.broadcast_to(plane_stress_Q(np.array(14.0), np.array(1.0), np.array(0.7),
                                       np.array(0.3)), (P, 1, 3, 3))
    eig = np.zeros((P, 1, 3))
    eig[:, 0, 1] = -np.asarray(shrink, dtype=float)
    return laminate(thickness=np.full((P, 1), 0.1), Q=Q,
                    angle=np.deg2rad(np.asarray(angles_deg, dtype=float))[:, None],
                    eigenstrain=eig)


def _cylinder_energy(K, C, th):
    """(K - K*)^T D_r (K - K*) of the best cylinder about ``th``: the definition, written out."""
    Dr = C[3:, 3:] - C[3:, :3] @ np.linalg.inv(C[:3, :3]) @ C[:3, 3:]
    u = np.array([np.cos(th) ** 2, np.sin(th) ** 2, 2 * np.cos(th) * np.sin(th)])
    kap = (u @ Dr @ K) / (u @ Dr @ u)
    return (kap * u - K) @ Dr @ (kap * u - K)


def test_preferred_cylinder_axis_is_the_principal_one_without_coupling():
    """[0/90], top shrinking: D is orthotropic in the axes of K*, no turn (exactly)."""
    lam = _stack([0.0, 90.0], [0.0, 0.01])
    k1, k2, ang = sim.principal(lam.s_star[0, 3:])
    near = ang if abs(k1) >= abs(k2) else ang + np.pi / 2
    assert sim.cylinder_direction(lam.s_star[0, 3:], lam.C[0], near) == near


def test_preferred_cylinder_axis_minimizes_the_cylinder_energy_with_coupling():
    """A stack with bend-twist coupling (0/45, both shrinking): the axis returned has the least
    cylinder energy, within the grid's 0.25 degrees, and differs from K*'s axis."""
    lam = _stack([0.0, 45.0], [0.01, 0.01])
    K, C = lam.s_star[0, 3:], lam.C[0]
    k1, k2, ang = sim.principal(K)
    near = ang if abs(k1) >= abs(k2) else ang + np.pi / 2
    th = sim.cylinder_direction(K, C, near)
    assert abs(th - near) > np.radians(3.0)  # 10.7 degrees on the slender 0/45 plate
    for d in np.radians([-1.0, -0.25, 0.25, 1.0, 10.0]):
        assert _cylinder_energy(K, C, th) <= _cylinder_energy(K, C, th + d) + 1e-15
    assert _cylinder_energy(K, C, th) < _cylinder_energy(K, C, near)


def test_six_ply_ribbon_starts_on_its_preferred_axis():
    """The 60 cm ribbon of six plies: 35 Newton iterations from K*'s axis (11 degrees off
    the result's), 16 from the laminate's preferred one; the same equilibrium."""
    r = solver.simulate(solver.cases.slender_panel("ribbon60_6ply", mesh="preview"))
    assert r.status == "converged" and r.iterations <= 20, r.message
    assert r.summary.k2 == pytest.approx(-0.0985, rel=2e-3)
