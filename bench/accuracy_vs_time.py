"""Accuracy against time: mesh size x solver tolerance on the paper's setups. Not a test.

Every case is swept over explicit mesh sizes ``h = fraction * sqrt(panel area)`` (the same
measure as the presets in ``solver/geometry/meshing.py``: preview 1/12, default 1/24,
accurate 1/48) and over solver tolerances (``scene.solver.tolerance``). Each run records
the curvature error against theory (where theory applies), the error against a reference
run on a finer mesh than any swept one (``error_vs_finest``), Newton iterations, vertices
and wall time.

Cases
-----
``timoshenko_ribbon``  Setup 1: 10 x 4 cm ribbon, two 0.1 cm plies of an isotropic-stiffness
                       material (E = 3500 MPa, nu = 0.3), the top one shrinking 1 % along x.
                       Theory: the model's exact answer, which is Timoshenko with finite
                       strain. CLT (``solver.cases.clt_free_curvature``) with the Green
                       eigenstrain e = ((1 - eps)^2 - 1) / 2 gives K = 1.5 |e| / t per
                       reference length^2; the mid-surface is stretched by the natural
                       strain e / 2 (equal plies, equal stiffness), so the geometric
                       curvature is K / (1 + e) = 1.5 eps/t * (1 - eps/2) / (1 - eps + eps^2/2)
                       = 1.005000 * 1.5 eps / t at eps = 0.01. The bare Timoshenko value
                       1.5 eps / t is 0.50 % lower; the presets table reports both.
``clt_small_plate``    A 4 x 4 cm carbon plate, plies (-20, 50, 10) deg of 0.1 cm, shrinkages
                       1e-6 (1, 1.5, 2) across the fibers (as in tests/validation/test_accuracy.py,
                       with eps 100 x smaller so the finite-strain floor, ~2 eps, is 2e-6).
                       Theory: CLT. L^2 k / t ~ 4e-4: linear.
``setup4_45``          Setup 4 at a top fiber angle of 45 deg: 10 x 10 cm, carbon_epoxy, two 0.2 cm
                       plies both shrinking 1 %. L^2 k / t = 4.6: not small deflection, so the
                       error is against the finest run; the gap to linear CLT is reported as
                       ``clt_gap`` (physics, not discretization).
``setup3_frustrated``  Setup 3: the 10 x 4 cm carbon_epoxy ribbon, 0/90 plies of 0.1 cm, both
                       shrinking 1 % (saddle-type natural curvature, frustrated). Against the
                       finest run; ``clt_gap`` as above.
``rolled_ribbon``      Setup 1 (isotropic stiffness, t = 0.2) at 10 % shrinkage: k = 0.79 1/cm, the
                       ribbon rolls through 1.26 turns, so the mesh must resolve the radius
                       (k h << 1), which a size relative to sqrt(area) does not ensure. Theory
                       as for ``timoshenko_ribbon`` (k t / eps = 1.5746).

Curvature error of a run: max(|k1 - k1_ref|, |k2 - k2_ref|) / max(|k1_ref|, |k2_ref|) on
the interior medians ``result.summary`` (for the ribbon, k2_ref = 0).

Sections (each prints a table; ``--json FILE`` writes everything):

``sweep``      rows ``{case, mesh, tolerance, error, error_vs_finest, time_s, iterations,
               vertices, ...}`` (``mesh`` is h in cm; ``fraction`` is h / sqrt(area)).
``presets``    Both bilayer ribbons at each preset (median and fastest of ``--repeat`` runs):
               error against the finite-strain theory and against bare 1.5 eps / t, time
               relative to preview; targets preview < 5 %, default < 2 %, accurate < 0.5 %;
               ``bound`` says what set h (the rolled ribbon's curvature, k h <= 0.25 /
               0.16 / 0.08).
``target_error`` ``mesh.target_error`` on both ribbons (5, 2, 1, 0.5, 0.2 %; quick 2 and
               0.5 %): true error, the estimate, whether it is below the target, the solves.
``order``      Observed order of convergence in h: least-squares slope of log(error) against
               log(h) at the tightest tolerance (error against theory where it applies and
               is above its floor, else against the finest run).
``tolerance``  Per case and mesh: time(1e-10) / time(1e-3) and the error at each.
``richardson`` The error estimate ``simulate`` returns with ``mesh.estimate_error`` (a
               companion solve at 2 h, Richardson with order p = 2), evaluated from the sweep's
               own (h, 2 h) pairs at tolerance 1e-8 (the same meshes the companion would use),
               against the known error (theory where it applies, else the finest run).
``preset study`` Per mesh fraction, every case's error at the default tolerance 1e-8, and the
               coarsest fraction that, with every finer one, meets each preset target
               (5 %, 2 %, 0.5 %) on all cases (and on all but ``rolled_ribbon``).

Wall-clock timings on a shared machine are noisy: compare ratios within one run. Sweep runs
shorter than 2 s are repeated (3 in all) and timed by the fastest repeat.

Usage::

    python bench/accuracy_vs_time.py --quick             # ~3 min: 3 sizes x 4 tolerances
    python bench/accuracy_vs_time.py --json acc.json     # full: 7 sizes x 4 tolerances, ~15 min
    python bench/accuracy_vs_time.py --plot docs/figures/pareto.png
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from common import json_safe

import solver
from solver import cases
from solver.core.linalg import HAVE_CHOLMOD

ROOT = Path(__file__).resolve().parents[1]

FRACTIONS = (1 / 8, 1 / 12, 1 / 16, 1 / 24, 1 / 32, 1 / 48, 1 / 96)
TOLERANCES = (1e-3, 1e-5, 1e-8, 1e-10)
REF_FRACTION = 1 / 136
QUICK_FRACTIONS = (1 / 12, 1 / 24, 1 / 48)
QUICK_TOLERANCES = TOLERANCES
QUICK_REF_FRACTION = 1 / 64
TARGETS = {"preview": 0.05, "default": 0.02, "accurate": 0.005}


# -- cases -------------------------------------------------------------------------------------


def timoshenko_theory(scene):
    """(k1, k2) of the bilayer ribbon: CLT with Green eigenstrain / mid-surface stretch^2."""
    return cases.clt_geometric_curvature_x(cases.reference_plies(scene["plies"])), 0.0


def clt_theory(scene):
    """(k1, k2) of the scene's laminate by linear CLT."""
    plies = cases.reference_plies(scene["plies"])
    k1, k2, _ = cases.principal_curvatures_2d(cases.clt_free_curvature(plies))
    return float(k1), float(k2)


