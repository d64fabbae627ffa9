"""Scenes chosen to break solvers (issue 7), shared by tests/hard and bench/hard_cases.py.

Each case is a scene factory plus the expected outcome, checked by ``check``.
"""

from __future__ import annotations

RESIN = {"E1": 3500.0, "E2": 3500.0, "G12": 3500.0 / 2.6, "nu12": 0.3, "density": 1200.0}


def bilayer(t, eps, *, length=10.0, width=1.0, mesh=None, units="cm", bottom=RESIN, top=RESIN,
            scale=1.0):
    """Two plies, bottom passive, top shrinking along x (fibers at 90 deg)."""
    return {
        "units": units,
        "surface": {"kind": "ribbon", "length": length * scale, "width": width * scale},
        "plies": [
            {"thickness": t / 2 * scale, "material": bottom,
             "fibers": {"kind": "uniform", "angle": 0}, "shrinkage": 0.0},
            {"thickness": t / 2 * scale, "material": top,
             "fibers": {"kind": "uniform", "angle": 90},
             "shrinkage": {"transverse": eps, "fiber": 0.0}},
        ],
        "mesh": mesh or {"preset": "preview"},
    }


def thin_rollup():
    # t = 0.01 cm, 5 % shrinkage: radius ~ 0.13 cm, the 10 cm ribbon rolls ~12 turns.
    return bilayer(0.01, 0.05, width=0.5, mesh={"size": 0.04})


def shrink30():
    return bilayer(0.4, 0.30, width=2.0, mesh={"size": 0.2})


def contrast_1e6():
    stiff = {**RESIN, "E1": 3500.0e6, "E2": 3500.0e6, "G12": 3500.0e6 / 2.6}
    return bilayer(0.2, 0.01, width=2.0, bottom=stiff)


def six_plies():
    angles = [0, 60, -30, 45, 90, -75]
    return {
        "surface": {"kind": "plate", "length": 8, "width": 8},
        "plies": [{"thickness": 0.05 + 0.01 * i, "material": "carbon_epoxy",
                   "fibers": {"kind": "uniform", "angle": a}, "shrinkage": 0.01 * (i % 3)}
                  for i, a in enumerate(angles)],
        "mesh": {"preset": "preview"},
    }


def checkerboard():
    board = [[0.0 if (r + c) % 2 == 0 else 90.0 for c in range(6)] for r in range(6)]
    return {
        "surface": {"kind": "plate", "length": 6, "width": 6},
        "plies": [
            {"thickness": 0.1, "material": "carbon_epoxy",
             "fibers": {"kind": "pixels", "angles": board}, "shrinkage": 0.02},
            {"thickness": 0.1, "material": "carbon_epoxy",
             "fibers": {"kind": "pixels", "angles": [[90.0 - a for a in row] for row in board]},
             "shrinkage": 0.02},
        ],
        "mesh": {"preset": "preview"},
    }


def needle_notch():
    # re-entrant corners and a needle-thin notch (0.02 cm wide, 3 cm deep)
    outline = [[0, 0], [6, 0], [6, 4], [3.01, 4], [3.01, 1.0], [2.99, 1.0], [2.99, 4],
               [0, 4], [0, 2.5], [1, 2.5], [1, 1.5], [0, 1.5]]
    return {
        "surface": {"kind": "freeform", "boundary": outline},
        "plies": [
            {"thickness": 0.1, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": 0}, "shrinkage": 0.0},
            {"thickness": 0.1, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": 60}, "shrinkage": 0.02},
        ],
        "mesh": {"preset": "preview"},
    }


def units(unit):
    """The same 4 x 2 cm ribbon in mm or m."""
    scale = {"mm": 10.0, "cm": 1.0, "m": 0.01}[unit]
    return bilayer(0.2, 0.01, length=4.0, width=2.0, units=unit, scale=scale,
                   mesh={"size": 0.25 * scale})


def bifurcation():
    # [0/90] square, equal plies both shrinking: saddle below the critical side length,
    # near-cylinder above. Side chosen at the measured transition (docs/validation.md).
    return {
        "surface": {"kind": "plate", "length": 10, "width": 10},
        "plies": [
            {"thickness": 0.1, "material": "isotropic_resin",
             "fibers": {"kind": "uniform", "angle": 0}, "shrinkage": {"transverse": 0.01, "fiber": 0}},
            {"thickness": 0.1, "material": "isotropic_resin",
             "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": {"transverse": 0.01, "fiber": 0}},
        ],
        "mesh": {"preset": "preview"},
    }


def passive():
    s = bilayer(0.2, 0.0, width=2.0)
    return s


def near_vertex_limit():
    return bilayer(0.2, 0.01, length=4, width=2, mesh={"size": 0.06})


CASES = {
    "thin_rollup": thin_rollup,
    "shrinkage_30pct": shrink30,
    "stiffness_contrast_1e6": contrast_1e6,
    "six_plies": six_plies,
    "checkerboard_0_90": checkerboard,
    "needle_notch": needle_notch,
    "units_mm": lambda: units("mm"),
    "units_m": lambda: units("m"),
    "bifurcation_0_90": bifurcation,
    "all_passive": passive,
    "near_vertex_limit": near_vertex_limit,
}
