"""The BLAS/OpenMP thread cap of solve workers, in force however a worker was started.

The pool already fills the cores (``settings.workers`` solves at once), so each worker gets
``cores // workers`` BLAS/OpenMP threads unless the server's environment sets the usual
variables itself (:data:`VARS`). Two layers keep the cap:

- :func:`start_env`: every worker (and so the fork server, which the first start launches
  and any later start relaunches if it died) is started with the variables set; the
  server's own environment is left as it was once the start returns. Libraries read them
  when they load, which for the fork server is when it preloads :mod:`solver`.
- :func:`run` is the workers' entry: it sets the variables in the worker and applies the
  cap to the thread pools already loaded (threadpoolctl), then runs
  :func:`server.worker.run`. Its first message on the pipe, ``("threads", info)``, reports
  what the worker runs with (:func:`report`).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

from solver.sweep.engines import BLAS_VARIABLES, patched_environ

from .config import cpu_count

#: the thread-count variables a worker gets (OpenMP, OpenBLAS, MKL)
VARS = BLAS_VARIABLES


def limits(workers: int, environ=None) -> dict[str, str]:
    """The variables a worker gets: the server's own where it sets them, else
    ``cores // workers`` (at least 1)."""
    env = os.environ if environ is None else environ
    default = str(max(1, cpu_count() // max(1, workers)))
    return {var: env.get(var) or default for var in VARS}


@contextlib.contextmanager
def start_env(values: dict[str, str]) -> Iterator[None]:
    """Set ``values`` in this process's environment for the duration of a process start,
    then restore it (starts are serialized, so concurrent starts cannot leak a value)."""
    with patched_environ(values):  # one lock with the sweep engines' own changes
        yield


def _int(value: str | None) -> int | None:
    try:
        n = int(str(value).split(",")[0])
    except (TypeError, ValueError):
        return None
    return n if n >= 1 else None


_CONTROLLER: list = []


def _controller():
    """The process's ThreadpoolController, made once: its scan of the loaded libraries
    takes ~7 ms, so the fork server makes it when it preloads this module and every
    worker forked from it inherits it (the workers load no thread pool of their own)."""
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - threadpoolctl is a server dependency
            return None
        _CONTROLLER.append(ThreadpoolController())  # scans the loaded libraries once
    return _CONTROLLER[0]


def apply(values: dict[str, str], controller=None) -> None:
    """In a worker: set the variables and cap the thread pools already loaded."""
    os.environ.update(values)
    ctl = controller if controller is not None else _controller()
    if ctl is None:  # pragma: no cover
        return
    caps: dict[str, int] = {}
    blas = _int(values.get("OPENBLAS_NUM_THREADS")) or _int(values.get("MKL_NUM_THREADS"))
    omp = _int(values.get("OMP_NUM_THREADS"))
    if blas is not None:
        caps["blas"] = blas
    if omp is not None:
        caps["openmp"] = omp
    # Only pools over their cap are limited: setting OpenBLAS' thread count in a forked
    # worker (to any value, even the one it has) makes the next solve ~70 ms slower
    # (measured on setup 1 at preview: 180-200 ms against 110), and a fork server started
    # with the variables (start_env) already runs every pool at its cap.
    over = {api: n for api, n in caps.items()
            if any(int(p.get("num_threads") or 0) > n for p in ctl.info()
                   if p.get("user_api") == api)}
    if over:
        ctl.limit(limits=over)  # for the rest of this process (not used as a context)


def _exec_environ() -> dict[str, str] | None:
    """The environment block this process was started with (``/proc/self/environ``; a
    forked worker shares its fork server's): what a restarted fork server got."""
    try:
        with open("/proc/self/environ", "rb") as fh:
            raw = fh.read()
    except OSError:  # pragma: no cover - not Linux
        return None
    out = {}
    for item in raw.split(b"\0"):
        k, sep, v = item.partition(b"=")
        if sep and k.decode(errors="replace") in VARS:
            out[k.decode()] = v.decode(errors="replace")
    return out


def report(controller=None) -> dict:
    """What this process runs with: the variables, those it was started with, and the
    thread count of each loaded thread pool (``{"openblas": 1, "openmp": 1}``)."""
    pools: dict[str, int] = {}
    try:
        ctl = controller if controller is not None else _controller()
        for pool in ctl.info() if ctl is not None else ():
            name = str(pool.get("internal_api") or pool.get("user_api"))
            pools[name] = max(pools.get(name, 0), int(pool.get("num_threads") or 0))
    except Exception:  # pragma: no cover - diagnostics only
        pass
    return {"env": {k: os.environ.get(k) for k in VARS}, "exec_env": _exec_environ(),
            "pools": pools}


def run(values: dict[str, str], conn, cancel_event, scene: dict, **kwargs) -> None:
    """A solve worker's entry: apply the cap, report it, then :func:`server.worker.run`."""
    ctl = _controller()
    apply(values, ctl)
    try:
        conn.send(("threads", report(ctl)))
    except Exception:  # pragma: no cover - the worker's own send reports the broken pipe
        pass
    from . import worker

    worker.run(conn, cancel_event, scene, **kwargs)
