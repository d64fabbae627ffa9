"""The figure of docs/fit.md: a target shape, the panel fitted to it, and how the fit went.

The design round trip of ``solver.fit.examples.design_problem`` (4 x 4 pixels of random
angles on a 10 x 10 cm plate, 2 x 1 mm carbon plies, preview mesh): the target is the
surface of the random design; the fit starts from uniform 45-degree fibers.

Usage::

    python docs/fit_figure.py                 # -> docs/figures/fit_design.png (~10 s)
    python docs/fit_figure.py --seed 1 -o /tmp/fit.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import solver
from solver.fit.examples import design_problem

FIGURE = Path(__file__).parent / "figures" / "fit_design.png"


def _fibers(ax, angles, color, label, side=10.0):
    """Fiber directions of a pixel matrix (row 0 at min y) as short segments."""
    a = np.asarray(angles, dtype=float)
    R, C = a.shape
    x = -side / 2 + (np.arange(C) + 0.5) * side / C
    y = -side / 2 + (np.arange(R) + 0.5) * side / R
    X, Y = np.meshgrid(x, y)
    t = np.deg2rad(a)
    L = 0.38 * side / C
    for xi, yi, ti in zip(X.ravel(), Y.ravel(), t.ravel(), strict=True):
        ax.plot([xi - L * np.cos(ti), xi + L * np.cos(ti)],
                [yi - L * np.sin(ti), yi + L * np.sin(ti)], color=color, lw=2.5, alpha=0.8,
                solid_capstyle="round", label=label)
        label = None
    ax.set_xlim(-side / 2, side / 2)
    ax.set_ylim(-side / 2, side / 2)
    ax.set_aspect("equal")
    for v in np.linspace(-side / 2, side / 2, C + 1):
        ax.axvline(v, color="0.85", lw=0.6, zorder=0)
    for v in np.linspace(-side / 2, side / 2, R + 1):
        ax.axhline(v, color="0.85", lw=0.6, zorder=0)


def plot(seed: int = 0, out: Path = FIGURE) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem, truth = design_problem(4, seed=seed)
    start = solver.simulate(problem["scenes"][0])
    res = solver.fit(problem)
    target = np.asarray(problem["targets"][0]["vertices"])
    fitted = res.results[0]
    V, F = fitted.mesh.vertices, fitted.mesh.faces

    # the target moved onto the fitted panel by the fit's own alignment
    from solver.fit.objective import SurfaceObjective
    from solver.fit.problem import SurfaceTarget

    diag = float(np.hypot(*np.ptp(fitted.mesh.rest, axis=0)))
    obj = SurfaceObjective(SurfaceTarget(vertices=target.tolist()), diag)
    ev = obj.evaluate(vertices=V, faces=F)
    moved, dist = ev.alignment.moved, ev.alignment.closest.dist

    fig = plt.figure(figsize=(12, 8.6))
    ax = fig.add_subplot(2, 2, 1, projection="3d")
    S = start.mesh.vertices
    ax.plot_trisurf(S[:, 0], S[:, 1], S[:, 2], triangles=start.mesh.faces, color="0.8",
                    alpha=0.5, lw=0.1, edgecolor="0.6")
    ax.scatter(*target.T, s=5, color="C3", label="target points")
    ax.set_title(f"start (uniform 45 deg, grey) and the target (red)\nshape error "
                 f"{100 * res.history[0]['shape_error']:.1f} % of the diagonal", fontsize=10)
    bx = fig.add_subplot(2, 2, 2, projection="3d")
    bx.plot_trisurf(V[:, 0], V[:, 1], V[:, 2], triangles=F, color="C0", lw=0.1,
                    edgecolor="0.5", alpha=0.35)
    sc = bx.scatter(*moved.T, s=6, c=100 * dist / diag, cmap="magma", vmin=0)
    fig.colorbar(sc, ax=bx, shrink=0.6, label="target point distance [% of diagonal]")
    bx.set_title(f"fitted panel and the aligned target\nshape error "
                 f"{100 * res.shape_error:.3g} % after {res.iterations} iterations, "
                 f"{res.forward_solves} forward solves", fontsize=10)
    for a in (ax, bx):
        a.set_box_aspect((1, 1, 0.45))
        a.set_xlabel("x [cm]")
        a.set_ylabel("y [cm]")
    cx = fig.add_subplot(2, 2, 3)
    _fibers(cx, truth["/plies/1/fibers/angles"], "C3", "target design")
    _fibers(cx, res.values["/plies/1/fibers/angles"], "C0", "fitted design")
    cx.legend(fontsize=8, loc="upper right", framealpha=0.9)
    cx.set_title("top-ply fibers per pixel: the shape is matched, the angles need not be",
                 fontsize=10)
    cx.set_xlabel("x [cm]")
    cx.set_ylabel("y [cm]")
    dx = fig.add_subplot(2, 2, 4)
    it = [h["iteration"] for h in res.history]
    dx.semilogy(it, [100 * h["shape_error"] for h in res.history], "o-", ms=3)
    dx.axhline(0.5, color="k", ls="--", lw=0.8, label="0.5 %")
    dx.set_xlabel("iteration")
    dx.set_ylabel("shape error [% of diagonal]")
    dx.set_title(f"least_squares, {res.elapsed_s:.1f} s", fontsize=10)
    dx.grid(alpha=0.3)
    dx.legend(fontsize=8)
    fig.text(0.99, 0.005, f"python docs/fit_figure.py --seed {seed}: {res.message[:110]}",
             ha="right", fontsize=7, color="gray")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0, help="the random design")
    ap.add_argument("-o", "--output", default=str(FIGURE), help="the PNG to write")
    args = ap.parse_args(argv)
    print(f"wrote {plot(args.seed, Path(args.output))}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
