"""Runs sweeps (``POST /v1/sweeps``): at most one at a time, in a thread, its own process pool.

A sweep is :func:`solver.sweep` with ``out=<data_dir>/sweeps/<id>/`` and ``workers=`` the
server's worker count, run with :func:`asyncio.to_thread`; its local pool (``spawn``) is
separate from the solve workers of :mod:`server.service`, so a sweep and jobs running at
the same time share the cores. A second sweep while one runs is :class:`SweepBusy` (503
with Retry-After). Progress ``{"done", "total"}`` comes from the ``progress`` callback;
``DELETE`` sets the event the ``cancel`` callback reads (the sweep stops within about
0.1 s plus the time to end its pool; the finished designs are merged into the table).

Each sweep's record is ``<data_dir>/sweeps/<id>.json``, written at the start and at the end
(not at every design: live progress is kept in memory). On start, records a previous
process left ``running`` become ``interrupted`` (their folders hold the designs finished so
far, in ``parts/``). Sweep folders are not expired: they are kept until removed by hand.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import solver
from solver.sweep import SweepSpec

from . import logs
from .config import Settings
from .service import ShuttingDown, iso, new_id
from .store import JOB_ID, TERMINAL, write_atomic

MSG_INTERRUPTED = ("The server stopped while this sweep was running; the designs it had "
                   "finished are in its folder (parts/), not merged. Submit the spec again.")


class SweepBusy(Exception):
    """A sweep is running already; ``retry_after`` is a guess in seconds."""

    def __init__(self, retry_after: int):
        super().__init__("a sweep is running")
        self.retry_after = retry_after


@dataclass(eq=False)
class SweepRun:
    id: str
    out: Path
    state: str = "running"
    message: str = ""
    done: int = 0
    total: int = 0
    created_at: float = field(default_factory=time.time)
    finished_at: float | None = None
    result: dict | None = None
    cancel_ev: threading.Event = field(default_factory=threading.Event)
    task: asyncio.Task | None = None

    def progress(self, done: int, total: int) -> None:  # called from the sweep's thread
        self.done, self.total = done, total

    def to_json(self) -> dict:
        return {"id": self.id, "state": self.state, "message": self.message,
                "progress": {"done": self.done, "total": self.total},
                "created_at": self.created_at, "finished_at": self.finished_at,
                "result": self.result}


def public_record(rec: dict) -> dict:
    """A sweep record as the API shows it."""
    sid = rec["id"]
    has_table = rec["state"] in ("done", "cancelled") and rec.get("result") is not None
    return {
        "id": sid,
        "state": rec["state"],
        "message": rec.get("message") or "",
        "progress": rec.get("progress") or {"done": 0, "total": 0},
        "created_at": iso(rec.get("created_at")),
        "finished_at": iso(rec.get("finished_at")),
        "status_url": f"/v1/sweeps/{sid}",
        "results_url": f"/v1/sweeps/{sid}/results.parquet" if has_table else None,
        "result": rec.get("result"),
    }


class SweepService:
    def __init__(self, settings: Settings):
        self.settings = settings
        self.root = Path(settings.data_dir) / "sweeps"
        self.tmp = Path(settings.data_dir) / "tmp"
        self._runs: dict[str, SweepRun] = {}  # this process's sweeps
        self._current: SweepRun | None = None
        self._closing = False

    # -- lifecycle (after SolveService.start: the data directory is locked) ---------------

    def start(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        self.tmp.mkdir(parents=True, exist_ok=True)
        for p in self.root.glob("*.json"):
            try:
                rec = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            if rec.get("state") not in TERMINAL:
                rec.update(state="interrupted", message=MSG_INTERRUPTED,
                           finished_at=time.time())
                self._write(rec)
                logs.event("sweep", id=rec.get("id"), state="interrupted",
                           message="found unfinished at start")

    async def stop(self) -> None:
        """Refuse new sweeps; cancel the running one and wait for its pool to end."""
        self._closing = True
        r = self._current
        if r is not None and r.task is not None:
            r.message = "Cancelled: the server is stopping."
            r.cancel_ev.set()
            await asyncio.gather(r.task, return_exceptions=True)

    # -- submitting -----------------------------------------------------------------------

    def submit(self, spec: SweepSpec) -> dict:
        """Start a validated sweep; :class:`SweepBusy` while another one runs."""
        if self._closing:
            raise ShuttingDown()
        cur = self._current
        if cur is not None:
            raise SweepBusy(self._retry_after(cur))
        sid = new_id()
        r = SweepRun(id=sid, out=self.root / sid)
        self._runs[sid] = r
        self._current = r
        self._write(r.to_json())
        r.task = asyncio.get_running_loop().create_task(self._run(r, spec))
        logs.event("sweep", id=sid, state="running")
        return public_record(r.to_json())

    def _retry_after(self, r: SweepRun) -> int:
        elapsed = time.time() - r.created_at
        if r.done <= 0 or r.total <= 0:
            return 10
        left = elapsed / r.done * max(0, r.total - r.done)
        return int(min(3600, max(1, math.ceil(left))))

    async def _run(self, r: SweepRun, spec: SweepSpec) -> None:
        try:
            res = await asyncio.to_thread(
                solver.sweep, spec, out=r.out, workers=self.settings.workers,
                progress=r.progress, cancel=r.cancel_ev.is_set)
            r.result = res.to_dict()
            r.done, r.total = res.done, res.total
            if res.state == "complete":
                r.state = "done"
            else:
                r.state = "cancelled"
                r.message = r.message or "Cancelled by the client."
        except Exception as exc:
            r.state, r.message = "failed", f"{type(exc).__name__}: {exc}"
            logs.event("sweep_failed", level=40, exc_info=True, id=r.id)
        finally:
            if r.state == "running":  # cancelled as a task (not expected) or worse
                r.state, r.message = "interrupted", MSG_INTERRUPTED
            r.finished_at = time.time()
            self._write(r.to_json())
            if self._current is r:
                self._current = None
            logs.event("sweep", id=r.id, state=r.state, done=r.done, total=r.total,
                       duration_s=round(r.finished_at - r.created_at, 3))

    # -- reading and cancelling -----------------------------------------------------------

    def _path(self, sid: str) -> Path:
        if not JOB_ID.match(sid):  # ids are generated; never build paths from other text
            raise ValueError("bad sweep id")
        return self.root / f"{sid}.json"

    def _write(self, rec: dict) -> None:
        write_atomic(self._path(rec["id"]), json.dumps(rec).encode(), self.tmp)

    def raw(self, sid: str) -> dict | None:
        if not JOB_ID.match(sid):
            return None
        r = self._runs.get(sid)
        if r is not None:
            return r.to_json()
        try:
            return json.loads(self._path(sid).read_text())
        except (OSError, ValueError):
            return None

    def record(self, sid: str) -> dict | None:
        rec = self.raw(sid)
        return None if rec is None else public_record(rec)

    def results_path(self, sid: str) -> Path:
        self._path(sid)  # checks the id
        return self.root / sid / "results.parquet"

    async def cancel(self, sid: str) -> dict | None:
        """Cancel a running sweep and return its record once it has stopped (None if
        unknown); a finished sweep is returned unchanged."""
        r = self._runs.get(sid)
        if r is not None and r.task is not None and not r.task.done():
            r.cancel_ev.set()
            await asyncio.shield(r.task)
        return self.record(sid)
