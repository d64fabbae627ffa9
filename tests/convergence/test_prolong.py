"""Coarse-to-fine (solver.prolong): a coarse equilibrium read on a finer mesh, and when
simulate uses it (after a crawl on a mesh finer than the preview)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from solver import cases
from solver.prolong import prolong

prepare = sys.modules["solver.simulate"].prepare


def _models():
    """A plate's preview and default models (rest meshes, the second finer)."""
    sc = cases.setup4()
    return (prepare(dict(sc, mesh={"preset": "preview"})).model,
            prepare(dict(sc, mesh={"preset": "default"})).model)


def _prolong(coarse, fine, xc):
    return prolong(coarse_rest=coarse.rest[: coarse.n_mesh], coarse_x=xc,
                   coarse_faces=coarse.faces, rest=fine.rest, faces=fine.faces,
                   elements=fine.shell.elements, n_mesh=fine.n_mesh, edges=fine.edges)


def _cylinder(P, k):
    """Rest points (n, 2) rolled isometrically about the y axis onto curvature k."""
    x, y = P[:, 0], P[:, 1]
    return np.c_[np.sin(k * x) / k, y, (1.0 - np.cos(k * x)) / k]


@pytest.fixture(scope="module")
def models():
    return _models()


def test_a_flat_coarse_state_prolongs_to_the_flat_fine_state(models):
    """Directors included: a mid-edge normal of +z puts each at its rest apex."""
    coarse, fine = models
    Vc = coarse.rest[: coarse.n_mesh]
    X = _prolong(coarse, fine, np.c_[Vc, np.zeros(len(Vc))])
    np.testing.assert_allclose(X, np.c_[fine.rest, np.zeros(len(fine.rest))], atol=1e-12)


def test_a_rolled_coarse_mesh_prolongs_within_its_chord_error(models):
    """On a cylinder of curvature k, the piecewise-linear coarse surface is within
    k h^2 / 8 of it (h: the coarse edge length; the chord's sagitta), and the fine
    mid-edge normals within O(k h) of the cylinder's."""
    coarse, fine = models
    k = 0.2
    Vc = coarse.rest[: coarse.n_mesh]
    X = _prolong(coarse, fine, _cylinder(Vc, k))
    Vf = fine.rest[: fine.n_mesh]
    exact = _cylinder(Vf, k)
    ec = np.linalg.norm(Vc[coarse.edges[:, 0]] - Vc[coarse.edges[:, 1]], axis=1)
    h = float(ec.max())
    err = np.linalg.norm(X[: fine.n_mesh] - exact, axis=1)
    assert err.max() <= k * h * h / 8.0 * 1.01
    assert err.max() > 0.05 * k * h * h / 8.0  # the bound is not vacuous
    # mid-edge normal: (g - mid) x t over its length, against the cylinder's normal
    n, E = fine.n_mesh, fine.edges
    lo, hi = X[E[:, 0]], X[E[:, 1]]
    t = (hi - lo) / np.linalg.norm(hi - lo, axis=1, keepdims=True)
    g = X[n:] - 0.5 * (lo + hi)
    nrm = np.cross(t, g)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    mid = 0.5 * (Vf[E[:, 0]] + Vf[E[:, 1]])
    want = np.c_[-np.sin(k * mid[:, 0]), np.zeros(len(mid)), np.cos(k * mid[:, 0])]
    angle = np.arccos(np.clip(np.sum(nrm * want, axis=1), -1.0, 1.0))
    assert angle.max() < 2.0 * k * h


@pytest.mark.parametrize("second", ["converges", "fails"])
def test_the_coarse_start_comes_after_a_crawl_and_before_the_ramp(second, monkeypatch):
    """solve(coarse_start=...): tried only after a crawl; Newton from it either ends the
    solve or hands over to the membrane ramp."""
    import solver.core.continuation as cont
    from solver.core.newton import MinimizeResult

    X0, Xc = np.zeros((3, 3)), np.ones((3, 3))
    starts = []

    def fake_minimize(system, X, **kw):
        starts.append(X)
        if len(starts) == 1:
            return MinimizeResult(x=X, success=False, status="stalled", message="stalled",
                                  nit=5, energy=1.0, residual=1e-3, crawled=True)
        ok = len(starts) > 2 or second == "converges"
        return MinimizeResult(x=X, success=ok, status="converged" if ok else "max_iterations",
                              message="converged" if ok else "reached max_iterations",
                              nit=3, energy=1.0, residual=1e-9)

    membrane = []
    monkeypatch.setattr(cont, "minimize", fake_minimize)
    res, info = cont.solve(None, X0, set_load=lambda lam: None, set_membrane=membrane.append,
                           coarse_start=lambda: Xc, tol=1e-8, max_iter=200)
    assert res.success and info["coarse_start"] and starts[1] is Xc
    if second == "converges":
        assert len(starts) == 2 and membrane == [] and res.nit == 8
        assert "started again from the coarser mesh's equilibrium" in res.message
    else:
        assert starts[2] is X0 and info["membrane_steps"] == 3  # the ramp, from the start
