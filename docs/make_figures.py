"""Reproduce the paper's EVALUATION (``seed/``, Figs 5-7) with theory beside it.

Writes ``docs/figures/*.png`` and ``docs/validation.md`` (tables of the measured numbers,
generated here: edit this script, not the markdown). Sections:

- ``fig5a``       setup 1 and 2 ribbons, principal curvature vs thickness, with Timoshenko / CLT
- ``fig5b``       setup 3 frustrated ribbons vs linear theory, against w^2 k / t
- ``fig6``        the setup-2 surfaces for t = 0.1 .. 1 cm coloured by curvature (from fig5a)
- ``fig7``        setup 4: curvature and direction vs top fiber angle, with CLT
- ``crossply``    [0/90] squares: saddle -> near-cylinder as the side grows (Hyer 1981), with
                  uniform-curvature Rayleigh-Ritz and Hyer's 4-term model computed here
- ``finite``      finite strain: k t / eps vs eps for setup 1
- ``strips``      +-45 strips: narrow twist, wide coil (Armon et al. 2011)
- optional tables from ``bench/accuracy_vs_time.py --json`` (``--bench FILE``)

Usage::

    python docs/make_figures.py                        # ~15 min on 2 shared cores
    python docs/make_figures.py --bench acc.json       # add the accuracy-vs-time tables
    python docs/make_figures.py --cache /tmp/val.json  # store/reuse the computed numbers
    python docs/make_figures.py --quick                # fewer points (smoke test)

Every simulation is a plain ``solver.simulate(scene)``; curvatures are the interior medians
of ``result.summary`` (DESIGN.md), in 1/cm.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar

import solver
from solver.cases import (
    CARBON_EPOXY,
    EPS,
    RESIN,
    angle_diff,
    bilayer_finite_strain,
    bilayer_finite_strain_estimate,
    bilayer_ribbon,
    clt_abd,
    clt_free_curvature,
    clt_geometric_curvature_x,
    clt_natural_curvature,
    crossply_square,
    isotropic,
    principal_curvatures_2d,
    reference_plies,
    setup1,
    setup2,
    setup3,
    setup4,
    strip,
    timoshenko_curvature,
)

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
DOC = ROOT / "docs" / "validation.md"

E = 3500.0
ORTHO5 = {"E1": E, "E2": E / 5, "G12": E / 5 / 2.6, "nu12": 0.3, "density": 1200.0}
ORTHO20 = {"E1": E, "E2": E / 20, "G12": E / 20 / 2.6, "nu12": 0.3, "density": 1200.0}
DEFAULT = {"preset": "default"}


def log(*a):
    print(*a, flush=True)


# -- theory ------------------------------------------------------------------------------------


class PlateRitz:
    """Uniform-curvature Rayleigh-Ritz model of a free square plate (side L).

    w = (a x^2 + b y^2) / 2, von Karman membrane strains, CLT energy
    1/2 s^T [[A, B], [B, D]] s - s . (N*, M*) with s = (eps0, kappa), kappa = -(a, b, 0).
    In-plane fields: ``"uniform"``: u, v complete polynomials of total degree ``n`` (the
    in-plane problem solved to convergence for the given uniform curvature);
    ``"hyer"``: Hyer's (1981) 4-term field, eps0 = (c - a b y^2 / 4, d - a b x^2 / 4, 0).
    The in-plane unknowns are eliminated exactly (quadratic), leaving E(a, b).
    """

    def __init__(self, plies, L, kind="uniform", n=10, ng=24):
        self.A, self.B, self.D, self.N, self.M = clt_abd(plies)
        g, wq = np.polynomial.legendre.leggauss(ng)
        X, Y = np.meshgrid(g * L / 2, g * L / 2, indexing="ij")
        self.x, self.y = X.ravel(), Y.ravel()
        self.w = np.outer(wq * L / 2, wq * L / 2).ravel()
        self.kind = kind
        npt = len(self.x)
        if kind == "hyer":
            G = np.zeros((npt, 3, 2))
            G[:, 0, 0] = 1.0
            G[:, 1, 1] = 1.0
        else:
            mons = [(i, j) for i in range(n + 1) for j in range(n + 1 - i) if i + j > 0]
            nm = len(mons)
            G = np.zeros((npt, 3, 2 * nm))
            xs, ys = 2 * self.x / L, 2 * self.y / L
            for k, (i, j) in enumerate(mons):
                dx = i * xs ** max(i - 1, 0) * ys**j * (2 / L) if i else 0 * xs
                dy = j * xs**i * ys ** max(j - 1, 0) * (2 / L) if j else 0 * xs
                G[:, 0, k] = dx
                G[:, 2, k] = dy
                G[:, 1, nm + k] = dy
                G[:, 2, nm + k] += dx
        self.G = G
        Mq = np.einsum("p,pik,ij,pjl->kl", self.w, G, self.A, G)
        self.Minv = np.linalg.pinv(Mq, rcond=1e-12)

    def energy(self, a, b):
        x, y, w, G = self.x, self.y, self.w, self.G
        kap = np.array([-a, -b, 0.0])
        if self.kind == "hyer":
            e0 = np.stack([-a * b * y**2 / 4, -a * b * x**2 / 4, 0 * x], 1)
        else:
            e0 = np.stack([a * a * x * x / 2, b * b * y * y / 2, a * b * x * y], 1)
        r = (np.einsum("p,pik,ij,pj->k", w, G, self.A, e0)
             + np.einsum("p,pik,i->k", w, G, self.B @ kap - self.N))
        e = e0 - np.einsum("pik,k->pi", G, self.Minv @ r)
        dens = (0.5 * np.einsum("pi,ij,pj->p", e, self.A, e) + e @ (self.B @ kap)
                + 0.5 * kap @ self.D @ kap - e @ self.N - kap @ self.M)
        return float(w @ dens)


def ritz_crossply(mat, kind, t=0.2, eps=EPS, xs=()):
    """Bifurcation L_c sqrt(k/t) of the symmetric saddle, and the minimizer along xs.

    k = |K*_xx| = |K*_yy|, the linear-theory (CLT) curvature. Returns dict(xc, curve)."""
    sq = crossply_square(side=1.0, thickness=t, shrinkage=eps, material=mat)
    pl = reference_plies(sq["plies"])
    k = clt_natural_curvature(sq["plies"])
    s = math.sqrt(t / k)

    def model(x):
        return PlateRitz(pl, x * s, kind)

    def saddle(R):
        # the symmetric branch b = -a (rotate by 90 deg and flip: the laminate maps to itself)
        r = minimize_scalar(lambda u: R.energy(u * k, -u * k), bounds=(1e-3, 1.5),
                            method="bounded", options=dict(xatol=1e-10))
        return r.x

    def asym_stiffness(x):
        R = model(x)
        u = saddle(R)
        d = 1e-3
        e0 = R.energy(u * k, -u * k)
        return (R.energy((u + d) * k, (-u + d) * k) + R.energy((u - d) * k, (-u - d) * k)
                - 2 * e0) / (d * d * abs(e0) + 1e-300)

    grid = np.arange(3.0, 10.01, 1.0)
    vals = [asym_stiffness(x) for x in grid]
    xc = None
    for i in range(len(grid) - 1):
        if vals[i] > 0 >= vals[i + 1]:
            xc = brentq(asym_stiffness, grid[i], grid[i + 1], xtol=1e-5)
            break
    curve = []
    for x in xs:
        R = model(x)
        u = saddle(R)
        best = (R.energy(u * k, -u * k), u, -u)
        for start in ((1.0, -0.3), (0.3, -1.0)):
            r = minimize(lambda v, R=R: R.energy(v[0] * k, v[1] * k), start, method="Nelder-Mead",
                         options=dict(xatol=1e-8, fatol=1e-14 * abs(best[0]), maxiter=4000))
            if r.fun < best[0] - 1e-12 * abs(best[0]):
                best = (r.fun, r.x[0], r.x[1])
        curve.append(dict(x=float(x), a=float(best[1]), b=float(best[2])))
    return dict(xc=xc, k=k, curve=curve)


def strip_uniform(W, nu):
    """Uniform-curvature infinite +-45 strip (isotropic plies): minimizer (a, b, c) / k.

    Energy per area / (D k^2): 1/2 [(a + b)^2 - 2 (1 - nu)(a b - (c - 1)^2)]
    + (1 - nu^2) W^4 / 120 (a b - c^2)^2, W = w sqrt(k / t), natural curvature a pure twist k
    (principal +-k at +-45 deg); membrane strain of a narrow strip -K_G (y^2 - w^2 / 12) / 2.
    Twisted branch a = b = 0 loses stability at W^4 = 240 / (1 - nu)^3."""
    def f(v):
        a, b, c = v
        return (0.5 * ((a + b) ** 2 - 2 * (1 - nu) * (a * b - (c - 1) ** 2))
                + (1 - nu * nu) * W**4 / 120 * (a * b - c * c) ** 2)
    best = None
    for start in ((0.0, 0.0, 0.5), (0.8, 0.8, 0.8), (-0.8, -0.8, 0.8)):
        r = minimize(f, start, method="BFGS", options=dict(gtol=1e-12))
        if best is None or r.fun < best.fun - 1e-14:
            best = r
    a, b, c = best.x
    K = np.array([[a, c], [c, b]])
    ev = np.linalg.eigvalsh(K)
    return dict(W=W, a=a, b=b, c=c, k_big=float(ev[np.argmax(abs(ev))]),
                k_small=float(ev[np.argmin(abs(ev))]))


def strip_wc(nu):
    return 240.0 ** 0.25 * (1.0 - nu) ** -0.75


# -- simulation --------------------------------------------------------------------------------


def sim(scene, mesh=DEFAULT, keep_mesh=False, guess="linear"):
    sc = copy.deepcopy(scene)
    sc["mesh"] = mesh
    t0 = time.perf_counter()
    r = solver.simulate(sc, initial_guess=guess)
    out = dict(status=r.status, iterations=int(r.iterations),
               vertices=int(r.diagnostics["vertices"]), k1=float(r.summary.k1),
               k2=float(r.summary.k2), dir1_angle=float(r.summary.dir1_angle),
               time_s=time.perf_counter() - t0,
               load_steps=int(r.diagnostics.get("load_steps") or 0),
               plain_status=r.diagnostics.get("plain_newton_status"))
    if keep_mesh:
        d = r.to_dict()
        out["mesh"] = dict(vertices=d["mesh"]["vertices"], faces=d["mesh"]["faces"],
                           k1=d["fields"]["k1"], k2=d["fields"]["k2"])
    return out


def asym(k1, k2):
    """(|k_big| - |k_small|) / (|k_big| + |k_small|): 0 for a symmetric saddle, 1 a cylinder."""
    a, b = abs(k1), abs(k2)
    return abs(a - b) / max(a + b, 1e-300)


def fig5a(ts):
    rows = []
    for t in ts:
        iso_sc = bilayer_ribbon(thickness=t, shrinkage=EPS)
        iso = sim(iso_sc)
        iso_th = clt_geometric_curvature_x(reference_plies(iso_sc["plies"]))
        c1_sc = setup1(thickness=t)
        c1 = sim(c1_sc)
        c_clt = clt_geometric_curvature_x(reference_plies(c1_sc["plies"]))
        c_tim = timoshenko_curvature(EPS, t / 2, t / 2, CARBON_EPOXY["E1"], CARBON_EPOXY["E2"])
        c2 = sim(setup2(thickness=t), keep_mesh=True)
        # the same fibers, but pixel values alternating 0/180 and 90/-90 (checkerboard): the
        # pixel borders become mesh edges, so the mesh differs while the physics does not
        c2b = sim(setup2(thickness=t, pattern="checkerboard"))
        row = dict(t=t, iso=iso, iso_bare=1.5 * EPS / t, iso_theory=iso_th, carbon=c1,
                   carbon_clt=c_clt, carbon_timoshenko=c_tim, pixel=c2, pixel_borders=c2b)
        rows.append(row)
        log(f"  t={t:.2f} iso k1={iso['k1']:.5f} (th {iso_th:.5f}, bare {1.5 * EPS / t:.5f}) "
            f"carbon {c1['k1']:.5f} (CLT {c_clt:.5f}, Tim {c_tim:.5f}) pixel {c2['k1']:.5f} "
            f"borders {c2b['k1']:.5f} ({c2b['vertices']} v)")
    return rows


def fig5b(ts, widths):
    rows = []
    for w in widths:
        for t in ts:
            sc = setup3(thickness=t, width=w)
            r = sim(sc)
            k1c, k2c, angc = principal_curvatures_2d(
                clt_free_curvature(reference_plies(sc["plies"])))
            k = max(abs(k1c), abs(k2c))
            rows.append(dict(w=w, t=t, sim=r, clt_k1=float(k1c), clt_k2=float(k2c),
                             clt_angle=float(angc), param=w * w * k / t))
            log(f"  w={w} t={t:.2f} k1={r['k1']:.5f} k2={r['k2']:.5f} CLT +-{k:.5f} "
                f"w^2k/t={w * w * k / t:.2f} dir={r['dir1_angle']:.1f}")
    return rows


def fig7(angles, sides):
    rows = []
    for side in sides:
        for a in angles:
            sc = setup4(angle=a, side=side)
            r = sim(sc)
            k1c, k2c, angc = principal_curvatures_2d(
                clt_free_curvature(reference_plies(sc["plies"])))
            rows.append(dict(side=side, angle=a, sim=r, clt_k1=float(k1c), clt_k2=float(k2c),
                             clt_angle=float(angc)))
            log(f"  L={side} angle={a:5.1f} k1={r['k1']:+.5f} k2={r['k2']:+.5f} "
                f"dir={r['dir1_angle']:6.1f}  CLT {k1c:+.5f} {k2c:+.5f} dir={angc:6.1f}")
    return rows


CROSSPLY_MATS = {
    "isotropic nu=0.3": RESIN,
    "isotropic nu=0": isotropic(E, nu=0.0),
    "E1/E2=5": ORTHO5,
    "E1/E2=20": ORTHO20,
}
#: the values quoted in the issue (uniform-curvature Ritz)
CROSSPLY_QUOTED = {"isotropic nu=0.3": 7.07, "isotropic nu=0": 5.41, "E1/E2=5": 5.87,
                   "E1/E2=20": 5.78}


def onset(run, lo, hi, thresh=0.1, steps=6, extra=(0.1, 0.25, 0.5), known=()):
    """Bisection on x for asym > thresh, then points beyond it; fit asym^2 = c (x - x0).

    ``known``: samples already computed (dicts with ``x``), reused instead of rerun."""
    samples = {s["x"]: s for s in known}

    def f(x):
        if x not in samples:
            samples[x] = run(x)
        return samples[x]

    a_lo, a_hi = f(lo), f(hi)
    if not (a_lo["asym"] < thresh < a_hi["asym"]):
        return dict(bracket=None, x0=None, samples=sorted(samples.values(), key=lambda s: s["x"]))
    for _ in range(steps):
        mid = round(0.5 * (lo + hi), 6)
        if f(mid)["asym"] > thresh:
            hi = mid
        else:
            lo = mid
    for dx in extra:
        f(round(hi + dx, 6))
    pts = [(s["x"], s["asym"]) for s in samples.values() if thresh <= s["asym"] <= 0.6]
    x0 = None
    if len(pts) >= 2:
        xs, ds = np.array(pts).T
        c1, c0 = np.polyfit(xs, ds**2, 1)
        x0 = float(-c0 / c1) if c1 > 0 else None
    return dict(bracket=[lo, hi], x0=x0, samples=sorted(samples.values(), key=lambda s: s["x"]))


def crossply(mats, curve_xs, div=28, check_div=40):
    out = {}
    for name in mats:
        mat = CROSSPLY_MATS[name]
        t0 = time.perf_counter()
        rxs = list(np.arange(3.0, 10.01, 0.5)) if name == "isotropic nu=0.3" else ()
        ru = ritz_crossply(mat, "uniform", xs=rxs)
        rh = ritz_crossply(mat, "hyer", xs=rxs)
        log(f"  {name}: Ritz uniform x_c={ru['xc']:.3f}, Hyer 4-term x_c={rh['xc']:.3f} "
            f"({time.perf_counter() - t0:.0f}s)")

        def run(x, d=div, mat=mat):
            sc = crossply_square(x=x, material=mat)
            L, k = sc["surface"]["length"], clt_natural_curvature(sc["plies"])
            r = sim(sc, {"size": L / d})
            r.update(x=x, L=L, k=k, asym=asym(r["k1"], r["k2"]))
            log(f"    x={x:.4f} L={L:.3f} k1/k={r['k1'] / k:+.4f} k2/k={r['k2'] / k:+.4f} "
                f"asym={r['asym']:.3f} it={r['iterations']} {r['status']} {r['time_s']:.1f}s")
            return r

        curve = [run(x) for x in curve_xs] if name == "isotropic nu=0.3" else []
        on = onset(run, 4.5, 6.5, steps=5, known=curve)
        res = dict(ritz_uniform=ru, ritz_hyer=rh, onset=on, div=div)
        if name == "isotropic nu=0.3":
            res["curve"] = curve
            if check_div:
                log(f"    mesh check: L/{check_div}")
                res["onset_check"] = onset(lambda x: run(x, check_div), 5.5, 6.5, steps=4,
                                           extra=(0.1, 0.25))
                res["check_div"] = check_div
        out[name] = res
        log(f"  {name}: simulation onset bracket {on['bracket']}, x0 = {on['x0']}")
    return out


def finite_strain(epss, t=1.0, extra=((0.1, 0.2),)):
    rows = []
    for eps in epss:
        r = sim(bilayer_ribbon(thickness=t, shrinkage=eps))
        rows.append(dict(eps=eps, t=t, sim=r, ratio=r["k1"] * t / eps))
        log(f"  eps={eps:.3f} t={t} k t/eps={r['k1'] * t / eps:.4f} exact {bilayer_finite_strain(eps):.4f}"
            f" brief {bilayer_finite_strain_estimate(eps):.4f}")
    for eps, tt in extra:
        for mesh in (DEFAULT, {"preset": "accurate"}):
            r = sim(bilayer_ribbon(thickness=tt, shrinkage=eps), mesh)
            rows.append(dict(eps=eps, t=tt, sim=r, ratio=r["k1"] * tt / eps, mesh=mesh["preset"]))
            log(f"  eps={eps:.3f} t={tt} ({mesh['preset']}) k t/eps={r['k1'] * tt / eps:.4f}")
    return rows


def strips(curve_xs, aspect=4.0, div=12, checks=((6.0, 12), (4.0, 16))):
    """+-45 strips of width w = x sqrt(t/k), length aspect * w, mesh h = w / div."""
    def run(x, asp=aspect, d=div):
        sc = strip(x=x, aspect=asp)
        w, k = sc["surface"]["width"], clt_natural_curvature(sc["plies"])
        r = sim(sc, {"size": w / d})
        r.update(x=x, w=w, k=k, asym=asym(r["k1"], r["k2"]), aspect=asp, div=d)
        log(f"    x={x:.4f} w={w:.3f} L/w={asp} h=w/{d} k1/k={r['k1'] / k:+.4f} "
            f"k2/k={r['k2'] / k:+.4f} asym={r['asym']:.3f} dir={r['dir1_angle']:.1f} "
            f"it={r['iterations']} {r['status']} {r['time_s']:.1f}s")
        return r

    curve = [run(x) for x in curve_xs]
    on = onset(run, 4.0, 5.0, steps=4, known=curve)
    log(f"  strips: onset bracket {on['bracket']}, x0 = {on['x0']}")
    chk = {}
    if on["x0"] is not None:
        for asp, d in checks:  # one point either side of the onset, other length / mesh
            log(f"  check L/w={asp}, h=w/{d}")
            chk[f"{asp}:{d}"] = [run(round(on["x0"] + dx, 3), asp, d) for dx in (-0.25, 0.3)]
    starts = []
    for x, asp in ((4.1, 6.0), (8.0, 4.0)):  # the default start against the flat panel
        sc = strip(x=x, aspect=asp)
        w, k = sc["surface"]["width"], clt_natural_curvature(sc["plies"])
        for guess in ("linear", "flat"):
            r = sim(sc, {"size": w / div}, guess=guess)
            r.update(x=x, aspect=asp, start=guess, k1_k=r["k1"] / k, k2_k=r["k2"] / k)
            log(f"  start {guess}: x={x} L/w={asp}: {r['status']} {r['iterations']} it, "
                f"{r['load_steps']} load steps, {r['time_s']:.1f}s")
            starts.append(r)
    theory = [strip_uniform(x, 0.3) for x in np.linspace(1.0, 12.0, 111)]
    return dict(curve=curve, onset=on, checks=chk, aspect=aspect, div=div,
                theory=theory, wc=strip_wc(0.3), starts=starts)


# -- driver ------------------------------------------------------------------------------------

SECTIONS = ("fig5a", "fig5b", "fig7", "finite", "crossply", "strips")


def compute(quick=False, only=None, save=None):
    ts = [0.1, 0.2, 0.4, 0.7, 1.0] if quick else [round(0.1 * i, 1) for i in range(1, 11)]
    data = {}
    sections = dict(
        fig5a=lambda: fig5a(ts),
        fig5b=lambda: fig5b(ts, (4.0, 2.0) if not quick else (4.0,)),
        fig7=lambda: fig7(list(range(0, 91, 15 if quick else 10)) + ([] if quick else [45.0]),
                          (10.0,) if quick else (10.0, 2.0)),
        finite=lambda: finite_strain([0.01, 0.05, 0.1] if quick else
                                     [0.01, 0.02, 0.05, 0.1, 0.15, 0.2]),
        crossply=lambda: crossply(["isotropic nu=0.3"] if quick else list(CROSSPLY_MATS),
                                  [3.0, 5.0, 6.5, 8.0] if quick else
                                  [3.0, 4.0, 5.0, 5.5, 6.0, 6.5, 7.0, 8.0, 10.0],
                                  check_div=None if quick else 40),
        strips=lambda: strips([2.0, 4.0, 6.0] if quick else
                              [2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0],
                              checks=() if quick else ((6.0, 12), (4.0, 16))),
    )
    for name, fn in sections.items():
        if only and name not in only:
            continue
        log(f"\n== {name}")
        t0 = time.perf_counter()
        data[name] = fn()
        data.setdefault("timing", {})[name] = time.perf_counter() - t0
        log(f"== {name}: {time.perf_counter() - t0:.0f} s")
        if save is not None:
            save(name, data[name], data["timing"][name])
    data["quick"] = quick
    return data



# -- figures and markdown ----------------------------------------------------------------------


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _decorate(ax, xlabel, ylabel, title=None, *, legend=7, grid="major"):
    """Axis labels, an optional title, the legend and a light grid: every panel's finish."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=legend)
    ax.grid(alpha=0.3, which=grid)


