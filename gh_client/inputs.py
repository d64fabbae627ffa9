"""The Morph inputs: their presets, defaults and units, and plain Python lists -> a
wire-format v1 scene dict (docs/wire-format.md). No Rhino here.

This module is the one copy of what the GhPython components (:mod:`gh_client.component`)
and the Hops function (:mod:`server.hops`) share: :data:`DEFAULT_MATERIAL`,
:data:`DEFAULT_PRESET`, :data:`MESH_PRESETS`, :data:`MATERIAL_PRESETS` and the unit table
(:func:`normalize_units`, :func:`unit_label`).

:mod:`gh_client.rhino` turns Grasshopper inputs into plain lists; :func:`build_scene` turns
those into the scene the service takes::

    scene = build_scene(
        outline=[[0, 0], [10, 0], [10, 4], [0, 4]],   # one closed polyline, or several
        angles={(0,): [0], (1,): [90]},               # per-ply branches, see below
        thickness=[0.1],                              # one for all plies, or one per ply
        shrinkage=[0.0, 0.01],                        # fractions: 0.01 = 1 %
        material="carbon_epoxy", preset="preview", units="cm")

Inputs (every length in ``units``; only x and y of a point count):

- ``outline``: the panel's outline, a list of points ``[x, y]`` or ``[x, y, z]`` (closed
  implicitly; a repeated first point is dropped), or a list of such rings, of which the one
  with the largest area is the outline and the others are holes. The points must lie in one
  plane parallel to XY (z constant). A dict is taken as a ready ``surface``.
- ``holes``: more rings cut out of the panel (optional).
- ``cutters``: polylines that split the panel into regions (open ones cross the outline;
  closed ones repeat their first point at the end).
- ``labels``: label points, one per region, in the order of the angles that go with them.
- ``angles``: the fiber angles (degrees, counter-clockwise from +x) as tree branches: a dict
  ``{path: [values]}`` or a list of ``(path, [values])`` pairs; a path is a tuple of ints or
  a string like ``"{1;0}"``. A plain list of lists means branches ``{0}, {1}, ...``.
  For ply ``p`` (bottom ply = 0):

  * one branch ``{p}`` with one angle: fibers at that angle everywhere (``uniform``);
    the value ``"iso"`` (or None) makes the ply isotropic (no fibers);
  * one branch ``{p}`` with one angle per label point: ``regions`` (each label's region gets
    its angle; regions without a label get ``default_angle``); one more angle than labels
    sets that ply's default angle;
  * branches ``{p;0}, {p;1}, ...``: ``pixels``, row ``r`` of the ply's angle matrix
    (row 0 at min y, column 0 at min x; the cells tile the outline's bounding box).

  The number of plies is the number of distinct ``p``; every ply from 0 up needs a branch.
- ``thickness``, ``shrinkage``, ``material``: one value for all plies or one per ply.
  Shrinkage is a fraction (0.03 = 3 %, positive shrinks, 0 = passive ply) across the fibers,
  or a dict ``{"transverse": .., "fiber": ..}``. A material is a preset name
  (:data:`MATERIAL_PRESETS`: ``"carbon_epoxy"``, ``"glass_epoxy"``, ``"aramid_epoxy"``,
  ``"isotropic_resin"``), a dict of constants, or that dict as JSON text.
- ``preset``: mesh fineness, one of :data:`MESH_PRESETS` (``"preview"``, ``"default"`` or
  ``"accurate"``), a number: the mesh's edge length, or a percentage such as ``"1%"``: the
  curvature error to reach (``mesh.target_error``: the mesh is refined until the estimate
  is below it).
- ``units``: ``"mm"``, ``"cm"`` or ``"m"`` (Rhino's names such as ``"Millimeters"`` too).
  Inches and feet are sent in cm: the lengths are multiplied by :func:`unit_factor`; turn the
  result back with :func:`gh_client.results.scale_result`.

Every problem raises :class:`SceneInputError` whose message starts with the input's name
(``"Angles: branch {1} has 3 angles but there are 2 label points ..."``).

Standard library only; runs on IronPython 2.7 and CPython 3.9+.
"""

