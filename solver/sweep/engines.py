"""Where the designs are solved: this process, a local process pool, or Dask distributed.

Every engine runs :func:`solve_design` (a plain module-level function, so a worker imports it
by name) and reports each task as ``(key, outcome, value)``: ``"ok"`` with the function's
dict, ``"crash"`` when the worker process died (local pool only: every task in flight gets
it, and the runner retries them one at a time to find the culprit), or ``"error"`` with an
exception the design caused (Dask's ``KilledWorker`` after its own retries, an unpicklable
result). Lost infrastructure (a Dask scheduler gone) raises.

BLAS threads: the local pool's workers are started (``spawn``) with ``OMP_NUM_THREADS``,
``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` set to 1 (this process's environment holds
them while a worker starts, then gets its own values back; the lock is not held while the
pool runs, so a server's own process starts are not held up) and, where threadpoolctl is
installed, also capped at 1 by it; a Dask nanny sets the same three variables to 1 by default
(``distributed.nanny.pre-spawn-environ``). In-process solves (``workers=0``) get the
threadpoolctl cap only.
"""

from __future__ import annotations

import collections
import contextlib
import importlib
import multiprocessing
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..scene.errors import SceneError, format_path

__all__ = ["BLAS_VARIABLES", "DaskEngine", "LocalPool", "SerialEngine", "default_workers",
           "solve_design"]

BLAS_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

Outcome = tuple[Any, str, Any]


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def solve_design(scene: dict, want_mesh: bool, simulate: Callable | None = None) -> dict:
    """Solve one design; never raises for what the design does (bad scene, a solver error).

    Returns ``{"result": {column: value}, "mesh": {name: array} | None}`` with the columns of
    :data:`solver.sweep.store.RESULT_COLUMNS` (Python scalars).
    """
    if simulate is None:
        from ..simulate import simulate as default

        simulate = default
    t0 = time.perf_counter()
    try:
        res = simulate(scene)
    except SceneError as exc:
        return {"result": {"status": "invalid", "time_s": time.perf_counter() - t0,
                           "message": exc.message,
                           "error": f"SceneError at {format_path(exc.path)}"}, "mesh": None}
    except Exception as exc:  # a solver bug must not end the sweep: it is this design's row
        where = traceback.extract_tb(exc.__traceback__)[-1:]
        at = f" (at {where[0].filename}:{where[0].lineno})" if where else ""
        return {"result": {"status": "error", "time_s": time.perf_counter() - t0,
                           "message": f"{type(exc).__name__}: {exc}{at}",
                           "error": type(exc).__name__}, "mesh": None}
    elapsed = time.perf_counter() - t0
    result = {"status": res.status, "iterations": int(res.iterations),
              "residual": float(res.residual), "time_s": elapsed,
              "k1": float(res.summary.k1), "k2": float(res.summary.k2),
              "dir1_angle": float(res.summary.dir1_angle), "energy": float(res.energy.total),
              "vertices": int(res.mesh.vertices.shape[0]), "message": res.message,
              "error": None}
    mesh = None
    if want_mesh:
        mesh = {"vertices": res.mesh.vertices, "faces": res.mesh.faces, "rest": res.mesh.rest,
                "k1": res.fields.k1, "k2": res.fields.k2, "dir1": res.fields.dir1,
                "dir2": res.fields.dir2}
    return {"result": result, "mesh": mesh}


# -- this process -----------------------------------------------------------------------------


def one_blas_thread() -> contextlib.AbstractContextManager:
    """One BLAS/OpenMP thread in this process while the context lasts, through threadpoolctl
    when it is installed (it comes with the server extra); else nothing changes."""
    try:
        tp = importlib.import_module("threadpoolctl")
    except ImportError:
        return contextlib.nullcontext()
    return tp.threadpool_limits(limits=1)


class SerialEngine:
    """``workers=0``: solve in this process, one design per :meth:`poll` (for debugging, and
    for a caller that is itself a worker process), with one BLAS thread if threadpoolctl is
    installed (so the results are those of a pool, bit for bit)."""

    capacity = 1

    def __init__(self) -> None:
        self._queue: collections.deque = collections.deque()
        self._cap = one_blas_thread()

    def __enter__(self) -> SerialEngine:
        self._cap.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._queue.clear()
        self._cap.__exit__(None, None, None)

    def submit(self, key: Any, fn: Callable, *args: Any) -> None:
        self._queue.append((key, fn, args))

    def poll(self, timeout: float) -> list[Outcome]:
        if not self._queue:
            return []
        key, fn, args = self._queue.popleft()
        return [(key, "ok", fn(*args))]

    def stop(self) -> None:
        self._queue.clear()


# -- local process pool -----------------------------------------------------------------------


def _worker_init() -> None:
    # Ctrl-C reaches the whole process group: the parent stops the pool, workers stay quiet
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the environment already asked for one BLAS thread; this holds even where it was not read
    one_blas_thread().__enter__()


#: serializes changes of os.environ for process starts (shared with server.threads)
ENVIRON_LOCK = threading.RLock()


