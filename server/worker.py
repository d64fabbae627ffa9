"""What runs in a solve worker process: one process per solve.

The parent (:mod:`server.service`) starts :func:`run` in a fresh process from a
``forkserver`` context whose server process has already imported :mod:`solver`, so a start
costs a fork, not an import. Messages go back through a one-way pipe:

- ``("progress", {"iteration", "residual", "energy", "elapsed_s"})`` every Newton iteration;
- ``("warm", WarmStart)`` once a solve converged: its equilibrium, for the parent's
  warm-start cache (:mod:`server.warm_cache`);
- then exactly one of ``("done", meta, payload)``, ``("invalid", detail)`` (a 422 detail list:
  the scene passed the server's checks but the solver refused it; or the solve ran out of
  memory, a detail at ``["body", "mesh"]`` of type ``value_error.out_of_memory``) or
  ``("error", text)``.

Memory: each worker's address space is capped (``RLIMIT_AS``) at ``max_memory_mb``
(``MORPH_WORKER_MAX_MEMORY_MB``; default 80 % of the machine's memory split over the
workers, :func:`server.config.default_worker_memory_mb`), so a scene whose mesh or laminate
is larger than its estimate said fails alone, with an "out of memory" message, instead of
taking the machine's memory from the other solves and the server.

``payload`` is the rendered result (bytes) when the parent asked for it, else None and the
result JSON has been written to ``out_path``. Cancellation: the parent sets ``cancel_event``
(polled every Newton iteration); if that does not end the process within the grace time,
the parent terminates it. The process also dies with its parent (PR_SET_PDEATHSIG on
Linux, and a watchdog thread on its pipe to the server: see :func:`_die_with_parent`).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
import traceback


def _die_with_parent(conn) -> None:
    """Exit when the server is gone, so that no solve outlives it.

    The worker's parent is the fork server, not the server, and the fork server stays up
    while any worker lives; so the worker watches its pipe to the server instead: when the
    server dies, the pipe's read end closes and the write end reports POLLERR / POLLHUP.
    (PR_SET_PDEATHSIG and the ppid check cover the fork server dying.)
    """
    ppid = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except Exception:  # pragma: no cover - best effort
            pass
    poller = None
    try:
        import select

        poller = select.poll()
        poller.register(conn.fileno(), select.POLLERR | select.POLLHUP)
    except (ImportError, AttributeError, OSError, ValueError):  # pragma: no cover - Windows
        poller = None

    def watch():
        while True:
            if poller is not None:
                if poller.poll(500):
                    os._exit(3)
            else:  # pragma: no cover
                time.sleep(0.5)
            if os.getppid() != ppid:
                os._exit(3)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _vm_size_mb() -> float:
    """This process's address space now, MB (0 where /proc is not there)."""
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmSize:"):
                return int(line.split()[1]) / 1024.0
    except OSError:  # pragma: no cover - not Linux
        pass
    return 0.0


#: the cap is never set below what the worker already maps plus this (MB): the solver's
#: libraries alone map a few hundred MB
MEMORY_HEADROOM_MB = 256


def cap_memory(max_memory_mb: int | None) -> int:
    """Cap this process's address space at ``max_memory_mb`` MB (0 or None: no cap); return
    the cap applied, MB (0 for none). Never below the current size plus
    :data:`MEMORY_HEADROOM_MB`."""
    if not max_memory_mb:
        return 0
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return 0
    mb = int(max(max_memory_mb, _vm_size_mb() + MEMORY_HEADROOM_MB))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = mb << 20
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    try:
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ValueError, OSError):  # pragma: no cover - not allowed here
        return 0
    return limit >> 20


def _configured_memory_mb() -> int:
    """The cap from the environment (``MORPH_WORKER_MAX_MEMORY_MB``, ``MORPH_WORKERS``),
    for a worker started without one."""
    try:
        from .config import Settings

        return Settings.from_env().worker_memory_mb
    except Exception:  # a bad setting was refused by the server itself already
        from .config import cpu_count, default_worker_memory_mb

        return default_worker_memory_mb(cpu_count())


def _is_out_of_memory(exc: BaseException) -> bool:
    """MemoryError, or a native library's way of saying it (CHOLMOD, SuperLU, BLAS)."""
    if isinstance(exc, MemoryError):
        return True
    name = type(exc).__name__.lower()
    text = str(exc).lower()
    return "outofmemory" in name or "out of memory" in text or "not enough memory" in text \
        or "cannot allocate memory" in text


