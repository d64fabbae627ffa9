"""End-to-end benchmark of ``solver.simulate`` on the paper's setups. Not a test.

Sections (each prints a table; ``--json FILE`` writes every row):

``presets``         The example scenes (``examples/``: the paper's four setups and the
                    free-form panel), each at the mesh presets "preview", "default" and
                    "accurate" (the scene's own ``mesh`` is overridden). Columns: vertices,
                    Newton iterations, ``timing`` (build_s, solve_s, analysis_s, total_s),
                    the time of one sparse factorization, and solve_s in units of it.
                    One factorization is taken as
                    ``diagnostics.solver_timing.factor_s / diagnostics.factorizations``.
                    That is the mean over the run. factor_s includes assembling the
                    constrained matrix and any failed (indefinite) attempts, but not the
                    final stability-check factorization, which the count includes. So it
                    is an estimate, not a separate measurement on the final Hessian.
``libshell``        The comparison case: a 1 x 1 m plate, h = 0.01, isotropic E = 1,
                    nu = 0.3, two plies of 0.005 at -45 / +45 deg, each shrinking 1 % across
                    its fibers, with explicit ``mesh.size`` chosen to give about 441, 1681 and
                    10201 vertices. Large-plate theory: a near-cylinder with
                    |k| ~ (1 - nu) 1.5 eps / h = 1.05 1/m. The libshell times were
                    measured elsewhere on this kind of machine and are quoted, not re-run.
``plate_target``    The two-ply 10 x 10 cm plate (setup 4) at the default preset: whole
                    ``simulate`` wall time (best and median of 3) against the < 1 s target.
``initial_guess``   Setups 1 and 4 at the default preset, ``initial_guess="linear"`` vs
                    ``"flat"``.
``linear_solver``   CHOLMOD vs SuperLU (only if scikit-sparse is installed) on the default
                    and accurate presets.

Timings are wall-clock and noisy on a shared machine. Compare ratios within one run, not
absolute seconds across runs.

Usage::

    python bench/simulate.py --quick            # preview + default; no 10201-vertex case
    python bench/simulate.py                    # everything
    python bench/simulate.py --json bench.json
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import scipy
from common import json_safe, print_table

import solver
from solver.core.linalg import HAVE_CHOLMOD
from solver.geometry.meshing import build_mesh
from solver.scene.checks import parse_scene

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CASES = [
    ("setup1", "setup1_bilayer_ribbon.json"),
    ("setup2", "setup2_pixelized_ribbon.json"),
    ("setup3", "setup3_frustrated_ribbon.json"),
    ("setup4", "setup4_square_angle.json"),
    ("freeform", "freeform_regions.json"),
]
PRESETS = ("preview", "default", "accurate")

#: libshell on the same problem, measured elsewhere on this kind of machine:
#: target vertices -> (seconds, Newton iterations or None if not reported).
LIBSHELL = {441: (2.1, 32), 1681: (10.5, None), 10201: (249.0, None)}
LIBSHELL_THEORY_K = (1.0 - 0.3) * 1.5 * 0.01 / 0.01  # 1.05 1/m
PLATE_TARGET_S = 1.0


# -- scenes ------------------------------------------------------------------------------------


def load_case(file: str) -> dict:
    with (EXAMPLES / file).open(encoding="utf-8") as f:
        return json.load(f)


def with_mesh(scene: dict, mesh: dict) -> dict:
    s = copy.deepcopy(scene)
    s["mesh"] = dict(mesh)
    return s


def libshell_scene(size: float | None = None) -> dict:
    E, nu = 1.0, 0.3
    mat = {"E1": E, "E2": E, "G12": E / (2.0 * (1.0 + nu)), "nu12": nu, "density": 1.0}
    ply = lambda angle: {  # noqa: E731
        "thickness": 0.005, "material": mat,
        "fibers": {"kind": "uniform", "angle": angle}, "shrinkage": 0.01,
    }
    s = {"version": 1, "units": "m", "surface": {"kind": "plate", "length": 1.0, "width": 1.0},
         "plies": [ply(-45.0), ply(45.0)]}
    if size is not None:
        s["mesh"] = {"size": size}
    return s


def n_vertices(scene: dict) -> int:
    return build_mesh(parse_scene(scene)).n_vertices


def size_for_vertices(target: int) -> tuple[float, int]:
    """A ``mesh.size`` giving about ``target`` vertices on the libshell plate (N ~ h^-2)."""
    h = math.sqrt(2.0 / (math.sqrt(3.0) * target))  # equilateral estimate for the unit square
    best = None
    for _ in range(4):
        n = n_vertices(libshell_scene(h))
        if best is None or abs(n - target) < abs(best[1] - target):
            best = (h, n)
        if abs(n - target) <= 0.01 * target:
            break
        h *= math.sqrt(n / target)
    return best


# -- running -----------------------------------------------------------------------------------


def run(scene: dict, **kw) -> tuple[solver.Result, float]:
    """Simulate; also return the wall time of the whole call."""
    t = time.perf_counter()
    r = solver.simulate(scene, **kw)
    return r, time.perf_counter() - t


def row_of(case: str, label: str, r: solver.Result, wall: float) -> dict:
    d = r.diagnostics
    st = d.get("solver_timing", {})
    nf = int(d.get("factorizations", 0) or 0)
    t_fact = st.get("factor_s", float("nan")) / nf if nf else float("nan")
    return dict(
        case=case, preset=label, vertices=int(d.get("vertices", len(r.mesh.vertices))),
        iterations=r.iterations, status=r.status, factorizations=nf,
        build_s=r.timing.build_s, solve_s=r.timing.solve_s, analysis_s=r.timing.analysis_s,
        total_s=r.timing.total_s, wall_s=wall, factor_one_s=t_fact,
        solve_per_factor=r.timing.solve_s / t_fact if t_fact and t_fact > 0 else float("nan"),
        k1=r.summary.k1, k2=r.summary.k2, dir1_angle=r.summary.dir1_angle,
        backend=("cholmod" if HAVE_CHOLMOD else "superlu"),
    )


# -- printing ----------------------------------------------------------------------------------


def fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        a = abs(v)
        if a == 0:
            return "0"
        if a >= 100:
            return f"{v:.0f}"
        if a >= 1:
            return f"{v:.2f}"
        if a >= 1e-3:
            return f"{v:.4f}"
        return f"{v:.2e}"
    return "-" if v is None else str(v)


def table(title: str, rows: list[dict], cols: list[tuple[str, str]]) -> None:
    print(f"\n== {title}")
    if not rows:
        print("(no rows)")
        return
    cells = [[fmt(r.get(k)) for k, _ in cols] for r in rows]
    heads = [h for _, h in cols]
    print_table(heads, cells)
    sys.stdout.flush()


# -- sections ----------------------------------------------------------------------------------


def bench_presets(presets) -> list[dict]:
    rows = []
    for case, file in CASES:
        base = load_case(file)
        for p in presets:
            r, wall = run(with_mesh(base, {"preset": p}))
            rows.append(row_of(case, p, r, wall))
    table("simulate on the example scenes at each mesh preset "
          "(t_fact = solver_timing.factor_s / factorizations)", rows,
          [("case", "case"), ("preset", "preset"), ("vertices", "vertices"),
           ("iterations", "newton_it"), ("status", "status"), ("build_s", "build_s"),
           ("solve_s", "solve_s"), ("analysis_s", "analysis_s"), ("total_s", "total_s"),
           ("factorizations", "n_fact"), ("factor_one_s", "t_fact_s"),
           ("solve_per_factor", "solve/t_fact"), ("k1", "k1"), ("k2", "k2")])
    return rows


def bench_libshell(quick: bool) -> list[dict]:
    rows = []
    targets = [441, 1681] if quick else [441, 1681, 10201]
    for target in targets:
        h, n = size_for_vertices(target)
        r, wall = run(libshell_scene(h))
        row = row_of(f"libshell~{target}", f"size={h:.4g}", r, wall)
        ls_t, ls_it = LIBSHELL[target]
        row.update(mesh_size=h, abs_k1=abs(r.summary.k1), abs_k2=abs(r.summary.k2),
                   theory_k=LIBSHELL_THEORY_K,
                   rel_err_kmax=max(abs(r.summary.k1), abs(r.summary.k2)) / LIBSHELL_THEORY_K - 1,
                   libshell_s=ls_t, libshell_iterations=ls_it, speedup=ls_t / wall)
        rows.append(row)
    table("libshell comparison: 1 x 1 plate, h = 0.01, E = 1, nu = 0.3, [-45/+45] each "
          "shrinking 1 % across fibers; theory |k| ~ 1.05 (near-cylinder)\n"
          "   libshell_s / libshell_it: libshell, measured elsewhere on this kind of machine "
          "(not re-run here); speedup = libshell_s / our wall_s", rows,
          [("case", "case"), ("mesh_size", "mesh.size"), ("vertices", "vertices"),
           ("iterations", "newton_it"), ("status", "status"), ("total_s", "total_s"),
           ("wall_s", "wall_s"), ("abs_k1", "|k1|"), ("abs_k2", "|k2|"),
           ("rel_err_kmax", "max|k|/1.05-1"), ("libshell_s", "libshell_s"),
           ("libshell_iterations", "libshell_it"), ("speedup", "speedup")])
    return rows


def bench_plate_target(repeats: int = 3) -> list[dict]:
    base = with_mesh(load_case("setup4_square_angle.json"), {"preset": "default"})
    walls, last = [], None
    for _ in range(repeats):
        r, wall = run(base)
        walls.append(wall)
        last = r
    row = row_of("setup4 10x10 plate", "default", last, walls[-1])
    row.update(wall_best_s=min(walls), wall_median_s=statistics.median(walls),
               target_s=PLATE_TARGET_S, met_best=min(walls) < PLATE_TARGET_S,
               met_median=statistics.median(walls) < PLATE_TARGET_S, repeats=repeats)
    table(f"two-ply 10 x 10 cm plate, default preset: whole simulate() wall time, "
          f"{repeats} runs (target < {PLATE_TARGET_S:g} s)", [row],
          [("case", "case"), ("vertices", "vertices"), ("iterations", "newton_it"),
           ("status", "status"), ("wall_best_s", "best_s"), ("wall_median_s", "median_s"),
           ("target_s", "target_s"), ("met_best", "met(best)"),
           ("met_median", "met(median)")])
    return [row]


def bench_initial_guess() -> list[dict]:
    rows = []
    for case, file in (CASES[0], CASES[3]):
        base = with_mesh(load_case(file), {"preset": "default"})
        for guess in ("linear", "flat"):
            r, wall = run(base, initial_guess=guess)
            row = row_of(case, "default", r, wall)
            row["initial_guess"] = guess
            rows.append(row)
    table("initial guess: linear-theory shape vs flat panel (default preset)", rows,
          [("case", "case"), ("initial_guess", "initial_guess"), ("vertices", "vertices"),
           ("iterations", "newton_it"), ("status", "status"), ("solve_s", "solve_s"),
           ("total_s", "total_s"), ("k1", "k1"), ("k2", "k2"), ("dir1_angle", "dir1_deg")])
    return rows


def bench_linear_solver(presets) -> list[dict]:
    if not HAVE_CHOLMOD:
        print("\n== linear solver: scikit-sparse (CHOLMOD) is not installed; skipped")
        return []
    rows = []
    for case, file in (CASES[0], CASES[3], CASES[4]):
        base = load_case(file)
        for p in presets:
            sc = with_mesh(base, {"preset": p})
            rc, wc = run(sc, linear_solver="cholmod")
            rs, ws = run(sc, linear_solver="superlu")
            st_c, st_s = rc.diagnostics["solver_timing"], rs.diagnostics["solver_timing"]
            rows.append(dict(
                case=case, preset=p, vertices=rc.diagnostics["vertices"],
                it_cholmod=rc.iterations, it_superlu=rs.iterations,
                status=f"{rc.status}/{rs.status}",
                total_cholmod_s=rc.timing.total_s, total_superlu_s=rs.timing.total_s,
                ratio_total=rs.timing.total_s / rc.timing.total_s,
                factor_cholmod_s=st_c["factor_s"], factor_superlu_s=st_s["factor_s"],
                ratio_factor=(st_s["factor_s"] / st_c["factor_s"]
                              if st_c["factor_s"] > 0 else float("nan")),
            ))
    table("linear solver: CHOLMOD vs SuperLU (ratio = SuperLU / CHOLMOD)", rows,
          [("case", "case"), ("preset", "preset"), ("vertices", "vertices"),
           ("it_cholmod", "it_chol"), ("it_superlu", "it_slu"), ("status", "status"),
           ("total_cholmod_s", "total_chol_s"), ("total_superlu_s", "total_slu_s"),
           ("ratio_total", "ratio_total"), ("factor_cholmod_s", "factor_chol_s"),
           ("factor_superlu_s", "factor_slu_s"), ("ratio_factor", "ratio_factor")])
    return rows


# -- main --------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="presets preview and default only; skip the 10201-vertex libshell case")
    ap.add_argument("--json", metavar="FILE", help="write every row to FILE as JSON")
    ap.add_argument("--sections", default="presets,libshell,plate_target,initial_guess,"
                    "linear_solver", help="comma-separated subset of sections to run")
    args = ap.parse_args(argv)
    presets = PRESETS[:2] if args.quick else PRESETS
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]

    info = dict(python=platform.python_version(), numpy=np.__version__, scipy=scipy.__version__,
                solver=solver.__version__, machine=platform.machine(),
                cpus=os.cpu_count(), cholmod=HAVE_CHOLMOD, quick=args.quick,
                load_average=os.getloadavg() if hasattr(os, "getloadavg") else None)
    print("bench/simulate.py:", ", ".join(f"{k}={v}" for k, v in info.items()))
    print("Wall-clock timings on a shared machine are noisy; compare ratios within this run.")

    runners = dict(presets=lambda: bench_presets(presets),
                   libshell=lambda: bench_libshell(args.quick),
                   plate_target=bench_plate_target,
                   initial_guess=bench_initial_guess,
                   linear_solver=lambda: bench_linear_solver(presets))
    out = {"info": info, "sections": {}}
    t0 = time.perf_counter()
    for name in sections:
        if name not in runners:
            ap.error(f"unknown section {name!r}; choose from {', '.join(runners)}")
        out["sections"][name] = runners[name]()
    out["info"]["bench_wall_s"] = time.perf_counter() - t0
    print(f"\nbenchmark wall time {out['info']['bench_wall_s']:.1f} s")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(json_safe(out), f, indent=1, allow_nan=False, default=str)
        print(f"rows written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
