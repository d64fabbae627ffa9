"""``sweep(spec, out=...)``: solve every design of a spec into a folder, resumably."""

from __future__ import annotations

import collections
import importlib
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .designs import Design, count, designs, scene_of
from .engines import DaskEngine, LocalPool, SerialEngine, default_workers, solve_design
from .spec import SweepSpec, load_spec
from .store import RESULT_COLUMNS, Store, _pq

__all__ = ["SweepResult", "sweep"]

POLL_S = 0.1  # how often cancel() is asked while designs run


@dataclass
class SweepResult:
    """What :func:`sweep` did. ``state`` is ``"complete"`` (every design has its row) or
    ``"cancelled"``; ``counts`` are the statuses of all rows in the table (this run's and
    earlier runs'), ``computed`` the designs solved by this run, ``skipped`` those found done."""

    out: Path
    state: str
    total: int
    done: int
    computed: int
    skipped: int
    counts: dict[str, int] = field(default_factory=dict)
    elapsed_s: float = 0.0
    engine: str = ""

    @property
    def table_path(self) -> Path:
        return self.out / "results.parquet"

    @property
    def complete(self) -> bool:
        return self.state == "complete"

    def table(self):
        """The results table (a ``pyarrow.Table``, one row per design, sorted by index)."""
        return _pq().read_table(self.table_path)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "state": self.state, "total": self.total,
                "done": self.done, "computed": self.computed, "skipped": self.skipped,
                "counts": dict(self.counts), "elapsed_s": self.elapsed_s,
                "engine": self.engine}


def _read_spec(spec: Any) -> SweepSpec:
    if isinstance(spec, (str, os.PathLike)):
        with open(spec, encoding="utf-8") as f:
            spec = json.load(f)
    return load_spec(spec)


class _Bar:
    """tqdm on stderr as a ``progress(done, total)`` callable."""

    def __init__(self) -> None:
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            tqdm = importlib.import_module("tqdm").tqdm  # ships no type information
            self._bar = tqdm(total=total, initial=done, unit="design", file=sys.stderr,
                             dynamic_ncols=True, smoothing=0.1)
        else:
            self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def sweep(spec: Any, *, out: str | os.PathLike, client: Any = None,
          workers: int | None = None, progress: bool | Callable[[int, int], Any] = True,
          cancel: Callable[[], bool] | None = None, batch: int = 256,
          simulate: Callable | None = None) -> SweepResult:
    """Solve every design of a sweep spec into the folder ``out``.

    Parameters
    ----------
    spec : dict, SweepSpec, or path of a JSON file
        docs/sweep.md: ``{"version": 1, "scene": ..., "vary": [...], "mode": ...,
        "outputs": [...]}``.
    out : path
        The output folder: new or empty, or holding this same spec (then only the designs
        without a row are solved: a resume). ``results.parquet``, ``spec.json``,
        ``meshes/<id>.npz``.
    client : dask.distributed.Client or str, optional
        Run on this Dask cluster (a str is a scheduler address; that client is closed at the
        end). Default: a local process pool.
    workers : int, optional
        Local pool size (default: the cores this process may use); 0 solves in this process.
        Not with ``client``.
    progress : bool or callable
        True: a tqdm bar on stderr; a callable: ``progress(done, total)`` once at the start
        and after every design (``done`` counts earlier runs' rows too).
    cancel : callable, optional
        Polled about every 0.1 s; returning True stops the sweep: the designs in flight are
        dropped, the finished ones are kept, the result's ``state`` is ``"cancelled"``.
    batch : int
        Rows per Parquet part file (rows are journaled one by one in between).
    simulate : callable, optional
        Replaces :func:`solver.simulate` (a module-level function, for tests).

    Returns
    -------
    SweepResult

    Raises
    ------
    SceneError
        A bad spec (path from the spec's top level, e.g. ``("vary", 0, "path")``).
    SweepError
        ``out`` holds another sweep, or another run is writing into it.
    """
    t0 = time.perf_counter()
    sp = _read_spec(spec)
    if client is not None and workers is not None:
        raise ValueError("give client (Dask) or workers (local pool), not both")
    if workers is not None and workers < 0:
        raise ValueError("workers must be >= 0")
    total = count(sp)
    store = Store(out, sp, total, batch=batch)
    store.open()
    bar = _Bar() if progress is True else None
    report: Callable[[int, int], Any] | None = bar if bar is not None else (
        progress if callable(progress) else None)
    own_client = None
    try:
        all_designs = designs(sp)
        found = store.existing()
        store.check_ids(found, all_designs)
        todo = collections.deque(d for d in all_designs if d.index not in found)
        skipped = total - len(todo)
        if client is not None:
            if isinstance(client, str):
                from distributed import Client

                client = own_client = Client(client)
            engine: Any = DaskEngine(client)
            name = "dask " + str(getattr(getattr(client, "scheduler", None), "address", ""))
        elif workers == 0:
            engine, name = SerialEngine(), "this process"
        else:
            engine = LocalPool(min(workers or default_workers(), max(1, len(todo))))
            name = f"local pool of {engine.workers}"
        computed, state = _run(sp, store, engine, todo, skipped, total, report, cancel,
                               simulate)
        done = store.merge(complete=state == "complete")
    finally:
        store.close()
        if bar is not None:
            bar.close()
        if own_client is not None:
            own_client.close()
    return SweepResult(out=Path(out), state=state, total=total, done=done, computed=computed,
                       skipped=skipped, counts=_counts(store), elapsed_s=time.perf_counter() - t0,
                       engine=name)


