"""Throughput of ``solver.sweep``: designs per second and parallel efficiency. Not a test.

The sweep: the paper's 10 x 10 cm two-ply plate (``solver.cases.setup4``, preview mesh, about
200 vertices), a 10 x 10 grid of the top ply's angle (0-90 deg) and the laminate's thickness
(0.2-0.6 cm): 100 designs, each a fresh output folder. Engines:

``serial``      ``workers=0``: every design in this process (no process start, no pickling)
``local 1``     the local process pool (``spawn``) with 1 worker
``local 2``     the same with 2 workers
``dask 2``      a ``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)``
                started first (its start time is reported apart, not in the sweep's; while
                the local pools run, its idle workers stay in memory)

Columns: ``wall_s`` the whole ``sweep()`` call (validation, pool start, solves, Parquet
merge); ``end_to_end`` designs / wall_s; ``steady`` designs per second between the first and
the last design finished (pool start excluded); ``solve_s`` the mean solve time of a design
(``time_s`` column); ``solve_x`` that over the 1-worker pool's (above 1 with 2 workers:
the two solves slow each other down, or other work on the machine slows them); ``busy`` the
summed solve time over (workers x wall_s), the share of the time the workers were solving
(the rest is pool start, scheduling, pickling and writing).
``efficiency`` = rate with 2 workers / (2 x rate with 1 worker of the same engine kind: the
local pool for ``local 2`` and ``dask 2``), end to end and steady.

Timings are wall-clock on a shared 2-core machine: other work on it lowers the 2-worker
numbers first. The load average is printed; compare within one run.

Usage::

    python bench/sweep.py                 # 100 designs
    python bench/sweep.py --repeat 2 --json sweep.json   # fastest of 2 per engine
    python bench/sweep.py --designs 36 --no-dask
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

from common import json_safe, print_table

import solver
from solver.cases import setup4


def spec(n: int) -> dict:
    side = max(1, round(math.sqrt(n)))
    other = max(1, math.ceil(n / side))
    angles = [round(90.0 * i / max(1, side - 1), 6) for i in range(side)]
    thick = [round(0.2 + 0.4 * j / max(1, other - 1), 6) for j in range(other)]
    return {"version": 1, "scene": setup4(mesh="preview"),
            "vary": [{"path": "/plies/1/fibers/angle", "values": angles},
                     {"path": "/plies/0/thickness", "values": thick}],
            "mode": "grid", "outputs": ["summary"]}


def run(name: str, sp: dict, root: Path, **kw) -> dict:
    out = root / name.replace(" ", "-")
    shutil.rmtree(out, ignore_errors=True)
    stamps: list[float] = []

    def progress(done: int, total: int) -> None:
        if done:
            stamps.append(time.perf_counter())

    t0 = time.perf_counter()
    res = solver.sweep(sp, out=out, progress=progress, **kw)
    wall = time.perf_counter() - t0
    table = res.table()
    times = [t for t in table.column("time_s").to_pylist() if t is not None]
    n = res.done
    workers = kw.get("workers") or 2
    steady = (n - 1) / (stamps[-1] - stamps[0]) if n > 1 and stamps[-1] > stamps[0] else None
    row = dict(engine=name, workers=workers if kw.get("workers") != 0 else 1, designs=n,
               counts=res.counts, wall_s=wall, end_to_end=n / wall, steady=steady,
               first_s=stamps[0] - t0 if stamps else None,
               solve_s=sum(times) / len(times) if times else None,
               busy=sum(times) / (wall * (workers if kw.get("workers") != 0 else 1)))
    print(f"  {name}: {n} designs in {wall:.1f} s", file=sys.stderr)
    return row


def fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return "-" if v is None else str(v)


def table(rows: list[dict], cols: list[tuple[str, str]]) -> None:
    cells = [[fmt(r.get(k)) for k, _ in cols] for r in rows]
    heads = [h for _, h in cols]
    print_table(heads, cells)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--designs", type=int, default=100, help="about this many designs (grid)")
    ap.add_argument("--json", metavar="FILE", help="write the rows to FILE as JSON")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster run")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each engine this many times (interleaved) and keep the fastest")
    args = ap.parse_args(argv)
    sp = spec(args.designs)
    info = dict(python=platform.python_version(), solver=solver.__version__,
                cpus=os.cpu_count(), designs=args.designs,
                load_average_start=os.getloadavg() if hasattr(os, "getloadavg") else None)
    print("bench/sweep.py:", ", ".join(f"{k}={v}" for k, v in info.items()))
    runs: dict[str, list[dict]] = {}

    def keep(row: dict) -> None:
        runs.setdefault(row["engine"], []).append(row)

    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as tmp:
        root = Path(tmp)
        cluster = client = None
        if not args.no_dask:
            from distributed import Client, LocalCluster

            t0 = time.perf_counter()
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
            client.wait_for_workers(2)
            info["dask_cluster_start_s"] = time.perf_counter() - t0
        try:
            for _ in range(max(1, args.repeat)):
                keep(run("serial", sp, root, workers=0))
                keep(run("local 1", sp, root, workers=1))
                keep(run("local 2", sp, root, workers=2))
                if client is not None:
                    keep(run("dask 2", sp, root, client=client))
        finally:
            if client is not None:
                client.close()
                cluster.close()
    rows = [min(rs, key=lambda r: r["wall_s"]) for rs in runs.values()]
    for r in rows:
        r["runs"] = len(runs[r["engine"]])
    base = next(r for r in rows if r["engine"] == "local 1")
    for r in rows:
        if r["solve_s"] and base["solve_s"]:
            r["solve_x"] = r["solve_s"] / base["solve_s"]
        if r["engine"] in ("local 2", "dask 2"):
            r["efficiency"] = r["end_to_end"] / (2 * base["end_to_end"])
            if r["steady"] and base["steady"]:
                r["efficiency_steady"] = r["steady"] / (2 * base["steady"])
    info["load_average_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    print(f"\n== {rows[0]['designs']} preview designs (setup 4 plate, angle x thickness grid)")
    table(rows, [("engine", "engine"), ("workers", "workers"), ("wall_s", "wall_s"),
                 ("end_to_end", "designs/s"), ("steady", "steady/s"),
                 ("first_s", "first_s"), ("solve_s", "solve_s"), ("solve_x", "solve_x"), ("busy", "busy"),
                 ("efficiency", "efficiency"), ("efficiency_steady", "eff. steady")])
    if "dask_cluster_start_s" in info:
        print(f"Dask LocalCluster start: {info['dask_cluster_start_s']:.1f} s (not in wall_s)")
    print(f"load average: start {info['load_average_start']}, end {info['load_average_end']}")
    for r in rows:
        if "efficiency" in r:
            ok = r.get("efficiency_steady", r["efficiency"]) >= 0.8
            print(f"{r['engine']}: parallel efficiency {100 * r['efficiency']:.0f} % end to end"
                  + (f", {100 * r['efficiency_steady']:.0f} % steady"
                     if "efficiency_steady" in r else "")
                  + f" (target 80 %: {'met' if ok else 'NOT met'})")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(json_safe({"info": info, "rows": rows}), f, indent=1, default=str)
        print(f"rows written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