from __future__ import absolute_import, division, print_function

import json

__all__ = [
    "DEFAULT_MATERIAL",
    "DEFAULT_PRESET",
    "MATERIAL_PRESETS",
    "MESH_PRESETS",
    "SceneInputError",
    "angle_plies",
    "build_scene",
    "format_path",
    "normalize_units",
    "parse_flag",
    "parse_path",
    "unit_factor",
    "unit_label",
]

#: Mesh fineness presets, coarsest first (the solver's ``mesh.preset``).
MESH_PRESETS = ("preview", "default", "accurate")
#: Material preset names the solver knows (``plies[i].material``).
MATERIAL_PRESETS = ("carbon_epoxy", "glass_epoxy", "aramid_epoxy", "isotropic_resin")
#: What the components and the Hops function use when Material is not given.
DEFAULT_MATERIAL = "carbon_epoxy"
#: What the components and the Hops function use when Preset is not given.
DEFAULT_PRESET = "preview"

_STRING_TYPES = (type(u""), type(""))
_ISO_WORDS = ("iso", "isotropic", "none", "")

# name -> (wire units, factor: wire length = factor * input length, short label)
_UNITS = {
    "mm": ("mm", 1.0, "mm"), "millimeter": ("mm", 1.0, "mm"),
    "millimeters": ("mm", 1.0, "mm"), "millimetre": ("mm", 1.0, "mm"),
    "millimetres": ("mm", 1.0, "mm"),
    "cm": ("cm", 1.0, "cm"), "centimeter": ("cm", 1.0, "cm"),
    "centimeters": ("cm", 1.0, "cm"), "centimetre": ("cm", 1.0, "cm"),
    "centimetres": ("cm", 1.0, "cm"),
    "m": ("m", 1.0, "m"), "meter": ("m", 1.0, "m"), "meters": ("m", 1.0, "m"),
    "metre": ("m", 1.0, "m"), "metres": ("m", 1.0, "m"),
    "in": ("cm", 2.54, "in"), "inch": ("cm", 2.54, "in"), "inches": ("cm", 2.54, "in"),
    "ft": ("cm", 30.48, "ft"), "foot": ("cm", 30.48, "ft"), "feet": ("cm", 30.48, "ft"),
}


class SceneInputError(ValueError):
    """Bad component input. ``input`` names it ("Angles"); the message starts with it."""

    def __init__(self, input_name, message):
        self.input = input_name
        self.message = message
        super(SceneInputError, self).__init__("%s: %s" % (input_name, message))


# -- small helpers ---------------------------------------------------------------------------


def _isfinite(x):
    return x == x and x not in (float("inf"), float("-inf"))


def _number(value, what, input_name):
    """A finite float from a number or numeric text, else SceneInputError."""
    if isinstance(value, bool):
        raise SceneInputError(input_name, "%s is %r, not a number" % (what, value))
    try:
        x = float(value.strip()) if isinstance(value, _STRING_TYPES) else float(value)
    except (TypeError, ValueError, AttributeError):
        raise SceneInputError(input_name, "%s is %r, not a number" % (what, value))
    if not _isfinite(x):
        raise SceneInputError(input_name, "%s is %r; it must be a finite number" % (what, value))
    return x


def parse_flag(value, input_name):
    """A Boolean Toggle's value (or 0/1, "true"/"false", "yes"/"no") -> bool; nothing
    connected (None, "") -> False; anything else is a SceneInputError naming the input."""
    if value is None or isinstance(value, bool):
        return bool(value)
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    if isinstance(value, _STRING_TYPES):
        key = value.strip().lower()
        if key in ("", "false", "0", "no"):
            return False
        if key in ("true", "1", "yes"):
            return True
    raise SceneInputError(input_name, "%r is not true or false; connect a Boolean Toggle"
                          % (value,))


