"""The Resthopper wire format: reading a solve request's input trees, writing the answer.

A request is ``{"pointer", "values": [{"ParamName", "InnerTree": {"{0}": [{"type", "data"},
...]}}], "absolutetolerance", "angletolerance", "modelunits", ...}``. ``data`` is always a
string: JSON text of a number or a string, ``{"X","Y","Z"}`` for points and vectors, or for
geometry the rhino3dm / RhinoCommon JSON encoding (``{"version", "archive3dm",
"opennurbs", "data"}``). Item and list inputs arrive in one branch (``"0"`` or ``"{0}"``;
Hops sends the branch path the data has in Grasshopper, e.g. ``"{0;2}"`` for the third
item of a grafted list), tree inputs with Grasshopper paths (``"{0}"``, ``"{1;2}"``).

The answer is ``{"values": [one tree per output], "errors": [...], "warnings": [...]}``.
Hops runs the function once per iteration of the component (a grafted list of outlines: one
request per branch) and puts each answer's trees where their keys say; every output of an
answer is therefore in one branch, the path of the request's item and list inputs
(:func:`iteration_path`), so that a grafted list of outlines gives one branch per panel.

What Hops does with the text (RemoteDefinition.GooFromResthopperObject in McNeel's Hops):
a number item is read with ``double.Parse`` in the user's culture, so :func:`number` writes
digits and an exponent only (``"123E-4"``, never ``"0.0123"``, which a comma-decimal culture
reads as 123), and never NaN or Infinity (culture-specific symbols); a text item has its
quotes trimmed but JSON escapes are not undone, so :func:`gh_text` keeps it to printable
ASCII without quotes or backslashes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import rhino3dm
from fastapi.responses import JSONResponse

from gh_client.inputs import SceneInputError, format_path, parse_path

from .errors import HopsInputError
from .params import COMPONENT, COMPONENT_URI, INPUT_NAMES, INPUTS

__all__ = ["ROOT_PATH", "Reply", "answer", "ascii_text", "branches", "collect", "flat",
           "gh_text", "item", "iteration_path", "number", "parse_key", "pointer_ok",
           "read_payload", "tree"]

#: The branch of an answer when the request says nothing else.
ROOT_PATH = "{0}"


@dataclass
class Reply:
    """What an answer carries besides its output values, gathered while the request is read
    (so that an error raised later still comes with the warnings raised before it)."""

    warnings: list[str] = field(default_factory=list)
    #: the branch every output goes in (:func:`iteration_path`)
    path: str = ROOT_PATH


# -- reading ----------------------------------------------------------------------------------


def read_payload(body: bytes, check_pointer: bool) -> dict:
    """The request body -> the request object; raises :class:`HopsInputError`."""
    try:
        payload = json.loads(body) if body.strip() else None
    except (ValueError, RecursionError) as exc:
        raise HopsInputError(f"Request: the body is not valid JSON ({exc}).") from None
    if not isinstance(payload, dict):
        raise HopsInputError("Request: the body must be a Hops solve request, a JSON object "
                             "with 'values'.")
    if check_pointer and not pointer_ok(payload.get("pointer")):
        raise HopsInputError(f"Request: this server has no Hops component "
                             f"'{payload.get('pointer')}'; use {COMPONENT_URI}.")
    return payload


def pointer_ok(pointer, component: str = COMPONENT) -> bool:
    """Whether the request's ``pointer`` names the function ``component`` (``"morph"``,
    ``"hops/morph"``, ``"/hops/morph"`` or the full URL; missing means morph)."""
    if pointer is None or (isinstance(pointer, str) and not pointer.strip()):
        return component == COMPONENT
    p = str(pointer).strip()
    if "://" in p:
        p = p.split("://", 1)[1]
        p = p[p.find("/"):] if "/" in p else ""
    p = p.split("?", 1)[0].strip("/")
    uri = COMPONENT_URI.rsplit("/", 1)[0].strip("/") + "/" + component
    return p in (component, uri)


def parse_key(key):
    """A branch key (``"0"``, ``"{1;2}"``) -> its path tuple, or None if unreadable."""
    try:
        return parse_path(key)
    except SceneInputError:
        return None


def branches(tree) -> list[tuple[str, list]]:
    """An ``InnerTree`` -> ``[(key, items)]`` in path order (unreadable keys last)."""
    if not isinstance(tree, dict):
        return []
    items = [(str(k), v if isinstance(v, list) else [v]) for k, v in tree.items()]
    return sorted(items, key=lambda kv: (parse_key(kv[0]) is None, parse_key(kv[0]) or ()))


def _decode_geometry(value, type_name, input_name):
    try:
        # the static CommonObject.Decode is missing from rhino3dm's bundled stubs
        obj = rhino3dm.CommonObject.Decode(value)  # type: ignore[attr-defined]
    except Exception:  # rhino3dm raises various types on bad archives
        obj = None
    if obj is None:
        raise HopsInputError(f"{input_name}: could not read the geometry sent as "
                             f"{type_name or 'geometry'}; send a curve, surface or Brep.")
    return obj


def _value(item, input_name):
    """One ``{"type", "data"}`` item -> a Python value (number, text, (x, y, z), geometry)."""
    if not isinstance(item, dict):
        return item
    type_name = str(item.get("type") or "")
    data = item.get("data")
    value = data
    if isinstance(data, str):
        try:
            value = json.loads(data)
        except ValueError:
            value = data
    if isinstance(value, dict):
        if {"X", "Y", "Z"} <= set(value):
            return (value["X"], value["Y"], value["Z"])
        if "archive3dm" in value or "opennurbs" in value:
            return _decode_geometry(value, type_name, input_name)
    return value


def collect(values, names=None, component: str = "Morph") -> tuple[dict, list[str]]:
    """``values`` -> ({input name: [(key, [python values])]}, warnings); ``names``: the
    function's input names (default Morph's), ``component`` its name for the warnings."""
    names = INPUT_NAMES if names is None else names
    if not isinstance(values, list):
        raise HopsInputError("Request: 'values' must be a list of inputs "
                             "({\"ParamName\", \"InnerTree\"}).")
    out: dict = {}
    warnings = []
    for entry in values:
        if not isinstance(entry, dict):
            continue
        name = str(entry.get("ParamName") or "")
        if name.startswith("RH_IN:"):
            name = name.split(":")[-1]
        if name not in names:
            warnings.append(f"Input '{name}' is not an input of {component}; it was ignored.")
            continue
        out[name] = [(k, [_value(v, name) for v in items])
                     for k, items in branches(entry.get("InnerTree"))]
    return out, warnings


def iteration_path(inputs, params=None) -> str:
    """The branch of this iteration's outputs: the path of the first item or list input (in
    the component's order) that is not ``{0}``, else ``{0}``.

    Hops sends an item or list input under the path its data has in Grasshopper for the
    iteration (RemoteDefinition.GetPathFromInputData): ``{0;2}`` for the third outline of a
    grafted list. Tree inputs (Angles) come whole and say nothing about the iteration."""
    for p in (INPUTS if params is None else params):
        if p["AtLeast"] == -1 and p["AtMost"] == -1:  # tree access
            continue
        for key, _ in inputs.get(p["Name"], []):
            path = parse_key(key)
            if path is not None and path != (0,):
                return format_path(path)
    return ROOT_PATH


def flat(inputs, name) -> list:
    """All values of an input, every branch in order (None dropped)."""
    return [v for _, items in inputs.get(name, []) for v in items if v is not None]


def item(inputs, name, warnings, default=None):
    """An item input's value (the first, with a warning if there are more)."""
    vals = flat(inputs, name)
    if not vals:
        return default
    if len(vals) > 1:
        warnings.append(f"{name}: takes one value; the first of {len(vals)} was used.")
    return vals[0]


