"""CHOLMOD's two factorization modes (simplicial LDL^T below SIMPLICIAL_MAX_DOFS,
supernodal LL^T above) tell positive definite from indefinite alike, and the caches of
patterns and symbolic analyses return the same matrices and solutions as fresh ones."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from solver import cases
from solver.core import linalg, system
from solver.core.linalg import HAVE_CHOLMOD, Factorizer, NotPositiveDefinite
from solver.simulate import prepare

pytestmark = pytest.mark.skipif(not HAVE_CHOLMOD, reason="CHOLMOD not installed")


def _laplacian(n, shift):
    """1D Laplacian + shift * I: positive definite for shift > 0, indefinite for
    shift < -4 sin^2(pi / (2 (n + 1))) (its smallest eigenvalue)."""
    main = (2.0 + shift) * np.ones(n)
    return sp.diags([-np.ones(n - 1), main, -np.ones(n - 1)], [-1, 0, 1]).tocsr()


@pytest.mark.parametrize("simplicial_max", [10**9, 0], ids=["simplicial", "supernodal"])
def test_both_modes_detect_indefinite(monkeypatch, simplicial_max):
    monkeypatch.setattr(linalg, "SIMPLICIAL_MAX_DOFS", simplicial_max)
    linalg._SYMBOLIC_CACHE.clear()
    A = _laplacian(200, 1e-3)
    solve = Factorizer("cholmod").factor(A)
    b = np.linspace(0.0, 1.0, 200)
    np.testing.assert_allclose(A @ solve(b), b, rtol=1e-10, atol=1e-12)
    # one slightly negative eigenvalue among 200: the smallest is about -1e-4
    with pytest.raises(NotPositiveDefinite):
        Factorizer("cholmod").factor(_laplacian(200, -4 * np.sin(np.pi / 402) ** 2 - 1e-4))


def test_symbolic_analysis_is_shared_by_pattern():
    linalg._SYMBOLIC_CACHE.clear()
    A = _laplacian(50, 1.0)
    Factorizer("cholmod").factor(A)
    Factorizer("cholmod").factor(A * 2.0)  # same pattern: the cached analysis
    assert len(linalg._SYMBOLIC_CACHE) == 1
    Factorizer("cholmod").factor(_laplacian(51, 1.0))
    assert len(linalg._SYMBOLIC_CACHE) == 2


def test_pattern_cache_gives_the_same_hessian():
    system._PATTERN_CACHE.clear()
    st1 = prepare(cases.setup1())
    H1 = st1.model.system.hessian(st1.build.X0)
    st2 = prepare(cases.setup1())  # the same mesh: a new System, the cached pattern
    assert st2.model.system.pattern is st1.model.system.pattern
    system._PATTERN_CACHE.clear()
    st3 = prepare(cases.setup1())  # computed afresh
    H3 = st3.model.system.hessian(st3.build.X0)
    assert st3.model.system.pattern is not st1.model.system.pattern
    assert (H1 != H3).nnz == 0
