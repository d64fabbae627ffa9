"""Runs solves in worker processes: the queue, the running solves, their progress and results.

One process per solve, started from a ``forkserver`` context whose server process has
already imported :mod:`solver` (a start costs a fork, a few milliseconds). At most
``settings.workers`` solves run at once; the others wait in a FIFO queue of at most
``settings.max_queued`` (then :class:`QueueFull`, which the routers turn into 503 with
Retry-After). Synchronous solves (``POST /v1/simulate``) and jobs share the pool and the
queue.

Each running solve has a reader thread that blocks on the worker's pipe and hands every
message to the event loop (``call_soon_threadsafe``); nothing here blocks the loop.

Cancel (``DELETE /v1/jobs/{id}``, a client leaving a synchronous request, the time limit):
the worker's cancel event is set (the solver polls it every Newton iteration); if the
process has not ended after ``settings.cancel_grace_s`` it gets SIGTERM, then SIGKILL. A
cancel returns when the process is gone, so the CPU is free when the client hears back.

Jobs are recorded in :class:`server.store.Store` at every change of state (not at every
progress message; live progress is kept in memory). On start the data directory is locked
(:mod:`server.datalock`: one server per directory), then jobs a previous process left
queued or running are marked ``interrupted``.

Workers get a BLAS/OpenMP thread cap (:mod:`server.threads`) however they start; a fork
server that died is started again in a thread while the solves wait queued
(:func:`_forkserver_dead`), not inside the next start on the event loop. A worker that dies
without a result is reported by its cause (:func:`exit_cause`: the signal, the exit code).

Warm starts: a converged worker sends its equilibrium before its answer; it is kept by the
scene's mesh key (:mod:`server.warm_cache`, ``settings.warm_starts`` entries) and handed to
the next solve of a scene with that key (sync, job or Hops alike), which starts from it.
"""

from __future__ import annotations

import asyncio
import collections
import math
import multiprocessing
import multiprocessing.context
import multiprocessing.process
import multiprocessing.synchronize
import os
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from . import datalock, logs, threads, worker
from .config import Settings
from .store import TERMINAL, Store
from .warm_cache import WarmCache

EMPTY_PROGRESS = {"iteration": 0, "residual": None, "energy": None, "elapsed_s": 0.0}
MSG_INTERRUPTED_RUNNING = ("The server stopped while this job was running; its result was "
                           "not saved. Submit the scene again.")
MSG_INTERRUPTED_QUEUED = ("The server stopped before this job started; submit the scene "
                          "again.")


class QueueFull(Exception):
    """Every worker is busy and the queue is full; ``retry_after`` is a guess in seconds."""

    def __init__(self, retry_after: int):
        super().__init__("queue full")
        self.retry_after = retry_after


class ShuttingDown(Exception):
    """The server is stopping and takes no new work."""


@dataclass
class SyncOutcome:
    """How a synchronous solve ended.

    kind: "done" (``payload`` holds the rendered result), "invalid" (``detail`` is a 422
    detail list), "error" (the solver failed; ``message``), "timeout", "cancelled"
    (the client left or the server stopped), "unavailable" (no worker could be started).
    """

    kind: str
    meta: dict | None = None
    payload: bytes | None = None
    detail: list | None = None
    message: str = ""


@dataclass(eq=False)
class Task:
    id: str
    kind: str  # "job" | "sync"
    scene: dict | None
    fmt: str
    units: str
    estimate: int
    state: str = "queued"
    message: str = ""
    progress: dict | None = None
    created_at: float = field(default_factory=time.time)
    started_at: float | None = None
    finished_at: float | None = None
    proc: multiprocessing.process.BaseProcess | None = None
    pid: int | None = None
    cancel_ev: multiprocessing.synchronize.Event | None = None
    outcome: tuple | None = None
    stop_reason: str | None = None  # "cancel" | "timeout" | "shutdown" | "disconnect" | "launch"
    stop_message: str = ""
    timer: asyncio.TimerHandle | None = None
    exited: asyncio.Event = field(default_factory=asyncio.Event)
    future: asyncio.Future | None = None
    subscribers: list = field(default_factory=list)
    threads: dict | None = None  # what the worker reported running with (server.threads)
    warm_key: str | None = None  # the scene's mesh key (server.warm_cache)
    work: str = "simulate"  # "simulate" | "fit" (a fit problem in ``scene``, server.fit_worker)
    time_limit_s: float | None = None  # a fit's own time limit (the Hops budget)


