"""Scaling benchmark of the sparse Newton solver (``solver.minimize``). Not a test.

Workloads (N = number of vertices, a square grid of side n = sqrt(N)):

``net``    A sagging spring net on the unit square: structural springs (grid edges) at
           rest length 0.9 h (in tension), one diagonal per square at rest length
           1.08 sqrt(2) h (in compression), the boundary vertices held by stiff anchors
           (``--net-support corners`` holds only the four corners: see NET_SUPPORT for
           why that is not the default), a total weight W_NET spread over the vertices
           as dead loads (-z). Start: flat (a compressed, nearly unstable state: the first
           Newton steps need the PSD fallback). The compressed diagonals have indefinite
           element Hessians although the assembled Hessian is positive definite near the
           equilibrium; this is what separates ``hessian="exact"`` from ``"projected"``.
``sheet``  A cantilever: a triangulated unit square (two triangles per grid square) with
           an isotropic ``Membrane`` (E t, nu) and ``Hinges.from_mesh`` (D = E t^3 /
           (12 (1 - nu^2))); the edge x = 0 clamped by anchors (stiffness E t) on its
           first two vertex columns (one column alone would be a pin line, not a clamp);
           a uniform transverse load of total W_SHEET (-z), large deflection. Start: flat.

For each (workload, N): Newton iterations, time per iteration split into assembly /
factorization / solve / line search (``result.timing``), total time, final residual and
status; then the same problem with ``scipy.optimize.minimize(method="L-BFGS-B")`` on the
same energy and gradient (``System.assemble(order=1)``: one pass for both), stopped by a
callback as soon as the gradient 2-norm reaches the one Newton ended with (gtol, ftol
set to 0 so that scipy does not stop earlier on its own criteria; it still stops when
the energy no longer decreases in floating point, reported as "stagnated"), or at a
CPU-time cap (``--lbfgs-max-time``). The L-BFGS-B / Newton ratio is taken in CPU time
(``time.process_time``, all threads) at common residual levels, because the benchmark
machine may be shared; a ratio ">x" means L-BFGS-B never reached that level. Also
``hessian="projected"`` versus ``"exact"`` on the net, with residual histories, and,
with ``--compare-backends``, CHOLMOD versus SuperLU.

Usage::

    python bench/solver_scaling.py --quick           # 1k, 4k
    python bench/solver_scaling.py                   # 1k, 4k, 16k, 64k
    python bench/solver_scaling.py --sizes 1k,16k --json out.json
    python bench/solver_scaling.py --compare-backends --profile 64k   # what was reported
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import sys
import time

import numpy as np
import scipy
import scipy.optimize as opt

import solver
from solver import System, minimize
from solver.core.linalg import available_backends
from solver.terms import Anchors, Hinges, Loads, Membrane, Springs

W_NET = 0.5  # total weight of the net
# Net support. With the four corners only (the first design) the net is not a
# well-posed benchmark at fine meshes: the free edges carry no tension across them, the
# springs there end up compressed and wrinkle at the mesh scale. Measured at N = 64k:
# the exact Hessian is indefinite from iteration 3 on (lowest eigenvalues -9.4e-4,
# -5.7e-4, -2.6e-4 at iteration 40, all three modes within 5% of the free edges), Newton
# runs on the projected model and reaches only residual 4.8e-6 in 200 iterations; the
# corner springs are stretched 19x (point supports of a membrane are singular) and the
# equilibrium energy keeps changing with N. Anchoring the whole boundary keeps the net
# in biaxial tension at every N; the compressed diagonals then give indefinite element
# Hessians inside a positive definite assembled Hessian, the exact-vs-projected case.
NET_SUPPORT = "boundary"
E_SHEET, NU_SHEET, T_SHEET = 1.0e3, 0.3, 0.01  # modulus, Poisson ratio, thickness
W_SHEET_FACTOR = 10.0  # total load = factor * D; the linear tip deflection would be 1.25
ANCHOR_FACTOR = 1e3  # anchor stiffness relative to the element stiffness scale


# --------------------------------------------------------------------------- meshes
def grid(n: int):
    """Vertices (n*n, 2) of the unit square, index v = row * n + col."""
    t = np.linspace(0.0, 1.0, n)
    xs, ys = np.meshgrid(t, t, indexing="xy")
    return np.c_[xs.ravel(), ys.ravel()]


def grid_faces(n: int) -> np.ndarray:
    """Two CCW triangles per square, diagonal from (col, row) to (col+1, row+1)."""
    idx = np.arange(n * n).reshape(n, n)
    v00, v10 = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    v01, v11 = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return np.concatenate([np.c_[v00, v10, v11], np.c_[v00, v11, v01]])


def side(N: int) -> int:
    return max(3, int(round(math.sqrt(N))))


# ------------------------------------------------------------------------ workloads
def sagging_net(N: int, support: str | None = None):
    """Spring net; ``support`` "boundary" (default) anchors every boundary vertex,
    "corners" only the four corners (see NET_SUPPORT)."""
    support = support or NET_SUPPORT
    n = side(N)
    V = grid(n)
    h = 1.0 / (n - 1)
    idx = np.arange(n * n).reshape(n, n)
    hor = np.c_[idx[:, :-1].ravel(), idx[:, 1:].ravel()]
    ver = np.c_[idx[:-1, :].ravel(), idx[1:, :].ravel()]
    dia = np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()]
    s = System(n * n)
    # k in force per length per spring: the membrane stiffness of the net is ~k whatever h
    k = 1.0
    struct = np.r_[hor, ver]
    s.add(Springs(struct[:, 0], struct[:, 1], 0.9 * h, k, name="struct"))
    s.add(Springs(dia[:, 0], dia[:, 1], 1.08 * math.sqrt(2) * h, k, name="diagonal"))
    X0 = np.c_[V, np.zeros(n * n)]
    if support == "corners":
        held = np.array([idx[0, 0], idx[0, -1], idx[-1, 0], idx[-1, -1]])
    elif support == "boundary":
        ring = np.zeros((n, n), bool)
        ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
        held = idx[ring]
    else:
        raise ValueError(f"unknown net support {support!r}")
    s.add(Anchors(held, X0[held], ANCHOR_FACTOR * k))
    f = np.zeros((n * n, 3))
    f[:, 2] = -W_NET / (n * n)
    s.add(Loads(np.arange(n * n), f))
    return s, X0, dict(n_vertices=n * n, side=n, n_springs=len(struct) + len(dia),
                       support=support)


def cantilever_sheet(N: int):
    n = side(N)
    V = grid(n)
    F = grid_faces(n)
    Et, nu = E_SHEET * T_SHEET, NU_SHEET
    C = Et / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    D = E_SHEET * T_SHEET**3 / (12 * (1 - nu**2))
    s = System(n * n)
    s.add(Membrane(F, V, C))
    hinges = s.add(Hinges.from_mesh(V, F, D))
    X0 = np.c_[V, np.zeros(n * n)]
    idx = np.arange(n * n).reshape(n, n)
    clamp = idx[:, :2].ravel()
    # clamp stiffness ~ membrane stiffness: stiffer anchors only raise the round-off floor
    # of the gradient (k_anchor * eps * |x|) without changing the answer
    s.add(Anchors(clamp, X0[clamp], Et))
    f = np.zeros((n * n, 3))
    f[:, 2] = -W_SHEET_FACTOR * D / (n * n)
    s.add(Loads(np.arange(n * n), f))
    tip = idx[n // 2, -1]
    return s, X0, dict(n_vertices=n * n, side=n, n_faces=len(F), n_hinges=hinges.n_elements,
                       tip=int(tip))


WORKLOADS = {"net": sagging_net, "sheet": cantilever_sheet}


# --------------------------------------------------------------------------- runners
def run_newton(system: System, X0, hessian="exact", tol=1e-8, max_iter=200, profile=None,
               linear_solver="auto"):
    """Newton with per-iteration wall-clock stamps; ``profile``: a cProfile.Profile."""
    t0 = time.perf_counter()
    system.pattern  # noqa: B018 - build the sparsity pattern (one-time setup), timed apart
    setup = time.perf_counter() - t0
    stamps = []
    t_start = time.perf_counter()
    c_start = time.process_time()

    def callback(info):
        stamps.append((time.perf_counter() - t_start, time.process_time() - c_start,
                       info["residual"]))

    if profile is not None:
        profile.enable()
    res = minimize(system, X0, tol=tol, max_iter=max_iter, hessian=hessian, callback=callback,
                   linear_solver=linear_solver)
    cpu = time.process_time() - c_start
    if profile is not None:
        profile.disable()
    tm = res.timing
    nit = max(res.nit, 1)
    gnorm = res.residual * res.force_scale
    row = dict(
        solver=f"newton-{hessian}", linear_solver=linear_solver, nit=res.nit, status=res.status, residual=res.residual,
        grad_norm=gnorm, force_scale=res.force_scale, energy=res.energy, setup_s=setup,
        total_s=tm["total_s"], cpu_s=cpu, assembly_s=tm["assembly_s"], factor_s=tm["factor_s"],
        solve_s=tm["solve_s"], line_search_s=tm["line_search_s"],
        stability_s=tm["stability_s"], per_iter_s=tm["total_s"] / nit,
        assembly_per_iter_s=tm["assembly_s"] / nit, factor_per_iter_s=tm["factor_s"] / nit,
        solve_per_iter_s=tm["solve_s"] / nit,
        line_search_per_iter_s=tm["line_search_s"] / nit,
        assembly_fraction=tm["assembly_s"] / tm["total_s"],
        n_factorizations=res.n_factorizations,
        regularizations=[h["regularization"] for h in res.history[1:]],
        history=[h["residual"] for h in res.history],
        steps=[h["step"] for h in res.history[1:]],
        stamps=stamps,
    )
    return row, res


def newton_time_to(row, level, cpu=True):
    """CPU (or wall) time at which Newton first had residual <= level (its total time,
    including the final stability check, for the last iterate)."""
    if row["history"][0] <= level:
        return 0.0
    for k, (tw, tc, r) in enumerate(row["stamps"]):
        if r <= level:
            if k == len(row["stamps"]) - 1:
                return row["cpu_s"] if cpu else row["total_s"]
            return tc if cpu else tw
    return None


def run_lbfgs(system: System, X0, target_grad_norm: float, force_scale: float,
              max_time: float, levels, maxcor: int = 10):
    """L-BFGS-B on the same energy/gradient, until |grad|_2 <= target (or the CPU-time
    cap, or scipy's own stop: with ftol = 0 that is "the energy no longer decreases")."""
    shape = X0.shape
    state = dict(x=None, g=None, nfev=0, extra=0, best=np.inf, reached=False, timeout=False)
    reach = {lv: None for lv in levels}
    reach_wall = {lv: None for lv in levels}
    t_start = time.perf_counter()
    c_start = time.process_time()

    def fun(z):
        a = system.assemble(z.reshape(shape), order=1)
        g = a.gradient.reshape(-1)
        state["x"], state["g"] = z.copy(), g
        state["nfev"] += 1
        return a.energy, g

    def callback(intermediate_result):
        z = intermediate_result.x
        if state["x"] is not None and np.array_equal(z, state["x"]):
            g = state["g"]
        else:  # not the last evaluated point (rare)
            state["extra"] += 1
            g = system.gradient(z.reshape(shape)).reshape(-1)
        gn = float(np.linalg.norm(g))
        state["best"] = min(state["best"], gn)
        t = time.process_time() - c_start
        for lv in levels:
            if reach[lv] is None and gn <= lv * force_scale:
                reach[lv] = t
                reach_wall[lv] = time.perf_counter() - t_start
        if gn <= target_grad_norm:
            state["reached"] = True
            raise StopIteration
        if t > max_time:  # CPU seconds
            state["timeout"] = True
            raise StopIteration

    res = opt.minimize(fun, X0.reshape(-1), jac=True, method="L-BFGS-B", callback=callback,
                       options=dict(maxiter=10**7, maxfun=10**8, gtol=0.0, ftol=0.0,
                                    maxcor=maxcor))
    total = time.perf_counter() - t_start
    cpu = time.process_time() - c_start
    gfinal = float(np.linalg.norm(system.gradient(res.x.reshape(shape))))
    if state["reached"]:
        status = "reached"
    elif state["timeout"]:
        status = f"CPU cap {max_time:.0f}s"
    elif "REDUCTION OF F" in str(res.message):
        status = "stagnated (E stops decreasing)"
    else:
        status = f"stopped: {res.message}"
    return dict(
        solver="L-BFGS-B", nit=int(res.nit), nfev=state["nfev"], extra_grad=state["extra"],
        status=status, reached=state["reached"], grad_norm=gfinal,
        residual=gfinal / force_scale, best_residual=state["best"] / force_scale,
        energy=float(res.fun), total_s=total, cpu_s=cpu,
        per_iter_s=total / max(int(res.nit), 1),
        time_to={f"{lv:.3g}": reach[lv] for lv in levels},
        wall_time_to={f"{lv:.3g}": reach_wall[lv] for lv in levels},
    )


def loglog_slope(N, t):
    N, t = np.asarray(N, float), np.asarray(t, float)
    ok = (N > 0) & (t > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(N[ok]), np.log(t[ok]), 1)[0])


