"""solver.core.threads: numpy's BLAS runs on one thread during a solve when CHOLMOD brings
another BLAS, the cap is re-entrant and process-wide, and it is lifted afterwards."""

from __future__ import annotations

import os
import threading

import pytest

from solver import cases
from solver.core import threads

WHEELS = ["/venv/site-packages/numpy.libs", "/venv/site-packages/scipy.libs"]


def pool(path, n):
    return {"user_api": "blas", "filepath": path, "num_threads": n}


def test_only_the_wheels_pools_are_capped_beside_another_blas():
    info = [pool("/venv/site-packages/numpy.libs/libscipy_openblas64_.so", 2),
            pool("/venv/site-packages/scipy.libs/libscipy_openblas.so", 2),
            pool("/usr/lib/x86_64-linux-gnu/libopenblas.so.0", 2),
            {"user_api": "openmp", "filepath": "/usr/lib/libgomp.so.1", "num_threads": 2}]
    assert threads.capped_pools(info, WHEELS) == [info[0]["filepath"], info[1]["filepath"]]


def test_nothing_is_capped_with_one_blas_or_pools_at_one_thread():
    shared = [pool("/usr/lib/x86_64-linux-gnu/libopenblas.so.0", 2)]
    assert threads.capped_pools(shared, WHEELS) == []  # numpy and CHOLMOD share it
    alone = [pool("/venv/site-packages/numpy.libs/libscipy_openblas64_.so", 2)]
    assert threads.capped_pools(alone, WHEELS) == []  # no CHOLMOD BLAS to compete with
    at_one = [pool("/venv/site-packages/numpy.libs/libscipy_openblas64_.so", 1),
              pool("/usr/lib/x86_64-linux-gnu/libopenblas.so.0", 2)]
    assert threads.capped_pools(at_one, WHEELS) == []  # a worker's cap already holds
    sibling = [pool("/venv/site-packages/numpy.libsX/lib.so", 2), shared[0]]
    assert threads.capped_pools(sibling, WHEELS) == []  # a directory, not a name prefix


def _threads_of(paths):
    ctl = threads.controller()
    return {p["filepath"]: p["num_threads"] for p in ctl.info() if p["filepath"] in paths}


needs_pools = pytest.mark.skipif(
    threads.controller() is None or (os.cpu_count() or 1) < 2,
    reason="no second BLAS beside numpy's (CHOLMOD) or numpy's BLAS already on one thread")


@needs_pools
def test_cap_holds_inside_nested_solves_and_is_lifted_after():
    paths = threads._STATE["pools"]
    before = _threads_of(paths)
    seen = []
    with threads.solver_threads():
        seen.append(_threads_of(paths))
        with threads.solver_threads():
            seen.append(_threads_of(paths))
        seen.append(_threads_of(paths))  # the inner exit does not lift the outer cap
    assert all(set(s.values()) == {1} for s in seen)
    assert _threads_of(paths) == before


@needs_pools
def test_a_concurrent_solve_leaving_first_keeps_the_cap():
    paths = threads._STATE["pools"]
    before = _threads_of(paths)

    def other():  # a solve in another thread that starts and ends inside this one
        with threads.solver_threads():
            pass

    with threads.solver_threads():
        t = threading.Thread(target=other)
        t.start()
        t.join(10)
        during = _threads_of(paths)
    assert set(during.values()) == {1}
    assert _threads_of(paths) == before


@needs_pools
def test_simulate_runs_capped_and_restores():
    paths = threads._STATE["pools"]
    before = _threads_of(paths)
    seen = []
    import solver

    solver.simulate(cases.setup1(), progress=lambda info: seen.append(_threads_of(paths)))
    assert seen and all(set(s.values()) == {1} for s in seen)
    assert _threads_of(paths) == before