def _save(fig, name):
    FIG.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG / name, dpi=110)
    _plt().close(fig)
    return f"figures/{name}"


def _p(x, d=2):
    """Percent, signed."""
    return f"{100 * x:+.{d}f} %"


def _table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def crossply_geo(K, e):
    """Principal curvatures of the natural state with the mid-surface stretch (axes x, y)."""
    return K[0] / (1 + 2 * e[0]), K[1] / (1 + 2 * e[1])


def render_fig5a(rows, md):
    plt = _plt()
    t = np.array([r["t"] for r in rows])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    tt = np.linspace(0.1, 1.0, 100)
    ax.plot(tt, 1.5 * EPS / tt, "k--", lw=1, label="Timoshenko 1.5 eps/t (equal isotropic plies)")
    ax.plot(t, [r["iso"]["k1"] for r in rows], "o", color="C2", mfc="none",
            label="setup 1, isotropic stiffness")
    ctim = [timoshenko_curvature(EPS, x / 2, x / 2, CARBON_EPOXY["E1"], CARBON_EPOXY["E2"])
            for x in tt]
    ax.plot(tt, ctim, "--", color="gray", lw=1, label="Timoshenko, n = E1/E2 (carbon)")
    ax.plot(t, [r["carbon"]["k1"] for r in rows], "s-", color="green", ms=5,
            label="setup 1, carbon_epoxy")
    ax.plot(t, [r["pixel"]["k1"] for r in rows], "x", color="blue", ms=8,
            label="setup 2 (pixels), carbon_epoxy")
    ax.plot(t, [r["pixel_borders"]["k1"] for r in rows], "+", color="C1", ms=10,
            label="setup 2, pixel borders as mesh edges")
    _decorate(ax, "thickness t [cm]",
              "principal curvature k1 [1/cm]", "Fig. 5a: curvature vs thickness (eps = 0.01)")
    bx.axhline(0, color="k", lw=0.5)
    bx.plot(t, [100 * (r["iso"]["k1"] / r["iso_bare"] - 1) for r in rows], "o-", color="C2",
            mfc="none", label="isotropic vs 1.5 eps/t")
    bx.plot(t, [100 * (r["iso"]["k1"] / r["iso_theory"] - 1) for r in rows], "o-", color="C0",
            label="isotropic vs finite-strain theory")
    bx.plot(t, [100 * (r["carbon"]["k1"] / r["carbon_clt"] - 1) for r in rows], "s-",
            color="green", label="carbon setup 1 vs CLT")
    bx.plot(t, [100 * (r["pixel"]["k1"] / r["carbon"]["k1"] - 1) for r in rows], "x-",
            color="blue", label="setup 2 vs setup 1")
    bx.plot(t, [100 * (r["pixel_borders"]["k1"] / r["carbon"]["k1"] - 1) for r in rows], "+-",
            color="C1", label="setup 2 (borders) vs setup 1")
    _decorate(bx, "thickness t [cm]", "difference [%]", "relative differences (default preset)")
    fig.tight_layout()
    f = _save(fig, "fig5a_curvature_vs_thickness.png")
    tab = []
    for r in rows:
        tab.append([f"{r['t']:.1f}", f"{r['iso']['k1']:.5f}", f"{r['iso_bare']:.5f}",
                    _p(r["iso"]["k1"] / r["iso_bare"] - 1),
                    f"{r['iso_theory']:.5f}", _p(r["iso"]["k1"] / r["iso_theory"] - 1, 3),
                    f"{r['carbon']['k1']:.5f}", f"{r['carbon_clt']:.5f}",
                    _p(r["carbon"]["k1"] / r["carbon_clt"] - 1, 3),
                    f"{r['carbon_timoshenko']:.5f}",
                    _p(r["pixel"]["k1"] / r["carbon"]["k1"] - 1, 3),
                    _p(r["pixel_borders"]["k1"] / r["carbon"]["k1"] - 1, 3)])
    iso_err = max(abs(r["iso"]["k1"] / r["iso_theory"] - 1) for r in rows)
    bare = [r["iso"]["k1"] / r["iso_bare"] - 1 for r in rows]
    c_err = max(abs(r["carbon"]["k1"] / r["carbon_clt"] - 1) for r in rows)
    px = max(abs(r["pixel"]["k1"] / r["carbon"]["k1"] - 1) for r in rows)
    pb = max(abs(r["pixel_borders"]["k1"] / r["carbon"]["k1"] - 1) for r in rows)
    nv = (rows[0]["pixel"]["vertices"], rows[0]["pixel_borders"]["vertices"])
    md += [
        "## Fig. 5a: curvature against thickness (setups 1 and 2)",
        "",
        f"![Fig 5a]({f})",
        "",
        "10 x 4 cm ribbon, two plies of t/2, bottom fibers 0 deg (passive), top fibers 90 deg "
        "shrinking eps = 0.01 across them (along x); default preset. Two materials: an "
        "isotropic-stiffness resin (E = 3500 MPa, nu = 0.3), for which Timoshenko's law for "
        "equal layers is k = 1.5 eps / t, and the `carbon_epoxy` preset of the examples "
        "(E1/E2 = 13.8), whose bottom ply is loaded along its fibers and top ply across, so "
        "the layers are not equally stiff along x and the equal-layer law does not apply: "
        "the reference is CLT (with Timoshenko's general bimetal formula, n = E1/E2, beside "
        "it; it ignores the plies' Poisson coupling and differs from CLT by 0.2 %). "
        "Setup 2 is setup 1 given as 4 x 10 pixel matrices of identical angles. Because "
        "borders between equal pixels are not region boundaries, its mesh is setup 1's and "
        "the result is identical; to test pixelization for real, the last column gives the "
        "top ply pixel values alternating 90/-90 and the bottom 0/180 in a checkerboard (the "
        "same fibers, but every pixel border becomes a constrained mesh edge: "
        f"{nv[1]} vertices instead of {nv[0]}).",
        "",
        "'Finite-strain theory' is this model's exact answer for the isotropic bilayer: CLT "
        "with the Green eigenstrain e = ((1 - eps)^2 - 1)/2 gives K = 1.5 |e| / t per "
        "reference length squared, and the mid-surface is stretched by the natural strain "
        "e/2, so the geometric curvature is K/(1 + e) = (1.5 eps / t)(1 - eps/2)/(1 - eps + "
        "eps^2/2), 0.50 % above 1.5 eps/t at eps = 0.01. The carbon CLT column includes the "
        "same stretch correction (K_xx / (1 + 2 eps*_xx)).",
        "",
        _table(["t [cm]", "iso k1", "1.5 eps/t", "diff", "finite-strain th.", "diff",
                "carbon k1", "CLT", "diff", "Timoshenko n=E1/E2", "setup 2 - 1",
                "setup 2 (borders) - 1"], tab),
        "",
        f"Largest differences over t = 0.1..1: isotropic vs finite-strain theory "
        f"{100 * iso_err:.3f} %, vs bare 1.5 eps/t {100 * min(bare):+.2f} .. "
        f"{100 * max(bare):+.2f} % (the finite-strain factor); carbon vs CLT "
        f"{100 * c_err:.3f} %; setup 2 vs setup 1 {100 * px:.3f} % (identical mesh) and "
        f"{100 * pb:.3f} % with every pixel border in the mesh. The curvature follows 1/t "
        "with no calibration factor (see 'The paper's statements' for the paper's 0.23).",
        "",
    ]
    return md