def _fmt(x):
    return "%g" % x


def _unit_entry(units):
    key = str(units).strip().lower()
    if key.startswith("unitsystem."):
        key = key[len("unitsystem."):]
    if key not in _UNITS:
        raise SceneInputError(
            "Units",
            "%r is not supported; draw in millimeters, centimeters, meters, inches or feet"
            % (units,),
        )
    return _UNITS[key]


def normalize_units(units):
    """``"Millimeters"`` -> ``("mm", 1.0)``; ``"inches"`` -> ``("cm", 2.54)``."""
    if units is None:
        return ("cm", 1.0)
    wire, factor, _ = _unit_entry(units)
    return (wire, factor)


def unit_label(units):
    """The short name of a unit for display: ``"Inches"`` -> ``"in"``, ``"Millimeters"`` ->
    ``"mm"`` (None: ``"cm"``, the scene's default)."""
    if units is None:
        return "cm"
    return _unit_entry(units)[2]


def unit_factor(units):
    """The factor that turns a length in ``units`` into the scene's (wire) units."""
    return normalize_units(units)[1]


def _point(p, what, input_name, factor):
    try:
        n = len(p)
    except TypeError:
        raise SceneInputError(input_name, "%s is %r, not a point [x, y]" % (what, p))
    if n < 2 or n > 3:
        raise SceneInputError(input_name, "%s has %d coordinates; give [x, y] or [x, y, z]"
                              % (what, n))
    return [_number(p[i], what, input_name) * factor for i in range(n)]


def _ring_area(xy):
    a = 0.0
    n = len(xy)
    for i in range(n):
        x0, y0 = xy[i][0], xy[i][1]
        x1, y1 = xy[(i + 1) % n][0], xy[(i + 1) % n][1]
        a += x0 * y1 - x1 * y0
    return 0.5 * a


def _check_flat(points, what, input_name):
    """Points of a ring must lie in one plane z = const (the panel is drawn flat in XY)."""
    zs = [p[2] for p in points if len(p) > 2]
    if not zs:
        return
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    size = max(max(xs) - min(xs), max(ys) - min(ys), 1e-300)
    if max(zs) - min(zs) > 1e-4 * size:
        raise SceneInputError(
            input_name,
            "%s is not flat in the XY plane (its z goes from %s to %s); draw the panel in "
            "the Top view, in a plane parallel to XY" % (what, _fmt(min(zs)), _fmt(max(zs))),
        )


def _ring(points, what, input_name, factor):
    """A ring of [x, y] points without the repeated closing point."""
    if points is None:
        raise SceneInputError(input_name, "%s is missing" % what)
    pts = [_point(p, "%s point %d" % (what, i), input_name, factor) for i, p in
           enumerate(points)]
    _check_flat(pts, what, input_name)
    xy = []  # type: list[list[float]]
    for p in pts:
        q = [p[0], p[1]]
        if not xy or q != xy[-1]:
            xy.append(q)
    while len(xy) > 1 and xy[0] == xy[-1]:
        xy.pop()
    if len(xy) < 3:
        raise SceneInputError(
            input_name,
            "%s has %d distinct points; a closed outline needs at least 3" % (what, len(xy)),
        )
    if abs(_ring_area(xy)) == 0.0:
        raise SceneInputError(input_name, "%s encloses no area (its points lie on a line)"
                              % what)
    return xy


def _is_point(p):
    try:
        return 2 <= len(p) <= 3 and not any(hasattr(c, "__len__") and
                                            not isinstance(c, _STRING_TYPES) for c in p)
    except TypeError:
        return False


def _rings(value):
    """A ring or a list of rings -> a list of rings."""
    if not value:
        return []
    first = value[0]
    if _is_point(first):
        return [value]
    return list(value)