def cases_table():
    """name -> (scene (its mesh is replaced per run), area, theory (k1, k2), theory applies,
    note)."""
    ribbon = cases.bilayer_ribbon(thickness=0.2, shrinkage=0.01)
    rolled = cases.bilayer_ribbon(thickness=0.2, shrinkage=0.1)
    plate = cases.clt_small_plate(shrinkage=1e-6)
    s4 = cases.setup4()
    s3 = cases.setup3()
    return {
        "timoshenko_ribbon": (ribbon, 40.0, timoshenko_theory(ribbon), True,
                              "setup 1, isotropic stiffness, t=0.2, eps=0.01; finite-strain "
                              "Timoshenko"),
        "clt_small_plate": (plate, 16.0, clt_theory(plate), True,
                            "4x4 cm carbon (-20/50/10), eps=1e-6; CLT"),
        "setup4_45": (s4, 100.0, clt_theory(s4), False,
                      "setup 4 at 45 deg, carbon_epoxy, t=0.4; vs finest"),
        "setup3_frustrated": (s3, 40.0, clt_theory(s3), False, "setup 3, carbon_epoxy 0/90 "
                              "both active, t=0.2; vs finest"),
        "rolled_ribbon": (rolled, 40.0, timoshenko_theory(rolled), True,
                          "setup 1 at 10 % shrinkage, t=0.2: rolls through 7.9 rad, "
                          "k h matters; finite-strain Timoshenko"),
    }


# -- running -----------------------------------------------------------------------------------


#: runs faster than this are repeated (up to REPEAT_SHORT times in all) and timed by the
#: fastest repeat, which is the least disturbed by other load on a shared machine
SHORT_S = 2.0
REPEAT_SHORT = 3