def render_fig6(rows, md):
    plt = _plt()
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ks = [np.asarray(r["pixel"]["mesh"]["k1"]) for r in rows]
    vmin = min(float(np.percentile(k, 2)) for k in ks)
    vmax = max(float(np.percentile(k, 98)) for k in ks)
    norm = colors.Normalize(vmin=vmin, vmax=vmax)
    cmap = plt.get_cmap("viridis")
    n = len(rows)
    ncol = 5 if n > 5 else n
    nrow = math.ceil(n / ncol)
    # one common box for all panels (true proportions, comparable shapes)
    ext = np.max([np.ptp(np.asarray(r["pixel"]["mesh"]["vertices"]), axis=0) for r in rows], axis=0)
    ext = np.maximum(ext, 0.05 * ext.max())
    fig = plt.figure(figsize=(3.2 * ncol, 1.9 * nrow + 0.5))
    for i, r in enumerate(rows):
        m = r["pixel"]["mesh"]
        V = np.asarray(m["vertices"])
        F = np.asarray(m["faces"])
        kf = np.asarray(m["k1"])[F].mean(axis=1)
        ax = fig.add_subplot(nrow, ncol, i + 1, projection="3d")
        P = V[F]
        nrm = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        shade = 0.55 + 0.45 * np.abs(nrm @ np.array([-0.4, -0.6, 0.7]) / 1.005)
        col = cmap(norm(kf))
        col[:, :3] *= shade[:, None]
        pc = Poly3DCollection(P, facecolors=col, edgecolor="none", linewidth=0,
                              antialiased=False)
        ax.add_collection3d(pc)
        c = 0.5 * (V.min(axis=0) + V.max(axis=0))
        ax.set_xlim(c[0] - ext[0] / 2, c[0] + ext[0] / 2)
        ax.set_ylim(c[1] - ext[1] / 2, c[1] + ext[1] / 2)
        ax.set_zlim(c[2] - ext[2] / 2, c[2] + ext[2] / 2)
        ax.set_box_aspect(tuple(ext), zoom=0.95)
        ax.view_init(elev=35, azim=-55)
        ax.set_axis_off()
        ax.set_title(f"t = {r['t']:.1f} cm: k1 = {r['pixel']['k1']:.4f}", fontsize=8, y=0.92)
    fig.subplots_adjust(left=0.0, right=0.9, top=0.9, bottom=0.0, wspace=0.0, hspace=0.0)
    cax = fig.add_axes([0.92, 0.15, 0.012, 0.7])
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax, label="k1 [1/cm]")
    fig.suptitle("Fig. 6: setup 2 (pixelized carbon_epoxy ribbon, eps = 0.01), "
                 "coloured by k1 (common scale)", fontsize=10)
    f = _save(fig, "fig6_setup2_surfaces.png")
    md += [
        "## Fig. 6: the setup-2 surfaces",
        "",
        f"![Fig 6]({f})",
        "",
        "The same runs as Fig. 5a (setup 2, carbon_epoxy), rendered headless from "
        "`result.mesh` with matplotlib `Poly3DCollection`, faces coloured by the per-vertex "
        "k1 field on one common scale (yellow = the most curved, t = 0.1 cm; dark = the "
        "least, t = 1 cm; the paper uses white and black), all panels in one box of true "
        "proportions. The ribbons are cylinders about the y axis; the thin ones roll through "
        f"{rows[0]['pixel']['k1'] * 10:.2f} rad over their 10 cm, the thick ones "
        f"{rows[-1]['pixel']['k1'] * 10:.3f} rad.",
        "",
    ]
    return md