# -- writing ----------------------------------------------------------------------------------


def number(x) -> str | None:
    """A finite number as text any .NET culture parses to the same double: an integer
    mantissa and a decimal exponent (``0.0123`` -> ``"123E-4"``, ``3.0`` -> ``"3"``), the
    shortest that reads back exactly; it is also a JSON number. None for NaN and infinities
    (the caller leaves the item out and says so).

    Read off ``repr`` (Python's shortest round-trip digits) by string operations alone:
    the outputs write one per vertex and field, and this is 4x faster than going
    through ``decimal.Decimal`` (``tests/api/test_hops_numbers.py`` checks the two agree).
    """
    x = float(x)
    if not math.isfinite(x):
        return None
    if x == 0.0:
        return "0"
    text = repr(x)  # "-0.0123", "3.0", "1.5e-05", "1e+16"
    sign = text[0] == "-"
    mantissa, _, e = text.lstrip("-").partition("e")
    whole, _, frac = mantissa.partition(".")
    digits = (whole + frac).lstrip("0")
    exp = (int(e) if e else 0) - len(frac)
    stripped = digits.rstrip("0")
    exp += len(digits) - len(stripped)
    return ("-" if sign else "") + stripped + (f"E{exp}" if exp else "")


def tree(name, rtype, datas, path: str = ROOT_PATH) -> dict:
    """One output: its items in branch ``path`` (no branch when empty)."""
    return {"ParamName": name, "InnerTree": {path: [{"type": rtype, "data": d}
                                                    for d in datas]} if datas else {}}


def ascii_text(text: str) -> str:
    """One line of ASCII (other characters become ``?``)."""
    return " ".join(str(text).split()).encode("ascii", "replace").decode("ascii")


def gh_text(text: str) -> str:
    """The ``data`` of a text item: ASCII, no double quotes (Hops trims them off the ends)
    nor backslashes (Hops shows JSON escapes as they are)."""
    return json.dumps(ascii_text(text).replace('"', "'").replace("\\", "/"))


def answer(values, errors, warnings, status: int = 200, headers=None) -> JSONResponse:
    """The answer (a Resthopper schema). Only a 200 is kept in Hops' memory cache; any other
    status is shown and asked again at the next solve."""
    return JSONResponse({"values": values, "errors": [ascii_text(e) for e in errors],
                         "warnings": [ascii_text(w) for w in warnings]},
                        status_code=status, headers=headers)