def run(scene, mesh, tol=None, repeat_short=REPEAT_SHORT):
    sc = copy.deepcopy(scene)
    sc["mesh"] = mesh
    if tol is not None:
        sc["solver"] = {"tolerance": tol}
    walls, solves = [], []
    while True:
        t0 = time.perf_counter()
        r = solver.simulate(sc)
        walls.append(time.perf_counter() - t0)
        solves.append(float(r.timing.solve_s))
        if walls[-1] >= SHORT_S or len(walls) >= repeat_short:
            break
    return dict(status=r.status, iterations=int(r.iterations),
                vertices=int(r.diagnostics["vertices"]), k1=float(r.summary.k1),
                k2=float(r.summary.k2), dir1_angle=float(r.summary.dir1_angle),
                residual=float(r.residual), time_s=min(walls), times_s=walls,
                solve_s=min(solves), size=float(r.diagnostics["mesh_size"]["size"]),
                size_bound=r.diagnostics["mesh_size"]["bound"])


def curvature_error(k1, k2, ref):
    big = max(abs(ref[0]), abs(ref[1]))
    return max(abs(k1 - ref[0]), abs(k2 - ref[1])) / big


def sweep(names, fractions, tolerances, ref_fraction, log=print):
    rows, refs = [], {}
    for name in names:
        scene, area, theory, applies, note = cases_table()[name]
        root = math.sqrt(area)
        log(f"\n[{name}] {note}")
        ref = run(scene, {"size": ref_fraction * root}, min(tolerances))
        refs[name] = dict(ref, fraction=ref_fraction)
        log(f"  reference: h={ref['size']:.4f} ({ref['vertices']} vertices) k1={ref['k1']:.6g} "
            f"k2={ref['k2']:.6g} {ref['status']} {ref['time_s']:.1f}s")
        rk = (ref["k1"], ref["k2"])
        log(f"  {'h':>7} {'frac':>6} {'tol':>7} {'verts':>6} {'it':>3} {'time_s':>7} "
            f"{'k1':>10} {'err_theory':>10} {'err_finest':>10} {'clt_gap':>8}")
        for f in fractions:
            for tol in tolerances:
                r = run(scene, {"size": f * root}, tol)
                err_th = curvature_error(r["k1"], r["k2"], theory)
                row = dict(case=name, mesh=r["size"], fraction=f, tolerance=tol,
                           error=err_th if applies else None,
                           error_vs_finest=curvature_error(r["k1"], r["k2"], rk),
                           clt_gap=None if applies else err_th,
                           time_s=r["time_s"], solve_s=r["solve_s"],
                           iterations=r["iterations"], vertices=r["vertices"], k1=r["k1"],
                           k2=r["k2"], dir1_angle=r["dir1_angle"], status=r["status"],
                           residual=r["residual"])
                rows.append(row)
                log(f"  {r['size']:7.4f} 1/{1 / f:<4.0f} {tol:7.0e} {r['vertices']:6d} "
                    f"{r['iterations']:3d} {r['time_s']:7.2f} {r['k1']:10.6g} "
                    f"{_pct(row['error']):>10} {_pct(row['error_vs_finest']):>10} "
                    f"{_pct(row['clt_gap']):>8}" + ("" if r["status"] == "converged"
                                                     else f"  {r['status']}"))
    return rows, refs


def _pct(x, digits=3):
    """Percent with ``digits`` significant digits ("-" for None)."""
    return "-" if x is None else f"{100 * x:.{digits}g}%"


PRESET_RIBBONS = {"timoshenko_ribbon": 0.01, "rolled_ribbon": 0.1}