def render_fig5b(rows, md):
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    widths = sorted({r["w"] for r in rows}, reverse=True)
    for j, w in enumerate(widths):
        rs = [r for r in rows if r["w"] == w]
        t = np.array([r["t"] for r in rs])
        if w == 4.0:
            ax.plot(t, [r["sim"]["k1"] for r in rs], "o-", color="C3", label="simulation k1")
            ax.plot(t, [-r["sim"]["k2"] for r in rs], "s-", color="C0", label="simulation -k2")
            ax.plot(t, [r["clt_k1"] for r in rs], "k--", lw=1, label="linear theory (CLT) +-k")
        p = np.array([r["param"] for r in rs])
        bx.semilogx(p, [r["sim"]["k1"] / r["clt_k1"] for r in rs], "o-" if j == 0 else "o:",
                    color="C3", mfc="none" if j else None, label=f"k1 / k_CLT, w = {w:g} cm")
        bx.semilogx(p, [r["sim"]["k2"] / r["clt_k2"] for r in rs], "s-" if j == 0 else "s:",
                    color="C0", mfc="none" if j else None, label=f"k2 / k2_CLT, w = {w:g} cm")
    _decorate(ax, "thickness t [cm]",
              "curvature [1/cm]", "Fig. 5b: setup 3, frustrated 10 x 4 cm ribbon", legend=8)
    bx.axhline(1, color="k", lw=0.5)
    _decorate(bx, "w^2 k / t   (k = CLT natural curvature, w = ribbon width)",
              "simulated / linear theory", "the gap is set by w^2 k / t (two widths collapse)", grid="both")
    fig.tight_layout()
    f = _save(fig, "fig5b_frustrated_ribbons.png")
    tab = []
    for r in sorted(rows, key=lambda r: (-r["w"], r["t"])):
        tab.append([f"{r['w']:g}", f"{r['t']:.1f}", f"{r['param']:.2f}", f"{r['sim']['k1']:.5f}",
                    f"{r['sim']['k2']:.5f}", f"{r['clt_k1']:.5f}",
                    _p(r["sim"]["k1"] / r["clt_k1"] - 1, 1), _p(r["sim"]["k2"] / r["clt_k2"] - 1, 1),
                    f"{r['sim']['dir1_angle']:.1f}"])
    r4 = [r for r in rows if r["w"] == 4.0]
    thin = r4[0]
    bad = [r["param"] for r in rows if max(abs(r["sim"]["k1"] / r["clt_k1"] - 1),
                                           abs(r["sim"]["k2"] / r["clt_k2"] - 1)) > 0.01]
    p_ok = max([r["param"] for r in rows if not bad or r["param"] < min(bad)], default=0.0)
    md += [
        "## Fig. 5b: frustrated ribbons (setup 3)",
        "",
        f"![Fig 5b]({f})",
        "",
        "Setup 1 with both plies active: 0/90 carbon_epoxy plies, each shrinking 1 % across "
        "its fibers. The top ply wants to bend the ribbon about y, the bottom one about x "
        "with the opposite sign, so the natural (CLT) curvature is a saddle, k_xx = -k_yy = "
        "k. A saddle has Gaussian curvature -k^2, which a flat sheet cannot take without "
        "stretching its mid-surface (Gauss's theorema egregium): the ribbon must trade "
        "bending energy against stretching energy, and the trade depends on its size. For a "
        "strip of width w with curvatures of order k, the stretching needed scales as "
        "E t (w^2 k^2)^2 per area, the bending as E t^3 k^2, so the ratio is (w^2 k / t)^2. "
        "For w^2 k / t << 1 the ribbon takes the natural saddle (linear theory holds); for "
        "w^2 k / t >> 1 it becomes nearly developable (one curvature survives, the other "
        "collapses). Right panel: the 2 cm and 4 cm ribbons fall on one curve of w^2 k / t, "
        "which confirms that the gap is this geometric incompatibility, not a modelling "
        "error; 'latent energy' is the stretching and bending energy locked in. Linear "
        f"theory is reached within 1 % for w^2 k / t <= {p_ok:.2f} (the small residual above "
        "CLT at large t is the finite-strain stretch factor, ~0.5 %). On the wide side the "
        "curvature along the ribbon's length (k1, dir1 = 0) survives and the one across its "
        "width collapses.",
        "",
        f"At the paper's thinnest ribbon (t = 0.1, w^2 k / t = {thin['param']:.1f}) k1 is "
        f"{_p(thin['sim']['k1'] / thin['clt_k1'] - 1, 0)} and k2 "
        f"{_p(thin['sim']['k2'] / thin['clt_k2'] - 1, 0)} off linear theory. "
        "Default preset; dir1 is the direction of k1 in the flat panel (0 = along the "
        "ribbon).",
        "",
        _table(["w [cm]", "t [cm]", "w^2 k / t", "k1", "k2", "CLT k (+-)", "k1 vs CLT",
                "k2 vs CLT", "dir1 [deg]"], tab),
        "",
    ]
    return md


def _sin_fit(rows):
    """Compare k(theta)/k(90) with sin(theta/2)/sin(45) and sin(theta)."""
    out = []
    r90 = next(r for r in rows if r["angle"] == 90)
    for r in rows:
        th = math.radians(r["angle"])
        out.append(dict(angle=r["angle"], sim=r["sim"]["k1"] / r90["sim"]["k1"],
                        clt=r["clt_k1"] / r90["clt_k1"],
                        half=math.sin(th / 2) / math.sin(math.pi / 4), sin=math.sin(th)))
    return out


def _unwrap(d, theta):
    """Axial angle d (mod 180) as the representative nearest to 135 + theta/2."""
    ref = 135.0 + theta / 2.0
    return ref + ((d - ref + 90.0) % 180.0 - 90.0)


def render_fig7(rows, md):
    plt = _plt()
    sides = sorted({r["side"] for r in rows}, reverse=True)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    big = [r for r in rows if r["side"] == sides[0]]
    big.sort(key=lambda r: r["angle"])
    ath = np.linspace(0, 90, 91)
    kc = []
    dc = []
    for x in ath:
        pl = reference_plies(setup4(angle=x)["plies"])
        k1c, k2c, angc = principal_curvatures_2d(clt_free_curvature(pl))
        kc.append((k1c, k2c))
        dc.append(angc)
    kc = np.array(kc)
    ax.plot(ath, kc[:, 0], "k--", lw=1, label="CLT k1, k2")
    ax.plot(ath, kc[:, 1], "k--", lw=1)
    k90 = kc[-1, 0]
    ax.plot(ath, k90 * np.sin(np.radians(ath) / 2) / math.sin(math.pi / 4), ":", color="C1",
            label="paper's sin(theta/2), scaled at 90")
    iso = []
    for x in ath:
        pl = reference_plies(setup4(angle=x, material=RESIN)["plies"])
        iso.append(principal_curvatures_2d(clt_free_curvature(pl))[0])
    ax.plot(ath, np.array(iso) * k90 / iso[-1], "-.", color="gray", lw=1,
            label="isotropic-stiffness CLT (= sin theta), scaled")
    for side, mk, col in zip(sides, ("o", "^"), ("C3", "C0"), strict=False):
        rs = sorted([r for r in rows if r["side"] == side], key=lambda r: r["angle"])
        aa = [r["angle"] for r in rs]
        ax.plot(aa, [r["sim"]["k1"] for r in rs], mk + "-", color=col, ms=5,
                label=f"simulation, {side:g} x {side:g} cm")
        ax.plot(aa, [r["sim"]["k2"] for r in rs], mk + "-", color=col, ms=5, mfc="none")
        keep = [r for r in rs if r["angle"] > 0]
        bx.plot([r["angle"] for r in keep], [_unwrap(r["sim"]["dir1_angle"], r["angle"])
                                             for r in keep],
                mk, color=col, ms=6, mfc="none", label=f"simulation, {side:g} x {side:g} cm")
    bx.plot(ath[1:], [_unwrap(d, x) for d, x in zip(dc[1:], ath[1:], strict=True)], "k--",
            lw=1, label="CLT dir1")
    bx.plot(ath, 135 + ath / 2, ":", color="gray", lw=1,
            label="theta/2 + 135: 45 deg from the fibers' bisector")
    _decorate(ax, "top fiber angle theta [deg] (bottom 0 deg)",
              "principal curvatures k1 > 0 > k2 [1/cm]", "Fig. 7: setup 4, carbon_epoxy, t = 0.4 cm, both plies 1 %")
    _decorate(bx, "top fiber angle theta [deg]",
              "dir1 in the flat panel [deg]", "principal direction of k1")
    fig.tight_layout()
    f = _save(fig, "fig7_setup4_angle.png")
    tab = []
    for r in sorted(rows, key=lambda r: (-r["side"], r["angle"])):
        s = r["sim"]
        big_c = max(abs(r["clt_k1"]), abs(r["clt_k2"]))
        err = (max(abs(s["k1"] - r["clt_k1"]), abs(s["k2"] - r["clt_k2"])) / big_c
               if big_c > 0 else float("nan"))
        dd = angle_diff(s["dir1_angle"], r["clt_angle"]) if big_c > 0 else float("nan")
        tab.append([f"{r['side']:g}", f"{r['angle']:g}", f"{s['k1']:+.5f}", f"{s['k2']:+.5f}",
                    f"{s['dir1_angle']:.1f}", f"{r['clt_k1']:+.5f}", f"{r['clt_k2']:+.5f}",
                    f"{r['clt_angle']:.1f}", "-" if big_c == 0 else f"{100 * err:.1f} %",
                    "-" if big_c == 0 else f"{dd:.1f}",
                    f"{r['side'] ** 2 * big_c / 0.4:.2f}"])
    sf = _sin_fit(big)
    stab = [[f"{x['angle']:g}", f"{x['sim']:.3f}", f"{x['clt']:.3f}", f"{x['sin']:.3f}",
             f"{x['half']:.3f}"] for x in sf if x["angle"] in (10, 20, 30, 45, 60, 70, 80, 90)]
    at45 = next(x for x in sf if x["angle"] == 45)
    r45 = next(r for r in big if r["angle"] == 45)
    md += [
        "## Fig. 7: setup 4, curvature and direction against the top fiber angle",
        "",
        f"![Fig 7]({f})",
        "",
        "10 x 10 cm plate, carbon_epoxy, two 0.2 cm plies both shrinking 1 % across their "
        "fibers, bottom fibers at 0 deg, top at theta; default preset. The natural curvature "
        "is a saddle (k1 > 0 > k2, nearly equal magnitudes) whose directions turn with theta. "
        f"The 10 cm plate has L^2 k / t up to {100 * max(abs(r['clt_k1']) for r in big) / 0.4:.1f}: "
        "the saddle is incompatible (Gaussian curvature), the plate is beyond the "
        "small-deflection regime and its curvature stays "
        f"{100 * (1 - r45['sim']['k1'] / r45['clt_k1']):.0f} % below CLT at 45 deg. A 2 x 2 cm plate "
        "(L^2 k / t < 0.25) is run beside it to show that the simulation reaches CLT where "
        "linear theory holds (within ~1 %, the finite-strain stretch factor). Directions "
        "agree with CLT within a degree for both sizes.",
        "",
        _table(["L [cm]", "theta", "k1", "k2", "dir1", "CLT k1", "CLT k2", "CLT dir1",
                "err vs CLT", "dir diff", "L^2 k/t"], tab),
        "",
        "Shape of k(theta): k1(theta)/k1(90), simulation (10 cm) and CLT, against sin(theta) "
        "and the paper's sin(theta/2) (both normalised at 90 deg):",
        "",
        _table(["theta", "simulation", "CLT", "sin theta", "sin(theta/2)/sin 45"], stab),
        "",
        f"At 45 deg: simulation {at45['sim']:.3f}, CLT {at45['clt']:.3f}, sin theta "
        f"{at45['sin']:.3f}, sin(theta/2)/sin 45 {at45['half']:.3f}. For plies of equal "
        "isotropic stiffness CLT gives exactly k = 1.5 eps sin(theta) / t: the difference of "
        "the two ply eigenstrain tensors, eps (n_top n_top - n_bot n_bot), has principal "
        "values +-eps sin(theta); its principal axes lie at 45 deg to the bisector of the two "
        "fiber directions, so dir1 = theta/2 + 135 deg (mod 180) turns as theta/2, which "
        "the carbon plate follows within a degree (right panel). The carbon plies' anisotropic "
        "stiffness makes k rise faster than sin(theta) at small angles (measured in the "
        "table: CLT and simulation alike). "
        "Neither is sin(theta/2): the half angle belongs to the direction, not the "
        "magnitude.",
        "",
    ]
    return md


