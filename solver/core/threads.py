"""numpy's BLAS on one thread while a solve runs, when CHOLMOD brings a BLAS of its own.

With scikit-sparse, a process holds two OpenBLAS thread pools: the one bundled in the
numpy/scipy wheels and the system one that CHOLMOD links. Each pool's threads spin for a
while after a call, so on a small machine every CHOLMOD call that follows numpy work (and
the reverse) competes with the other pool's spinning threads. Measured on libshell's case
at 1,747 vertices on this project's 2-core machine (``simulate``, interleaved runs, medians):
3.14 s with both pools at 2 threads, 2.01 s with numpy's at 1, 2.00 s with CHOLMOD's at 1,
2.97 s with only OpenMP at 1; per supernodal factorization 120 against 42 ms, and a solve
with the same factor 20-54 against 2.5 ms. numpy's pool is the one capped: the solver's own
numpy products are small (kept below OpenBLAS' threading threshold on purpose), while
CHOLMOD's supernodal factorizations of large meshes are what threads pay for.

:func:`solver_threads` is re-entrant and process-wide: the first solve to enter caps the
pools, the last to leave restores them, so concurrent solves in threads of one process do
not undo each other's cap, and a caller's own numpy work outside a solve keeps its threads.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Callable, Iterator
from typing import Any, ParamSpec, TypeVar

_P = ParamSpec("_P")
_R = TypeVar("_R")

_LOCK = threading.Lock()
_STATE: dict[str, Any] = {"depth": 0, "limiter": None, "controller": None, "pools": None}


def _wheel_dirs() -> list[str]:
    """Directories of the BLAS libraries bundled in the numpy and scipy wheels."""
    dirs = []
    for name in ("numpy", "scipy"):
        try:
            mod = __import__(name)
        except ImportError:  # pragma: no cover - numpy is a dependency; scipy too
            continue
        root = os.path.dirname(os.path.dirname(os.path.abspath(str(mod.__file__))))
        dirs += [os.path.join(root, f"{name}.libs"), os.path.join(root, name, ".libs")]
    return dirs


def capped_pools(info: list[dict], wheel_dirs: list[str]) -> list[str]:
    """File paths of the BLAS pools to cap, from threadpoolctl's ``info()``: the wheels'
    own BLAS libraries, and only when another BLAS (CHOLMOD's) is loaded beside them and
    they run more than one thread. One BLAS shared by numpy and CHOLMOD (a distribution's
    numpy) has no pool to compete with and is left alone."""
    blas = [p for p in info if p.get("user_api") == "blas"]
    ours = [p for p in blas if any(str(p.get("filepath", "")).startswith(d + os.sep)
                                   for d in wheel_dirs)]
    if len(ours) == len(blas):
        return []
    return [str(p["filepath"]) for p in ours if int(p.get("num_threads") or 1) > 1]


def controller():
    """threadpoolctl's controller and the pools to cap, found once per process (the scan
    of the loaded libraries takes a few ms). None without threadpoolctl or CHOLMOD."""
    if _STATE["pools"] is None:
        _STATE["pools"] = []
        try:
            from threadpoolctl import ThreadpoolController

            from .linalg import HAVE_CHOLMOD
        except ImportError:  # pragma: no cover - threadpoolctl is a dependency
            return None
        if HAVE_CHOLMOD:
            ctl = ThreadpoolController()
            _STATE["controller"] = ctl
            _STATE["pools"] = capped_pools(ctl.info(), _wheel_dirs())
    return _STATE["controller"] if _STATE["pools"] else None


@contextlib.contextmanager
def solver_threads() -> Iterator[None]:
    """numpy's BLAS pool at one thread while the context lasts (module docstring); a no-op
    where there is nothing to cap. Re-entrant across calls and threads."""
    with _LOCK:
        if _STATE["depth"] == 0:
            ctl = controller()
            if ctl is not None:
                limiter = ctl.select(filepath=_STATE["pools"]).limit(limits=1)
                _STATE["limiter"] = limiter
        _STATE["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] -= 1
            if _STATE["depth"] == 0 and _STATE["limiter"] is not None:
                _STATE["limiter"].restore_original_limits()
                _STATE["limiter"] = None


def with_solver_threads(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorator: ``fn`` runs inside :func:`solver_threads`."""
    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with solver_threads():
            return fn(*args, **kwargs)

    return wrapper