def presets_table(repeat=3, log=print):
    """Both bilayer ribbons at each preset: error and median wall time (the rolled one's
    preset size is set by its curvature, k h <= 0.25 / 0.16 / 0.08)."""
    out = []
    for case, eps in PRESET_RIBBONS.items():
        scene = cases.bilayer_ribbon(thickness=0.2, shrinkage=eps)
        theory = timoshenko_theory(scene)
        bare = 1.5 * eps / 0.2
        times = {p: [] for p in TARGETS}
        res = {}
        for _ in range(repeat):  # interleaved, so load drifts hit every preset alike
            for p in TARGETS:
                r = run(scene, {"preset": p}, repeat_short=1)
                times[p].append(r["time_s"])
                res[p] = r
        log(f"\n[presets] {case} (setup 1, isotropic stiffness, t = 0.2, eps = {eps:g}), "
            f"median of {repeat} interleaved runs")
        log(f"  {'preset':9} {'h':>7} {'bound':>9} {'verts':>6} {'it':>3} {'k1':>10} "
            f"{'err':>8} {'err_bare':>8} {'target':>7} {'time_s':>7} {'x prev':>6} "
            f"{'min_s':>6} {'x prev':>6}")
        t_prev = statistics.median(times["preview"])
        for p, target in TARGETS.items():
            r = res[p]
            err = curvature_error(r["k1"], r["k2"], theory)
            err_bare = abs(r["k1"] - bare) / bare
            tm = statistics.median(times[p])
            row = dict(case=case, preset=p, mesh=r["size"], size_bound=r["size_bound"],
                       vertices=r["vertices"], iterations=r["iterations"], k1=r["k1"],
                       error=err, error_vs_bare_timoshenko=err_bare, target=target,
                       meets_target=err < target, meets_target_bare=err_bare < target,
                       time_s=tm, time_min_s=min(times[p]), times_s=times[p],
                       time_vs_preview=tm / t_prev,
                       time_min_vs_preview=min(times[p]) / min(times["preview"]))
            out.append(row)
            log(f"  {p:9} {r['size']:7.4f} {r['size_bound']:>9} {r['vertices']:6d} "
                f"{r['iterations']:3d} {r['k1']:10.6g} {_pct(err):>8} {_pct(err_bare):>8} "
                f"{_pct(target, 1):>7} {tm:7.2f} {tm / t_prev:6.2f} {min(times[p]):6.2f} "
                f"{row['time_min_vs_preview']:6.2f}")
    return out


TARGET_ERRORS = (0.05, 0.02, 0.01, 0.005, 0.002)
QUICK_TARGET_ERRORS = (0.02, 0.005)


def target_table(targets, log=print):
    """``mesh.target_error`` on both ribbons: the true error (against finite-strain
    Timoshenko) must come out below the target."""
    out = []
    log("\n[target_error] both ribbons: true error against theory, the estimate, the solves")
    log(f"  {'case':18} {'target':>7} {'true':>8} {'estimate':>8} {'met':>4} {'below':>5} "
        f"{'solves':>6} {'vertices':>16} {'it':>9} {'time_s':>7}")
    for case, eps in PRESET_RIBBONS.items():
        scene = cases.bilayer_ribbon(thickness=0.2, shrinkage=eps)
        theory = timoshenko_theory(scene)
        for e in targets:
            sc = copy.deepcopy(scene)
            sc["mesh"] = {"target_error": e}
            t0 = time.perf_counter()
            r = solver.simulate(sc)
            dt = time.perf_counter() - t0
            est = r.error_estimate
            err = curvature_error(r.summary.k1, r.summary.k2, theory)
            rows = est.refinements if est is not None else []
            row = dict(case=case, target=e, status=r.status, error=err,
                       estimate=None if est is None else est.relative,
                       met=bool(est is not None and est.met), below_target=err < e,
                       solves=len(rows), vertices=[x.vertices for x in rows],
                       iterations=[x.iterations for x in rows], time_s=dt)
            out.append(row)
            verts = "/".join(str(v) for v in row["vertices"])
            its = "/".join(str(v) for v in row["iterations"])
            log(f"  {case:18} {_pct(e, 1):>7} {_pct(err):>8} "
                f"{_pct(row['estimate']) if row['estimate'] is not None else '-':>8} "
                f"{'yes' if row['met'] else 'no':>4} {'yes' if err < e else 'NO':>5} "
                f"{len(rows):6d} {verts:>16} {its:>9} {dt:7.2f}")
    n_ok = sum(r["below_target"] for r in out)
    log(f"  true error below the target: {n_ok} of {len(out)}")
    return out


