"""One data directory, one server: an exclusive lock on ``<data dir>/server.lock``.

A second server on the same directory would mark the first one's queued and running jobs
``interrupted`` at its start (and sweep its files), so the directory is locked
(``fcntl.flock``, exclusive, non-blocking) for the server's whole life and a second server
refuses to start with :class:`DataDirInUse`, naming the directory and the pid that holds
it. The lock file holds that pid; the kernel releases the lock when the process ends,
however it ends (a crash leaves a stale pid in the file, never a stale lock).

Within one process the lock is re-entrant (counted): ``python -m server`` takes it before
anything else and the solve service takes it again at start, and tests run several apps
one after the other on one directory.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no lock
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = "server.lock"

_HELD: dict[str, list[int]] = {}  # resolved directory -> [fd, count]
_GUARD = threading.Lock()


class DataDirInUse(RuntimeError):
    """Another process holds the data directory's lock."""

    def __init__(self, data_dir: Path, pid: int | None):
        who = f"pid {pid}" if pid is not None else "another process"
        super().__init__(
            f"The data directory {data_dir} is in use by another morphsim server ({who} holds "
            f"{data_dir / LOCK_NAME}). Stop that server, or give this one its own directory "
            "(--data-dir or MORPH_DATA_DIR).")
        self.data_dir = data_dir
        self.pid = pid


def _read_pid(fd: int) -> int | None:
    try:
        return int(os.pread(fd, 32, 0).decode().strip())
    except (OSError, ValueError):
        return None


def acquire(data_dir: Path | str) -> str:
    """Lock ``data_dir`` (created if missing) for this process; returns the key for
    :func:`release`. Raises :class:`DataDirInUse` if another process holds it."""
    root = Path(data_dir).resolve()
    root.mkdir(parents=True, exist_ok=True)
    key = str(root)
    with _GUARD:
        held = _HELD.get(key)
        if held is not None:
            held[1] += 1
            return key
        fd = os.open(root / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:  # BlockingIOError: held elsewhere
                pid = _read_pid(fd)
                os.close(fd)
                raise DataDirInUse(root, pid) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _HELD[key] = [fd, 1]
    return key


def release(key: str) -> None:
    """Undo one :func:`acquire`; the lock goes with the last one."""
    with _GUARD:
        held = _HELD.get(key)
        if held is None:
            return
        held[1] -= 1
        if held[1] <= 0:
            del _HELD[key]
            os.close(held[0])  # closing the file releases the flock