def out_of_memory_detail(cap_mb: int, estimate: int | None) -> list[dict]:
    """The detail of a solve that ran out of memory (a 413 on the synchronous route)."""
    size = f" (about {estimate:,} mesh vertices estimated)" if estimate else ""
    where = (f"the worker's limit of {cap_mb:,} MB (MORPH_WORKER_MAX_MEMORY_MB)" if cap_mb
             else "the memory available to the worker")
    msg = (f"The solve ran out of memory: it needed more than {where}{size}. Choose a "
           "coarser mesh (fewer vertices) or fewer plies, or raise MORPH_WORKER_MAX_MEMORY_MB.")
    return [{"loc": ["body", "mesh"], "msg": msg, "type": "value_error.out_of_memory",
             "ctx": {"limit_mb": cap_mb, "estimated_vertices": estimate}}]


def _meta(result: dict, n_bytes: int | None) -> dict:
    return {
        "status": result["status"],
        "message": result["message"],
        "iterations": result["iterations"],
        "residual": result["residual"],
        "summary": result["summary"],
        "vertices": len(result["mesh"]["vertices"]),
        "faces": len(result["mesh"]["faces"]),
        "bytes": n_bytes,
    }


def run(conn, cancel_event, scene: dict, *, max_vertices: int, fmt: str, units: str,
        out_path: str | None, tmp_dir: str | None, max_memory_mb: int | None = None,
        estimate: int | None = None, start=None, work: str = "simulate",
        time_limit_s: float | None = None) -> None:
    """Simulate ``scene``; report through ``conn`` (see the module doc).

    ``max_memory_mb``: the address-space cap (None: from the environment, see
    :func:`_configured_memory_mb`; 0: none). ``estimate``: the scene's estimated vertices,
    for the out-of-memory message. ``start``: a :class:`solver.WarmStart` from the
    server's cache, or None. The scene's size limits were checked by the server
    before the solve was queued, so the solver does not count them again. ``work="fit"``:
    ``scene`` is a fit problem, run by :func:`server.fit_worker.run_fit` (``time_limit_s``).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server decides when a solve stops
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(conn)
    cap = cap_memory(_configured_memory_mb() if max_memory_mb is None else max_memory_mb)
    oom = False
    try:
        if work == "fit":
            from .fit_worker import run_fit

            run_fit(conn, cancel_event, scene, max_vertices=max_vertices, out_path=out_path,
                    tmp_dir=tmp_dir, time_limit_s=time_limit_s)
        else:
            oom = not _solve(conn, cancel_event, scene, max_vertices=max_vertices, fmt=fmt,
                             units=units, out_path=out_path, tmp_dir=tmp_dir, start=start)
    except BaseException as exc:  # report everything; the parent logs it
        if _is_out_of_memory(exc):
            oom = True  # reported below, once the failed solve's arrays are released
        else:
            text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
            try:
                conn.send(("error", {"type": type(exc).__name__, "message": str(exc)[:500],
                                     "traceback": text[-8000:]}))
            except Exception:
                pass
    try:
        if oom:
            gc.collect()
            conn.send(("invalid", out_of_memory_detail(cap, estimate)))
    except Exception:
        pass
    finally:
        try:
            conn.close()
        except Exception:
            pass


def _solve(conn, cancel_event, scene: dict, *, max_vertices: int, fmt: str, units: str,
           out_path: str | None, tmp_dir: str | None, start=None) -> bool:
    """The solve, its export and its report; False if it ran out of memory (the arrays of
    the failed solve are released when this returns)."""
    import solver
    from solver.scene.limits import NO_LIMITS

    from . import exports

    def progress(info):
        conn.send(("progress", {k: info.get(k) for k in
                                ("iteration", "residual", "energy", "elapsed_s")}))

    try:
        res = solver.simulate(scene, progress=progress, cancel=cancel_event.is_set,
                              max_vertices=max_vertices, limits=NO_LIMITS, start=start)
        warm = res.warm_start()
        result = res.to_dict()
        del res
        data = exports.render(result, fmt, units=units)
    except solver.SceneError as exc:
        conn.send(("invalid", exc.to_detail()))
        return True
    except BaseException as exc:
        if _is_out_of_memory(exc):
            return False
        raise
    if warm is not None:  # for the server's warm-start cache, before the answer
        conn.send(("warm", warm))
    if out_path is None:
        conn.send(("done", _meta(result, len(data)), data))
    else:
        from pathlib import Path

        from .store import write_atomic

        assert tmp_dir is not None  # the server gives it with out_path
        write_atomic(Path(out_path), data, Path(tmp_dir))
        conn.send(("done", _meta(result, len(data)), None))
    return True


def noop() -> None:
    """Warm-up target: starts the fork server (and its imports) before the first request."""