def render_crossply(res, md):
    plt = _plt()
    iso = res.get("isotropic nu=0.3")
    f = None
    if iso and "curve" in iso:
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
        cur = iso["curve"]
        x = [c["x"] for c in cur]
        ax.plot(x, [min(abs(c["k1"]), abs(c["k2"])) / max(abs(c["k1"]), abs(c["k2"]))
                    for c in cur], "o-", color="C3", label="simulation")
        samp = iso["onset"]["samples"]
        ax.plot([s["x"] for s in samp], [min(abs(s["k1"]), abs(s["k2"])) /
                                        max(abs(s["k1"]), abs(s["k2"])) for s in samp],
                ".", color="C3", ms=4)
        for key, col, lab in (("ritz_uniform", "k", "uniform-curvature Ritz"),
                              ("ritz_hyer", "C0", "Hyer 4-term Ritz")):
            rc = iso[key]["curve"]
            if rc:
                ax.plot([c["x"] for c in rc], [min(abs(c["a"]), abs(c["b"])) /
                                               max(abs(c["a"]), abs(c["b"])) for c in rc],
                        "--", color=col, label=lab)
                bx.plot([c["x"] for c in rc], [max(abs(c["a"]), abs(c["b"])) for c in rc],
                        "--", color=col, label=f"{lab}, |k_big|/k")
                bx.plot([c["x"] for c in rc], [min(abs(c["a"]), abs(c["b"])) for c in rc],
                        ":", color=col, label=f"{lab}, |k_small|/k")
            ax.axvline(iso[key]["xc"], color=col, lw=0.8, ls=":")
        if iso["onset"]["x0"]:
            ax.axvline(iso["onset"]["x0"], color="C3", lw=0.8, ls=":")
        bx.plot(x, [max(abs(c["k1"]), abs(c["k2"])) / c["k"] for c in cur], "o-", color="C3",
                label="simulation |k_big|/k")
        bx.plot(x, [min(abs(c["k1"]), abs(c["k2"])) / c["k"] for c in cur], "s-", color="C3",
                mfc="none", label="simulation |k_small|/k")
        _decorate(ax, "L sqrt(k / t)   (L side, k linear-theory curvature, t thickness)",
                  "|k_small| / |k_big|  (1 = saddle, 0 = cylinder)", "[0/90] square, isotropic plies nu = 0.3: saddle -> cylinder")
        _decorate(bx, "L sqrt(k / t)", "principal curvature / k", "magnitudes", legend=6)
        fig.tight_layout()
        f = _save(fig, "crossply_transition.png")
    tab = []
    for name, r in res.items():
        on = r["onset"]
        xu, xh = r["ritz_uniform"]["xc"], r["ritz_hyer"]["xc"]
        x0 = on["x0"]
        br = on["bracket"]
        tab.append([name, f"{CROSSPLY_QUOTED[name]:.2f}", f"{xu:.3f}", f"{xh:.3f}",
                    _p(xh / xu - 1, 1),
                    "-" if br is None else f"{br[0]:.3f} .. {br[1]:.3f}",
                    "-" if x0 is None else f"{x0:.3f}",
                    "-" if x0 is None else _p(x0 / xu - 1, 1),
                    "-" if x0 is None else _p(x0 / xh - 1, 1)])
    chk = ""
    if iso and "onset_check" in iso:
        c = iso["onset_check"]
        chk = (f"Mesh check (isotropic nu = 0.3): with h = L/{iso['check_div']} instead of "
               f"L/{iso['div']} the onset bracket is {c['bracket'][0]:.3f} .. "
               f"{c['bracket'][1]:.3f} and the extrapolated bifurcation "
               f"{c['x0']:.3f} (vs {iso['onset']['x0']:.3f}).")
    shifts = {n: r["onset"]["x0"] / r["ritz_uniform"]["xc"] - 1 for n, r in res.items()
              if r["onset"]["x0"]}
    hyer = {n: r["ritz_hyer"]["xc"] / r["ritz_uniform"]["xc"] - 1 for n, r in res.items()}
    vs_h = {n: r["onset"]["x0"] / r["ritz_hyer"]["xc"] - 1 for n, r in res.items()
            if r["onset"]["x0"]}
    # setup 4 (carbon cross-ply, 10 cm, t = 0.4) on the same axis
    k4 = clt_natural_curvature(crossply_square(side=10.0, thickness=0.4,
                                               material="carbon_epoxy")["plies"])
    x4 = 10.0 * math.sqrt(k4 / 0.4)
    amp = ""
    if iso and "curve" in iso:
        c5 = [c for c in iso["curve"] if abs(c["x"] - 5.0) < 1e-9]
        r5 = [c for c in iso["ritz_uniform"]["curve"] if abs(c["x"] - 5.0) < 1e-9]
        if c5 and r5:
            amp = (f" Below the transition the saddle is already far below k: at "
                   f"L sqrt(k/t) = 5, |k1| = {abs(c5[0]['k1']) / c5[0]['k']:.2f} k in the "
                   f"simulation and {abs(r5[0]['a']):.2f} k in the uniform model.")
    concl = (
        "Edge boundary layers: the simulation's bifurcation comes "
        + ", ".join(f"{100 * -v:.0f} %" for v in shifts.values())
        + " earlier than the uniform-curvature Ritz value ("
        + ", ".join(shifts) + "). The uniform model forbids the curvature to vary over the "
        "plate; the real plate relaxes toward its natural curvature in boundary layers of "
        "width ~ sqrt(t/k) along the free edges, which changes the energy balance of the "
        "two branches and lets the saddle lose stability at a smaller plate. Hyer's 4-term "
        "field bifurcates " + ", ".join(f"{100 * -v:.0f} %" for v in hyer.values())
        + " earlier than the uniform model: about 15 % for isotropic plies as quoted, and "
        "the simulation is then within " + ", ".join(f"{100 * v:+.0f} %" for v in vs_h.values())
        + " of it; for orthotropic plies its in-plane field (shear-free, the same for every "
        "material) is too crude and it bifurcates far too early."
        + amp + f" The paper's setup-4 squares sit at L sqrt(k/t) = {x4:.2f} (k at theta = 90 "
        "deg), well below the transition: they are saddles, partially relaxed (Fig. 7)."
    )
    md += [
        "## Geometric nonlinearity: cross-ply squares, saddle to cylinder (Hyer 1981)",
        "",
    ] + ([f"![cross-ply transition]({f})", ""] if f else []) + [
        "Free [0/90] square plates of side L, t = 0.2 cm, both plies shrinking 1 % across "
        "their fibers: the natural curvature is a saddle k_xx = -k_yy = k (k from CLT). "
        "Small plates take the saddle; past a critical L sqrt(k/t) the saddle becomes "
        "unstable and the plate snaps to one of two near-cylinders (a pitchfork "
        "bifurcation; the two cylinders are the bistable states of unsymmetric laminates). "
        "Columns: the value quoted in the issue; this script's uniform-curvature "
        "Rayleigh-Ritz (w = (a x^2 + b y^2)/2 with the in-plane problem solved in complete "
        "polynomials of degree 10, 24 x 24 Gauss points, von Karman strains, CLT energy, the bifurcation where the "
        "condensed energy's curvature along the antisymmetric mode (1, 1) vanishes on the "
        "saddle branch b = -a); Hyer's 4-term field (same curvature, in-plane strains "
        "(c - a b y^2/4, d - a b x^2/4, 0)); and the simulation. The simulation's onset is "
        "found by bisection on the asymmetry (|k_big| - |k_small|)/(|k_big| + |k_small|) of "
        "the interior medians crossing 0.1, then the bifurcation point x0 by fitting "
        "asymmetry^2 = c (x - x0) to the points with asymmetry 0.1 .. 0.6 (a supercritical "
        "pitchfork grows as sqrt(x - x0)). Mesh h = L/28 (about 1050 vertices). Materials "
        "'E1/E2 = 5, 20' have E2 = 3500/ratio MPa, G12 = E2/2.6, nu12 = 0.3 (that reproduces "
        "the issue's 5.87 and 5.78).",
        "",
        _table(["plies", "quoted", "uniform Ritz", "Hyer 4-term", "Hyer vs uniform",
                "simulation onset (asym 0.1)", "simulation x0", "sim vs uniform",
                "sim vs Hyer"], tab),
        "",
        chk,
        "",
        concl,
        "",
    ]
    return md


def render_finite(rows, md):
    plt = _plt()
    main = [r for r in rows if "mesh" not in r]
    extra = [r for r in rows if "mesh" in r]
    e = np.array([r["eps"] for r in main])
    ee = np.linspace(0.0, max(e) * 1.02, 100)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(ee, 1.5 + 0 * ee, "k:", lw=1, label="Timoshenko (small strain) 1.5")
    ax.plot(ee, bilayer_finite_strain_estimate(ee), "--", color="gray", lw=1, label="1.5 / (1 - eps/2)")
    ax.plot(ee, bilayer_finite_strain(ee), "k-", lw=1,
            label="model exact: 1.5 (1 - eps/2) / (1 - eps + eps^2/2)")
    ax.plot(e, [r["ratio"] for r in main], "o", color="C3", label=f"simulation, t = {main[0]['t']:g} cm")
    _decorate(ax, "shrinkage eps of the top ply",
              "k t / eps", "Finite strain: setup 1, isotropic stiffness")
    fig.tight_layout()
    f = _save(fig, "finite_strain.png")
    tab = [[f"{r['eps']:.2f}", f"{r['t']:g}", r.get("mesh", "default"), f"{r['ratio']:.4f}",
            f"{bilayer_finite_strain(r['eps']):.4f}", _p(r["ratio"] / bilayer_finite_strain(r["eps"]) - 1, 2),
            f"{1.5 / (1 - r['eps'] / 2):.4f}", _p(r["ratio"] / (1.5 / (1 - r['eps'] / 2)) - 1, 2),
            _p(r["ratio"] / 1.5 - 1, 1), f"{r['sim']['k1'] * 10:.2f}"] for r in main + extra]
    r10 = next(r for r in main if abs(r["eps"] - 0.1) < 1e-9)
    md += [
        "## Finite strain: 10 % shrinkage",
        "",
        f"![finite strain]({f})",
        "",
        "Setup 1 with the isotropic-stiffness resin. Timoshenko's 1.5 is a small-strain "
        "result. This model's eigenstrain is the Green strain of the stretch 1 - eps and its "
        "curvature is measured on the deformed (shrunk) mid-surface, so its exact answer is "
        "k t / eps = 1.5 (1 - eps/2) / (1 - eps + eps^2/2), which agrees with the issue's "
        "1.5 / (1 - eps/2) to second order (they differ by eps^2/4 relative: 0.27 % at "
        "eps = 0.1). Both are 'about 1.58' at 10 %. "
        f"At eps = 0.1 the simulation gives k t / eps = {r10['ratio']:.4f} "
        f"({_p(r10['ratio'] / 1.5 - 1, 1)} above Timoshenko). The last column is the rolled "
        "angle over the 10 cm length: the thin ribbon at 10 % rolls through more than a "
        "full turn, and the mesh must then resolve the radius (k h << 1): at t = 0.2 the "
        "default preset (k h = 0.21) is 2.5 % high, the accurate preset 0.7 %.",
        "",
        _table(["eps", "t [cm]", "mesh", "k t/eps (sim)", "model exact", "diff",
                "1.5/(1-eps/2)", "diff", "vs 1.5", "k L [rad]"], tab),
        "",
    ]
    return md


