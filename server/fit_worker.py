"""What a solve worker runs for a fit (:func:`server.worker.run` with ``work="fit"``):
:func:`solver.fit` with progress and cancel; the FitResult JSON is written as the job's
result (or sent back, for a Hops fit); ``("done", meta, payload)`` as for a solve. No web
framework here: the worker imports only this and the solver."""

from __future__ import annotations

import json
import time

__all__ = ["run_fit"]


def _meta(fit: dict, n_bytes: int) -> dict:
    return {"status": fit["status"], "message": fit["message"],
            "iterations": fit["iterations"], "forward_solves": fit["forward_solves"],
            "objective": fit["objective"], "shape_error": fit["shape_error"],
            "values": fit["values"], "bytes": n_bytes}


def run_fit(conn, cancel_event, problem: dict, *, max_vertices: int, out_path: str | None,
            tmp_dir: str | None, time_limit_s: float | None = None) -> None:
    """In a solve worker: fit ``problem``; report through ``conn`` (progress per accepted
    iteration, then ``("done", meta, payload)`` or ``("invalid", detail)``). With
    ``time_limit_s`` the fit stops (status ``cancelled``, the best values so far) once
    that many seconds have passed (the Hops budget)."""
    t0 = time.monotonic()

    def progress(info):
        conn.send(("progress", {k: info.get(k) for k in
                                ("iteration", "objective", "shape_error", "forward_solves",
                                 "elapsed_s")}))

    def cancel():
        if cancel_event.is_set():
            return True
        return time_limit_s is not None and time.monotonic() - t0 > time_limit_s

    import solver
    from solver.scene.limits import NO_LIMITS

    try:
        res = solver.fit(problem, progress=progress, cancel=cancel, limits=NO_LIMITS,
                         max_vertices=max_vertices)
    except solver.SceneError as exc:
        conn.send(("invalid", exc.to_detail()))
        return
    fit = res.to_dict()
    data = json.dumps(fit, allow_nan=False, separators=(",", ":")).encode()
    if out_path is None:
        conn.send(("done", _meta(fit, len(data)), data))
        return
    from pathlib import Path

    from .store import write_atomic

    assert tmp_dir is not None  # the server gives it with out_path
    write_atomic(Path(out_path), data, Path(tmp_dir))
    conn.send(("done", _meta(fit, len(data)), None))