def _scale_surface(surface, factor):
    s = dict(surface)
    if factor == 1.0:
        return s
    for key in ("length", "width"):
        if key in s:
            s[key] = s[key] * factor
    if "boundary" in s:
        s["boundary"] = [[p[0] * factor, p[1] * factor] for p in s["boundary"]]
    if "holes" in s:
        s["holes"] = [[[p[0] * factor, p[1] * factor] for p in h] for h in s["holes"]]
    return s


def _surface(outline, holes, factor):
    if isinstance(outline, dict):
        return _scale_surface(outline, factor)
    rings = _rings(outline)
    if not rings:
        raise SceneInputError("Outline", "no outline given; connect a closed planar curve")
    names = ["curve %d" % i for i in range(len(rings))] if len(rings) > 1 else ["the outline"]
    xy = [_ring(r, names[i], "Outline", factor) for i, r in enumerate(rings)]
    order = sorted(range(len(xy)), key=lambda i: -abs(_ring_area(xy[i])))
    boundary = xy[order[0]]
    hole_rings = [xy[i] for i in order[1:]]
    for i, h in enumerate(_rings(holes)):
        hole_rings.append(_ring(h, "hole %d" % i, "Holes", factor))
    surface = {"kind": "freeform", "boundary": boundary}
    if hole_rings:
        surface["holes"] = hole_rings
    return surface


def _polylines(value, input_name, factor):
    out = []
    for i, pl in enumerate(_rings(value) if value else []):
        if pl is None:
            continue
        pts = [_point(p, "cutter %d point %d" % (i, j), input_name, factor)[:2]
               for j, p in enumerate(pl)]
        dedup = []  # type: list[list[float]]
        for q in pts:
            if not dedup or q != dedup[-1]:
                dedup.append(q)
        if len(dedup) < 2:
            raise SceneInputError(input_name, "cutter %d has fewer than 2 distinct points" % i)
        out.append(dedup)
    return out


def _labels(value, factor):
    if not value:
        return []
    if _is_point(value) and not _is_point(value[0]):
        value = [value]
    return [_point(p, "label point %d" % i, "Labels", factor)[:2] for i, p in enumerate(value)]


# -- angle trees -----------------------------------------------------------------------------


def parse_path(path):
    """``(1, 0)``, ``[1, 0]``, ``"{1;0}"``, ``"1;0"``, ``1`` -> ``(1, 0)``."""
    if isinstance(path, _STRING_TYPES):
        text = path.strip().strip("{}").strip()
        if not text:
            raise SceneInputError("Angles", "empty branch path %r" % (path,))
        try:
            return tuple(int(t) for t in text.split(";"))
        except ValueError:
            raise SceneInputError("Angles", "branch path %r is not like {0} or {1;2}" % (path,))
    if isinstance(path, int):
        return (path,)
    try:
        return tuple(int(i) for i in path)
    except (TypeError, ValueError):
        raise SceneInputError("Angles", "branch path %r is not like {0} or {1;2}" % (path,))


def format_path(path):
    """``(1, 0)`` -> ``"{1;0}"``."""
    return "{" + ";".join(str(i) for i in path) + "}"


def _is_pair(item):
    """``(path, [values])`` with a path that is a tuple, a string or an int."""
    return (isinstance(item, (tuple, list)) and len(item) == 2 and
            isinstance(item[1], (list, tuple)) and not isinstance(item[0], (bool, float, list))
            and isinstance(item[0], (tuple, int) + _STRING_TYPES))