def _counts(store: Store) -> dict[str, int]:
    status = _pq().read_table(store.results_path, columns=["status"]).column("status").to_pylist()
    return dict(sorted(collections.Counter(status).items()))


def _run(sp: SweepSpec, store: Store, engine: Any, todo: collections.deque, skipped: int,
         total: int, report: Callable | None, cancel: Callable | None,
         simulate: Callable | None) -> tuple[int, str]:
    """The scheduling loop; returns (designs computed, state). On any exception (an
    interrupt, a progress callback raising) the finished rows are merged, then it re-raises."""
    inflight: dict[int, Design] = {}
    suspects: collections.deque[Design] = collections.deque()
    alone: int | None = None  # a suspect of a worker crash, running by itself
    computed = 0
    solved = 0  # designs a worker returned
    lone_crashes = 0
    done = skipped
    state = "complete"

    def record(design: Design, result: dict, mesh: Any = None) -> None:
        nonlocal computed, done
        if mesh is not None:
            store.save_mesh(design, mesh)
        store.add(store.row(design, result))
        computed += 1
        done += 1
        if report is not None:
            report(done, total)

    def submit(d: Design) -> None:
        inflight[d.index] = d
        engine.submit(d.index, solve_design, scene_of(sp, d), sp.want_mesh, simulate)

    try:
        with engine:
            if report is not None:
                report(done, total)
            while todo or suspects or inflight:
                if cancel is not None and cancel():
                    state = "cancelled"
                    engine.stop()
                    break
                if suspects and not inflight:
                    alone = suspects[0].index
                    submit(suspects.popleft())
                elif not suspects and alone is None:
                    while todo and len(inflight) < engine.capacity:
                        submit(todo.popleft())
                for key, outcome, value in engine.poll(POLL_S):
                    d = inflight.pop(key)
                    was_alone = key == alone
                    if was_alone:
                        alone = None
                    if outcome == "ok":
                        solved += 1
                        record(d, value["result"], value["mesh"])
                    elif outcome == "crash" and not was_alone:
                        suspects.append(d)  # retried by itself to tell who crashed the pool
                    else:
                        if outcome == "crash":
                            lone_crashes += 1
                            if lone_crashes >= 2 and solved == 0:
                                raise RuntimeError(_NO_WORKER)
                        record(d, _failure(outcome, value))
    except BaseException:
        store.merge(complete=False)
        raise
    return computed, state



_NO_WORKER = (
    "The sweep's worker processes die before they finish any design. With the local pool "
    "(multiprocessing 'spawn') each worker imports the main module again: run sweeps from a "
    "script file whose top-level code is under `if __name__ == \"__main__\":` (not from "
    "stdin), or use workers=0 (this process) to see the error.")


def _failure(outcome: str, exc: Any) -> dict:
    row: dict[str, Any] = {name: None for name, _ in RESULT_COLUMNS}
    if outcome == "crash":
        row.update(status="error", error="WorkerCrash",
                   message="The worker process died while solving this design (alone: it "
                           "was retried by itself), e.g. out of memory or a crash in native "
                           "code.")
    else:
        row.update(status="error", error=type(exc).__name__,
                   message=f"{type(exc).__name__}: {exc}")
    return row