def observed_order(rows, log=print):
    """Slope of log(error) vs log(h) at the tightest tolerance, per case."""
    out = []
    log("\n[order] observed order in h (tightest tolerance): slope of log(error) vs log(h)")
    for name in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == name]
        tol = min(r["tolerance"] for r in rs)
        rs = sorted((r for r in rs if r["tolerance"] == tol), key=lambda r: -r["mesh"])
        for kind in ("error", "error_vs_finest"):
            pts = [(r["mesh"], r[kind]) for r in rs if r[kind] is not None]
            if len(pts) < 2:
                continue
            h = np.array([p[0] for p in pts])
            e = np.array([p[1] for p in pts])
            # below ~1e-6 the differences are at the solver-tolerance / round-off level, and
            # the small CLT plate's error against theory is its finite-strain floor (~2 eps)
            floor = 1e-5 if kind == "error" and name == "clt_small_plate" else 1e-6
            ok = e > floor
            spread = float(e.max() / max(e.min(), 1e-300))
            if ok.sum() >= 2 and spread > 1.5:
                p = float(np.polyfit(np.log(h[ok]), np.log(e[ok]), 1)[0])
            else:
                p = None
            row = dict(case=name, against="theory" if kind == "error" else "finest",
                       tolerance=tol, h=h.tolist(), errors=e.tolist(), order=p,
                       error_range=[float(e.min()), float(e.max())])
            out.append(row)
            es = " ".join(f"{x:.2e}" for x in e)
            log(f"  {name:18} vs {row['against']:6}: order "
                f"{'n/a' if p is None else f'{p:5.2f}'}   errors (coarse->fine) {es}")
    return out


def preset_study(rows, log=print):
    """Per mesh fraction: error of every case at the solver's default tolerance 1e-8
    (against theory where it applies, else the finest run) and the coarsest fraction that
    meets each preset target on all cases."""
    tol = 1e-8 if any(r["tolerance"] == 1e-8 for r in rows) else min(r["tolerance"] for r in rows)
    names = list(dict.fromkeys(r["case"] for r in rows))
    fr = sorted({r["fraction"] for r in rows}, reverse=True)
    table = []
    log(f"\n[preset study] error per case at tolerance {tol:.0e} "
        "(theory where it applies, else finest)")
    log("  " + f"{'h/sqrt(A)':>9} " + " ".join(f"{n[:17]:>17}" for n in names))
    for f in fr:
        errs = {}
        for n in names:
            r = next((x for x in rows if x["case"] == n and x["fraction"] == f
                      and x["tolerance"] == tol), None)
            if r is not None:
                errs[n] = r["error"] if r["error"] is not None else r["error_vs_finest"]
        table.append(dict(fraction=f, errors=errs))
        log("  " + f"{'1/' + format(1 / f, '.0f'):>9} " + " ".join(
            f"{_pct(errs.get(n)):>17}" for n in names))
    out = dict(tolerance=tol, table=table, coarsest={})
    for p, target in TARGETS.items():
        for strict in (True, False):
            # the coarsest fraction at which it and every finer one meet the target
            best = None
            for t in sorted(table, key=lambda t: t["fraction"]):  # finest first
                if all(e < target for n, e in t["errors"].items()
                       if strict or n != "rolled_ribbon"):
                    best = t["fraction"]
                else:
                    break
            key = p if strict else f"{p} (without rolled_ribbon)"
            out["coarsest"][key] = best
    log("  coarsest fraction meeting each target (and every finer one): " + ", ".join(
        f"{k} {'none' if v is None else '1/' + format(1 / v, '.0f')}"
        for k, v in out["coarsest"].items()))
    return out


