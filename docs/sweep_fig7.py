"""The paper's Figure 7 from one sweep: curvature of setup 4 against the top ply's angle.

    python docs/sweep_fig7.py --write-spec        # (re)writes docs/sweep_fig7.json
    python -m solver sweep docs/sweep_fig7.json --out runs/fig7
    python docs/sweep_fig7.py runs/fig7           # -> docs/figures/sweep_fig7.png

The spec is ``solver.cases.setup4()`` (10 x 10 cm, carbon/epoxy 0 / theta, t = 0.4 cm, both
plies shrinking 1 % across their fibers, preview mesh) with the top angle theta = 0, 5, ...,
90. The plot adds classical lamination theory (small deflection) for reference, as
``docs/make_figures.py fig7`` does.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from solver.cases import clt_free_curvature, principal_curvatures_2d, reference_plies, setup4

HERE = Path(__file__).resolve().parent
SPEC = HERE / "sweep_fig7.json"
FIGURE = HERE / "figures" / "sweep_fig7.png"
ANGLE = "/plies/1/fibers/angle"


def spec() -> dict:
    return {"version": 1, "scene": setup4(angle=0.0, mesh="preview"),
            "vary": [{"path": ANGLE, "values": [float(a) for a in range(0, 91, 5)]}],
            "mode": "grid", "outputs": ["summary"]}


def _axial_near(d: float, ref: float) -> float:
    """The representative of the axial angle d (mod 180) nearest to ref."""
    return ref + ((d - ref + 90.0) % 180.0 - 90.0)


def plot(run: Path, out: Path = FIGURE) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    rows = sorted(pq.read_table(run / "results.parquet").to_pylist(), key=lambda r: r[ANGLE])
    rows = [r for r in rows if r["status"] == "converged"]
    theta = np.array([r[ANGLE] for r in rows])
    k1 = np.array([r["k1"] for r in rows])
    k2 = np.array([r["k2"] for r in rows])
    ath = np.linspace(0.0, 90.0, 91)
    clt = np.array([principal_curvatures_2d(clt_free_curvature(
        reference_plies(setup4(angle=float(a))["plies"]))) for a in ath])

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax.plot(ath, clt[:, 0], "k--", lw=1, label="CLT k1, k2 (small deflection)")
    ax.plot(ath, clt[:, 1], "k--", lw=1)
    ax.plot(theta, k1, "o-", color="C3", ms=5, label="sweep: k1")
    ax.plot(theta, k2, "o-", color="C3", ms=5, mfc="none", label="sweep: k2")
    ax.set_xlabel("top fiber angle theta [deg] (bottom 0 deg)")
    ax.set_ylabel("principal curvatures [1/cm]")
    ax.set_title("setup 4: 10 x 10 cm carbon/epoxy, t = 0.4 cm, 1 % shrinkage", fontsize=10)
    keep = theta > 0
    ref = 135.0 + theta / 2.0
    bx.plot(theta[keep], [_axial_near(r["dir1_angle"], x) for r, x, k in
                          zip(rows, ref, keep, strict=True) if k],
            "o", color="C3", mfc="none", ms=6, label="sweep: dir1")
    bx.plot(ath[1:], [_axial_near(d, 135.0 + a / 2.0) for d, a in
                      zip(clt[1:, 2], ath[1:], strict=True)], "k--", lw=1, label="CLT dir1")
    bx.set_xlabel("top fiber angle theta [deg]")
    bx.set_ylabel("dir1 in the flat panel [deg]")
    bx.set_title("principal direction of k1", fontsize=10)
    for a in (ax, bx):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.text(0.99, 0.01, f"python -m solver sweep docs/sweep_fig7.json --out {run.name}: "
             f"{len(rows)} designs", ha="right", fontsize=7, color="gray")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", nargs="?", help="the sweep's output folder (has results.parquet)")
    ap.add_argument("--write-spec", action="store_true", help=f"write {SPEC.name}")
    ap.add_argument("-o", "--output", default=str(FIGURE), help="the PNG to write")
    args = ap.parse_args(argv)
    if args.write_spec:
        SPEC.write_text(json.dumps(spec(), indent=1) + "\n", encoding="utf-8")
        print(f"wrote {SPEC}", file=sys.stderr)
    if args.run:
        print(f"wrote {plot(Path(args.run), Path(args.output))}", file=sys.stderr)
    elif not args.write_spec:
        ap.error("give the sweep's output folder, or --write-spec")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
