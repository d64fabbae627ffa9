"""Certificates of indefiniteness (solver.core.certificate): sound (a positive definite
matrix is never ruled out, and the certifying vector really has v^T A v < 0), and in
Newton they only skip factorizations that would fail: the same iterates, fewer
factorizations (iteration and factorization counts are deterministic)."""

import sys

import numpy as np
import pytest
import scipy.sparse as sp

import solver
from solver import cases, minimize
from solver.core import certificate
from solver.core.certificate import PrincipalBlocks, _first_negative_pivot
from solver.core.gauge import ReducedFactorizer
from solver.core.newton import _Run


def _small_matrices(k, m=400, seed=0):
    """m symmetric k x k matrices, a third of them shifted to be indefinite."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((m, k, k))
    S = B @ B.transpose(0, 2, 1) + 0.05 * np.eye(k)
    S[::3] -= 0.8 * rng.random((len(S[::3]), 1, 1)) * np.eye(k)
    return S


@pytest.mark.parametrize("k", [1, 3, 6, 7])
def test_negative_pivot_is_found_exactly_when_a_matrix_is_indefinite(k):
    S = _small_matrices(k)
    lam = np.linalg.eigvalsh(S)[:, 0]
    found = _first_negative_pivot(S)
    assert (found is not None) == bool(np.any(lam <= 0))
    assert np.any(lam < 0)  # the sample has indefinite ones
    rho, i, v = found
    assert np.linalg.norm(v) == pytest.approx(1.0)
    assert v @ S[i] @ v == pytest.approx(rho, rel=1e-10)  # a Rayleigh quotient ...
    assert lam[i] <= rho < 0.0  # ... so an upper bound on the lowest eigenvalue
    # only the positive definite ones: nothing to certify
    assert _first_negative_pivot(S[lam > 1e-9]) is None


def _grid_matrix(n, seed=1):
    """A sparse symmetric positive definite matrix over n vertices (3 DOFs each), block
    tridiagonal, and its pattern."""
    rng = np.random.default_rng(seed)
    N = 3 * n
    B = sp.lil_matrix((N, N))
    for v in range(n):
        for w in (v, v + 1):
            if w < n:
                blk = 0.1 * rng.standard_normal((3, 3))
                B[3 * v:3 * v + 3, 3 * w:3 * w + 3] = blk
    A = (B + B.T + 3.0 * sp.identity(N)).tocsr()
    A.sort_indices()
    return A


def test_blocks_never_rule_out_a_positive_definite_matrix_and_certify_a_negative_block():
    n = 40
    A = _grid_matrix(n)
    assert np.linalg.eigvalsh(A.toarray())[0] > 0
    vert = 3 * np.arange(n)[:, None] + np.arange(3)
    pairs = np.concatenate([vert[:-1], vert[1:]], axis=1)
    blocks = PrincipalBlocks([vert, pairs], A)
    assert not blocks.certify(A).rules_out()
    # soften one vertex until its block is indefinite: certified, with a true vector
    B = A.copy()
    row = slice(B.indptr[30], B.indptr[31])
    B.data[row.start + np.flatnonzero(B.indices[row] == 30)[0]] = -0.5  # entry (30, 30)
    c = blocks.certify(B)
    assert c.rules_out() and c.v @ (B @ c.v) == pytest.approx(c.lam)
    assert np.linalg.eigvalsh(B.toarray())[0] <= c.lam
    # a shift larger than -lam on the vector is not ruled out; a smaller one is
    assert not c.rules_out(mu=-1.01 * c.lam) and c.rules_out(mu=-0.99 * c.lam)


def test_newton_takes_the_same_steps_with_fewer_factorizations_on_the_hanging_net(
        monkeypatch):
    """The 45 x 45 net from flat: the exact Hessian is indefinite at ten iterates, and
    at nine a vertex's or a spring's block shows it (measured: 44 -> 28 factorizations)."""
    system, X0, fixed = cases.hanging_net(45)
    with_cert = minimize(system, X0, fixed=fixed, tol=1e-8)
    monkeypatch.setattr(certificate.PrincipalBlocks, "certify",
                        lambda self, A: certificate.Certificate(np.inf, np.zeros(self.N)))
    without = minimize(system, X0, fixed=fixed, tol=1e-8)
    assert with_cert.status == without.status == "converged"
    assert [h["energy"] for h in with_cert.history] == [h["energy"] for h in without.history]
    assert with_cert.n_certified >= 8 and without.n_certified == 0
    assert with_cert.n_factorizations <= without.n_factorizations - 2 * 8 + 2


def test_reduced_certificate_accounts_for_the_shift_in_reduced_coordinates():
    """For a laminate, a diagonal shift mu I of the full model is mu T^T T in reduced
    coordinates: the certificate's v^T (T^T T) v is |T v|^2, so a shift just below the
    certified level leaves the reduced shifted model indefinite, and one above it may not."""
    scene = cases.setup1()
    res = solver.simulate(scene)
    model = sys.modules["solver.simulate"].prepare(scene).model
    system = model.system
    X = res.warm_start().x
    A = system.assemble(X, order=2).hessian
    held = np.array([], dtype=int)
    # make one mesh vertex's block indefinite in the full model
    p = system.pattern
    H = A.copy()
    v0 = 7
    for c in range(3):
        H.data[p["diag_pos"][3 * v0 + c]] = -1e3 * abs(A.diagonal()).mean()
    fac = ReducedFactorizer(None, system.gauge.basis(X, held, H))
    run = _Run(system=system, fac=None, fixed_mask=np.zeros(3 * system.n, bool), modes="none",
               rigid_verts=None, timing={})
    cert, vMv = run.certificate(fac, H)
    assert cert.rules_out()
    Tv = fac.reduction.lift(cert.v)
    assert vMv == pytest.approx(Tv @ Tv)
    Ar = fac.reduced(H).toarray()
    M = (fac.reduction.T.T @ fac.reduction.T).toarray()
    mu = 0.99 * (-cert.lam / vMv)
    assert cert.rules_out(mu, vMv)
    assert np.linalg.eigvalsh(Ar + mu * M)[0] < 0
