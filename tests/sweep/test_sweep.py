"""Sweeps end to end: local pool = Dask, the Parquet table, meshes, resume after an interrupt
or a kill, failed designs as rows, reproducible random data sets.

Tiny panels (preview mesh, 0.1-0.3 s a solve); the whole module takes about half a minute on
2 cores, a fifth of it the Dask cluster's start.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

import solver
from solver.sweep import designs, load_spec, scene_of
from solver.sweep.store import RESULT_COLUMNS

from .helpers import (
    ANGLES,
    COUNT_ENV,
    THICKNESSES,
    counting_simulate,
    crashing_simulate,
    grid_spec,
    raising_simulate,
    random_spec,
    solves,
)

COLUMNS = ["index", "id", "/plies/1/fibers/angle", "/plies/0/thickness",
           *[name for name, _ in RESULT_COLUMNS]]


def _same(a, b, *, exact=True):
    """Two tables equal but for the wall times; not ``exact``: equal to round-off (solves
    in this process may use more BLAS threads than a pool's: the last digits differ, and a
    residual near the tolerance may take one Newton iteration more)."""
    a, b = a.drop_columns(["time_s"]), b.drop_columns(["time_s"])
    if exact:
        assert a.equals(b), (a.to_pylist(), b.to_pylist())
        return
    assert a.schema.equals(b.schema, check_metadata=False)
    for name in a.column_names:
        x, y = a.column(name).to_pylist(), b.column(name).to_pylist()
        if name in ("k1", "k2", "dir1_angle", "energy"):
            ok = [abs(u - v) <= 1e-7 * max(1.0, abs(u), abs(v)) for u, v in zip(x, y, strict=True)]
        elif name == "residual":
            ok = [u < 1e-8 and v < 1e-8 for u, v in zip(x, y, strict=True)]
        elif name == "iterations":
            ok = [abs(u - v) <= 1 for u, v in zip(x, y, strict=True)]
        elif name == "message":  # quotes the residual and the iterations
            continue
        else:
            ok = [u == v for u, v in zip(x, y, strict=True)]
        assert all(ok), (name, x, y)


@pytest.fixture(scope="module")
def local_grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid") / "local"
    calls = []
    res = solver.sweep(grid_spec(), out=out, workers=2,
                       progress=lambda done, total: calls.append((done, total)))
    return res, calls


def test_grid_table_columns_and_meshes(local_grid):
    res, calls = local_grid
    assert res.state == "complete" and (res.total, res.done, res.computed) == (9, 9, 9)
    assert calls[0] == (0, 9) and calls[-1] == (9, 9) and len(calls) == 10
    table = pq.read_table(res.out / "results.parquet")
    assert table.column_names == COLUMNS
    rows = table.to_pylist()
    assert [r["index"] for r in rows] == list(range(9))
    assert [(r["/plies/1/fibers/angle"], r["/plies/0/thickness"]) for r in rows] == [
        (a, t) for a in ANGLES for t in THICKNESSES]
    assert all(r["status"] == "converged" and r["error"] is None for r in rows), rows
    assert all(r["k1"] > 0 and r["iterations"] >= 1 and r["time_s"] > 0 for r in rows)
    meta = json.loads(table.schema.metadata[b"morphsim.sweep"])
    assert meta["complete"] and meta["designs"] == 9
    assert json.loads((res.out / "spec.json").read_text())["vary"][0]["values"] == ANGLES
    assert not (res.out / "parts").exists()
    with np.load(res.out / "meshes" / f"{rows[4]['id']}.npz") as m:
        assert set(m.files) == {"vertices", "faces", "rest", "k1", "k2", "dir1", "dir2"}
        n = m["vertices"].shape[0]
        assert m["vertices"].shape == (n, 3) and m["rest"].shape == (n, 2)
        assert m["k1"].shape == (n,) and m["dir1"].shape == (n, 3) and m["faces"].shape[1] == 3
        assert n == rows[4]["vertices"]
    assert len(list((res.out / "meshes").glob("*.npz"))) == 9
    # the solve itself: the same as simulate() of the design's scene
    spec = load_spec(grid_spec())
    one = solver.simulate(scene_of(spec, designs(spec)[4]))
    assert rows[4]["k1"] == pytest.approx(one.summary.k1, rel=1e-8)


def test_dask_local_cluster_gives_the_same_table(local_grid, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = solver.sweep(grid_spec(), out=tmp_path / "dask", client=client, progress=False)
    assert res.state == "complete" and res.done == 9 and res.engine.startswith("dask")
    _same(local_grid[0].table(), res.table())
    for f in (local_grid[0].out / "meshes").glob("*.npz"):
        with np.load(f) as a, np.load(tmp_path / "dask" / "meshes" / f.name) as b:
            assert all(np.array_equal(a[k], b[k]) for k in a.files)


class _Stop(KeyboardInterrupt):
    pass


def test_interrupted_sweep_resumes_without_recomputing(local_grid, tmp_path, monkeypatch):
    """A progress callback raising KeyboardInterrupt after 4 designs (solved in this
    process); the rerun (local pool) solves exactly the 5 others."""
    count = tmp_path / "solves.txt"
    monkeypatch.setenv(COUNT_ENV, str(count))
    out = tmp_path / "resume"

    def stop_after_4(done, total):
        if done >= 4:
            raise _Stop

    with pytest.raises(_Stop):
        solver.sweep(grid_spec(), out=out, workers=0, progress=stop_after_4,
                     simulate=counting_simulate)
    first = pq.read_table(out / "results.parquet")
    assert first.num_rows == 4 and len(solves(count)) == 4
    assert not json.loads(first.schema.metadata[b"morphsim.sweep"])["complete"]
    have = {(r["/plies/1/fibers/angle"], r["/plies/0/thickness"]) for r in first.to_pylist()}
    count.unlink()
    res = solver.sweep(grid_spec(), out=out, workers=2, progress=False,
                       simulate=counting_simulate)
    again = solves(count)
    assert len(again) == 5 and not have & set(again)  # only the 5 missing designs
    assert (res.computed, res.skipped, res.state) == (5, 4, "complete")
    # this process's BLAS may use 2 threads: equal to round-off, not bit for bit
    _same(local_grid[0].table(), res.table(), exact=False)
    assert len(list((out / "meshes").glob("*.npz"))) == 9
    count.unlink()
    res = solver.sweep(grid_spec(), out=out, workers=2, progress=False,
                       simulate=counting_simulate)
    assert solves(count) == [] and res.computed == 0


def test_killed_sweep_keeps_every_finished_design(local_grid, tmp_path):
    """SIGKILL after 3 designs (in-process solves): their journal lines survive; the next
    run solves the other 6 and merges."""
    out = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import os, signal, solver
        from tests.sweep.helpers import grid_spec
        def kill_after_3(done, total):
            if done == 3:
                os.kill(os.getpid(), signal.SIGKILL)
        solver.sweep(grid_spec(), out={str(out)!r}, workers=0, progress=kill_after_3)
    """)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=120, env=env, cwd=os.getcwd())
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert not (out / "results.parquet").exists()
    journals = list((out / "parts").glob("*.jsonl"))
    assert len(journals) == 1 and len(journals[0].read_text().splitlines()) == 3
    with journals[0].open("a") as f:
        f.write('{"index": 7, "id": "cut sho')  # a line cut short by the kill
    res = solver.sweep(grid_spec(), out=out, workers=0, progress=False)
    assert (res.computed, res.skipped, res.done, res.state) == (6, 3, 9, "complete")
    assert not (out / "parts").exists()
    _same(local_grid[0].table(), res.table(), exact=False)