def _branches(angles):
    """Any accepted form of the Angles input -> sorted list of (path tuple, list of values).

    A dict or a list of (path, values) pairs is a tree; a list of lists is branches {0},
    {1}, ...; a flat list of values is the single branch {0} (as in Grasshopper).
    """
    if angles is None:
        raise SceneInputError("Angles", "no fiber angles given; give one branch per ply "
                              "({0} = bottom ply)")
    if isinstance(angles, dict):
        items = list(angles.items())
    else:
        items = list(angles)
        if items and all(_is_pair(it) for it in items):
            pass
        elif items and all(isinstance(it, (list, tuple)) for it in items):
            items = [((i,), list(v)) for i, v in enumerate(items)]
        else:
            items = [((0,), items)] if items else []
    out = []
    seen = set()
    for path, values in items:
        p = parse_path(path)
        if p in seen:
            raise SceneInputError("Angles", "branch %s appears twice" % format_path(p))
        seen.add(p)
        if any(i < 0 for i in p):
            raise SceneInputError("Angles", "branch %s has a negative index" % format_path(p))
        out.append((p, list(values) if values is not None else []))
    if not out:
        raise SceneInputError("Angles", "the tree is empty; give one branch per ply "
                              "({0} = bottom ply)")
    out.sort(key=lambda pv: pv[0])
    return out


def _is_iso(v):
    return v is None or (isinstance(v, _STRING_TYPES) and v.strip().lower() in _ISO_WORDS)


def _angle_value(v, path):
    if isinstance(v, bool):
        raise SceneInputError("Angles", "branch %s holds %r, not an angle in degrees"
                              % (format_path(path), v))
    try:
        x = float(v.strip()) if isinstance(v, _STRING_TYPES) else float(v)
    except (TypeError, ValueError, AttributeError):
        raise SceneInputError("Angles", "branch %s holds %r, not an angle in degrees"
                              % (format_path(path), v))
    if not _isfinite(x):
        raise SceneInputError("Angles", "branch %s holds %r; angles must be finite"
                              % (format_path(path), v))
    return x


def angle_plies(angles, n_labels=0, has_cutters=False, default_angle=0.0, labels=None,
                cutters=None):
    """Per-ply ``fibers`` dicts from the Angles branches (see the module docstring)."""
    branches = _branches(angles)
    by_ply = {}  # type: dict[int, list]
    for path, values in branches:
        if len(path) > 2:
            raise SceneInputError(
                "Angles",
                "branch %s has %d indices; use {ply} or {ply;row} (Simplify or Flatten the "
                "tree first)" % (format_path(path), len(path)),
            )
        by_ply.setdefault(path[0], []).append((path, values))
    n_plies = max(by_ply) + 1
    missing = [p for p in range(n_plies) if p not in by_ply]
    if missing:
        raise SceneInputError(
            "Angles",
            "no branch for ply %d (the tree has %s); every ply from {0} (bottom) up needs "
            "a branch" % (missing[0], ", ".join(format_path(pv[0]) for pv in branches)),
        )
    fibers = []
    for p in range(n_plies):
        group = by_ply[p]
        lengths = set(len(path) for path, _ in group)
        if len(lengths) > 1:
            raise SceneInputError(
                "Angles",
                "ply %d mixes a branch {%d} with pixel rows {%d;r}; use one or the other"
                % (p, p, p),
            )
        if lengths == set([1]):
            fibers.append(_ply_fibers(p, group[0][1], n_labels, has_cutters, default_angle,
                                      labels, cutters))
        else:
            fibers.append(_pixel_fibers(p, group))
    return fibers


