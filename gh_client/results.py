"""Reading a result (wire format v1) for display: fields, legend, colours, segments, text.

No Rhino here: :mod:`gh_client.rhino` turns these plain values into Rhino geometry.

- :func:`field_values` - a per-vertex field (``k1``, ``k2``, ``mean``, ``gaussian``).
- :func:`legend_range` - the colour legend's (min, max): the user's values, or by default
  symmetric about 0 (``-m .. m`` with ``m`` the largest magnitude), so that white is flat,
  red bends toward the top ply (positive) and blue away from it (negative). Giving only one
  end mirrors it.
- :func:`colour` / :func:`vertex_colours` - a blue-white-red ramp (ColorBrewer RdBu).
- :func:`direction_segments` - a segment through each vertex along ``dir1`` (or ``dir2``).
- :func:`scale_result` - a result in other length units (inches, feet: see
  :func:`gh_client.inputs.unit_factor`).
- :func:`status_lines` - a short text summary for a Grasshopper panel.

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

import copy
import math

__all__ = [
    "COLOUR_FIELDS",
    "colour",
    "direction_segments",
    "field_values",
    "legend_range",
    "mean_edge_length",
    "scale_result",
    "status_lines",
    "vertex_colours",
]

COLOUR_FIELDS = ("k1", "k2", "mean", "gaussian")

# ColorBrewer RdBu (reversed): negative blue, zero white, positive red
_RAMP = [
    (33, 102, 172),
    (103, 169, 207),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (239, 138, 98),
    (178, 24, 43),
]


def field_values(result, name):
    """The per-vertex values of field ``name`` (k1, k2, mean, gaussian) as floats."""
    key = str(name).strip().lower() if name is not None else "k1"
    if key not in COLOUR_FIELDS:
        raise ValueError("field %r is not one of %s" % (name, ", ".join(COLOUR_FIELDS)))
    fields = (result or {}).get("fields") or {}
    if key not in fields:
        raise ValueError("the result has no field %r" % key)
    return [float(v) for v in fields[key]]


def legend_range(values, lo=None, hi=None):
    """(min, max) of the colour legend. Defaults: symmetric about 0 from the data."""
    if lo is not None and hi is None:
        hi = -float(lo) if float(lo) < 0 else None
    if hi is not None and lo is None:
        lo = -float(hi) if float(hi) > 0 else None
    if lo is None or hi is None:
        m = max([abs(v) for v in values if v == v] or [0.0])
        if m == 0.0:
            m = 1.0
        lo = -m if lo is None else lo
        hi = m if hi is None else hi
    lo, hi = float(lo), float(hi)
    if lo > hi:
        lo, hi = hi, lo
    if lo == hi:
        d = abs(lo) * 1e-9 or 1e-12
        lo, hi = lo - d, hi + d
    return lo, hi


def colour(value, lo, hi):
    """(r, g, b) in 0..255 for ``value`` on the legend ``lo..hi`` (clamped)."""
    if value != value:  # NaN: grey
        return (128, 128, 128)
    t = (float(value) - lo) / (hi - lo)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    x = t * (len(_RAMP) - 1)
    i = min(int(math.floor(x)), len(_RAMP) - 2)
    f = x - i
    a, b = _RAMP[i], _RAMP[i + 1]
    return tuple(int(round(a[k] + (b[k] - a[k]) * f)) for k in range(3))


def vertex_colours(values, lo, hi):
    return [colour(v, lo, hi) for v in values]


def mean_edge_length(vertices, faces):
    """Mean length of the mesh's face edges (each edge once per face)."""
    total, count = 0.0, 0
    for f in faces:
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            p, q = vertices[a], vertices[b]
            total += math.sqrt(sum((p[k] - q[k]) ** 2 for k in range(3)))
            count += 1
    return total / count if count else 1.0


def direction_segments(result, field="dir1", length=None, proportional=False):
    """((x0, y0, z0), (x1, y1, z1)) per vertex: centred on it, along ``field``.

    ``length`` defaults to 0.8 x the mean edge length. ``proportional=True`` scales each
    segment by ``|k1| / max |k1|`` (``|k2|`` for dir2), so flat spots get short segments.
    """
    mesh = result["mesh"]
    verts = mesh["vertices"]
    dirs = result["fields"][field]
    if length is None:
        length = 0.8 * mean_edge_length(verts, mesh["faces"])
    weights = None
    if proportional:
        k = [abs(float(v)) for v in result["fields"]["k1" if field == "dir1" else "k2"]]
        m = max(k or [0.0]) or 1.0
        weights = [v / m for v in k]
    out = []
    for i, (p, d) in enumerate(zip(verts, dirs)):
        h = 0.5 * float(length) * (weights[i] if weights is not None else 1.0)
        out.append((tuple(p[k] - h * d[k] for k in range(3)),
                    tuple(p[k] + h * d[k] for k in range(3))))
    return out


def _scale_points(points, s):
    return [[c * s for c in p] for p in points]


def scale_result(result, factor):
    """A copy of ``result`` in other units: lengths divided by ``factor``, curvatures
    multiplied (``factor`` = scene units per target unit, e.g. 2.54 for a result in cm shown
    in inches)."""
    if factor == 1.0:
        return result
    r = copy.deepcopy(result)
    inv = 1.0 / factor
    mesh = r.get("mesh") or {}
    for key in ("vertices", "rest"):
        if key in mesh:
            mesh[key] = _scale_points(mesh[key], inv)
    for ply in r.get("plies") or []:
        if "vertices" in ply:
            ply["vertices"] = _scale_points(ply["vertices"], inv)
    fields = r.get("fields") or {}
    for key in ("k1", "k2", "mean"):
        if key in fields:
            fields[key] = [v * factor for v in fields[key]]
    if "gaussian" in fields:
        fields["gaussian"] = [v * factor * factor for v in fields["gaussian"]]
    summary = r.get("summary") or {}
    for key in ("k1", "k2"):
        if key in summary:
            summary[key] = summary[key] * factor
    est = r.get("error_estimate") or {}  # relative and order are unit-free
    for key in ("k1", "k2", "coarse_k1", "coarse_k2"):
        if key in est:
            est[key] = est[key] * factor
    for key in ("size", "coarse_size"):
        if key in est:
            est[key] = est[key] * inv
    return r


def status_lines(result, units=""):
    """A few lines summarising a result, e.g. for the component's Status output."""
    lines = []
    status = result.get("status", "?")
    msg = result.get("message")
    lines.append("%s%s" % (status, (": " + msg) if msg else ""))
    s = result.get("summary") or {}
    per = " 1/%s" % units if units else ""
    if s:
        lines.append("k1 = %.4g%s, k2 = %.4g%s, dir1 = %.1f deg" % (
            s.get("k1", float("nan")), per, s.get("k2", float("nan")), per,
            s.get("dir1_angle", float("nan"))))
    parts = []
    if "residual" in result:
        parts.append("residual %.2e" % result["residual"])
    if "iterations" in result:
        parts.append("%d iterations" % result["iterations"])
    t = (result.get("timing") or {}).get("total_s")
    if t is not None:
        parts.append("%.2f s" % t)
    mesh = result.get("mesh") or {}
    if mesh.get("vertices") is not None:
        parts.append("%d vertices" % len(mesh["vertices"]))
    if parts:
        lines.append(", ".join(parts))
    est = result.get("error_estimate")
    if est:
        lines.append("estimated discretization error %.3g %%%s" % (
            100.0 * est.get("relative", float("nan")),
            "" if est.get("reliable", True) else " (unreliable: see message)"))
    return lines
