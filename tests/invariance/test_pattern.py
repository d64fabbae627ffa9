"""The Hessian's sparsity pattern, built from vertex pairs (System._compute_pattern), is
exactly the one of every element's DOF pairs plus the diagonal, and its maps put every
element entry where that pattern has it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from solver import System, cases
from solver.cases import hanging_net
from solver.simulate import prepare
from solver.terms import Loads, Springs


def reference_pattern(system):
    """The plain construction: unique (row, col) keys of every element's DOF pairs and of
    the diagonal, sorted; each element entry's position among them."""
    N = 3 * system.n
    keys = [np.arange(N, dtype=np.int64) * (N + 1)]
    for t in system.terms:
        el = np.asarray(t.elements, dtype=np.int64)
        if el.size:
            dof = (3 * el[:, :, None] + np.arange(3)).reshape(el.shape[0], -1)
            keys.append((dof[:, :, None] * N + dof[:, None, :]).ravel())
    uniq, inv = np.unique(np.concatenate(keys), return_inverse=True)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(uniq // N, minlength=N))])
    maps, start = [], N
    for t in system.terms:
        cnt = t.elements.size * 9 * t.elements.shape[1] if t.elements.size else 0
        maps.append(inv[start:start + cnt])
        start += cnt
    return dict(indptr=indptr, indices=uniq % N, rows=uniq // N, maps=maps, diag_pos=inv[:N])


def lone_vertices():
    s = System(7)  # vertices 2, 4 and 6 belong to no term
    s.add(Springs([0, 1], [1, 3], [1.0, 1.0], 2.0))
    s.add(Loads([5], [[0.0, 0.0, -1.0]]))
    return s


SYSTEMS = {
    "shell": lambda: prepare(cases.setup1()).model.system,
    "spring net": lambda: hanging_net(6)[0],
    "lone vertices": lone_vertices,
    "no terms": lambda: System(3),
}


@pytest.mark.parametrize("name", SYSTEMS)
def test_pattern_is_the_dof_pair_pattern(name):
    system = SYSTEMS[name]()
    ref, got = reference_pattern(system), system.pattern
    for key in ("indptr", "indices", "rows", "diag_pos"):
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)
    assert got["nnz"] == len(ref["indices"])
    assert len(got["maps"]) == len(ref["maps"])
    for a, b in zip(got["maps"], ref["maps"], strict=True):
        np.testing.assert_array_equal(a, b)


def test_assembled_hessian_matches_the_dense_sum_of_element_blocks():
    system = hanging_net(5)[0]
    X = np.random.default_rng(3).normal(size=(system.n, 3))
    H = system.hessian(X)
    dense = np.zeros((3 * system.n, 3 * system.n))
    for t in system.terms:
        ev = t.evaluate(X, order=2)
        if ev.hessian is None or not ev.hessian.size:
            continue
        dof = (3 * np.asarray(t.elements)[:, :, None] + np.arange(3)).reshape(len(t.elements), -1)
        for e in range(len(dof)):  # a test's reference loop, not a hot path
            dense[np.ix_(dof[e], dof[e])] += ev.hessian[e]
    assert sp.issparse(H)
    np.testing.assert_allclose(H.toarray(), dense, rtol=1e-12, atol=1e-12)
