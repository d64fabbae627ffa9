"""Fixtures for the HTTP service tests: scenes, a live server (a real ``python -m server``
process on a free loopback port) and an in-process app (FastAPI's TestClient)."""

from __future__ import annotations

import contextlib
import copy
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]

TINY = {
    "surface": {"kind": "ribbon", "length": 4, "width": 2},
    "plies": [
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}},
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 90},
         "shrinkage": 0.01},
    ],
    "mesh": {"size": 0.5},
}


def tiny() -> dict:
    return copy.deepcopy(TINY)


def _plate(size: float) -> dict:
    """TINY's stack on a 10 x 10 plate at mesh size ``size``."""
    s = tiny()
    s["surface"] = {"kind": "plate", "length": 10, "width": 10}
    s["mesh"] = {"size": size}
    return s


def long_scene(size: float = 0.15) -> dict:
    """A 10 x 10 plate of two plies at -45/+45, both shrinking, at tolerance 1e-12. At
    size 0.15 (about 5,700 vertices, over the synchronous limit) meshing and the first
    Newton iteration alone take seconds, and the solve about nine iterations (10 s
    headless on the 2-core machine): long because it is big and frustrated. (TINY's
    compatible 0/90 stack converged in 2 iterations, 4.5 s, once the solver got faster:
    too short for the tests that hold a job running.) Tests cancel it long before it ends."""
    s = _plate(size)
    for ply, angle in zip(s["plies"], (-45, 45), strict=True):
        ply["fibers"]["angle"], ply["shrinkage"] = angle, 0.01
    s["solver"] = {"tolerance": 1e-12, "max_iterations": 200}
    return s


def medium_scene(size: float = 0.3) -> dict:
    """TINY's 0/90 plate, coarser, at the default tolerance: about 1,500 vertices (size
    0.3), a few Newton iterations of a few tenths of a second each, so several progress
    messages arrive in about 2-3 s; size 0.2 (about 3,200 vertices) doubles that."""
    s = _plate(size)
    s["solver"] = {"tolerance": 1e-8}
    return s


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """``python -m server --port P --workers N`` with its own data directory."""

    def __init__(self, data_dir: Path, workers: int = 2, env: dict | None = None,
                 log_path: Path | None = None):
        self.data_dir = Path(data_dir)
        self.workers = workers
        self.extra_env = dict(env or {})
        self.log_path = log_path or (self.data_dir.parent / f"server-{os.getpid()}-{time.time_ns()}.log")
        self.port = None
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> LiveServer:
        self.port = free_port()
        env = dict(os.environ)
        env.update({"MORPH_DATA_DIR": str(self.data_dir), "PYTHONUNBUFFERED": "1"})
        env.update(self.extra_env)
        self._log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "server", "--port", str(self.port),
             "--workers", str(self.workers)],
            cwd=ROOT, env=env, stdout=self._log, stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}:\n{self.log()}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop(signal.SIGKILL)
        raise RuntimeError(f"server did not start in {timeout} s:\n{self.log()}")

    def stop(self, sig=signal.SIGTERM, timeout: float = 15.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        code = self.proc.returncode
        self._log.close()
        return code

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-20000:]
        except OSError:
            return ""

    def client(self, **kw) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=kw.pop("timeout", 60.0), **kw)


@pytest.fixture(scope="session")
def live(tmp_path_factory):
    """One live server for the session: 2 workers, a temporary data directory."""
    base = tmp_path_factory.mktemp("live")
    server = LiveServer(base / "data", workers=2, log_path=base / "server.log").start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def live_client(live):
    with live.client() as c:
        yield c


@pytest.fixture(scope="session")
def app_client(tmp_path_factory):
    """The app in-process (TestClient), 2 workers, its own data directory."""
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    settings = Settings.from_env(environ={}, data_dir=tmp_path_factory.mktemp("inproc") / "data",
                                 workers=2, sync_timeout_s=30.0)
    app = create_app(settings)
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


# -- process helpers (Linux /proc) ---------------------------------------------------------

HAVE_PROC = Path("/proc/self/stat").exists()


def _stat(pid: int):
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    # state, ppid, ..., utime (index 11), stime (12) after the comm field
    return {"state": fields[0], "ppid": int(fields[1]),
            "cpu": (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")}


def descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            st = _stat(int(p.name))
            if st is not None and st["state"] != "Z":
                children.setdefault(st["ppid"], []).append(int(p.name))
    out, stack = [], [pid]
    while stack:
        for c in children.get(stack.pop(), []):
            out.append(c)
            stack.append(c)
    return out


def cpu_of(pids) -> float:
    total = 0.0
    for p in pids:
        st = _stat(p)
        if st is not None:
            total += st["cpu"]
    return total


def descendants_cpu_rate(pid: int, window: float = 0.5) -> float:
    """CPU seconds per second used by all descendants of ``pid`` over ``window``."""
    pids = descendants(pid)
    a = cpu_of(pids)
    time.sleep(window)
    pids2 = set(pids) | set(descendants(pid))
    return (cpu_of(pids2) - a) / window


@contextlib.contextmanager
def timer():
    t = {"start": time.perf_counter()}
    yield t
    t["elapsed"] = time.perf_counter() - t["start"]
