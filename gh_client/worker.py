"""The job state machine behind the Grasshopper components: one job at a time, off the UI
thread. No Rhino here; it runs the same under IronPython 2.7 and CPython 3.

A component calls :meth:`JobWorker.request` on every solution with its current inputs. The
worker compares them with the job it already has:

- same scene and server: nothing happens (the job runs on, or its result stays);
- anything changed: the job in flight is superseded. Its thread sends
  ``DELETE /v1/jobs/{id}`` and ends; its result, should it still arrive, is dropped. A new
  thread submits the new scene (``POST /v1/jobs``) and polls ``GET /v1/jobs/{id}`` every
  ``poll_interval`` seconds (0.3) until the job is ``done``, then fetches the result.

Calls back, from the worker's thread (the component schedules them on the UI thread):

- ``on_progress(snapshot)`` whenever the state or the progress message changes
  ("queued", "running: iteration 7, residual 3.2e-05, 1.2 s");
- ``on_done(snapshot)`` exactly once per job that ends, with its ``result`` or ``error``
  (superseded and cancelled jobs never call it).

:meth:`JobWorker.snapshot` is what the component reads: ``state`` (``idle``, ``submitting``,
``queued``, ``running``, ``done``, ``failed``), ``message``, ``result`` (of the current
inputs, or None), ``last_result`` (the latest result of any inputs, to show while a new one
is computed), ``error`` (text), ``job_id``, ``progress``.

A busy server (503) is retried up to ``busy_retries`` times, waiting its Retry-After (or
2 s) each time. :meth:`JobWorker.cancel` stops the job in flight (Run switched off).

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

import json
import threading
import time

from .client import Client, ClientError, job_messages

__all__ = ["JobWorker", "format_progress", "forget_worker", "get_worker", "scene_key"]

_STRING_TYPES = (type(u""), type(""))


def scene_key(scene, server, api_key=None):
    """A text key of what a job depends on: the scene and where it is sent."""
    return json.dumps([str(server), api_key or "", scene], sort_keys=True,
                      separators=(",", ":"))


def _num(x, fmt):
    try:
        return fmt % x
    except (TypeError, ValueError):
        return str(x)


def format_progress(status, elapsed=None):
    """One line for ``ghenv.Component.Message`` from a job status dict.

    Reads ``queue_position`` (jobs ahead, 0 = next), and from ``progress``: a text
    ``stage``/``phase``/``message``, ``iteration``, ``residual``, ``fraction`` or ``percent``;
    ``elapsed`` is the client's own clock since the submit.
    """
    state = status.get("state", "?") if isinstance(status, dict) else str(status)
    prog = status.get("progress") if isinstance(status, dict) else None
    parts = []
    ahead = status.get("queue_position") if isinstance(status, dict) else None
    if ahead is None and isinstance(prog, dict):
        ahead = prog.get("queue_position")
    if isinstance(ahead, int) and not isinstance(ahead, bool):
        parts.append("next in line" if ahead == 0 else "%d jobs ahead" % ahead)
    if isinstance(prog, _STRING_TYPES):
        if prog:
            parts.append(prog)
    elif isinstance(prog, dict):
        for key in ("stage", "phase", "step", "message"):
            if isinstance(prog.get(key), _STRING_TYPES) and prog[key]:
                parts.append(prog[key])
                break
        if prog.get("iteration") is not None and (state != "queued" or prog["iteration"]):
            parts.append("iteration %s" % prog["iteration"])
        if prog.get("residual") is not None:
            parts.append("residual " + _num(prog["residual"], "%.1e"))
        if prog.get("fraction") is not None:
            parts.append(_num(100.0 * prog["fraction"], "%.0f") + " %")
        elif prog.get("percent") is not None:
            parts.append(_num(prog["percent"], "%.0f") + " %")
    if elapsed is not None:
        parts.append("%.1f s" % elapsed)
    return state + (": " + ", ".join(parts) if parts else "")


def _default_client_factory(server, api_key):
    return Client(server, api_key=api_key)


class JobWorker(object):
    """One component's jobs. See the module docstring.

    ``client_factory(server, api_key)`` makes the client (default:
    :class:`gh_client.client.Client`); tests pass a fake.
    """

    def __init__(self, client_factory=None, poll_interval=0.3, on_progress=None, on_done=None,
                 busy_retries=3, busy_wait=2.0):
        self._client_factory = client_factory or _default_client_factory
        self.poll_interval = float(poll_interval)
        self.on_progress = on_progress
        self.on_done = on_done
        self.busy_retries = int(busy_retries)
        self.busy_wait = float(busy_wait)
        self._lock = threading.Lock()
        self._gen = 0
        self._key = None
        self._stop = None
        self._thread = None
        self._state = "idle"
        self._message = "idle"
        self._result = None
        self._last_result = None
        self._error = None
        self._job_id = None
        self._progress = None
        self.callback_errors = []

    # -- the component's side --------------------------------------------------------------

    def request(self, scene, server, api_key=None):
        """Make sure a job for these inputs exists; True if a new one was started."""
        key = scene_key(scene, server, api_key)
        with self._lock:
            if key == self._key:
                return False
            old = self._stop
            self._gen += 1
            gen = self._gen
            self._key = key
            self._stop = stop = threading.Event()
            self._state, self._message = "submitting", "sending"
            self._result = self._error = self._job_id = self._progress = None
            if old is not None:  # in the lock: superseded and stopped at the same moment
                old.set()
        try:
            client = self._client_factory(server, api_key)
        except ClientError as e:
            self._finish(gen, error=str(e))
            return True
        t = threading.Thread(target=self._run, args=(gen, client, scene, stop),
                             name="morphsim-job-%d" % gen)
        t.daemon = True
        self._thread = t
        t.start()
        return True

    def cancel(self, message="stopped"):
        """Stop the job in flight, if any (its thread sends the DELETE); forget the inputs."""
        with self._lock:
            old = self._stop
            self._gen += 1
            self._key = None
            self._stop = None
            self._state, self._message = "idle", message
            self._result = self._error = self._job_id = self._progress = None
            if old is not None:
                old.set()

    def snapshot(self):
        with self._lock:
            return {
                "state": self._state,
                "message": self._message,
                "result": self._result,
                "last_result": self._last_result,
                "error": self._error,
                "job_id": self._job_id,
                "progress": self._progress,
            }

    def join(self, timeout=None):
        """Wait for the current thread to end (for tests and scripts)."""
        t = self._thread
        if t is not None:
            t.join(timeout)

    @property
    def busy(self):
        with self._lock:
            return self._state in ("submitting", "queued", "running")

    # -- the worker thread's side ----------------------------------------------------------

    def _call(self, fn, snap):
        if fn is None:
            return
        try:
            fn(snap)
        except Exception as e:  # a callback must never kill the worker
            self.callback_errors.append(e)

    def _update(self, gen, state, message, progress=None, job_id=None):
        with self._lock:
            if gen != self._gen:
                return False
            changed = (state, message) != (self._state, self._message)
            self._state, self._message = state, message
            if progress is not None:
                self._progress = progress
            if job_id is not None:
                self._job_id = job_id
        if changed:
            self._call(self.on_progress, self.snapshot())
        return True

    def _finish(self, gen, result=None, error=None):
        with self._lock:
            if gen != self._gen or self._state in ("done", "failed"):
                return False
            if error is None:
                self._state = "done"
                self._result = self._last_result = result
                t = (result.get("timing") or {}).get("total_s") if isinstance(result, dict) \
                    else None
                status = result.get("status", "done") if isinstance(result, dict) else "done"
                self._message = status + (" in %.1f s" % t if t is not None else "")
            else:
                self._state = "failed"
                self._error = error
                self._message = "error"
        self._call(self.on_done, self.snapshot())
        return True

    @staticmethod
    def _safe_cancel(client, job_id):
        if job_id is None:
            return
        try:
            client.cancel(job_id)
        except Exception:  # the job may already be over; nothing to do
            pass

    def _submit(self, gen, client, scene, stop):
        attempts = 0
        while True:
            if stop.is_set():  # superseded before it was sent: send nothing
                return None
            try:
                return client.submit(scene)
            except ClientError as e:
                if e.status != 503 or attempts >= self.busy_retries:
                    raise
                attempts += 1
                wait = e.retry_after if e.retry_after is not None else self.busy_wait
                wait = min(max(wait, 0.0), 60.0)
                self._update(gen, "submitting", "server busy; retry %d/%d in %.0f s"
                             % (attempts, self.busy_retries, wait))
                if stop.wait(wait):
                    return None

    def _run(self, gen, client, scene, stop):
        job_id = None
        t0 = time.time()
        try:
            job_id = self._submit(gen, client, scene, stop)
            if job_id is None:
                return
            if stop.is_set() or not self._update(gen, "queued", "queued", job_id=job_id):
                self._safe_cancel(client, job_id)
                return
            while True:
                st = client.status(job_id)
                if stop.is_set():
                    self._safe_cancel(client, job_id)
                    return
                state = st.get("state") if isinstance(st, dict) else None
                if state == "done":
                    result = client.result(job_id)
                    self._finish(gen, result=result)
                    return
                if state in ("failed", "cancelled", "interrupted"):
                    self._finish(gen, error=self._job_error(client, job_id, st, state))
                    return
                self._update(gen, state or "running",
                             format_progress(st, time.time() - t0), progress=st.get("progress"))
                if stop.wait(self.poll_interval):
                    self._safe_cancel(client, job_id)
                    return
        except ClientError as e:
            if stop.is_set():
                self._safe_cancel(client, job_id)
                return
            self._finish(gen, error=str(e))
        except Exception as e:  # never let the thread die silently
            self._finish(gen, error="unexpected error in the worker: %r" % (e,))

    @staticmethod
    def _job_error(client, job_id, status, state):
        lines = job_messages(status)
        if not lines and state == "failed":
            try:  # the result route may carry the server's detail
                client.result(job_id)
            except ClientError as e:
                lines = e.messages or [str(e)]
        if state == "interrupted":
            head = "The job was interrupted (the server restarted); change an input or " \
                   "toggle Run to send it again"
        elif state == "cancelled":
            head = "The job was cancelled on the server"
        else:
            head = "The job failed on the server"
        if not lines:
            return head
        if len(lines) == 1:
            return head + ": " + lines[0]
        return head + ":\n" + "\n".join("- " + m for m in lines)


# -- one worker per component, kept across solutions -----------------------------------------

_WORKERS = {}  # type: dict
_WORKERS_LOCK = threading.Lock()


def get_worker(key, factory):
    """The worker stored under ``key`` (a component's InstanceGuid), made by ``factory()``
    the first time. Module state survives between solutions of a component."""
    with _WORKERS_LOCK:
        w = _WORKERS.get(key)
        if w is None:
            w = _WORKERS[key] = factory()
        return w


def forget_worker(key):
    """Cancel and drop the worker stored under ``key``."""
    with _WORKERS_LOCK:
        w = _WORKERS.pop(key, None)
    if w is not None:
        w.cancel("removed")