def tolerance_savings(rows, log=print):
    out = []
    tols = sorted({r["tolerance"] for r in rows})
    lo, hi = max(tols), min(tols)
    log(f"\n[tolerance] time({hi:.0e}) / time({lo:.0e}) and error at each, per case and mesh")
    log(f"  {'case':18} {'h':>7} {'verts':>6} {'it_lo':>5} {'it_hi':>5} {'t_lo':>6} "
        f"{'t_hi':>6} {'t_lo/t_hi':>9} {'err_lo':>9} {'err_hi':>9}")
    for name in dict.fromkeys(r["case"] for r in rows):
        for h in sorted({r["mesh"] for r in rows if r["case"] == name}, reverse=True):
            a = [r for r in rows if r["case"] == name and r["mesh"] == h]
            rl = next(r for r in a if r["tolerance"] == lo)
            rh = next(r for r in a if r["tolerance"] == hi)
            key = "error" if rl["error"] is not None else "error_vs_finest"
            row = dict(case=name, mesh=h, vertices=rl["vertices"], iterations_loose=rl["iterations"],
                       iterations_tight=rh["iterations"], time_loose=rl["time_s"],
                       time_tight=rh["time_s"], ratio_loose_over_tight=rl["time_s"] / rh["time_s"],
                       solve_ratio=rl["solve_s"] / max(rh["solve_s"], 1e-9),
                       error_kind=key, error_loose=rl[key], error_tight=rh[key])
            out.append(row)
            log(f"  {name:18} {h:7.4f} {rl['vertices']:6d} {rl['iterations']:5d} "
                f"{rh['iterations']:5d} {rl['time_s']:6.2f} {rh['time_s']:6.2f} "
                f"{row['ratio_loose_over_tight']:9.2f} {_pct(rl[key]):>9} {_pct(rh[key]):>9}")
    return out