def render_strips(res, md):
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    th = res["theory"]
    W = [x["W"] for x in th]
    ax.plot(W, [abs(x["k_small"]) / abs(x["k_big"]) for x in th], "k--", lw=1,
            label="uniform-curvature theory (infinite strip)")
    bx.plot(W, [abs(x["k_big"]) for x in th], "k--", lw=1, label="theory |k_big|/k")
    bx.plot(W, [abs(x["k_small"]) for x in th], "k:", lw=1, label="theory |k_small|/k")
    cur = res["curve"]
    allpts = sorted({s["x"]: s for s in cur + res["onset"]["samples"]}.values(),
                    key=lambda s: s["x"])
    ax.plot([c["x"] for c in allpts], [min(abs(c["k1"]), abs(c["k2"])) /
                                      max(abs(c["k1"]), abs(c["k2"])) for c in allpts],
            "o-", color="C3", label=f"simulation, L = {res['aspect']:g} w, h = w/{res['div']}")
    bx.plot([c["x"] for c in allpts], [max(abs(c["k1"]), abs(c["k2"])) / c["k"] for c in allpts],
            "o-", color="C3", label="simulation |k_big|/k")
    bx.plot([c["x"] for c in allpts], [min(abs(c["k1"]), abs(c["k2"])) / c["k"] for c in allpts],
            "s-", color="C3", mfc="none", label="simulation |k_small|/k")
    ax.axvline(res["wc"], color="k", lw=0.8, ls=":")
    if res["onset"]["x0"]:
        ax.axvline(res["onset"]["x0"], color="C3", lw=0.8, ls=":")
    _decorate(ax, "w sqrt(k / t)",
              "|k_small| / |k_big|  (1 = twisted saddle, 0 = coil)", "+-45 strips (isotropic plies, nu = 0.3): narrow twist, wide coil")
    _decorate(bx, "w sqrt(k / t)", "principal curvature / k")
    fig.tight_layout()
    f = _save(fig, "strips_twist_coil.png")
    tab = [[f"{c['x']:.3f}", f"{c['w']:.2f}", f"{c['k1'] / c['k']:+.3f}",
            f"{c['k2'] / c['k']:+.3f}", f"{c['asym']:.3f}", f"{c['dir1_angle']:.1f}",
            c["vertices"], c["iterations"]] for c in allpts]
    on = res["onset"]
    chk = [[f"L = {res['aspect']:g} w, h = w/{res['div']} (bisection)",
            "-" if on["bracket"] is None else f"{on['bracket'][0]:.3f} .. {on['bracket'][1]:.3f}",
            "-" if on["x0"] is None else f"{on['x0']:.3f}", "", ""]]
    for key, pair in res["checks"].items():
        asp, d = key.split(":")
        chk.append([f"L = {float(asp):g} w, h = w/{d} (one point either side)", "", "",
                    f"x = {pair[0]['x']:.3f}: asym {pair[0]['asym']:.3f}, "
                    f"{pair[0]['iterations']} it, {pair[0]['status']}",
                    f"x = {pair[1]['x']:.3f}: asym {pair[1]['asym']:.3f}, "
                    f"{pair[1]['iterations']} it, {pair[1]['status']}"])
    x0 = on["x0"]
    shift = "" if x0 is None else (
        f"The simulation puts the transition at w sqrt(k/t) = {x0:.2f} (extrapolated "
        f"bifurcation; onset bracket {on['bracket'][0]:.3f} .. {on['bracket'][1]:.3f}), "
        f"{100 * (1 - x0 / res['wc']):.0f} % below the uniform-curvature value "
        f"{res['wc']:.2f}: as for the cross-ply squares, the free edges' boundary layers "
        "(width ~ sqrt(t/k)), where the curvature is not uniform, change the energy "
        "balance of the twisted and the coiled branch, and the finite length (L = 4 w) adds "
        "end effects; the checks below change the length and the mesh.")
    md += [
        "## Narrow twist, wide coil: +-45 strips (Armon et al. 2011)",
        "",
        f"![strips]({f})",
        "",
        "Strips of width w and length L = 4 w, t = 0.2 cm, two plies of the isotropic-stiffness "
        "resin with fibers at -45 and +45 deg, each shrinking 1 % across its fibers: the "
        "natural curvature is a saddle with principal curvatures +-k along the diagonals (a "
        "pure twist k in strip axes). Narrow strips take the saddle and twist into a "
        "helicoid (k1 = -k2, directions at 45 deg); wide strips keep one principal curvature "
        "and coil into a helix (k2 -> 0). The uniform-curvature theory of a long strip (energy "
        "per area 1/2 [(a + b)^2 - 2 (1 - nu)(a b - (c - 1)^2)] + (1 - nu^2) W^4 / 120 (a b - "
        "c^2)^2 in units of D k^2, W = w sqrt(k/t); the membrane term is the narrow-strip "
        "stretching -K_G (y^2 - w^2/12)/2) loses the twisted branch at W^4 = 240/(1 - nu)^3, "
        f"W_c = {res['wc']:.3f} for nu = 0.3 (minimised numerically here: the dashed curve), "
        "where the twist has dropped to (1 - nu)/2 = 0.35 k.",
        "",
        shift,
        "",
        _table(["run", "onset bracket (asym 0.1)", "extrapolated bifurcation x0", "below",
                "above"], chk),
        "",
        _table(["w sqrt(k/t)", "w [cm]", "k1/k", "k2/k", "asym", "dir1", "vertices",
                "iterations"], tab),
        "",
    ]
    return md



def render_bench(bench, md):
    info = bench["info"]
    md += [
        "## Accuracy against time (bench/accuracy_vs_time.py)",
        "",
        "![Pareto](figures/pareto.png)",
        "",
        f"From `bench/accuracy_vs_time.py{' --quick' if info.get('quick') else ''}` "
        f"({info.get('cpus')} cores, load average "
        f"{', '.join(f'{x:.1f}' for x in info.get('load_average') or [])}, CHOLMOD "
        f"{info.get('cholmod')}). Mesh sizes are h = fraction * sqrt(area) (the presets' "
        "measure), the reference ('finest') run uses "
        f"h = sqrt(area)/{1 / info['ref_fraction']:.0f} at the tightest tolerance. Error = "
        "max(|dk1|, |dk2|) / max|k_ref| of the interior medians. Times are wall-clock seconds "
        "of one `simulate` call on a shared machine: compare ratios, not absolute values.",
        "",
        "### Presets on the bilayer ribbons (setup 1, isotropic stiffness, t = 0.2; eps = 0.01 "
        "and the rolled one at 0.1)",
        "",
        "`bound` is what set the edge size: the area, the width, or the curvature (k h at most "
        "0.25 / 0.16 / 0.08).",
        "",
    ]
    pr = bench["presets"]
    md += [_table(["case", "preset", "h [cm]", "bound", "vertices", "iterations", "k1",
                   "error (finite-strain th.)", "error vs bare 1.5 eps/t", "target",
                   "met (finite-strain / bare)", "median time [s]", "x preview", "fastest [s]",
                   "x preview"],
                  [[r.get("case", "timoshenko_ribbon"), r["preset"], f"{r['mesh']:.4f}",
                    r.get("size_bound", "area"), r["vertices"], r["iterations"],
                    f"{r['k1']:.6f}", f"{100 * r['error']:.4f} %",
                    f"{100 * r['error_vs_bare_timoshenko']:.3f} %", f"{100 * r['target']:g} %",
                    ("yes" if r["meets_target"] else "NO") + " / "
                    + ("yes" if r["meets_target_bare"] else "NO"), f"{r['time_s']:.2f}",
                    f"{r['time_vs_preview']:.1f}", f"{r.get('time_min_s', r['time_s']):.2f}",
                    f"{r.get('time_min_vs_preview', r['time_vs_preview']):.1f}"] for r in pr]),
           ""]
    if bench.get("target_error"):
        md += ["### `mesh.target_error` on the ribbons", "",
               "True error against finite-strain Timoshenko, the Richardson estimate of the "
               "last two solves, and every solve's vertex count.", "",
               _table(["case", "target", "true error", "estimate", "met", "true < target",
                       "solves", "vertices", "iterations", "time [s]"],
                      [[r["case"], f"{100 * r['target']:g} %", f"{100 * r['error']:.3g} %",
                        "-" if r["estimate"] is None else f"{100 * r['estimate']:.3g} %",
                        "yes" if r["met"] else "no", "yes" if r["below_target"] else "NO",
                        r["solves"], " / ".join(map(str, r["vertices"])),
                        " / ".join(map(str, r["iterations"])), f"{r['time_s']:.2f}"]
                       for r in bench["target_error"]]), ""]
    tols = sorted({r["tolerance"] for r in bench["rows"]}, reverse=True)
    sweep = []
    for case in dict.fromkeys(r["case"] for r in bench["rows"]):
        for f in sorted({r["fraction"] for r in bench["rows"] if r["case"] == case},
                        reverse=True):
            rs = {r["tolerance"]: r for r in bench["rows"]
                  if r["case"] == case and r["fraction"] == f}
            any_r = next(iter(rs.values()))
            row = [case, f"1/{1 / f:.0f}", f"{any_r['mesh']:.4f}", any_r["vertices"]]
            for tol in tols:
                r = rs.get(tol)
                row.append("-" if r is None else
                           f"{r['iterations']} / {r['time_s']:.2f} / "
                           + ("-" if r["error"] is None else f"{r['error']:.2e}") + " / "
                           + f"{r['error_vs_finest']:.2e}")
            sweep.append(row)
    md += ["### Sweep", "",
           "Each cell: Newton iterations / wall time [s] / error vs theory / error vs the "
           "finest run ('-': no theory applies).", "",
           _table(["case", "h/sqrt(A)", "h [cm]", "vertices"] + [f"tol {t:.0e}" for t in tols],
                  sweep), ""]
    md += ["Against the bare 1.5 eps / t the accurate preset misses its 0.5 % target only by "
           "the finite-strain factor (1 - eps/2) / (1 - eps + eps^2/2) - 1 = 0.500 %, which no "
           "mesh removes; against the model's exact (finite-strain) value every preset meets "
           "its target by a factor of 50 or more on this ribbon. See the preset study below "
           "for the other cases.", ""]
    md += ["### Observed order of convergence in h (tightest tolerance)", "",
           "Least-squares slope of log(error) against log(h) over all swept sizes "
           "(errors below 1e-6 are at the tolerance / round-off floor and excluded). The "
           "small-deflection CLT plate shows no discretization error at all: its error "
           "against CLT is the finite-strain floor (about 2 eps = 2e-6) on every mesh, since "
           "uniform curvature is represented exactly by the elements (a patch test). "
           "Setup 4's and setup 3's interior medians carry a mesh-to-mesh noise of a few "
           "0.1 % on the coarse meshes (e.g. setup 3 at h/sqrt(A) = 1/32 is worse than at 1/24), "
           "so their slopes are rough.", "",
           _table(["case", "against", "order", "errors, coarse to fine"],
                  [[o["case"], o["against"], "n/a" if o["order"] is None else f"{o['order']:.2f}",
                    " ".join(f"{e:.1e}" for e in o["errors"])] for o in bench["order"]]), ""]
    tol = bench["tolerance"]
    ratios = [r["ratio_loose_over_tight"] for r in tol if r["time_tight"] > 0.5]
    rows = bench["rows"]

    def err_of(r):
        return r["error"] if r["error"] is not None else r["error_vs_finest"]

    worst_loose = max(((err_of(a) - err_of(b)), a["case"], a["mesh"], err_of(b)) for a in rows
                      for b in rows if a["case"] == b["case"] and a["mesh"] == b["mesh"]
                      and a["tolerance"] == 1e-3 and b["tolerance"] == 1e-10)
    mid = [(a, b) for a in rows for b in rows if a["case"] == b["case"] and a["mesh"] == b["mesh"]
           and a["tolerance"] == 1e-5 and b["tolerance"] == 1e-10]
    worst5 = max(abs(err_of(a) - err_of(b)) for a, b in mid) if mid else float("nan")
    r5 = [a["time_s"] / b["time_s"] for a, b in mid if b["time_s"] > 0.5]
    md += ["### What a loose tolerance saves (1e-3 against 1e-10)", "",
           f"Median time ratio t(1e-3) / t(1e-10) over the runs longer than 0.5 s: "
           f"{float(np.median(ratios)):.2f} (range {min(ratios):.2f} .. {max(ratios):.2f}; "
           "the noise of a shared machine is of the same order). A loose tolerance saves "
           f"{min(r['iterations_tight'] - r['iterations_loose'] for r in tol)}-"
           f"{max(r['iterations_tight'] - r['iterations_loose'] for r in tol)} Newton "
           f"iterations of {min(r['iterations_tight'] for r in tol)}-"
           f"{max(r['iterations_tight'] for r in tol)}, and can cost "
           f"accuracy: the largest increase of the error was {100 * worst_loose[0]:.2f} "
           f"percentage points ({worst_loose[1]}, h = {worst_loose[2]:.3f}, where the error "
           f"at 1e-10 is {100 * worst_loose[3]:.3f} %). Tolerance 1e-5 against 1e-10: largest difference of the error "
           f"{100 * worst5:.4f} percentage points, median time ratio "
           f"{float(np.median(r5)) if r5 else float('nan'):.2f}.", "",
           _table(["case", "h [cm]", "vertices", "iterations 1e-3 / 1e-10",
                   "time 1e-3 / time 1e-10", "error at 1e-3", "error at 1e-10"],
                  [[r["case"], f"{r['mesh']:.4f}", r["vertices"],
                    f"{r['iterations_loose']} / {r['iterations_tight']}",
                    f"{r['ratio_loose_over_tight']:.2f}", f"{r['error_loose']:.2e}",
                    f"{r['error_tight']:.2e}"] for r in tol]), ""]
    st = bench.get("preset_study")
    if st:
        names = list(st["table"][0]["errors"])
        md += ["### Preset study: coarsest mesh that meets each target", "",
               f"Error of every case at the default tolerance {st['tolerance']:.0e} (theory "
               "where it applies, else the finest run), by mesh fraction h / sqrt(area):", "",
               _table(["h / sqrt(A)"] + names,
                      [[f"1/{1 / t['fraction']:.0f}"] + [
                          "-" if t["errors"].get(n) is None else f"{100 * t['errors'][n]:.3g} %"
                          for n in names] for t in st["table"]]), "",
               "Coarsest fraction at which it and every finer one meet each target on all "
               "cases: " + ", ".join(
                   f"{k}: {'none' if v is None else '1/' + format(1 / v, '.0f')}"
                   for k, v in st["coarsest"].items()) + ".", ""]
    # curvature resolution: error against k h on the two ribbons with theory
    pts = []
    for case, eps in (("timoshenko_ribbon", 0.01), ("rolled_ribbon", 0.1)):
        k = bilayer_finite_strain(eps) * eps / 0.2
        pts += [(k * r["mesh"], r["error"], case) for r in rows
                if r["case"] == case and r["tolerance"] == 1e-8 and r["error"]
                and r["error"] > 2e-5]
    if len(pts) >= 3:
        kh = np.array([p[0] for p in pts])
        er = np.array([p[1] for p in pts])
        p_, c_ = np.polyfit(np.log(kh), np.log(er), 1)
        C = math.exp(c_)
        need = {name: (t / C) ** (1 / p_) for name, t in
                (("5 %", 0.05), ("2 %", 0.02), ("0.5 %", 0.005))}
        md += ["Curvature resolution. On the two bilayer ribbons (1 % and 10 % shrinkage, "
               "k = 0.075 and 0.79 1/cm) the error is one function of k h: a fit over "
               f"{len(pts)} runs gives error = {C:.2f} (k h)^{p_:.2f}, so the targets need "
               + ", ".join(f"k h <= {v:.2f} for {n}" for n, v in need.items())
               + ". A mesh size proportional to sqrt(area) alone cannot guarantee this on "
               "strongly curved panels (the rolled ribbon), so the presets also keep the "
               "plies' natural curvature times h at most 0.25 / 0.16 / 0.08 "
               "(`solver.mesh_size`, docs/model.md; `bench/accuracy_vs_time.py` now lists both "
               "ribbons at each preset).", ""]
    rich = bench.get("richardson")
    if rich:
        ok = [r for r in rich if r["ratio"] is not None and r["case"] != "clt_small_plate"]
        fine = [r for r in ok if r["fraction"] <= 1 / 24 + 1e-12]
        md += ["### Self-estimated discretization error (`mesh.estimate_error`)", "",
               "With `\"mesh\": {..., \"estimate_error\": true}` `simulate` also solves the scene "
               "on a mesh twice as coarse and returns `result.error_estimate`: the Richardson "
               "estimate (S_h - S_2h) / (2^p - 1) with p = 2 (the observed order above), the "
               "extrapolated curvatures, and a `reliable` flag (false when the companion did "
               "not converge, has under 40 vertices, or differs by more than 50 %). It costs "
               "one more solve with a quarter of the vertices (measured on the ribbons: 1.20-1.27x the time of a plain solve at the default and accurate presets, 1.34-1.49x at preview). Below, the "
               "estimate computed from this sweep's own (h, 2 h) pairs (the same meshes the "
               "companion solve uses) against the known error. The small CLT plate is left out "
               "of the summary: its discretization error is at the solver-tolerance level "
               "(1e-8) and its error against theory is a finite-strain offset that no mesh "
               "changes, which a mesh-to-mesh estimate cannot and should not report.", "",
               _table(["case", "h/sqrt(A)", "vertices", "estimate", "known error", "against",
                       "estimate / known"],
                      [[r["case"], f"1/{1 / r['fraction']:.0f}", r["vertices"],
                        f"{100 * r['estimate']:.3g} %", f"{100 * r['known']:.3g} %",
                        r["against"], "-" if r["ratio"] is None else f"{r['ratio']:.2f}"]
                       for r in rich]), ""]
        if fine:
            q = sorted(r["ratio"] for r in fine)
            rib = sorted(r["ratio"] for r in fine if "ribbon" in r["case"])
            md += [f"At h <= sqrt(A)/24 (default preset and finer), estimate / known error "
                   f"ranges over {q[0]:.2f} .. {q[-1]:.2f} on the four cases with a "
                   f"discretization error ({len(q)} pairs; {rib[0]:.2f} .. {rib[-1]:.2f} on the "
                   "two ribbons, where the error is smooth in h). It underestimates where the "
                   "error is not yet monotone in h (setup 4, whose 'known' error at 1/96 is "
                   "itself measured against a finest run only 1.4x finer) and overestimates "
                   "up to 2.5x on setup 3's mesh-to-mesh noise. Tested in "
                   "`tests/validation/test_error_estimate.py` on the two ribbons (within "
                   "0.6-1.6x of the known error).", ""]
    return md


