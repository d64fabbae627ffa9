"""Benchmark of the HTTP service (``python -m server``) against headless ``solver.simulate``.
Not a test.

Sections (each prints a table; ``--json FILE`` writes every row):

``throughput``  Preview scenes (the paper's setups 1 and 4 from ``examples/``, alternating)
                POSTed to ``/v1/simulate`` by 1, 4 and 16 concurrent clients (threads, one
                HTTP connection each), a bounded number of requests per level. Columns:
                requests, wall time, throughput (req/s), latency p50 / p95 / max, and how
                many answers were not 200 (503s would show here).
``overhead``    One client at a time: the wall time of ``POST /v1/simulate`` (request, JSON
                parsing and validation, queueing, a fork of the worker, the solve, JSON
                back) against the wall time of ``solver.simulate`` in this process, for
                setup 1 at the "preview" and "accurate" presets, interleaved, median of
                ``--repeat`` runs each; "http/headless" is their ratio. Since the solve's
                own time is noisy, "overhead" is also measured directly: the request's
                wall time minus the ``timing.total_s`` that ``simulate`` measured inside
                the worker, and given relative to the headless time. The headless runs
                use the same BLAS thread count as a server worker (``cores // workers``).
``sizes``       Bytes of the result in each ``format`` (json, obj, ply, glb, 3dm) for the same
                two scenes.

The server is started by the benchmark on a free loopback port with its own temporary data
directory and ``--workers`` workers (default: cores). Timings are wall-clock and noisy on a
shared machine; compare ratios within one run.

Usage::

    python bench/service.py                  # everything
    python bench/service.py --quick          # fewer requests, one repeat
    python bench/service.py --json service.json
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from common import print_table

ROOT = Path(__file__).resolve().parents[1]


def cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def set_threads(workers: int) -> None:
    # before numpy is imported: the same BLAS threading as a server worker
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(max(1, cores() // workers)))


def load(name: str, preset: str | None = None) -> dict:
    s = json.loads((ROOT / "examples" / name).read_text())
    if preset is not None:
        s = copy.deepcopy(s)
        s["mesh"] = {"preset": preset}
    return s


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``python -m server`` on a free loopback port; ``env``: extra ``MORPH_*`` settings."""

    def __init__(self, workers: int, env: dict | None = None):
        self.tmp = tempfile.TemporaryDirectory(prefix="morph-bench-")
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, MORPH_DATA_DIR=str(Path(self.tmp.name) / "data"),
                   MORPH_LOG_LEVEL="warning", MORPH_MAX_QUEUED="256", **(env or {}))
        self.log = open(Path(self.tmp.name) / "server.log", "wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "server", "--port", str(self.port), "--workers", str(workers),
             "--log-level", "warning"], cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT)

    def wait(self, timeout: float = 60.0) -> None:
        import httpx

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError("server exited")
            try:
                if httpx.get(self.url + "/healthz", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.1)
        raise RuntimeError("server did not start")

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()
        self.tmp.cleanup()


def pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    k = (len(xs) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def throughput(url: str, scenes: list[dict], clients: int, requests: int) -> dict:
    import httpx

    lat, bad, lock = [], [], threading.Lock()
    bodies = [json.dumps(s).encode() for s in scenes]
    counter = iter(range(requests))

    def client():
        with httpx.Client(base_url=url, timeout=300) as c:
            c.get("/healthz")
            while True:
                with lock:
                    i = next(counter, None)
                if i is None:
                    return
                t0 = time.perf_counter()
                r = c.post("/v1/simulate", content=bodies[i % len(bodies)],
                           headers={"Content-Type": "application/json"})
                dt = time.perf_counter() - t0
                with lock:
                    lat.append(dt)
                    if r.status_code != 200:
                        bad.append(r.status_code)

    threads = [threading.Thread(target=client) for _ in range(clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    return {"clients": clients, "requests": requests, "wall_s": wall,
            "throughput_rps": requests / wall, "p50_s": pct(lat, 0.5), "p95_s": pct(lat, 0.95),
            "max_s": max(lat), "not_200": len(bad)}


def overhead(url: str, name: str, scene: dict, repeat: int) -> dict:
    import httpx

    import solver

    body = json.dumps(scene).encode()
    with httpx.Client(base_url=url, timeout=600) as c:
        r = c.post("/v1/simulate", content=body, headers={"Content-Type": "application/json"})
        vertices = len(r.json()["mesh"]["vertices"])
        solver.simulate(scene)  # warm caches
        http, inside, head = [], [], []
        for _ in range(repeat):  # interleaved, so that load changes hit both alike
            t0 = time.perf_counter()
            r = c.post("/v1/simulate", content=body, headers={"Content-Type": "application/json"})
            http.append(time.perf_counter() - t0)
            assert r.status_code == 200, r.text
            inside.append(r.json()["timing"]["total_s"])
            t0 = time.perf_counter()
            solver.simulate(scene)
            head.append(time.perf_counter() - t0)
    h, s = statistics.median(http), statistics.median(head)
    # the part of the HTTP time that is not the solve: the request minus simulate's own
    # total_s measured inside the worker (robust to the solve's own noise)
    over = statistics.median([a - b for a, b in zip(http, inside, strict=True)])
    return {"scene": name, "vertices": vertices, "headless_s": s, "http_s": h,
            "worker_solve_s": statistics.median(inside), "overhead_s": over, "ratio": h / s,
            "overhead_frac": over / s}


def sizes(url: str, name: str, scene: dict) -> dict:
    import httpx

    row = {"scene": name}
    with httpx.Client(base_url=url, timeout=600) as c:
        for fmt in ("json", "obj", "ply", "glb", "3dm"):
            r = c.post(f"/v1/simulate?format={fmt}", json=scene)
            assert r.status_code == 200, r.text
            row[fmt] = len(r.content)
        row["vertices"] = len(c.post("/v1/simulate", json=scene).json()["mesh"]["vertices"])
    return row


def table(title: str, rows: list[dict], cols: list[tuple[str, str]]) -> None:
    print(f"\n== {title}")
    heads = [h for h, _ in cols]
    cells = [[(f.format(r[k]) if not isinstance(r[k], str) else r[k]) for k, f in
              [(c[1].split("|")[0], c[1].split("|")[1]) for c in cols]] for r in rows]
    print_table(heads, cells)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=None, help="server workers (default: cores)")
    ap.add_argument("--quick", action="store_true", help="fewer requests and repeats")
    ap.add_argument("--repeat", type=int, default=None, help="runs per overhead case (default 3)")
    ap.add_argument("--json", help="write all rows to this file")
    args = ap.parse_args(argv)
    workers = args.workers or cores()
    set_threads(workers)
    repeat = args.repeat or (1 if args.quick else 3)
    levels = [(1, 8), (4, 16), (16, 32)] if args.quick else [(1, 16), (4, 32), (16, 64)]

    preview = [load("setup1_bilayer_ribbon.json"), load("setup4_square_angle.json")]
    cases = [("setup1 preview", load("setup1_bilayer_ribbon.json", "preview")),
             ("setup1 accurate", load("setup1_bilayer_ribbon.json", "accurate"))]
    info = {"python": platform.python_version(), "machine": platform.machine(),
            "cores": cores(), "workers": workers, "quick": args.quick,
            "load_avg": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    print("bench/service.py:", ", ".join(f"{k}={v}" for k, v in info.items()))
    print("Wall-clock timings on a shared machine are noisy; compare ratios within this run.")
    t_all = time.perf_counter()
    srv = Server(workers)
    try:
        srv.wait()
        out = {"info": info}
        out["throughput"] = [throughput(srv.url, preview, c, n) for c, n in levels]
        table("throughput: preview scenes (setups 1 and 4), POST /v1/simulate",
              out["throughput"],
              [("clients", "clients|{}"), ("requests", "requests|{}"), ("wall s", "wall_s|{:.2f}"),
               ("req/s", "throughput_rps|{:.2f}"), ("p50 s", "p50_s|{:.3f}"),
               ("p95 s", "p95_s|{:.3f}"), ("max s", "max_s|{:.3f}"), ("not 200", "not_200|{}")])
        out["overhead"] = [overhead(srv.url, n, s, repeat) for n, s in cases]
        table(f"overhead: HTTP+JSON vs headless solver.simulate (median of {repeat})",
              out["overhead"],
              [("scene", "scene|{}"), ("vertices", "vertices|{}"),
               ("headless s", "headless_s|{:.3f}"), ("http s", "http_s|{:.3f}"),
               ("http/headless", "ratio|{:.2f}"), ("solve in worker s", "worker_solve_s|{:.3f}"),
               ("overhead s", "overhead_s|{:.3f}"), ("overhead/headless", "overhead_frac|{:.3f}")])
        out["sizes"] = [sizes(srv.url, n, s) for n, s in cases]
        table("result size, bytes per format", out["sizes"],
              [("scene", "scene|{}"), ("vertices", "vertices|{}"), ("json", "json|{:,}"),
               ("obj", "obj|{:,}"), ("ply", "ply|{:,}"), ("glb", "glb|{:,}"),
               ("3dm", "3dm|{:,}")])
    finally:
        srv.stop()
    out["info"]["bench_wall_s"] = time.perf_counter() - t_all
    print(f"\nbenchmark wall time {out['info']['bench_wall_s']:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
        print(f"rows written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
