"""What runs in a solve worker process: one process per solve.

The parent (:mod:`server.service`) starts :func:`run` in a fresh process from a
``forkserver`` context whose server process has already imported :mod:`solver`, so a start
costs a fork, not an import. Messages go back through a one-way pipe:

- ``("progress", {"iteration", "residual", "energy", "elapsed_s"})`` every Newton iteration;
- then exactly one of ``("done", meta, payload)``, ``("invalid", detail)`` (a 422 detail list:
  the scene passed the server's checks but the solver refused it) or ``("error", text)``.

``payload`` is the rendered result (bytes) when the parent asked for it, else None and the
result JSON has been written to ``out_path``. Cancellation: the parent sets ``cancel_event``
(polled every Newton iteration); if that does not end the process within the grace time,
the parent terminates it. The process also dies with its parent (PR_SET_PDEATHSIG on
Linux, and a watchdog thread on its pipe to the server: see :func:`_die_with_parent`).
"""

from __future__ import annotations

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
        out_path: str | None, tmp_dir: str | None) -> None:
    """Simulate ``scene``; report through ``conn`` (see the module doc)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server decides when a solve stops
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(conn)
    try:
        import solver

        from . import exports

        def progress(info):
            conn.send(("progress", {k: info.get(k) for k in
                                    ("iteration", "residual", "energy", "elapsed_s")}))

        try:
            res = solver.simulate(scene, progress=progress, cancel=cancel_event.is_set,
                                  max_vertices=max_vertices)
        except solver.SceneError as exc:
            conn.send(("invalid", exc.to_detail()))
            return
        result = res.to_dict()
        data = exports.render(result, fmt, units=units)
        if out_path is None:
            conn.send(("done", _meta(result, len(data)), data))
        else:
            from pathlib import Path

            from .store import write_atomic

            assert tmp_dir is not None  # the server gives it with out_path
            write_atomic(Path(out_path), data, Path(tmp_dir))
            conn.send(("done", _meta(result, len(data)), None))
    except BaseException as exc:  # report everything; the parent logs it
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        try:
            conn.send(("error", {"type": type(exc).__name__, "message": str(exc)[:500],
                                 "traceback": text[-8000:]}))
        except Exception:
            pass
    finally:
        try:
            conn.close()
        except Exception:
            pass


def noop() -> None:
    """Warm-up target: starts the fork server (and its imports) before the first request."""