def render_statements(data, md):
    a = data.get("fig5a")
    rows = []
    if a:
        r02 = next(r for r in a if abs(r["t"] - 0.2) < 1e-9)
        ratio_c = r02["carbon"]["k1"] / (1.5 * EPS / 0.2)
        # modulus ratio for which Timoshenko's equal-thickness law gives 0.23 of 1.5 eps / t
        n23 = brentq(lambda n: timoshenko_curvature(1.0, 0.5, 0.5, n, 1.0) / 1.5 - 0.23, 1.0,
                     1e4)
        rows += [
            ["Fig. 5a normalises the measured curvature by 0.23 ('one-time calibration')",
             f"none needed: isotropic plies k t / (1.5 eps) = "
             f"{r02['iso']['k1'] / r02['iso_bare']:.4f} (the finite-strain 1.005), carbon "
             f"setup 1 = CLT within {100 * abs(r02['carbon']['k1'] / r02['carbon_clt'] - 1):.2f} %",
             f"For carbon_epoxy setup 1, k / (1.5 eps / t) = {ratio_c:.3f}, not 0.23; a "
             f"ratio of 0.23 needs a modulus ratio E_bottom/E_top = {n23:.0f} in Timoshenko's "
             "formula, far beyond any fiber composite (~14). The factor calibrates the "
             "paper's rod lattice, not the physics."],
            ["k ~ eps / t (Sharon & Efrati), 'r = 1/k ~ eps/t'",
             "k = c eps / t with c = 1.5 (equal isotropic layers), "
             f"{r02['carbon']['k1'] * 0.2 / EPS:.2f} (carbon setup 1)",
             "the radius is r = t / (c eps), not eps / t (a typo in the paper); the "
             "prefactor depends on the stiffness ratio along the bending direction"],
        ]
    fs = data.get("finite")
    if fs:
        r10 = next(r for r in fs if abs(r["eps"] - 0.1) < 1e-9 and "mesh" not in r)
        rows.append(["Setup 1 text: top layer 10 % shrinkage; Fig. 5a: eps = 0.01",
                     f"at 10 %: k t / eps = {r10['ratio']:.3f}",
                     f"{100 * (r10['ratio'] / 1.5 - 1):.1f} % above small-strain Timoshenko; "
                     "the two statements are not the same experiment"])
    b = data.get("fig5b")
    if b:
        thin = next(r for r in b if r["w"] == 4.0 and abs(r["t"] - 0.1) < 1e-9)
        thick = next(r for r in b if r["w"] == 4.0 and abs(r["t"] - 1.0) < 1e-9)
        rows.append(["Fig. 5b: frustrated ribbons differ from the reference curvature "
                     "('latent energy persists')",
                     f"t = 0.1: k1 {_p(thin['sim']['k1'] / thin['clt_k1'] - 1, 0)}, k2 "
                     f"{_p(thin['sim']['k2'] / thin['clt_k2'] - 1, 0)}; t = 1: "
                     f"{_p(thick['sim']['k1'] / thick['clt_k1'] - 1, 1)}",
                     "true for thin/wide ribbons only: the gap is a function of w^2 k / t "
                     "(geometric incompatibility of the saddle) and is below 1 % for "
                     "w^2 k / t up to ~0.5 (see Fig. 5b)"])
    f7 = data.get("fig7")
    if f7:
        big = sorted([r for r in f7 if r["side"] == 10.0], key=lambda r: r["angle"])
        sf = {x["angle"]: x for x in _sin_fit(big)}
        rows.append(["Curvature grows as sin(theta/2) with the relative fiber angle",
                     f"k(45)/k(90): sim {sf[45]['sim']:.3f}, CLT {sf[45]['clt']:.3f}; "
                     f"sin(theta/2)/sin 45 = {sf[45]['half']:.3f}, sin theta = {sf[45]['sin']:.3f}",
                     "k ~ sin(theta) exactly for isotropic stiffness; carbon rises faster. "
                     "theta/2 is the turn of the principal direction (bisector), not the "
                     "magnitude law"])
        r45 = next(r for r in big if r["angle"] == 45)
        rows.append(["Curvature orientation 'aligns perpendicular to the fiber direction'",
                     f"setup 4 at 45 deg: dir1 = {r45['sim']['dir1_angle']:.1f} deg (CLT "
                     f"{r45['clt_angle']:.1f})",
                     "true for one active ply (setup 1: k1 along x, across the top fibers); "
                     "with two active plies k1 lies at 45 deg to the bisector of the two fiber "
                     "directions (theta/2 + 135 mod 180), perpendicular to a fiber only at "
                     "theta = 90"])
        rows.append(["Fig. 7 squares as a check of the fiber-angle law",
                     f"10 cm plate: k1 {_p(r45['sim']['k1'] / r45['clt_k1'] - 1, 0)} vs CLT "
                     "at 45 deg",
                     "the 10 x 10 x 0.4 cm plate is geometrically nonlinear (L^2 k / t ~ 4-5); "
                     "a 2 cm plate follows CLT within ~1 %"])
    md += ["## The paper's statements against theory and the simulation", "",
           _table(["paper (seed/, EVALUATION)", "measured here", "comment"], rows), ""]
    return md


