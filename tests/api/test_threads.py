"""server.threads.apply limits only the thread pools over their cap (setting OpenBLAS'
count in a forked worker slows its solve, so pools already at the cap are left alone)."""

from __future__ import annotations

from server import threads


class FakeController:
    def __init__(self, pools):
        self.pools = pools
        self.calls = []

    def info(self):
        return [dict(p) for p in self.pools]

    def limit(self, *, limits):
        self.calls.append(limits)


def caps(blas, omp):
    return {"OPENBLAS_NUM_THREADS": str(blas), "MKL_NUM_THREADS": str(blas),
            "OMP_NUM_THREADS": str(omp)}


def test_pools_at_their_cap_are_not_touched():
    ctl = FakeController([{"user_api": "blas", "num_threads": 1},
                          {"user_api": "openmp", "num_threads": 1}])
    threads.apply(caps(1, 1), ctl)
    assert ctl.calls == []


def test_pools_over_their_cap_are_limited():
    ctl = FakeController([{"user_api": "blas", "num_threads": 2},
                          {"user_api": "blas", "num_threads": 1},
                          {"user_api": "openmp", "num_threads": 1}])
    threads.apply(caps(1, 1), ctl)
    assert ctl.calls == [{"blas": 1}]
