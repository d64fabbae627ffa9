"""Caches of a re-solve of the same mesh (issue 13): the mesh (solver.geometry.meshing), the
curvature fit's neighbourhoods (solver.geometry.curvature) and the shell's chunk buffers
(solver.terms.shell). A cached solve equals an uncached one bit for bit, the caches are
bounded, their arrays read-only, and another mesh misses."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import solver
from solver import cases
from solver.geometry import curvature, meshing
from solver.scene.checks import parse_scene
from solver.terms import shell


def _clear():
    meshing._MESH_CACHE.clear()
    curvature._TOPOLOGY_CACHE.clear()
    shell._POOL.clear()


def _at(angle: float, **surface) -> dict:
    s = cases.setup1()
    s = copy.deepcopy(s)
    s["plies"][-1]["fibers"]["angle"] = angle
    s["surface"].update(surface)
    return s


def _same(a, b):
    assert a.iterations == b.iterations
    assert a.residual == b.residual
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
    assert np.array_equal(a.mesh.faces, b.mesh.faces)
    for k in ("k1", "k2", "dir1", "mean", "gaussian"):
        assert np.array_equal(getattr(a.fields, k), getattr(b.fields, k)), k
    assert a.summary == b.summary
    assert a.warnings == b.warnings


def test_cached_solve_equals_uncached():
    _clear()
    cold = solver.simulate(_at(30.0))  # meshes, fits the neighbourhoods
    assert len(meshing._MESH_CACHE) == 1 and len(curvature._TOPOLOGY_CACHE) == 1
    _clear()
    solver.simulate(_at(0.0))  # fills the caches with the same mesh at another angle
    hit = solver.simulate(_at(30.0))
    assert len(meshing._MESH_CACHE) == 1 and len(curvature._TOPOLOGY_CACHE) == 1
    _same(cold, hit)


def test_cached_warm_solve_equals_uncached():
    _clear()
    prev = solver.simulate(_at(0.0))
    _clear()
    uncached = solver.simulate(_at(4.5), start=prev)
    cached = solver.simulate(_at(4.5), start=prev)
    assert uncached.diagnostics["start"] == "warm"
    _same(uncached, cached)


def test_mesh_cache_hits_only_the_same_mesh():
    _clear()
    sc = parse_scene(_at(0.0))
    a = meshing.build_mesh(sc)
    # the angle, thickness and shrinkage do not change the mesh: the same arrays
    other = _at(60.0)
    other["plies"][0]["thickness"] *= 2
    b = meshing.build_mesh(parse_scene(other))
    assert b.vertices is a.vertices and len(meshing._MESH_CACHE) == 1
    # another size, another panel, another vertex limit: misses, and meshes anew
    c = meshing.build_mesh(sc, curvature=1.0)
    d = meshing.build_mesh(parse_scene(_at(0.0, length=12.0)))
    e = meshing.build_mesh(sc, max_vertices=10_000)
    assert len(meshing._MESH_CACHE) == 4
    assert len(c.vertices) > len(a.vertices)
    assert d.vertices.max(axis=0)[0] > a.vertices.max(axis=0)[0]
    assert np.array_equal(e.vertices, a.vertices) and e.vertices is not a.vertices
    # a vertex limit below the mesh refuses it, cached or not
    with pytest.raises(solver.SceneError):
        meshing.build_mesh(sc, max_vertices=20)


def test_mesh_cache_returns_read_only_arrays_and_own_region_lists():
    _clear()
    sc = parse_scene(_at(0.0))
    a = meshing.build_mesh(sc)
    b = meshing.build_mesh(sc)
    for arr in (a.vertices, a.faces, a.face_region, a.boundary_edges):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 0
    b.regions.append(None)
    assert meshing.build_mesh(sc).regions == a.regions


def test_mesh_cache_is_bounded(monkeypatch):
    _clear()
    monkeypatch.setattr(meshing, "_MESH_CACHE_SIZE", 2)
    for length in (10.0, 11.0, 12.0, 13.0):
        meshing.build_mesh(parse_scene(_at(0.0, length=length)))
        assert len(meshing._MESH_CACHE) <= 2
    # the last two stay, the first ones were dropped
    n = len(meshing._MESH_CACHE)
    meshing.build_mesh(parse_scene(_at(0.0, length=13.0)))
    assert len(meshing._MESH_CACHE) == n
    meshing.build_mesh(parse_scene(_at(0.0, length=10.0)))
    assert len(meshing._MESH_CACHE) == 2
    # a mesh over the size limit is not kept
    _clear()
    monkeypatch.setattr(meshing, "_MESH_CACHE_MAX_FACES", 10)
    meshing.build_mesh(parse_scene(_at(0.0)))
    assert len(meshing._MESH_CACHE) == 0


def _sheet(nx: int, ny: int, bend: float):
    x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 0.5, ny))
    X = np.c_[x.ravel(), y.ravel(), bend * x.ravel() ** 2]
    idx = np.arange(nx * ny).reshape(ny, nx)
    F = np.concatenate([np.c_[idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()],
                        np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]])
    return X, F


def test_curvature_topology_cache_equals_uncached_and_is_bounded(monkeypatch):
    monkeypatch.setattr(curvature, "_TOPOLOGY_CACHE_SIZE", 2)
    curvature._TOPOLOGY_CACHE.clear()
    meshes = [_sheet(n, 5, 0.3) for n in (6, 7, 8)]
    fresh = []
    for X, F in meshes:
        curvature._TOPOLOGY_CACHE.clear()
        fresh.append(curvature.principal_curvatures(vertices=X, faces=F))
    curvature._TOPOLOGY_CACHE.clear()
    for (X, F), ref in zip(meshes * 2, fresh * 2, strict=True):
        # the same faces at another shape: a hit, and the fit of that shape
        got = curvature.principal_curvatures(vertices=X, faces=F)
        assert len(curvature._TOPOLOGY_CACHE) <= 2
        for k in ("k1", "k2", "dir1", "normals"):
            assert np.array_equal(getattr(got, k), getattr(ref, k))
    X, F = meshes[0]
    a = curvature.principal_curvatures(vertices=X, faces=F)
    b = curvature.principal_curvatures(vertices=X * [1, 1, 2], faces=F)
    assert not np.allclose(a.k1, b.k1)  # a cached topology, not a cached answer
    top = curvature._topology(F, len(X))
    assert all(not arr.flags.writeable for c in top.chunks for arr in c)


def test_shell_buffers_are_shared_bounded_and_give_fresh_results(monkeypatch):
    from solver.simulate import prepare

    st = prepare(_at(20.0))
    sh, X = st.model.shell, st.build.X0 + 0.01
    shell._POOL.clear()
    pooled = sh.evaluate(X, 2)
    # the same evaluation with buffers of its own (what a concurrent caller gets)
    monkeypatch.setattr(shell, "_with_states", lambda fn: fn({}))
    alone = sh.evaluate(X, 2)
    P = np.full_like(X, 1e-3)
    rem_alone = sh.remainder_force(X, P)
    monkeypatch.undo()
    for a, b in ((pooled.energy, alone.energy), (pooled.gradient, alone.gradient),
                 (pooled.hessian, alone.hessian), (sh.remainder_force(X, P), rem_alone)):
        assert np.array_equal(a, b)
    monkeypatch.setattr(shell, "_CHUNK", 50)
    monkeypatch.setattr(shell, "_POOL_SIZE", 2)
    sh.evaluate(X, 2)  # chunks of 50 and of the rest
    assert len(shell._POOL) <= 2