def render_summary(data):
    """Headline numbers, one line per check."""
    rows = []
    a = data.get("fig5a")
    if a:
        e_iso = max(abs(r["iso"]["k1"] / r["iso_theory"] - 1) for r in a)
        e_bare = max(abs(r["iso"]["k1"] / r["iso_bare"] - 1) for r in a)
        e_c = max(abs(r["carbon"]["k1"] / r["carbon_clt"] - 1) for r in a)
        e_p = max(abs(r["pixel_borders"]["k1"] / r["carbon"]["k1"] - 1) for r in a)
        rows += [["Fig. 5a setup 1, isotropic, t = 0.1..1", "finite-strain Timoshenko",
                  f"max {100 * e_iso:.3f} % (vs bare 1.5 eps/t: {100 * e_bare:.2f} %)"],
                 ["Fig. 5a setup 1, carbon_epoxy", "CLT", f"max {100 * e_c:.3f} %"],
                 ["Fig. 5a setup 2 (pixel borders in the mesh)", "= setup 1",
                  f"max {100 * e_p:.3f} %"]]
    b = data.get("fig5b")
    if b:
        thick = next(r for r in b if r["w"] == 4.0 and abs(r["t"] - 1.0) < 1e-9)
        thin = next(r for r in b if r["w"] == 4.0 and abs(r["t"] - 0.1) < 1e-9)
        rows += [["Fig. 5b setup 3, t = 1 (w^2 k/t = %.2f)" % thick["param"], "CLT saddle",
                  f"k1 {_p(thick['sim']['k1'] / thick['clt_k1'] - 1)}"],
                 ["Fig. 5b setup 3, t = 0.1 (w^2 k/t = %.1f)" % thin["param"], "CLT saddle",
                  f"k1 {_p(thin['sim']['k1'] / thin['clt_k1'] - 1, 0)}, k2 "
                  f"{_p(thin['sim']['k2'] / thin['clt_k2'] - 1, 0)} (frustrated)"]]
    f7 = data.get("fig7")
    if f7:
        def err(r):
            big = max(abs(r["clt_k1"]), abs(r["clt_k2"]))
            return (max(abs(r["sim"]["k1"] - r["clt_k1"]), abs(r["sim"]["k2"] - r["clt_k2"]))
                    / big if big else 0.0)
        small = [r for r in f7 if r["side"] == 2.0 and r["angle"] > 0]
        big = [r for r in f7 if r["side"] == 10.0 and r["angle"] > 0]
        dd = max(angle_diff(r["sim"]["dir1_angle"], r["clt_angle"]) for r in small + big)
        if small:
            rows.append(["Fig. 7 setup 4 as a 2 cm plate, theta = 10..90", "CLT",
                         f"max {100 * max(err(r) for r in small):.1f} %"])
        rows.append(["Fig. 7 setup 4, 10 cm plate (paper), theta = 10..90", "CLT",
                     f"{100 * min(err(r) for r in big):.0f} .. {100 * max(err(r) for r in big):.0f} % "
                     f"below (nonlinear); directions within {dd:.1f} deg"])
    fs = data.get("finite")
    if fs:
        r10 = next(r for r in fs if abs(r["eps"] - 0.1) < 1e-9 and "mesh" not in r)
        rows.append(["Finite strain, eps = 0.1 (t = 1)", "1.5/(1-eps/2) = 1.579; exact 1.575",
                     f"k t/eps = {r10['ratio']:.4f}"])
    cp = data.get("crossply")
    if cp:
        for n, r in cp.items():
            rows.append([f"Cross-ply transition, {n}", f"uniform Ritz {r['ritz_uniform']['xc']:.2f}, "
                         f"Hyer {r['ritz_hyer']['xc']:.2f}",
                         "-" if r["onset"]["x0"] is None else
                         f"L sqrt(k/t) = {r['onset']['x0']:.2f} "
                         f"({_p(r['onset']['x0'] / r['ritz_uniform']['xc'] - 1, 0)} vs uniform)"])
    st = data.get("strips")
    if st and st["onset"]["x0"]:
        rows.append(["+-45 strips: twist -> coil", f"uniform {st['wc']:.2f}",
                     f"w sqrt(k/t) = {st['onset']['x0']:.2f} "
                     f"({_p(st['onset']['x0'] / st['wc'] - 1, 0)})"])
    return ["## Summary", "", _table(["check", "reference", "simulation"], rows), ""]


def render_solver_notes(data):
    """Iteration counts and failures seen in this run (for the solver's maintainers)."""
    runs = []
    for n, r in (data.get("crossply") or {}).items():
        for key in ("onset", "onset_check"):
            if key in r:
                runs += [("cross-ply " + n, s) for s in r[key]["samples"]]
        runs += [("cross-ply " + n, s) for s in r.get("curve", [])]
    st = data.get("strips")
    if st:
        runs += [("+-45 strip", s) for s in st["curve"] + st["onset"]["samples"]]
        for pair in st["checks"].values():
            runs += [("+-45 strip", s) for s in pair]
    if not runs:
        return []
    runs = list({(n, s["x"], s["vertices"], s["iterations"]): (n, s) for n, s in runs}.values())
    bad = [(n, s) for n, s in runs if s["status"] != "converged"]
    known = [(n, s) for n, s in runs if "load_steps" in s]
    cont = [(n, s) for n, s in known if s["load_steps"]]
    steps_note = (f"{len(cont)} needed load steps after plain Newton failed" if len(known) == len(runs)
                  else f"load steps recorded for {len(known)} of them ({len(cont)} needed any; "
                  "the others come from a cache written before they were recorded)")
    worst = sorted(runs, key=lambda ns: -ns[1]["iterations"])[:5]
    lines = ["## Solver observations", "",
             f"{len(runs)} runs near bifurcations (cross-ply and strip sweeps): "
             f"{len(bad)} not converged; {steps_note}. Most Newton iterations:", "",
             _table(["case", "x", "vertices", "iterations", "load steps", "time [s]", "status"],
                    [[n, f"{s['x']:.3f}", s["vertices"], s["iterations"],
                      s.get("load_steps", "n/r"), f"{s['time_s']:.1f}", s["status"]]
                     for n, s in worst]), "",
             "Near a pitchfork the Hessian is nearly singular and the energy landscape is "
             "flat, so Newton needs many iterations (critical slowing down); where plain "
             "Newton fails within 150 iterations the solver ramps the eigenstrain in load "
             "steps (continuation)"
             + (", which then converges." if not bad else
                f", which converges in all but {len(bad)} run{'s' if len(bad) > 1 else ''} "
                "(status in the table: the run ends honestly at max_iterations, its best "
                "iterate reported). Such a panel sits at the pitchfork, where both branches "
                "and the saddle between them are nearly equal in energy."), ""]
    starts = (st or {}).get("starts")
    if starts:
        lines += ["Start: the default (linear-theory shape, relaxed for the panel's size, "
                  "docs/model.md) against the flat panel, on a long strip just below the "
                  "twist/coil transition and on a wide (coiling) strip:", "",
                  _table(["strip", "start", "status", "iterations", "load steps", "time [s]",
                          "k1/k", "k2/k"],
                         [[f"w sqrt(k/t) = {r['x']:g}, L = {r['aspect']:g} w", r["start"],
                           r["status"], r["iterations"], r["load_steps"],
                           f"{r['time_s']:.1f}", f"{r['k1_k']:+.3f}", f"{r['k2_k']:+.3f}"]
                          for r in starts]), "",
                  "The flat start is no remedy: from the flat panel Newton has to find the "
                  "bending direction itself, and on the wide strip it wanders between the "
                  "coiled branches (two mirror-image helices, k1 and k2 swapped: either is "
                  "the coil) for many iterations, with load steps. This script uses the "
                  "default start everywhere.", ""]
    return lines


def render(data, bench=None):
    md = [
        "# Validation: the paper's EVALUATION against theory",
        "",
        "Generated by `docs/make_figures.py` (do not edit by hand; rerun it). It repeats the "
        "four setups of the paper's EVALUATION section (`seed/`, Figs. 5-7) with this "
        "solver, puts the theory beside each figure, and adds the geometric-nonlinearity "
        "checks that the paper's figures depend on. Curvatures are the interior medians of "
        "`result.summary` (1/cm); k1 >= k2, positive toward the top ply. The examples' "
        "`carbon_epoxy` preset (E1 = 142, E2 = 10.3, G12 = 7.2 GPa, nu12 = 0.27) is used for the "
        "paper's setups; theory is CLT (`solver/cases.py`) with the same Green eigenstrain "
        "as the model. Default mesh preset unless stated.",
        "",
    ]
    tm = data.get("timing", {})
    if tm:
        md += ["Compute time of this run: " + ", ".join(f"{k} {v:.0f} s" for k, v in tm.items())
               + f" (total {sum(tm.values()) / 60:.1f} min" + (", --quick" if data.get("quick")
                                                                 else "") + ").", ""]
    md += render_summary(data)
    if "fig5a" in data:
        md = render_fig5a(data["fig5a"], md)
        md = render_fig6(data["fig5a"], md)
    if "fig5b" in data:
        md = render_fig5b(data["fig5b"], md)
    if "fig7" in data:
        md = render_fig7(data["fig7"], md)
    if "crossply" in data:
        md = render_crossply(data["crossply"], md)
    if "finite" in data:
        md = render_finite(data["finite"], md)
    if "strips" in data:
        md = render_strips(data["strips"], md)
    md = render_statements(data, md)
    md += render_solver_notes(data)
    if bench:
        md = render_bench(bench, md)
    else:
        md += ["## Accuracy against time", "",
               "Run `python bench/accuracy_vs_time.py --json acc.json` (writes "
               "`docs/figures/pareto.png`) and then `python docs/make_figures.py --bench "
               "acc.json` to include its tables here.", ""]
    md += ["## Tests", "",
           "`tests/validation/test_paper_setups.py` checks a few points of each figure within "
           "stated tolerances (setup 1 vs Timoshenko, setup 2 = setup 1, setup 4 vs CLT, the "
           "10 % finite-strain point, one plate either side of the cross-ply transition, and one "
           "+-45 strip either side of the twist/coil transition); "
           "`tests/validation/test_error_estimate.py` checks `mesh.estimate_error` against the "
           "known error of the two ribbons.",
           ""]
    DOC.write_text("\n".join(md).rstrip() + "\n", encoding="utf-8")
    log(f"wrote {DOC.relative_to(ROOT)} and figures in {FIG.relative_to(ROOT)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer points (smoke test)")
    ap.add_argument("--cache", metavar="JSON", help="reuse the numbers stored in JSON (sections "
                    "missing from it are computed and added)")
    ap.add_argument("--bench", metavar="JSON", help="output of bench/accuracy_vs_time.py --json "
                    "to include as tables")
    ap.add_argument("--only", help="comma-separated sections to compute (with --cache: "
                    "recompute these, keep the others)")
    ap.add_argument("--no-render", action="store_true", help="compute (and cache) only")
    args = ap.parse_args(argv)
    only = set(args.only.split(",")) if args.only else None
    data = {}
    if args.cache and Path(args.cache).exists():
        data = json.loads(Path(args.cache).read_text())
        log(f"numbers from {args.cache}")
    todo = only or {name for name in SECTIONS if name not in data}  # resume a partial cache
    if todo:
        t0 = time.perf_counter()
        data.setdefault("timing", {})

        def save(name, value, seconds):  # after every section, so an interrupted run keeps it
            data[name] = value
            data["timing"][name] = seconds
            data["quick"] = args.quick
            if args.cache:
                Path(args.cache).write_text(json.dumps(data))

        compute(args.quick, todo, save)
        log(f"\ncompute: {time.perf_counter() - t0:.0f} s")
    if args.no_render:
        return 0
    bench = json.loads(Path(args.bench).read_text()) if args.bench else None
    render(data, bench)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