def new_id() -> str:
    return uuid.uuid4().hex


def iso(t: float | None) -> str | None:
    if t is None:
        return None
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(t)) + f".{int((t % 1) * 1000):03d}Z"


_CONTEXTS: dict = {}


def worker_context(method: str, workers: int) -> multiprocessing.context.BaseContext:
    """The multiprocessing context for solve workers (one per start method, created once).

    ``workers`` is not used here: the thread cap goes with each start
    (:mod:`server.threads`)."""
    key = method
    if key in _CONTEXTS:
        return _CONTEXTS[key]
    methods = multiprocessing.get_all_start_methods()
    if method not in methods:
        method = "forkserver" if "forkserver" in methods else "spawn"
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(["server.preload"])
    _CONTEXTS[key] = ctx
    return ctx


def _warm_up(ctx: multiprocessing.context.BaseContext, limits: dict[str, str]) -> None:
    # typeshed declares Process on each concrete context, not on BaseContext
    p = ctx.Process(target=worker.noop, daemon=True)  # type: ignore[attr-defined]
    # the fork server starts (its libraries load) with the thread cap in its environment;
    # this process's environment is restored once the start returns
    with threads.start_env(limits):
        p.start()
    p.join()


def _forkserver_dead(ctx: multiprocessing.context.BaseContext) -> bool:
    """Whether ``ctx``'s fork server was started and has died since (Linux: its /proc
    entry is gone or a zombie; it is not reaped here, multiprocessing does that when it
    starts the next one). False where it cannot tell: the next start then restarts it."""
    if ctx.get_start_method() != "forkserver" or not sys.platform.startswith("linux"):
        return False
    from multiprocessing import forkserver

    pid = getattr(getattr(forkserver, "_forkserver", None), "_forkserver_pid", None)
    if not isinstance(pid, int):
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state in ("Z", "X")


def prewarm(settings: Settings) -> threading.Thread:
    """Start the fork server (and its imports) in the background, e.g. while the web
    framework is still importing; :meth:`SolveService.start` then finds it running."""
    ctx = worker_context(settings.start_method, settings.workers)
    t = threading.Thread(target=_warm_up, args=(ctx, threads.limits(settings.workers)),
                         name="forkserver-warm-up", daemon=True)
    t.start()
    return t