def test_failed_designs_are_rows(tmp_path):
    """A worker that dies (found by retrying the designs it had, one by one), a bad scene, a
    solver exception: each is that design's row; the sweep goes on."""
    spec = grid_spec(outputs=["summary"])
    spec["vary"][1]["values"] = [0.1]
    res = solver.sweep(spec, out=tmp_path / "a", workers=2, progress=False,
                       simulate=crashing_simulate)
    rows = {r["/plies/1/fibers/angle"]: r for r in res.table().to_pylist()}
    assert res.state == "complete" and res.counts == {"converged": 2, "error": 1}
    assert rows[45]["status"] == "error" and rows[45]["error"] == "WorkerCrash"
    assert rows[45]["k1"] is None and "died" in rows[45]["message"]
    assert rows[0]["status"] == rows[90]["status"] == "converged"

    spec["vary"][1]["values"] = [0.1, -0.1]  # a negative thickness: an invalid design
    res = solver.sweep(spec, out=tmp_path / "b", workers=0, progress=False,
                       simulate=raising_simulate)
    by = {(r["/plies/1/fibers/angle"], r["/plies/0/thickness"]): r
          for r in res.table().to_pylist()}
    assert res.counts == {"converged": 2, "error": 2, "invalid": 2}  # 45 deg raises first
    bad = by[(0, -0.1)]
    assert bad["status"] == "invalid" and bad["k1"] is None
    assert bad["error"] == "SceneError at plies[0].thickness"
    assert "plies[0].thickness must be greater than 0" in bad["message"]
    row = by[(45, 0.1)]
    assert row["status"] == "error" and row["error"] == "ZeroDivisionError"
    assert "a solver bug" in row["message"]


def test_cancel_stops_and_keeps_what_is_done(tmp_path):
    seen = []
    res = solver.sweep(grid_spec(outputs=["summary"]), out=tmp_path / "c", workers=0,
                       progress=lambda d, t: seen.append(d), cancel=lambda: len(seen) > 2)
    assert res.state == "cancelled" and res.done == 2 and res.table().num_rows == 2
    res = solver.sweep(grid_spec(outputs=["summary"]), out=tmp_path / "c", workers=0,
                       progress=False)
    assert res.state == "complete" and (res.computed, res.skipped) == (7, 2)


def test_random_pixel_data_set_is_reproducible_from_its_seed(tmp_path):
    a = solver.sweep(random_spec(n=20, seed=1), out=tmp_path / "a", workers=2, progress=False)
    b = solver.sweep(random_spec(n=20, seed=1), out=tmp_path / "b", workers=2, progress=False)
    assert a.done == b.done == 20 and a.counts == {"converged": 20}
    _same(a.table(), b.table())
    angles = a.table().column("/plies/1/fibers/angles").to_pylist()
    assert all(len(m) == 4 and all(len(r) == 4 for r in m) for m in angles)
    assert len({json.dumps(m) for m in angles}) == 20
    assert len(set(a.table().column("k1").to_pylist())) == 20
    other = designs(load_spec(random_spec(n=20, seed=2)))
    assert [list(map(list, d.values[0])) for d in other] != angles
    assert [d.id for d in other] != a.table().column("id").to_pylist()