def _ply_fibers(p, values, n_labels, has_cutters, default_angle, labels, cutters):
    path = (p,)
    n = len(values)
    if n == 0:
        raise SceneInputError("Angles", "branch %s is empty; give the ply's fiber angle"
                              % format_path(path))
    if n == 1:
        if _is_iso(values[0]):
            return {"kind": "isotropic"}
        return {"kind": "uniform", "angle": _angle_value(values[0], path)}
    if n_labels == 0:
        raise SceneInputError(
            "Angles",
            "branch %s has %d angles but there are no label points (Labels); give one angle "
            "for the whole ply, one angle per label point, or pixel rows {%d;0}, {%d;1}, ... "
            "(to give one angle per ply, put each in its own branch: Graft, then Simplify Tree)"
            % (format_path(path), n, p, p),
        )
    if n == n_labels or n == n_labels + 1:
        vals = [_angle_value(v, path) for v in values]
        if not has_cutters:
            raise SceneInputError(
                "Angles",
                "ply %d gives one angle per label point, but there are no Cutters to split "
                "the panel into regions" % p,
            )
        default = vals[n_labels] if n == n_labels + 1 else _number(default_angle, "the "
                                                                   "default angle", "Angles")
        return {
            "kind": "regions",
            "cutters": [list(c) for c in (cutters or [])],
            "regions": [{"point": list(labels[i]), "angle": vals[i]} for i in range(n_labels)],
            "default_angle": default,
        }
    raise SceneInputError(
        "Angles",
        "branch %s has %d angles but there are %d label points; give one angle for the whole "
        "ply, one per label point (%d), or one per label point plus the default angle (%d)"
        % (format_path(path), n, n_labels, n_labels, n_labels + 1),
    )


def _pixel_fibers(p, group):
    rows = sorted(group, key=lambda pv: pv[0][1])
    idx = [path[1] for path, _ in rows]
    if idx != list(range(len(rows))):
        gap = [r for r in range(len(rows) + 1) if r not in idx][0]
        raise SceneInputError(
            "Angles",
            "ply %d has pixel rows %s but no row {%d;%d}; rows must run from {%d;0} without "
            "gaps" % (p, ", ".join(format_path(path) for path, _ in rows), p, gap, p),
        )
    matrix = []
    for path, values in rows:
        if not values:
            raise SceneInputError("Angles", "pixel row %s is empty" % format_path(path))
        if any(_is_iso(v) for v in values):
            raise SceneInputError("Angles", "pixel row %s holds a non-angle; a pixel ply "
                                  "needs an angle in every cell" % format_path(path))
        matrix.append([_angle_value(v, path) for v in values])
    widths = set(len(r) for r in matrix)
    if len(widths) > 1:
        lens = ", ".join("%s: %d" % (format_path(path), len(v)) for path, v in rows)
        raise SceneInputError(
            "Angles",
            "ply %d's pixel rows have different lengths (%s); every row needs the same "
            "number of cells" % (p, lens),
        )
    return {"kind": "pixels", "angles": matrix}


# -- per-ply values --------------------------------------------------------------------------


def _per_ply(value, n_plies, input_name, what):
    if isinstance(value, (list, tuple)):
        vals = list(value)
    else:
        vals = [value]
    vals = [v for v in vals if v is not None and not (isinstance(v, _STRING_TYPES) and
                                                       not v.strip())]
    if not vals:
        raise SceneInputError(input_name, "no value; give %s for all plies or one per ply"
                              % what)
    if len(vals) == 1:
        return vals * n_plies
    if len(vals) != n_plies:
        raise SceneInputError(
            input_name,
            "%d values for %d plies (Angles has branches for plies 0..%d); give one value "
            "for all plies or one per ply, bottom first" % (len(vals), n_plies, n_plies - 1),
        )
    return vals


def _thickness(v, i, factor):
    t = _number(v, "ply %d's thickness %r" % (i, v), "Thickness")
    if t <= 0:
        raise SceneInputError("Thickness", "ply %d's thickness is %s; it must be greater "
                              "than 0" % (i, _fmt(t)))
    return t * factor


def _shrink_value(v, i, key="shrinkage"):
    s = _number(v, "ply %d's %s %r" % (i, key, v), "Shrinkage")
    if not -1.0 < s < 1.0:
        raise SceneInputError(
            "Shrinkage",
            "ply %d's %s is %s, which is not a fraction; write 0.03 for 3 %% (positive "
            "shrinks, 0 = passive ply)" % (i, key, _fmt(s)),
        )
    return s


