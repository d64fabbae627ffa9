"""Round-trip fit problems: a known design is simulated, its shape or curvature becomes the
target, and the fit starts elsewhere. Shared by the tests, ``bench/fit.py`` and docs/fit.md.

Each factory returns ``(problem, truth)``: the problem dict (docs/fit.md) and the values it
should recover (pointer -> value). Scenes are in cm, carbon/epoxy (``solver.cases``).
"""

from __future__ import annotations

import copy

import numpy as np

from .. import cases
from ..simulate import simulate

__all__ = ["calibration_problem", "design_problem", "design_scene", "regions_problem",
           "regions_scene"]


def design_scene(angles, *, side: float = 10.0, thickness: float = 0.2, mesh="preview") -> dict:
    """A square plate: a passive carbon ply at 0 degrees under an active one (1 %
    transverse shrinkage) whose fibers are the pixel matrix ``angles`` (rows, cols)."""
    sc = cases.setup4(angle=0.0, thickness=thickness, side=side, mesh=mesh)
    sc["plies"][0]["shrinkage"] = 0.0
    sc["plies"][1]["fibers"] = {"kind": "pixels",
                                "angles": np.asarray(angles, dtype=float).tolist()}
    return sc


def design_problem(rows: int = 4, cols: int | None = None, *, seed: int = 0,
                   low: float = -90.0, high: float = 90.0, start: float = 45.0,
                   mesh="preview", thickness: float = 0.2, options: dict | None = None):
    """Design: the surface of :func:`design_scene` at random pixel angles (uniform in
    [low, high]) is the target; the fit starts from uniform angles ``start``."""
    cols = rows if cols is None else cols
    truth = np.random.default_rng(seed).uniform(low, high, (rows, cols))
    target = simulate(design_scene(truth, thickness=thickness, mesh=mesh))
    problem = {"version": 1,
               "scenes": [design_scene(np.full((rows, cols), start), thickness=thickness,
                                       mesh=mesh)],
               "targets": [{"kind": "surface", "vertices": target.mesh.vertices.tolist()}],
               "vary": [{"path": "/plies/1/fibers/angles", "lower": -90, "upper": 90}],
               "options": dict(options or {})}
    return problem, {"/plies/1/fibers/angles": truth.tolist()}


def regions_scene(angles, *, thickness: float = 0.2, mesh="preview") -> dict:
    """The plate of :func:`design_scene` whose active ply is cut into three strips by two
    cutters (x = -1.5 and x = 2), with fiber angles ``angles`` (left to right)."""
    sc = design_scene([[0.0]], thickness=thickness, mesh=mesh)
    sc["plies"][1]["fibers"] = {
        "kind": "regions", "cutters": [[[-1.5, -6.0], [-1.5, 6.0]], [[2.0, -6.0], [2.0, 6.0]]],
        "regions": [{"point": [x, 0.0], "angle": float(a)}
                    for x, a in zip((-3.5, 0.25, 3.5), angles, strict=True)]}
    return sc


def regions_problem(truth=(20.0, 70.0, -40.0), start=(45.0, 45.0, 45.0), *,
                    mesh="preview", options: dict | None = None):
    """Regions: the surface of :func:`regions_scene` at ``truth`` is the target; the fit
    varies the three label angles from ``start``."""
    target = simulate(regions_scene(truth, mesh=mesh))
    problem = {"version": 1, "scenes": [regions_scene(start, mesh=mesh)],
               "targets": [{"kind": "surface", "vertices": target.mesh.vertices.tolist()}],
               "vary": [{"path": f"/plies/1/fibers/regions/{i}/angle", "lower": -90,
                         "upper": 90} for i in range(3)],
               "options": dict(options or {})}
    return problem, {f"/plies/1/fibers/regions/{i}/angle": float(a)
                     for i, a in enumerate(truth)}


def _coupon(top_angle: float, t: float, E2: float, shrinkage: float, mesh) -> dict:
    carbon = dict(cases.CARBON_EPOXY, E2=E2)
    plies = [cases.ply(thickness=t, material=cases.RESIN, angle=0.0),
             cases.ply(thickness=t, material=carbon, angle=top_angle,
                       shrinkage={"transverse": shrinkage, "fiber": 0.0})]
    return {"units": "cm", "surface": {"kind": "ribbon", "length": 6.0, "width": 2.0},
            "plies": plies, "mesh": copy.deepcopy(mesh) if isinstance(mesh, dict)
            else {"preset": mesh}}


def calibration_problem(*, E2: float = 10300.0, shrinkage: float = 0.02,
                        start=(15000.0, 0.01), mesh="preview", options: dict | None = None):
    """Calibration: four 6 x 2 cm coupons (two stacks: a resin ply under a carbon ply at 90
    or 45 degrees; two thicknesses, 2 x 0.05 and 2 x 0.1 cm) simulated with the carbon's
    transverse modulus ``E2`` and transverse shrinkage; their summary curvatures are the
    targets; the fit varies both, shared by the four, from ``start`` = (E2, shrinkage)."""
    specs = [(90.0, 0.05), (90.0, 0.1), (45.0, 0.05), (45.0, 0.1)]
    targets = []
    for a, t in specs:
        r = simulate(_coupon(a, t, E2, shrinkage, mesh))
        targets.append({"kind": "curvature", **r.summary.model_dump()})
    problem = {"version": 1,
               "scenes": [_coupon(a, t, start[0], start[1], mesh) for a, t in specs],
               "targets": targets,
               "vary": [{"path": "/plies/1/material/E2", "lower": 1000, "upper": 100000},
                        {"path": "/plies/1/shrinkage/transverse", "lower": 0, "upper": 0.2}],
               "options": dict(options or {})}
    return problem, {"/plies/1/material/E2": E2, "/plies/1/shrinkage/transverse": shrinkage}