def richardson_check(rows, tol=1e-8, log=print):
    """Estimated vs known error for every (h, 2 h) pair of the sweep at tolerance ``tol``."""
    from solver.error_estimate import RICHARDSON_ORDER

    f = 1.0 / (2.0**RICHARDSON_ORDER - 1.0)
    at = {(r["case"], round(1.0 / r["fraction"])): r for r in rows if r["tolerance"] == tol}
    out = []
    log(f"\n[richardson] estimate (S_h - S_2h) / (2^p - 1), p = {RICHARDSON_ORDER:g}, "
        f"tolerance {tol:.0e}, against the known error")
    log(f"  {'case':18} {'h/sqrtA':>8} {'verts':>6} {'estimate':>9} {'known':>9} {'ratio':>6}")
    for (name, n), r in sorted(at.items()):
        c = at.get((name, n // 2)) if n % 2 == 0 else None
        if c is None:
            continue
        big = max(abs(r["k1"]), abs(r["k2"]))
        est = f * max(abs(r["k1"] - c["k1"]), abs(r["k2"] - c["k2"])) / big
        # the small CLT plate's error against theory is a mesh-independent finite-strain
        # offset (~2 eps), not a discretization error: compare it with the finest run
        kind = "theory" if r["error"] is not None and name != "clt_small_plate" else "finest"
        known = r["error"] if kind == "theory" else r["error_vs_finest"]
        row = dict(case=name, fraction=r["fraction"], vertices=r["vertices"],
                   coarse_vertices=c["vertices"], estimate=est, known=known, against=kind,
                   ratio=est / known if known > 0 else None)
        out.append(row)
        log(f"  {name:18} 1/{n:<6d} {r['vertices']:6d} {_pct(est):>9} {_pct(known):>9} "
            f"{'-' if row['ratio'] is None else format(row['ratio'], '.2f'):>6}")
    return out


def pareto_plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    names = list(dict.fromkeys(r["case"] for r in rows))
    tols = sorted({r["tolerance"] for r in rows}, reverse=True)
    markers = dict(zip(tols, "ovs^D", strict=False))
    ncol = 2
    nrow = math.ceil(len(names) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 4.2 * nrow), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        rs = [r for r in rows if r["case"] == name]
        key = "error" if rs[0]["error"] is not None else "error_vs_finest"
        fr = sorted({r["fraction"] for r in rs}, reverse=True)
        cmap = plt.get_cmap("viridis")
        for i, f in enumerate(fr):
            for tol in tols:
                r = [x for x in rs if x["fraction"] == f and x["tolerance"] == tol]
                if not r:
                    continue
                ax.loglog(r[0]["time_s"], max(r[0][key], 1e-9), markers[tol],
                          color=cmap(i / max(len(fr) - 1, 1)), ms=7, mfc="none" if tol > 1e-6
                          else None)
        pts = sorted((r["time_s"], max(r[key], 1e-9)) for r in rs)
        front, best = [], math.inf
        for t, e in pts:
            if e < best:
                front.append((t, e))
                best = e
        ax.loglog([p[0] for p in front], [p[1] for p in front], "k-", lw=1, alpha=0.6, label="Pareto front")
        for i, f in enumerate(fr):
            ax.plot([], [], "s", color=cmap(i / max(len(fr) - 1, 1)), label=f"h = 1/{1 / f:.0f} sqrt(A)")
        for tol in tols:
            ax.plot([], [], markers[tol], color="gray", mfc="none" if tol > 1e-6 else None,
                    label=f"tol {tol:.0e}")
        ax.set_title(f"{name}: error vs {'theory' if key == 'error' else 'finest run'}",
                     fontsize=10)
        ax.set_xlabel("wall time of simulate [s]")
        ax.set_ylabel("relative curvature error")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize=7, ncol=2)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    fig.suptitle("Accuracy vs time (bench/accuracy_vs_time.py); noisy shared-machine timings")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="3 sizes (1/12..1/48) x 4 tolerances, reference 1/64, 3 preset repeats")
    ap.add_argument("--json", metavar="FILE", help="write rows and tables to FILE as JSON")
    ap.add_argument("--plot", metavar="PNG", default=None,
                    help="Pareto plot of error vs time (default docs/figures/pareto.png, the "
                    "documentation's figure; none with --quick); '' for none")
    ap.add_argument("--cases", default=",".join(cases_table()), help="comma-separated subset")
    ap.add_argument("--repeat", type=int, default=None, help="preset-table repeats (5; quick 3)")
    args = ap.parse_args(argv)
    if args.plot is None:  # a smoke test must not overwrite the documented figure
        args.plot = "" if args.quick else str(ROOT / "docs" / "figures" / "pareto.png")
    names = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = set(names) - set(cases_table())
    if unknown:
        ap.error(f"unknown case(s) {sorted(unknown)}; choose from {', '.join(cases_table())}")
    fr = QUICK_FRACTIONS if args.quick else FRACTIONS
    tols = QUICK_TOLERANCES if args.quick else TOLERANCES
    ref_f = QUICK_REF_FRACTION if args.quick else REF_FRACTION
    repeat = args.repeat or (3 if args.quick else 5)

    info = dict(python=platform.python_version(), numpy=np.__version__,
                solver=getattr(solver, "__version__", None), machine=platform.machine(),
                cpus=os.cpu_count(), cholmod=HAVE_CHOLMOD, quick=args.quick,
                fractions=list(fr), tolerances=list(tols), ref_fraction=ref_f,
                load_average=os.getloadavg() if hasattr(os, "getloadavg") else None)
    print("bench/accuracy_vs_time.py:", ", ".join(f"{k}={v}" for k, v in info.items()))
    print("Wall-clock timings on a shared machine are noisy; compare ratios within this run.")
    t0 = time.perf_counter()
    presets = presets_table(repeat)
    targets = target_table(QUICK_TARGET_ERRORS if args.quick else TARGET_ERRORS)
    rows, refs = sweep(names, fr, tols, ref_f)
    order = observed_order(rows)
    tol_rows = tolerance_savings(rows)
    study = preset_study(rows)
    richardson = richardson_check(rows)
    info["bench_wall_s"] = time.perf_counter() - t0
    print(f"\nbenchmark wall time {info['bench_wall_s']:.1f} s")
    if args.plot:
        pareto_plot(rows, args.plot)
        print(f"Pareto plot written to {args.plot}")
    if args.json:
        out = dict(info=info, rows=rows, references=refs, presets=presets, order=order,
                   tolerance=tol_rows, preset_study=study, richardson=richardson,
                   target_error=targets)
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(json_safe(out), f, indent=1, allow_nan=False, default=str)
        print(f"rows written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
