"""Settings of the service: defaults, overridden by the environment, overridden by the CLI.

Every setting has an environment variable ``MORPH_<NAME>`` (see :data:`ENV`); the table in
``docs/service.md`` lists them with their defaults.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

from solver.scene.limits import DEFAULT_LIMITS, Limits


def cpu_count() -> int:
    """Cores this process may run on (the affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def total_memory_mb() -> int | None:
    """Memory this process may use, MB: the cgroup's limit (a container) where one is set,
    else the machine's physical memory; None if neither can be read."""
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            raw = Path(path).read_text().strip()
        except OSError:
            continue
        if raw.isdigit() and int(raw) < 1 << 60:  # "max" or a huge number: no limit
            cgroup = int(raw) // (1 << 20)
            break
    else:
        cgroup = None
    try:
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // (1 << 20)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        phys = None
    known = [m for m in (cgroup, phys) if m]
    return min(known) if known else None


#: a worker's memory cap is at least this (MB), whatever the machine
MIN_WORKER_MEMORY_MB = 1024


def default_worker_memory_mb(workers: int) -> int:
    """Each worker's share of the memory: 80 % of it split over the workers (at least
    :data:`MIN_WORKER_MEMORY_MB`); 0 (no cap) where the memory cannot be read."""
    total = total_memory_mb()
    if total is None:
        return 0
    return max(MIN_WORKER_MEMORY_MB, int(0.8 * total / max(1, workers)))


@dataclass(frozen=True)
class Settings:
    host: str = "127.0.0.1"
    port: int = 8000
    #: size of the solve process pool (jobs and synchronous solves running at once)
    workers: int = field(default_factory=cpu_count)
    data_dir: Path = Path("./data")
    #: finished jobs (records, results, cached exports) are deleted after this many seconds
    result_ttl_s: float = 7 * 24 * 3600.0
    #: largest request body, bytes (413 above it)
    max_body_bytes: int = 16 * 1024 * 1024
    #: estimated vertex count above which POST /v1/simulate answers 413 (use /v1/jobs)
    sync_max_vertices: int = 5_000
    #: estimated vertex count above which any scene is refused with 413
    max_vertices: int = 200_000
    #: size limits counted on the raw scene before any check (413 above them; see
    #: solver.scene.limits): [x, y] points, holes, plies, pixels, cutter curves
    max_points: int = DEFAULT_LIMITS.points
    max_holes: int = DEFAULT_LIMITS.holes
    max_plies: int = DEFAULT_LIMITS.plies
    max_pixels: int = DEFAULT_LIMITS.pixels
    max_cutters: int = DEFAULT_LIMITS.cutters
    #: address space a solve worker may use, MB (RLIMIT_AS): None = 80 % of the memory
    #: split over the workers, 0 = no cap. A solve over it fails with "out of memory".
    worker_max_memory_mb: int | None = None
    #: wall time a job may run before it is stopped and marked failed
    job_timeout_s: float = 1800.0
    #: wall time a synchronous solve may run before it is stopped (413, use /v1/jobs)
    sync_timeout_s: float = 60.0
    #: jobs (and synchronous solves) waiting for a worker; above it: 503 with Retry-After
    max_queued: int = 64
    #: after a cancel, how long the cooperative cancel may take before the worker is killed
    cancel_grace_s: float = 0.3
    api_key: str | None = None
    cors_origins: tuple[str, ...] = ()
    log_level: str = "info"
    #: multiprocessing start method for solve workers ("forkserver", "spawn", "fork")
    start_method: str = "forkserver"
    #: recent equilibria kept to warm-start solves on the same mesh (0: off)
    warm_starts: int = 32

    @classmethod
    def from_env(cls, environ=None, **overrides) -> Settings:
        """Defaults <- ``MORPH_*`` environment variables <- ``overrides`` (None = not given)."""
        env = os.environ if environ is None else environ
        values = {}
        for f in dataclasses.fields(cls):
            raw = env.get(ENV[f.name])
            if raw is None or raw.strip() == "":
                continue
            try:
                values[f.name] = _convert(f.name, raw.strip())
            except ValueError as exc:
                raise ValueError(f"{ENV[f.name]}={raw!r}: {exc}") from None
        values.update({k: v for k, v in overrides.items() if v is not None})
        if "data_dir" in values:
            values["data_dir"] = Path(values["data_dir"])
        if isinstance(values.get("cors_origins"), (list, str)):
            raw = values["cors_origins"]
            values["cors_origins"] = tuple(raw.split(",") if isinstance(raw, str) else raw)
        s = cls(**values)
        s.check()
        return s

    @property
    def limits(self) -> Limits:
        """The scene size limits (:class:`solver.scene.limits.Limits`)."""
        return Limits(points=self.max_points, holes=self.max_holes, plies=self.max_plies,
                      pixels=self.max_pixels, cutters=self.max_cutters)

    @property
    def worker_memory_mb(self) -> int:
        """Each worker's memory cap in MB (0: none), the default resolved."""
        if self.worker_max_memory_mb is None:
            return default_worker_memory_mb(self.workers)
        return int(self.worker_max_memory_mb)

    def check(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port {self.port} is not in 0..65535")
        if self.workers < 1:
            raise ValueError("workers must be at least 1")
        for name in ("max_body_bytes", "sync_max_vertices", "max_vertices", "max_points",
                     "max_holes", "max_plies", "max_pixels", "max_cutters"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1")
        if self.worker_max_memory_mb is not None and self.worker_max_memory_mb < 0:
            raise ValueError("worker_max_memory_mb must be 0 (no cap) or a number of MB")
        if self.max_queued < 0:
            raise ValueError("max_queued must be at least 0")
        if self.warm_starts < 0:
            raise ValueError("warm_starts must be at least 0 (0 turns warm starts off)")
        for name in ("result_ttl_s", "job_timeout_s", "sync_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")


ENV = {f.name: "MORPH_" + f.name.upper() for f in dataclasses.fields(Settings)}

_INT = {"port", "workers", "max_body_bytes", "sync_max_vertices", "max_vertices", "max_queued",
        "max_points", "max_holes", "max_plies", "max_pixels", "max_cutters",
        "worker_max_memory_mb", "warm_starts"}
_FLOAT = {"result_ttl_s", "job_timeout_s", "sync_timeout_s", "cancel_grace_s"}


def _convert(name: str, raw: str):
    if name in _INT:
        return int(raw)
    if name in _FLOAT:
        return float(raw)
    if name == "data_dir":
        return Path(raw)
    if name == "cors_origins":
        return tuple(o.strip() for o in raw.split(",") if o.strip())
    return raw