class SolveService:
    def __init__(self, settings: Settings, store: Store | None = None):
        self.settings = settings
        self.store = store if store is not None else Store(settings.data_dir)
        self._pending: collections.deque[Task] = collections.deque()
        self._running: dict[str, Task] = {}
        self._jobs: dict[str, Task] = {}  # jobs not finished yet (queued or running)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ctx: multiprocessing.context.BaseContext | None = None
        self._closing = False
        self._sweeper: asyncio.Task | None = None
        self._avg_s = 2.0  # running mean of solve durations, for Retry-After
        #: the thread-count variables every worker gets (server.threads)
        self.thread_limits = threads.limits(settings.workers)
        self._lock_key: str | None = None
        self._restarting = False  # the fork server is being started again (_pump waits)
        self.started_at = time.time()
        self.counters: collections.Counter = collections.Counter()
        #: recent equilibria by mesh key, for warm starts (server.warm_cache)
        self.warm = WarmCache(settings.warm_starts)

    @property
    def loop(self) -> asyncio.AbstractEventLoop:
        """The event loop the service runs on (set by :meth:`start`)."""
        assert self._loop is not None, "SolveService.start() has not run"
        return self._loop

    @property
    def ctx(self) -> multiprocessing.context.BaseContext:
        """The multiprocessing context of the workers (set by :meth:`start`)."""
        assert self._ctx is not None, "SolveService.start() has not run"
        return self._ctx

    # -- lifecycle ------------------------------------------------------------------------

    async def start(self) -> None:
        # one server per data directory: a second one would interrupt this one's jobs
        # (raises datalock.DataDirInUse before touching anything)
        self._lock_key = datalock.acquire(self.settings.data_dir)
        self._loop = asyncio.get_running_loop()
        self._ctx = worker_context(self.settings.start_method, self.settings.workers)
        for job_id in self.store.interrupt_unfinished(MSG_INTERRUPTED_RUNNING,
                                                      MSG_INTERRUPTED_QUEUED):
            logs.event("job", id=job_id, state="interrupted", duration_s=None,
                       status="interrupted", message="found unfinished at start")
        self.store.expire(self.settings.result_ttl_s)
        self.store.sweep_files()
        await asyncio.to_thread(_warm_up, self._ctx, self.thread_limits)
        self._sweeper = asyncio.create_task(self._sweep_loop())

    def begin_shutdown(self) -> None:
        """Stop taking work and end the event streams (called when the server is told to exit)."""
        if self._closing:
            return
        self._closing = True
        for t in list(self._jobs.values()):
            self._notify(t, "shutdown", None)

    async def stop(self) -> None:
        self.begin_shutdown()
        if self._sweeper is not None:
            self._sweeper.cancel()
        while self._pending:
            t = self._pending.popleft()
            self._finish(t, "interrupted", MSG_INTERRUPTED_QUEUED)
        running = list(self._running.values())
        for t in running:
            t.stop_reason, t.stop_message = "shutdown", MSG_INTERRUPTED_RUNNING
            self._signal(t, signal.SIGKILL)
        for t in running:
            try:
                await asyncio.wait_for(t.exited.wait(), 3.0)
            except asyncio.TimeoutError:  # pragma: no cover
                pass
        self.store.close()
        if self._lock_key is not None:
            datalock.release(self._lock_key)
            self._lock_key = None

    async def _sweep_loop(self) -> None:
        period = min(60.0, max(1.0, self.settings.result_ttl_s / 10.0))
        while True:
            await asyncio.sleep(period)
            try:
                for job_id in self.store.expire(self.settings.result_ttl_s):
                    logs.event("job_expired", id=job_id)
                self.store.sweep_files()
            except Exception:  # pragma: no cover - keep sweeping
                logs.event("sweep_failed", level=40, exc_info=True)

    # -- state ----------------------------------------------------------------------------

    @property
    def running(self) -> int:
        return len(self._running)

    @property
    def queued(self) -> int:
        return len(self._pending)

    @property
    def closing(self) -> bool:
        return self._closing

    def retry_after(self) -> int:
        waits = (len(self._pending) + 1) / max(1, self.settings.workers)
        return int(min(600, max(1, math.ceil(self._avg_s * waits))))

    def _admit(self) -> None:
        if self._closing:
            raise ShuttingDown()
        if (len(self._running) >= self.settings.workers
                and len(self._pending) >= self.settings.max_queued):
            self.counters["rejected_busy"] += 1
            raise QueueFull(self.retry_after())

    # -- submitting -----------------------------------------------------------------------

    def submit_job(self, scene: dict, *, units: str, estimate: int,
                   work: str = "simulate") -> Task:
        self._admit()
        t = Task(id=new_id(), kind="job", scene=scene, fmt="json", units=units,
                 estimate=estimate, work=work)
        self.store.insert({"id": t.id, "state": "queued", "message": "",
                           "created_at": t.created_at, "progress": None,
                           "info": self._info(t)})
        self._jobs[t.id] = t
        self._pending.append(t)
        self.counters["jobs"] += 1
        self._pump()
        return t

    async def solve(self, scene: dict, *, fmt: str, units: str, estimate: int,
                    disconnected=None, work: str = "simulate",
                    time_limit_s: float | None = None) -> SyncOutcome:
        """Run a synchronous solve; ``disconnected()`` returns an awaitable that completes
        when the client leaves (the solve is then stopped). ``work="fit"``: ``scene`` is a
        fit problem, stopped by itself after ``time_limit_s`` (the payload is its
        FitResult JSON)."""
        self._admit()
        t = Task(id=new_id(), kind="sync", scene=scene, fmt=fmt, units=units, estimate=estimate,
                 work=work, time_limit_s=time_limit_s)
        t.future = self.loop.create_future()
        self._pending.append(t)
        self.counters["sync"] += 1
        self._pump()
        watcher = asyncio.ensure_future(disconnected()) if disconnected is not None else None
        try:
            waiters = {t.future} | ({watcher} if watcher is not None else set())
            done, _ = await asyncio.wait(waiters, return_when=asyncio.FIRST_COMPLETED)
            if t.future not in done:
                await self._stop(t, "disconnect", "The client closed the connection.")
            return await t.future
        finally:
            if watcher is not None:
                watcher.cancel()
            if not t.future.done():  # the handler was cancelled: do not leave a solve behind
                asyncio.ensure_future(self._stop(t, "disconnect", "The request was cancelled."))

    def _info(self, t: Task) -> dict:
        info: dict = {"units": t.units, "estimated_vertices": t.estimate}
        if t.work != "simulate":
            info["kind"] = t.work
        if t.pid is not None:
            info["worker_pid"] = t.pid
        return info

    # -- running --------------------------------------------------------------------------

    def _pump(self) -> None:
        if self._restarting:
            return
        if (self._pending and len(self._running) < self.settings.workers
                and not self._closing and _forkserver_dead(self.ctx)):
            self._restart_forkserver()
            return
        while self._pending and len(self._running) < self.settings.workers and not self._closing:
            t = self._pending.popleft()
            try:
                self._launch(t)
            except Exception as exc:
                logs.event("worker_start_failed", level=40, exc_info=True, id=t.id)
                t.stop_reason = "launch"
                self._finish(t, "failed", f"The server could not start a worker process "
                                          f"({type(exc).__name__}: {exc}); try again later.")

    def _restart_forkserver(self) -> None:
        """The fork server died: start it again in a thread (its imports take seconds), the
        solves waiting meanwhile, instead of inside the next start on the event loop."""
        self._restarting = True
        logs.event("forkserver_restart", level=30, queued=len(self._pending))
        loop = self.loop

        def restart() -> None:
            try:
                _warm_up(self.ctx, self.thread_limits)
            except Exception:  # the next start tries again, and reports its failure
                logs.event("forkserver_restart_failed", level=40, exc_info=True)
            finally:
                def resume() -> None:
                    self._restarting = False
                    self._pump()

                try:
                    loop.call_soon_threadsafe(resume)
                except RuntimeError:  # pragma: no cover - loop closed
                    pass

        threading.Thread(target=restart, name="forkserver-restart", daemon=True).start()

    def _launch(self, t: Task) -> None:
        s = self.settings
        r, w = self.ctx.Pipe(duplex=False)
        ev = self.ctx.Event()
        job = t.kind == "job"
        if t.scene is not None and t.work == "simulate":
            t.warm_key = self.warm.key(t.scene)
        kwargs = dict(
            max_vertices=s.max_vertices, fmt=t.fmt, units=t.units,
            out_path=str(self.store.result_path(t.id)) if job else None,
            tmp_dir=str(self.store.tmp) if job else None,
            max_memory_mb=s.worker_memory_mb, estimate=t.estimate,
            start=self.warm.get(t.warm_key),
        )
        if t.work != "simulate":  # a fit (server.fit_worker)
            kwargs.update(work=t.work, time_limit_s=t.time_limit_s)
        # typeshed declares Process on each concrete context, not on BaseContext
        # the entry applies the thread cap in the worker; the start's environment carries it
        # to a fork server that this start (re)launches (server.threads)
        p = self.ctx.Process(  # type: ignore[attr-defined]
            target=threads.run, args=(self.thread_limits, w, ev, t.scene), kwargs=kwargs,
            name=f"morph-solve-{t.id[:8]}", daemon=True)
        try:
            with threads.start_env(self.thread_limits):
                p.start()
        finally:
            w.close()
        t.scene = None  # the worker has it now
        t.proc, t.pid, t.cancel_ev = p, p.pid, ev
        t.state, t.started_at = "running", time.time()
        self._running[t.id] = t
        limit = s.job_timeout_s if job else s.sync_timeout_s
        t.timer = self.loop.call_later(limit, self._on_timeout, t)
        threading.Thread(target=self._reader, args=(t, r, p), name=f"reader-{t.id[:8]}",
                         daemon=True).start()
        if job:
            self.store.update(t.id, state="running", started_at=t.started_at, info=self._info(t))
            self._notify(t, "state", self.record(t.id))

    def _reader(self, t: Task, conn, proc) -> None:
        """Thread: forward the worker's messages to the loop; report its exit."""
        loop = self.loop
        try:
            while True:
                msg = conn.recv()
                loop.call_soon_threadsafe(self._on_message, t, msg)
        except (EOFError, OSError):
            pass
        except Exception:  # pragma: no cover - a message that does not unpickle
            logs.event("worker_message_failed", level=40, exc_info=True, id=t.id)
        finally:
            conn.close()
            proc.join()
            code = proc.exitcode
            try:
                proc.close()
            except Exception:  # pragma: no cover
                pass
            try:
                loop.call_soon_threadsafe(self._on_exit, t, code)
            except RuntimeError:  # pragma: no cover - loop closed
                pass

    def _on_message(self, t: Task, msg) -> None:
        if msg[0] == "progress":
            t.progress = msg[1]
            self._notify(t, "progress", msg[1])
        elif msg[0] == "threads":  # server.threads.run, before the solve
            t.threads = msg[1]
        elif msg[0] == "warm":  # the worker's converged state, before its answer
            self.warm.put(t.warm_key, msg[1])
        else:
            t.outcome = msg

    def _on_timeout(self, t: Task) -> None:
        if t.exited.is_set() or t.stop_reason is not None:
            return
        limit = self.settings.job_timeout_s if t.kind == "job" else self.settings.sync_timeout_s
        t.stop_reason = "timeout"
        t.stop_message = (f"The solve ran longer than the time limit of {limit:g} s and was "
                          "stopped; use a coarser mesh (mesh.preset 'preview' or a larger "
                          "mesh.size) or a looser solver.tolerance.")
        assert t.cancel_ev is not None  # set with the process, before the timer
        t.cancel_ev.set()
        self._signal(t, signal.SIGTERM)
        self.loop.call_later(0.5, self._signal, t, signal.SIGKILL)

    def _signal(self, t: Task, sig) -> None:
        if t.pid is None or t.exited.is_set():
            return
        try:
            os.kill(t.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def _on_exit(self, t: Task, code) -> None:
        t.exited.set()
        if t.timer is not None:
            t.timer.cancel()
        self._running.pop(t.id, None)
        out = t.outcome
        meta = None
        if t.stop_reason == "cancel" or t.stop_reason == "disconnect":
            state, message = "cancelled", t.stop_message
        elif t.stop_reason == "shutdown":
            state, message = "interrupted", t.stop_message
        elif t.stop_reason == "timeout":
            state, message = "failed", t.stop_message
        elif out is not None and out[0] == "done":
            state, meta = "done", out[1]
            message = meta["message"]
        elif out is not None and out[0] == "invalid":
            state = "failed"
            message = " ".join(d["msg"] for d in out[1])
        elif out is not None and out[0] == "error":
            err = out[1]
            state = "failed"
            message = (f"The solver failed on this scene ({err['type']}: {err['message']}). "
                       "This is a bug in the solver; the error has been logged.")
            self.counters["solver_errors"] += 1
            logs.event("solver_error", level=40, id=t.id, kind=t.kind, type=err["type"],
                       error=err["message"], traceback=err["traceback"])
        else:
            state = "failed"
            message = exit_cause(code, t.pid)
            self.counters["worker_crashes"] += 1
            logs.event("worker_died", level=30, id=t.id, kind=t.kind, worker_pid=t.pid,
                       exit_code=code, signal=_signal_name(-code) if code and code < 0 else None,
                       message=message)
        if state != "done" and t.kind == "job":
            self.store.result_path(t.id).unlink(missing_ok=True)
        if state == "done" and t.started_at is not None:
            self._avg_s = 0.8 * self._avg_s + 0.2 * (time.time() - t.started_at)
        self._finish(t, state, message, meta=meta, outcome=out)
        self._pump()

    def _finish(self, t: Task, state: str, message: str, *, meta=None, outcome=None) -> None:
        t.state, t.message, t.finished_at = state, message, time.time()
        duration = t.finished_at - (t.started_at or t.created_at)
        self.counters[f"{t.kind}_{state}"] += 1
        if t.kind == "job":
            info = self._info(t)
            if meta is not None:
                info["result"] = meta
            self.store.update(t.id, state=state, message=message, finished_at=t.finished_at,
                              progress=t.progress, info=info)
            self._jobs.pop(t.id, None)
            self._notify(t, "state", self.record(t.id))
            logs.event("job", id=t.id, state=state, status=(meta or {}).get("status", state),
                       duration_s=round(duration, 4),
                       queued_s=round((t.started_at or t.finished_at) - t.created_at, 4),
                       iterations=(meta or {}).get("iterations"),
                       vertices=(meta or {}).get("vertices"), worker_pid=t.pid,
                       threads=(t.threads or {}).get("pools"), message=message)
            return
        # synchronous
        if outcome is not None and outcome[0] == "done" and state == "done":
            res = SyncOutcome("done", meta=outcome[1], payload=outcome[2], message=message)
        elif outcome is not None and outcome[0] == "invalid" and t.stop_reason is None:
            res = SyncOutcome("invalid", detail=outcome[1], message=message)
        elif t.stop_reason == "timeout":
            res = SyncOutcome("timeout", message=message)
        elif t.stop_reason == "launch":
            res = SyncOutcome("unavailable", message=message)
        elif state in ("cancelled", "interrupted"):
            res = SyncOutcome("cancelled", message=message)
        else:
            res = SyncOutcome("error", message=message)
        if t.future is not None and not t.future.done():
            t.future.set_result(res)

    # -- cancelling -----------------------------------------------------------------------

    async def cancel(self, job_id: str) -> dict | None:
        """Cancel a queued or running job; returns its record (None if unknown)."""
        t = self._jobs.get(job_id)
        if t is not None:
            await self._stop(t, "cancel", "Cancelled by the client.")
        return self.record(job_id)

    async def _stop(self, t: Task, reason: str, message: str) -> None:
        if t.state == "queued":
            try:
                self._pending.remove(t)
            except ValueError:  # pragma: no cover
                pass
            t.stop_reason = reason
            if reason == "cancel":
                message = "Cancelled by the client before it started."
            self._finish(t, "cancelled", message)
            return
        if t.exited.is_set() or t.state in TERMINAL:
            return
        if t.stop_reason is None:
            t.stop_reason, t.stop_message = reason, message
        assert t.cancel_ev is not None  # a task past "queued" has its process
        t.cancel_ev.set()
        grace = self.settings.cancel_grace_s
        for sig, wait in ((None, grace), (signal.SIGTERM, 0.5), (signal.SIGKILL, 2.0)):
            if sig is not None:
                self._signal(t, sig)
            try:
                await asyncio.wait_for(t.exited.wait(), wait)
                return
            except asyncio.TimeoutError:
                continue

    # -- reading --------------------------------------------------------------------------

    def record(self, job_id: str) -> dict | None:
        """The public JSON of a job (live for unfinished jobs), or None if unknown."""
        t = self._jobs.get(job_id)
        if t is not None:
            rec = {"id": t.id, "state": t.state, "message": t.message,
                   "created_at": t.created_at, "started_at": t.started_at,
                   "finished_at": t.finished_at, "progress": t.progress, "info": self._info(t)}
            out = public_record(rec, self.settings.result_ttl_s)
            if t.state == "queued":
                out["queue_position"] = next(
                    (i for i, q in enumerate(self._pending) if q is t), None)
            return out
        stored = self.store.get(job_id)
        return None if stored is None else public_record(stored, self.settings.result_ttl_s)

    def _notify(self, t: Task, kind: str, data) -> None:
        for q in list(t.subscribers):
            try:
                q.put_nowait((kind, data))
            except asyncio.QueueFull:
                if kind != "progress":  # a slow reader loses progress, never the end
                    while not q.empty():
                        q.get_nowait()
                    q.put_nowait((kind, data))

    async def events(self, job_id: str, keepalive_s: float = 15.0):
        """Async iterator of ("state" | "progress" | "ping", data) for one job, ending with
        its final state. Unknown job: nothing."""
        t = self._jobs.get(job_id)
        if t is None:
            rec = self.record(job_id)
            if rec is not None:
                yield ("state", rec)
            return
        q: asyncio.Queue = asyncio.Queue(maxsize=1000)
        t.subscribers.append(q)
        try:
            yield ("state", self.record(job_id))
            if t.progress is not None:
                yield ("progress", t.progress)
            while True:
                try:
                    kind, data = await asyncio.wait_for(q.get(), keepalive_s)
                except asyncio.TimeoutError:
                    yield ("ping", None)
                    continue
                if kind == "shutdown":
                    return
                yield (kind, data)
                if kind == "state" and data is not None and data["state"] in TERMINAL:
                    return
        finally:
            if q in t.subscribers:
                t.subscribers.remove(q)


def public_record(rec: dict, ttl_s: float) -> dict:
    """A job record as the API shows it."""
    job_id = rec["id"]
    info = rec.get("info") or {}
    out = {
        "id": job_id,
        "state": rec["state"],
        "message": rec.get("message") or "",
        "progress": rec.get("progress") or dict(EMPTY_PROGRESS),
        "created_at": iso(rec.get("created_at")),
        "started_at": iso(rec.get("started_at")),
        "finished_at": iso(rec.get("finished_at")),
        "expires_at": iso(rec["finished_at"] + ttl_s) if rec.get("finished_at") else None,
        "estimated_vertices": info.get("estimated_vertices"),
        "units": info.get("units"),
        "worker_pid": info.get("worker_pid"),
        "status_url": f"/v1/jobs/{job_id}",
        "events_url": f"/v1/jobs/{job_id}/events",
        "result_url": f"/v1/jobs/{job_id}/result" if rec["state"] == "done" else None,
        "result": info.get("result"),
    }
    if info.get("kind"):  # a fit job (POST /v1/fits)
        out["kind"] = info["kind"]
    return out


def _signal_name(num: int) -> str:
    try:
        return signal.Signals(num).name
    except ValueError:
        return f"signal {num}"


#: what a worker's death by each signal most likely means
_SIGNAL_CAUSES = {
    "SIGKILL": "it may have run out of memory (the kernel's out-of-memory killer sends "
               "SIGKILL); try a coarser mesh",
    "SIGTERM": "something other than this server asked it to stop (a process manager, an "
               "administrator, a container shutting down); submit the scene again",
    "SIGINT": "it was interrupted from outside the server; submit the scene again",
    "SIGHUP": "its terminal or session went away; submit the scene again",
    "SIGSEGV": "it crashed in native code; this is a bug, and it has been logged",
    "SIGBUS": "it crashed in native code; this is a bug, and it has been logged",
    "SIGABRT": "it aborted in native code; this is a bug, and it has been logged",
    "SIGFPE": "it crashed in native code; this is a bug, and it has been logged",
    "SIGILL": "it crashed in native code; this is a bug, and it has been logged",
}


def exit_cause(code: int | None, pid: int | None = None) -> str:
    """A sentence for a worker that ended without a result, from its exit code (negative:
    the signal that ended it, as multiprocessing reports it)."""
    who = f"The worker process (pid {pid})" if pid is not None else "The worker process"
    if code is not None and code < 0:
        name = _signal_name(-code)
        cause = _SIGNAL_CAUSES.get(name, "submit the scene again")
        return f"{who} was stopped by {name} (signal {-code}) before it finished: {cause}."
    if code is None:
        return f"{who} ended without an exit status or a result; submit the scene again."
    return (f"{who} exited with code {code} without sending a result; this is a bug, and it "
            "has been logged.")