def parse_sizes(text: str) -> list[int]:
    out = []
    for tok in text.replace(" ", "").split(","):
        if not tok:
            continue
        mult = 1
        if tok[-1] in "kK":
            tok, mult = tok[:-1], 1024
        out.append(int(float(tok) * mult))
    return out


# ---------------------------------------------------------------------------- output
def fmt_table(rows, cols, headers=None):
    headers = headers or cols
    cells = [[_fmt(r.get(c)) for c in cols] for r in rows]
    w = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h)
         for i, h in enumerate(headers)]
    line = "  ".join(h.rjust(w[i]) for i, h in enumerate(headers))
    out = [line, "-" * len(line)]
    out += ["  ".join(c[i].rjust(w[i]) for i in range(len(cols))) for c in cells]
    return "\n".join(out)


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v == 0:
            return "0"
        if abs(v) >= 1e4 or abs(v) < 1e-2:
            return f"{v:.2e}"
        return f"{v:.3g}"
    return str(v)


def _ratio_text(t_lb, t_nt, cap_s):
    if t_nt is None:
        return "-"
    if t_lb is None:
        return f">{cap_s / t_nt:.3g}" if t_nt > 0 else "-"
    return f"{t_lb / t_nt:.3g}" if t_nt > 0 else "-"


def _profile_summary(prof, limit=22):
    buf = io.StringIO()
    st = pstats.Stats(prof, stream=buf)
    st.sort_stats("tottime").print_stats(limit)
    st.sort_stats("cumulative").print_stats(limit)
    return buf.getvalue()


