"""A Hops solve request -> a wire-format scene.

The inputs are turned into a scene by :func:`gh_client.inputs.build_scene` (the Morph
component's rules: the Angles tree, per-ply lists, units), so the Hops function and the
Morph component read the same inputs the same way; their defaults (Material, Preset) come
from :mod:`gh_client.inputs` too. Curves are sampled by :mod:`server.hops.curves` within the
request's ``absolutetolerance``.

Units: the scene knows mm, cm and m; a document in inches or feet is sent in cm and the
result converted back, so outputs are in document units and curvatures in 1/document unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import solver
from gh_client.inputs import (
    DEFAULT_MATERIAL,
    DEFAULT_PRESET,
    build_scene,
    normalize_units,
    parse_flag,
    unit_label,
)

from .curves import cutter_polylines, label_points, outline_rings
from .errors import HopsInputError
from .protocol import Reply, collect, flat, item, iteration_path, parse_key, read_payload

__all__ = ["HopsScene", "build_hops_scene", "prepare"]


def _finite_or_none(x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _pixel_warning(angles) -> str | None:
    """Branches all ``{0;r}`` with one angle each: read as stripes, maybe meant as plies."""
    paths = [parse_key(k) for k, _ in angles]
    if (len(paths) > 1 and all(p is not None and len(p) == 2 and p[0] == 0 for p in paths)
            and all(len(v) == 1 for _, v in angles)):
        return ("Angles: every branch is {0;r} with one angle, so ply 0 gets a pixel matrix "
                "of one column (stripes along x). If you meant one angle per ply, the branches "
                "must be {0}, {1}, ...: Simplify the tree after Graft.")
    return None



@dataclass(frozen=True)
class Frame:
    """What every Hops function reads first: the document's units (``units`` as Hops sent
    them, their ``label`` and scene ``factor``), the absolute ``tolerance`` (or None) and
    the Outline input's ``rings``."""

    units: str
    label: str
    factor: float
    tolerance: float | None
    rings: list


def units_and_outline(payload: dict, inputs: dict, warnings: list[str]) -> Frame:
    """The :class:`Frame` of a Hops request; warnings go to ``warnings``."""
    raw_units = payload.get("modelunits")
    if raw_units is None or (isinstance(raw_units, str) and not raw_units.strip()):
        raw_units = "Millimeters"  # Resthopper's default
        warnings.append("Units: the request has no modelunits; Millimeters assumed.")
    _, factor = normalize_units(raw_units)
    tol = _finite_or_none(payload.get("absolutetolerance"))
    outline = item(inputs, "Outline", warnings)
    if outline is None:
        raise HopsInputError("Outline: no outline given; connect a closed planar curve or a "
                             "planar surface.")
    return Frame(raw_units, unit_label(raw_units), factor, tol,
                 outline_rings(outline, tol, warnings))


def build_hops_scene(payload: dict, reply: Reply | None = None
                     ) -> tuple[dict, str, float, list[str]]:
    """A Hops request -> ``(scene dict, document unit label, unit factor, warnings)``.

    Raises :class:`HopsInputError` / :class:`gh_client.inputs.SceneInputError`. The
    warnings (and the outputs' branch) go into ``reply`` as they are found, so that they
    are still there when an error is raised later.
    """
    reply = reply if reply is not None else Reply()
    warnings = reply.warnings
    inputs, w = collect(payload.get("values"))
    warnings += w
    reply.path = iteration_path(inputs)
    fr = units_and_outline(payload, inputs, warnings)
    raw_units, label, factor, tol, rings = fr.units, fr.label, fr.factor, fr.tolerance, fr.rings
    cutters = cutter_polylines(flat(inputs, "Cutters"), tol, warnings)
    labels = label_points(flat(inputs, "Labels"))
    angles = [(k, v) for k, v in inputs.get("Angles", [])]
    if not any(v for _, v in angles):
        raise HopsInputError("Angles: no fiber angles given; give one branch per ply "
                             "({0} = bottom ply), e.g. 0 and 90 in branches {0} and {1}.")
    pw = _pixel_warning(angles)
    if pw:
        warnings.append(pw)
    thickness = flat(inputs, "Thickness")
    shrinkage = flat(inputs, "Shrinkage")
    if not thickness:
        raise HopsInputError("Thickness: no value; give each ply's thickness (one value for "
                             "all plies or one per ply, bottom first).")
    if not shrinkage:
        raise HopsInputError("Shrinkage: no value; give each ply's shrinkage as a fraction "
                             "(0.01 = 1 %; one value for all plies or one per ply).")
    material = item(inputs, "Material", warnings, DEFAULT_MATERIAL)
    if isinstance(material, str) and not material.strip():
        material = DEFAULT_MATERIAL
    preset = item(inputs, "Preset", warnings, DEFAULT_PRESET)
    if isinstance(preset, str) and not preset.strip():
        preset = DEFAULT_PRESET
    estimate = parse_flag(item(inputs, "Estimate error", warnings, False), "Estimate error")
    scene = build_scene(
        outline=[[list(p) for p in r] for r in rings], angles=dict(angles),
        thickness=thickness, shrinkage=shrinkage, material=material,
        cutters=[[list(p) for p in c] for c in cutters] or None,
        labels=[list(p) for p in labels] or None, preset=preset, units=raw_units)
    if estimate:
        scene["mesh"]["estimate_error"] = True
    return scene, label, factor, warnings


@dataclass
class HopsScene:
    """A checked Hops request: the scene (wire dict and parsed), how to show its result."""

    data: dict
    scene: solver.Scene
    unit: str  # the document's unit label ("mm", "in", ...)
    factor: float  # scene length = factor * document length
    estimate: int  # estimated vertices (solver.geometry.meshing.UNCOUNTABLE: too many)
    warnings: list[str]


def prepare(body: bytes, check_pointer: bool, reply: Reply | None = None) -> HopsScene:
    """The request body -> a checked scene. Raises :class:`HopsInputError`,
    :class:`gh_client.inputs.SceneInputError` or :class:`solver.SceneError`; the warnings
    found until then, and the outputs' branch, are in ``reply``."""
    reply = reply if reply is not None else Reply()
    payload = read_payload(body, check_pointer)
    data, unit, factor, warnings = build_hops_scene(payload, reply)
    parsed = solver.parse_scene(data)
    return HopsScene(data, parsed, unit, factor, solver.estimate_vertices(parsed), warnings)
