"""The Morph component's logic, shared by ``components/morph_rhino7.py`` and
``components/morph_rhino8.py``. It does not import Rhino itself: conversions go through
:mod:`gh_client.rhino` (imported on first use, or passed in as ``rh`` by tests).

One solution of the component (:func:`solve`):

1. Rhino inputs -> plain lists (:mod:`gh_client.rhino`) -> a scene
   (:func:`gh_client.inputs.build_scene`), in the document's units. Bad input: Status says
   what is wrong, the job in flight (if any) is cancelled, nothing is sent.
2. ``Run`` true: the component's :class:`~gh_client.worker.JobWorker` (one per component,
   kept across solutions) gets the scene. A new scene or server cancels the job in flight
   and submits a new job; the same one changes nothing. ``Run`` false cancels the job.
3. The worker's thread polls the job; its progress shows under the component
   (``ghenv.Component.Message``, redrawn on the UI thread); when the result arrives it
   expires the component on the UI thread, and the next solution outputs it.
4. Outputs come from the current result, or the last one while a new one is computed
   (Status says so).

Inputs: Outline, Cutters, Labels, Thickness, Shrinkage, Angles (tree), Material, Preset,
Server, Run; optional extra inputs, if you add them to the component: ApiKey, Field
(k1 | k2 | mean | gaussian, the mesh colours), Min and Max (legend range), Scale (length of
the Dir1 lines), Tolerance (curve sampling), EstimateError (true: the result carries an
estimate of its mesh error, shown in Status). Outputs: Mesh, K1, K2, Dir1, Status, Residual.

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

from .inputs import (
    DEFAULT_MATERIAL,
    DEFAULT_PRESET,
    SceneInputError,
    build_scene,
    normalize_units,
    parse_flag,
    unit_label,
)
from .results import scale_result, status_lines
from .worker import JobWorker, get_worker

__all__ = ["DEFAULT_MATERIAL", "DEFAULT_PRESET", "DEFAULT_SERVER", "INPUTS", "OPTIONAL_INPUTS",
           "OUTPUTS", "solve"]

INPUTS = ("Outline", "Cutters", "Labels", "Thickness", "Shrinkage", "Angles", "Material",
          "Preset", "Server", "Run")
OPTIONAL_INPUTS = ("ApiKey", "Field", "Min", "Max", "Scale", "Tolerance", "EstimateError")
OUTPUTS = ("Mesh", "K1", "K2", "Dir1", "Status", "Residual")

_STRING_TYPES = (type(u""), type(""))

DEFAULT_SERVER = "http://127.0.0.1:8000"


def _first(value):
    """A list input's first item, or an item input as is."""
    if isinstance(value, (list, tuple)):
        return value[0] if value else None
    return value


def _text(value):
    v = _first(value)
    if v is None:
        return None
    v = str(v).strip()
    return v or None


def _float(value):
    v = _first(value)
    if v is None or (isinstance(v, _STRING_TYPES) and not v.strip()):
        return None
    return float(v)


def _make_worker(component, rh, client_factory, poll_interval):
    def on_progress(snap):
        rh.show_message(component, snap["message"])

    def on_done(snap):
        rh.expire_later(component)

    return JobWorker(client_factory=client_factory, poll_interval=poll_interval,
                     on_progress=on_progress, on_done=on_done)


def _scene(rh, inputs, units):
    tol = _float(inputs.get("Tolerance"))
    material = rh.to_list(inputs.get("Material")) or [DEFAULT_MATERIAL]
    scene = build_scene(
        outline=rh.outline_rings(inputs.get("Outline"), tol),
        cutters=rh.cutter_polylines(inputs.get("Cutters"), tol),
        labels=rh.points_xyz(inputs.get("Labels")),
        thickness=rh.to_list(inputs.get("Thickness")),
        shrinkage=rh.to_list(inputs.get("Shrinkage")),
        angles=rh.tree_branches(inputs.get("Angles")),
        material=[str(m) if not isinstance(m, dict) else m for m in material],
        preset=_text(inputs.get("Preset")) or DEFAULT_PRESET,
        units=units,
    )
    if parse_flag(_first(inputs.get("EstimateError")), "EstimateError"):
        scene["mesh"]["estimate_error"] = True
    return scene


def solve(ghenv, inputs, rh=None, client_factory=None, poll_interval=0.3):
    """One solution of the Morph component: returns a dict of the six outputs."""
    if rh is None:
        from . import rhino as rh
    comp = ghenv.Component
    out = dict((name, None) for name in OUTPUTS)
    worker = get_worker(str(comp.InstanceGuid),
                        lambda: _make_worker(comp, rh, client_factory, poll_interval))
    run = bool(_first(inputs.get("Run")))
    server = _text(inputs.get("Server")) or DEFAULT_SERVER
    api_key = _text(inputs.get("ApiKey"))
    status = []
    try:
        units = rh.document_units()
        factor = normalize_units(units)[1]
        scene = _scene(rh, inputs, units)
    except (SceneInputError, ValueError) as e:
        worker.cancel("input error")
        comp.Message = "input error"
        rh.runtime_message(comp, "warning", str(e))
        out["Status"] = str(e)
        return out

    if run:
        worker.request(scene, server, api_key)
    else:
        worker.cancel("Run is off")
    snap = worker.snapshot()
    comp.Message = snap["message"]

    if snap["error"]:
        status.append(snap["error"])
        rh.runtime_message(comp, "error", snap["error"])
    result = snap["result"]
    if result is None and snap["last_result"] is not None:
        result = snap["last_result"]
        status.append("Showing the previous result (%s)." % (
            "Run is off" if not run else "computing the new one: " + snap["message"]))
    elif result is None and run and not snap["error"]:
        status.append("Computing: " + snap["message"])
    elif not run:
        status.append("Run is off.")
    if result is None:
        out["Status"] = "\n".join(status)
        return out

    shown = scale_result(result, factor)
    status.extend(status_lines(shown, unit_label(units)))
    field = _text(inputs.get("Field")) or "k1"
    try:
        mesh, (lo, hi) = rh.result_mesh(shown, field, _float(inputs.get("Min")),
                                        _float(inputs.get("Max")))
        status.append("colours: %s from %.4g (blue) to %.4g (red)" % (field, lo, hi))
    except ValueError as e:
        mesh = None
        status.append(str(e))
    out["Mesh"] = mesh
    out["K1"] = list(shown["fields"]["k1"])
    out["K2"] = list(shown["fields"]["k2"])
    out["Dir1"] = rh.direction_lines(shown, "dir1", _float(inputs.get("Scale")))
    out["Residual"] = shown.get("residual")
    out["Status"] = "\n".join(status)
    return out