def main(argv=None):
    global NET_SUPPORT
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1k,4k,16k,64k",
                    help="vertex counts, comma separated (k = 1024); default 1k,4k,16k,64k")
    ap.add_argument("--quick", action="store_true", help="only 1k and 4k")
    ap.add_argument("--workloads", default="net,sheet")
    ap.add_argument("--net-support", default=NET_SUPPORT, choices=["boundary", "corners"])
    ap.add_argument("--lbfgs-all", action="store_true", help="run L-BFGS-B above 16k too")
    ap.add_argument("--lbfgs-max-time", type=float, default=600.0,
                    help="CPU-time cap (s) per L-BFGS-B run; default 600")
    ap.add_argument("--no-lbfgs", action="store_true")
    ap.add_argument("--projected-max", type=int, default=16384,
                    help="largest N for the exact-vs-projected comparison (default 16k)")
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--linear-solver", default="auto", choices=["auto", "cholmod", "superlu"])
    ap.add_argument("--compare-backends", action="store_true",
                    help="also run Newton with every other available linear solver")
    ap.add_argument("--compare-max", type=int, default=16384,
                    help="largest N for --compare-backends (default 16k)")
    ap.add_argument("--profile", default=None, metavar="N",
                    help="run the Newton solves of size N (e.g. 64k) under cProfile and print "
                         "a summary")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    NET_SUPPORT = args.net_support

    sizes = parse_sizes("1k,4k" if args.quick else args.sizes)
    prof_N = side(parse_sizes(args.profile)[0]) ** 2 if args.profile else None
    workloads = [w for w in args.workloads.split(",") if w]
    load0 = os.getloadavg()
    print(f"solver {solver.__version__}  numpy {np.__version__}  scipy {scipy.__version__}  "
          f"python {platform.python_version()}  linear solvers {available_backends()}  "
          f"cpus {os.cpu_count()}  load average {load0[0]:.2f}", flush=True)
    lin = args.linear_solver
    lin_used = available_backends()[0] if lin == "auto" else lin
    print(f"Newton linear solver: {lin_used}", flush=True)
    levels_base = [1e-2, 1e-4, 1e-6]
    rows, proj_rows, lb_rows, be_rows, profiles = [], [], [], [], {}

    for wl in workloads:
        for N in sizes:
            system, X0, meta = WORKLOADS[wl](N)
            prof = cProfile.Profile() if meta["n_vertices"] == prof_N else None
            row, res = run_newton(system, X0, tol=args.tol, profile=prof, linear_solver=lin_used)
            row.update(workload=wl, N=meta["n_vertices"], dofs=3 * meta["n_vertices"], **meta)
            row["load_average"] = os.getloadavg()[0]
            if prof is not None:
                profiles[(wl, row["N"])] = (_profile_summary(prof), res)
            if wl == "sheet":
                row["tip_deflection"] = float(X0[meta["tip"], 2] - res.x[meta["tip"], 2])
            rows.append(row)
            print(f"[{wl} N={row['N']}] newton: {row['nit']} it, {row['total_s']:.2f} s "
                  f"({row['cpu_s']:.2f} s CPU), "
                  f"residual {row['residual']:.2e}, {row['status']}", flush=True)
            if wl == "net" and row["N"] <= args.projected_max:
                system2, X02, _ = WORKLOADS[wl](N)
                prow, _ = run_newton(system2, X02, hessian="projected", tol=args.tol,
                                     linear_solver=lin_used)
                prow.update(workload=wl, N=row["N"])
                proj_rows.append((row, prow))
                print(f"[{wl} N={row['N']}] newton-projected: {prow['nit']} it, "
                      f"{prow['total_s']:.2f} s, residual {prow['residual']:.2e}, "
                      f"{prow['status']}", flush=True)
            if args.compare_backends and row["N"] <= args.compare_max:
                be_rows.append(dict(row, backend=lin_used))
                for be in available_backends():
                    if be == lin_used:
                        continue
                    system3, X03, _ = WORKLOADS[wl](N)
                    brow, _ = run_newton(system3, X03, tol=args.tol, linear_solver=be)
                    brow.update(workload=wl, N=row["N"], backend=be)
                    be_rows.append(brow)
                    print(f"[{wl} N={row['N']}] newton/{be}: {brow['nit']} it, "
                          f"{brow['total_s']:.2f} s, factorization {brow['factor_s']:.2f} s, "
                          f"{brow['status']}", flush=True)
            run_lb = not args.no_lbfgs and (row["N"] <= 16384 or args.lbfgs_all)
            if run_lb:
                # Target: the gradient 2-norm Newton ended with. Newton's last (quadratic)
                # step usually lands far below its tolerance, so the time to Newton's
                # tolerance (tol * F) is reported as well, with looser levels.
                target = row["grad_norm"]
                levels = sorted(set(levels_base + [args.tol, row["residual"]]), reverse=True)
                lb = run_lbfgs(system, X0, target, res.force_scale, args.lbfgs_max_time,
                               levels)
                lb.update(workload=wl, N=row["N"], target_grad_norm=target,
                          target_residual=row["residual"], newton_nit=row["nit"],
                          newton_total_s=row["total_s"])
                lb["newton_time_to"] = {f"{lv:.3g}": newton_time_to(row, lv) for lv in levels}
                lb["ratio_at"] = {}
                for lv in levels:
                    key = f"{lv:.3g}"
                    tl, tn = lb["time_to"][key], lb["newton_time_to"][key]
                    lb["ratio_at"][key] = (tl / tn) if (tl is not None and tn) else None
                    lb[f"ratio@{key}"] = _ratio_text(tl, tn, lb["cpu_s"])
                lb["ratio@tol"] = lb[f"ratio@{args.tol:.3g}"]
                lb["ratio@newton_final"] = _ratio_text(
                    lb["time_to"][f"{row['residual']:.3g}"], row["cpu_s"], lb["cpu_s"])
                lb["wall_ratio@newton_final"] = _ratio_text(
                    lb["wall_time_to"][f"{row['residual']:.3g}"], row["total_s"],
                    lb["total_s"])
                lb["newton_cpu_s"] = row["cpu_s"]
                lb_rows.append(lb)
                print(f"[{wl} N={row['N']}] L-BFGS-B: {lb['nit']} it, {lb['total_s']:.2f} s "
                      f"({lb['cpu_s']:.2f} s CPU), "
                      f"residual {lb['residual']:.2e} (best {lb['best_residual']:.2e}), "
                      f"{lb['status']}", flush=True)

    # ------------------------------------------------------------------ tables
    print("\nNewton (hessian='exact'); seconds; per-iteration columns are totals / nit; "
          "asm/iter = assembly time / total time; setup = sparsity pattern (once, not in total)")
    cols = ["workload", "N", "nit", "setup_s", "assembly_per_iter_s", "factor_per_iter_s",
            "solve_per_iter_s", "line_search_per_iter_s", "per_iter_s", "assembly_fraction",
            "total_s", "cpu_s", "residual", "status", "load_average"]
    heads = ["work", "N", "nit", "setup", "asm/it", "fact/it", "solve/it", "ls/it", "iter",
             "asm/iter", "total", "CPU", "residual", "status", "load"]
    print(fmt_table(rows, cols, heads))
    summary = {}
    for wl in workloads:
        r = [x for x in rows if x["workload"] == wl]
        if len(r) >= 2:
            Ns = [x["N"] for x in r]
            s_tot = loglog_slope(Ns, [x["total_s"] for x in r])
            s_it = loglog_slope(Ns, [x["per_iter_s"] for x in r])
            s_asm = loglog_slope(Ns, [x["assembly_per_iter_s"] for x in r])
            s_fac = loglog_slope(Ns, [x["factor_per_iter_s"] for x in r])
            summary[wl] = dict(total_time_exponent=s_tot, per_iteration_exponent=s_it,
                               assembly_exponent=s_asm, factor_exponent=s_fac)
            print(f"{wl}: total time ~ N^{s_tot:.2f}, per iteration ~ N^{s_it:.2f} "
                  f"(assembly ~ N^{s_asm:.2f}, factorization ~ N^{s_fac:.2f}); "
                  f"log-log fit over N = {Ns}")
    sheet = [x for x in rows if x["workload"] == "sheet"]
    if sheet:
        print("sheet tip deflection (span 1): " + ", ".join(
            f"N={x['N']}: {x['tip_deflection']:.4f}" for x in sheet))

    if be_rows:
        print("\nLinear solver backends (Newton, hessian='exact')")
        print(fmt_table(be_rows, ["workload", "N", "backend", "nit", "n_factorizations",
                                  "factor_per_iter_s", "solve_per_iter_s", "per_iter_s",
                                  "total_s", "status"],
                        ["work", "N", "backend", "nit", "factorizations", "fact/it",
                         "solve/it", "iter", "total", "status"]))

    if lb_rows:
        print("\nL-BFGS-B (maxcor 10, gtol = ftol = 0) on the same energy and gradient, "
              "stopped at Newton's final gradient norm; CPU-time ratio L-BFGS-B / Newton to "
              "the same residual level ('>x': L-BFGS-B never got there, ratio of its whole "
              "run); CPU time because the machine is shared (wall ratio at the end)")
        lvl_cols = [f"ratio@{lv:.3g}" for lv in levels_base] + ["ratio@tol",
                                                                "ratio@newton_final"]
        print(fmt_table(lb_rows,
                        ["workload", "N", "newton_nit", "newton_cpu_s", "target_residual",
                         "nit", "nfev", "cpu_s", "best_residual", "status"] + lvl_cols
                        + ["wall_ratio@newton_final"],
                        ["work", "N", "newton it", "newton CPU", "target", "lbfgs it", "nfev",
                         "lbfgs CPU", "lbfgs best", "lbfgs status"]
                        + [f"x@{lv:.0e}" for lv in levels_base]
                        + [f"x@tol={args.tol:.0e}", "x@newton final", "wall x@final"]))

    if proj_rows:
        print("\nNet: hessian='exact' vs 'projected' (every element block PSD-projected)")
        tab = []
        for ex, pr in proj_rows:
            tab.append(dict(N=ex["N"], nit_exact=ex["nit"], nit_proj=pr["nit"],
                            t_exact=ex["total_s"], t_proj=pr["total_s"],
                            r_exact=ex["residual"], r_proj=pr["residual"],
                            st_exact=ex["status"], st_proj=pr["status"],
                            psd_its_exact=sum(r != "none" for r in ex["regularizations"]),
                            time_ratio=pr["total_s"] / ex["total_s"]))
        print(fmt_table(tab, list(tab[0].keys()),
                        ["N", "it exact", "it proj", "s exact", "s proj", "resid exact",
                         "resid proj", "status exact", "status proj", "exact its w/ psd",
                         "proj/exact time"]))
        for ex, pr in proj_rows:
            he, hp = ex["history"], pr["history"]
            tail = hp[-6:]
            rates = [b / a for a, b in zip(tail[:-1], tail[1:], strict=True) if a > 0]
            print(f"\nresidual history, net N={ex['N']} (exact | projected); projected "
                  f"contraction per iteration at the end: {np.mean(rates):.3f}")
            for i in range(max(len(he), len(hp))):
                a = f"{he[i]:.3e}" if i < len(he) else " " * 9
                b = f"{hp[i]:.3e}" if i < len(hp) else ""
                print(f"  {i:3d}: {a} | {b}")

    for (wl, N), (text, res) in profiles.items():
        print(f"\ncProfile of the Newton solve, {wl} N={N}: {res.nit} it; timing "
              + json.dumps({k: round(v, 2) for k, v in res.timing.items()}))
        print(text)

    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    if args.json:
        out = dict(newton=rows, lbfgs=lb_rows, backends=be_rows,
                   projected=[dict(exact=a, projected=b) for a, b in proj_rows],
                   summary=summary, argv=sys.argv[1:], load_average_start=load0[0],
                   versions=dict(numpy=np.__version__, scipy=scipy.__version__,
                                 python=platform.python_version(),
                                 linear_solvers=available_backends()))
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