def _shrinkage(v, i):
    if isinstance(v, dict):
        out = {}
        for key in v:
            if key not in ("transverse", "fiber"):
                raise SceneInputError("Shrinkage", "ply %d: unknown key %r; use 'transverse' "
                                      "and 'fiber'" % (i, key))
            out[key] = _shrink_value(v[key], i, key)
        return out
    return _shrink_value(v, i)


def _material(v, i):
    if isinstance(v, dict):
        return dict(v)
    if isinstance(v, _STRING_TYPES):
        text = v.strip()
        if text.startswith("{"):
            try:
                m = json.loads(text)
            except ValueError as e:
                raise SceneInputError("Material", "ply %d's material is not valid JSON: %s"
                                      % (i, e))
            if not isinstance(m, dict):
                raise SceneInputError("Material", "ply %d's material must be a JSON object"
                                      % i)
            return m
        return text
    raise SceneInputError("Material", "ply %d's material is %r; give a preset name such as "
                          "%s or a JSON object of constants" % (i, v, DEFAULT_MATERIAL))


def _mesh(preset, factor):
    if preset is None or (isinstance(preset, _STRING_TYPES) and not preset.strip()):
        return {"preset": "default"}
    if isinstance(preset, dict):
        return dict(preset)
    if isinstance(preset, _STRING_TYPES):
        key = preset.strip().lower()
        if key in MESH_PRESETS:
            return {"preset": key}
        if key.endswith("%"):  # a target error: refine until the estimate is below it
            try:
                pct = float(key[:-1])
            except ValueError:
                pct = float("nan")
            if not (_isfinite(pct) and 0 < pct <= 50):
                raise SceneInputError("Preset", "%r is not a target error; give a percentage "
                                      "above 0 and at most 50, e.g. '1%%'" % (preset,))
            return {"target_error": pct / 100.0}
        try:
            size = float(key)
        except ValueError:
            raise SceneInputError("Preset", "%r is not a mesh preset; use %s, an edge "
                                  "length (a number) or a target error such as '1%%'"
                                  % (preset, ", ".join(MESH_PRESETS)))
    else:
        size = _number(preset, "the mesh size", "Preset")
    if not (_isfinite(size) and size > 0):
        raise SceneInputError("Preset", "the mesh edge length must be a positive number, "
                              "got %r" % (preset,))
    return {"size": size * factor}


def build_scene(outline, angles, thickness, shrinkage, material=DEFAULT_MATERIAL, cutters=None,
                labels=None, preset=None, units="cm", default_angle=0.0, holes=None,
                solver=None, effects=None):
    """A wire-format v1 scene dict from plain lists (see the module docstring)."""
    wire_units, factor = normalize_units(units)
    surface = _surface(outline, holes, factor)
    cutter_list = _polylines(cutters, "Cutters", factor)
    label_list = _labels(labels, factor)
    fibers = angle_plies(angles, n_labels=len(label_list), has_cutters=bool(cutter_list),
                         default_angle=default_angle, labels=label_list, cutters=cutter_list)
    n = len(fibers)
    thick = [_thickness(v, i, factor) for i, v in
             enumerate(_per_ply(thickness, n, "Thickness", "a thickness"))]
    shrink = [_shrinkage(v, i) for i, v in
              enumerate(_per_ply(shrinkage, n, "Shrinkage", "a shrinkage (0.03 = 3 %)"))]
    mats = [_material(v, i) for i, v in
            enumerate(_per_ply(material if material is not None else DEFAULT_MATERIAL, n,
                               "Material", "a material"))]
    plies = []
    for i in range(n):
        plies.append({"thickness": thick[i], "material": mats[i], "fibers": fibers[i],
                      "shrinkage": shrink[i]})
    scene = {"version": 1, "units": wire_units, "surface": surface, "plies": plies,
             "mesh": _mesh(preset, factor)}
    if effects:
        scene["effects"] = dict(effects)
    if solver:
        scene["solver"] = dict(solver)
    return scene