@contextlib.contextmanager
def patched_environ(values: dict[str, str]) -> Iterator[None]:
    """``values`` set in this process's environment while the context lasts, then the old
    values back; changes are serialized by :data:`ENVIRON_LOCK`."""
    with ENVIRON_LOCK:
        saved = {k: os.environ.get(k) for k in values}
        os.environ.update(values)
        try:
            yield
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def single_thread_blas() -> contextlib.AbstractContextManager:
    """This process's environment with one BLAS/OpenMP thread, for the workers it spawns."""
    return patched_environ({k: "1" for k in BLAS_VARIABLES})


class LocalPool:
    """A ``concurrent.futures`` process pool (``spawn``) of ``workers`` processes."""

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self.capacity = 2 * self.workers
        self._pool: ProcessPoolExecutor | None = None
        self._futures: dict[Future, Any] = {}

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self._shutdown(kill=False)
        else:
            self.stop()

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers,
                                             mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_worker_init)
        return self._pool

    def submit(self, key: Any, fn: Callable, *args: Any) -> None:
        # the executor starts its workers in submit (spawn: in this thread), so the
        # environment is set for as long as that takes, not for the pool's whole run
        with single_thread_blas():
            self._futures[self._executor().submit(fn, *args)] = key

    def poll(self, timeout: float) -> list[Outcome]:
        if not self._futures:
            time.sleep(min(timeout, 0.01))
            return []
        done, _ = wait(list(self._futures), timeout=timeout, return_when=FIRST_COMPLETED)
        out: list[Outcome] = []
        crashed = False
        for f in done:
            key = self._futures.pop(f)
            exc = f.exception()
            if isinstance(exc, BrokenProcessPool):
                crashed = True
                out.append((key, "crash", exc))
            elif exc is not None:
                out.append((key, "error", exc))
            else:
                out.append((key, "ok", f.result()))
        if crashed:  # every other task of the broken pool is lost too
            out += [(key, "crash", None) for key in self._futures.values()]
            self._futures.clear()
            self._shutdown(kill=True)
        return out

    def stop(self) -> None:
        """Drop the queued tasks and end the workers now (their designs are lost)."""
        self._futures.clear()
        self._shutdown(kill=True)

    def _shutdown(self, *, kill: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if not kill:
            pool.shutdown(wait=True)
            return
        # ProcessPoolExecutor has no public way to end running workers before Python 3.14
        terminate = getattr(pool, "terminate_workers", None)
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        if terminate is not None:
            with contextlib.suppress(Exception):
                terminate()
        for p in processes:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in processes:
            with contextlib.suppress(Exception):
                p.join(5)


# -- Dask distributed -------------------------------------------------------------------------


class DaskEngine:
    """Tasks on a ``dask.distributed`` Client (``client.submit`` / ``as_completed``)."""

    def __init__(self, client: Any):
        from distributed import as_completed

        self.client = client
        self._done = as_completed()
        self._futures: dict[str, tuple[Any, Any]] = {}
        self._capacity_at = 0.0
        self._capacity = 2

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.stop()

    @property
    def capacity(self) -> int:
        """Twice the cluster's threads (asked again every 5 s: workers come and go)."""
        now = time.monotonic()
        if now - self._capacity_at > 5.0:
            with contextlib.suppress(Exception):
                self._capacity = max(2, 2 * sum(self.client.nthreads().values()))
            self._capacity_at = now
        return self._capacity

    def submit(self, key: Any, fn: Callable, *args: Any) -> None:
        f = self.client.submit(fn, *args, pure=False)
        self._futures[f.key] = (f, key)
        self._done.add(f)

    def poll(self, timeout: float) -> list[Outcome]:
        from distributed import KilledWorker

        deadline = time.monotonic() + timeout
        while not self._done.has_ready() and time.monotonic() < deadline:
            time.sleep(0.005)
        out: list[Outcome] = []
        for f in self._done.next_batch(block=False):
            entry = self._futures.pop(f.key, None)
            if entry is None:
                continue
            key = entry[1]
            if f.status == "finished":
                out.append((key, "ok", f.result()))
            elif f.status == "error":
                exc = f.exception()
                if isinstance(exc, KilledWorker) or not _infrastructure(exc):
                    out.append((key, "error", exc))
                else:
                    raise exc
            else:  # cancelled: by someone else (a client restart), not by this sweep
                raise RuntimeError(f"the Dask task of design {key} was {f.status} outside the "
                                   "sweep (scheduler restarted?)")
        return out

    def stop(self) -> None:
        futures = [f for f, _ in self._futures.values()]
        self._futures.clear()
        self._done.clear()
        if futures:
            with contextlib.suppress(Exception):
                self.client.cancel(futures)


def _infrastructure(exc: BaseException | None) -> bool:
    """An error of the cluster rather than of the design (connection lost, ...)."""
    if exc is None:
        return False
    from distributed.comm.core import CommClosedError

    return isinstance(exc, (CommClosedError, OSError, TimeoutError))
