"""Scenes, specs and stand-ins for ``solver.simulate`` shared by the sweep tests.

The stand-ins are module-level functions so that spawned worker processes import them by
name (``tests`` is a package on the workers' ``sys.path``, which ``spawn`` hands down).
"""

from __future__ import annotations

import copy
import json
import os

from solver.simulate import simulate

#: a 4 x 2 cm ribbon, preview mesh (about 200 vertices): about 0.1-0.3 s a solve
TINY = {
    "surface": {"kind": "ribbon", "length": 4, "width": 2},
    "plies": [
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}},
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 90},
         "shrinkage": 0.01},
    ],
    "mesh": {"preset": "preview"},
}

#: a 4 x 4 cm plate whose top ply is a 4 x 4 pixel matrix, coarse mesh (about 0.05 s a solve)
PIXELS = {
    "surface": {"kind": "plate", "length": 4, "width": 4},
    "plies": [
        {"thickness": 0.1, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}},
        {"thickness": 0.1, "material": "carbon_epoxy",
         "fibers": {"kind": "pixels", "angles": [[0.0] * 4 for _ in range(4)]},
         "shrinkage": 0.01},
    ],
    "mesh": {"size": 0.5},
}

ANGLES = [0, 45, 90]
THICKNESSES = [0.05, 0.1, 0.2]


def grid_spec(outputs=("summary", "mesh")) -> dict:
    """The 3 x 3 grid: top ply angle x bottom ply thickness."""
    return {"version": 1, "scene": copy.deepcopy(TINY),
            "vary": [{"path": "/plies/1/fibers/angle", "values": list(ANGLES)},
                     {"path": "/plies/0/thickness", "values": list(THICKNESSES)}],
            "mode": "grid", "outputs": list(outputs)}


def random_spec(n=20, seed=1) -> dict:
    return {"version": 1, "scene": copy.deepcopy(PIXELS),
            "vary": [{"path": "/plies/1/fibers/angles", "lower": -90, "upper": 90}],
            "mode": {"random": n, "seed": seed}}


COUNT_ENV = "SWEEP_TEST_SOLVES"


def counting_simulate(scene):
    """``simulate``, first appending the design's varied values to the file $SWEEP_TEST_SOLVES."""
    with open(os.environ[COUNT_ENV], "a", encoding="utf-8") as f:
        f.write(json.dumps([scene["plies"][1]["fibers"].get("angle"),
                            scene["plies"][0]["thickness"]]) + "\n")
    return simulate(scene)


def solves(path) -> list:
    try:
        with open(path, encoding="utf-8") as f:
            return [tuple(json.loads(line)) for line in f]
    except FileNotFoundError:
        return []


def crashing_simulate(scene):
    """The worker process dies on the design (45 deg, 0.1)."""
    if scene["plies"][1]["fibers"]["angle"] == 45 and scene["plies"][0]["thickness"] == 0.1:
        os._exit(3)
    return simulate(scene)


def raising_simulate(scene):
    if scene["plies"][1]["fibers"]["angle"] == 45:
        raise ZeroDivisionError("a solver bug")
    return simulate(scene)
