"""Geometric checks of a parsed scene, and :func:`parse_scene` (schema, then geometry).

Everything a schema cannot check: the outline and holes (:mod:`solver.geometry.panel`), the
panel's size and the plies' thickness against it, per ply finite angles, a rectangular
non-empty pixel matrix, cutters that split the panel, label points inside the panel and
at most one per region. Every failure is a :class:`SceneError` naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from pydantic import ValidationError
from shapely.geometry import Point, Polygon

from ..geometry.arrangement import cutter_lines, polygon_faces
from ..geometry.panel import diagonal, fmt_xy, surface_polygon
from .errors import SceneError
from .limits import Limits, check_limits
from .schema import (
    MAX_THICKNESS_RATIO,
    MIN_LAMINATE_RATIO,
    MIN_PANEL_SIZE,
    MIN_THICKNESS_RATIO,
    SLIVER_WIDTH,
    PixelFibers,
    RegionFibers,
    Scene,
)

__all__ = ["parse_scene", "validate_geometry"]


def parse_scene(data, *, limits: Limits | None = None) -> Scene:
    """Validate a scene dict (or :class:`Scene`) completely: size limits, schema, geometry.

    The size limits (:mod:`solver.scene.limits`; default
    :data:`~solver.scene.limits.DEFAULT_LIMITS`) are counted on the raw data first, so an
    oversized scene is refused before the schema or any geometry runs.

    Raises :class:`SceneError` for every kind of bad input (its ``detail``
    lists each schema error, or the one geometric error); over a size limit, its subclass
    :class:`~solver.scene.limits.SceneTooLarge`.
    """
    check_limits(data, limits)
    scene = _schema(data)
    validate_geometry(scene)
    return scene


def _schema(data) -> Scene:
    """``data`` checked against the schema only."""
    if isinstance(data, Scene):
        return data
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise SceneError.from_validation(exc, Scene) from None


def validate_geometry(scene) -> None:
    """Check what the schema cannot; raise :class:`SceneError` with the offending field's path.

    ``scene`` is a :class:`Scene` (a dict is checked against the schema first). Checks, in
    order: the freeform outline and holes (see :func:`solver.geometry.panel.check_ring`);
    per ply, finite angles, a rectangular non-empty pixel matrix, cutters that each split the
    panel (cross the outline or close a loop inside it), label points strictly inside the
    panel and off the cutters, at most one label per region.
    """
    scene = _schema(scene)
    panel = surface_polygon(scene.surface, check=True)
    diag = diagonal(panel.bounds)
    if not diag >= MIN_PANEL_SIZE:
        raise SceneError(
            ("surface",),
            f"The panel is only {diag:.3g} {scene.units} across; panels must be at least "
            f"{MIN_PANEL_SIZE:g} {scene.units} across (check the units).",
        )
    _check_thickness(scene, diag)
    for p, ply in enumerate(scene.plies):
        fib = ply.fibers
        base = ("plies", p, "fibers")
        try:
            if fib.kind == "uniform":
                if not math.isfinite(fib.angle):
                    raise SceneError((*base, "angle"), "The fiber angle must be a finite number.")
            elif fib.kind == "pixels":
                _check_pixels(fib, base)
            elif fib.kind == "regions":
                _check_regions(scene, p, fib, panel, base)
        except SceneError as exc:  # say which ply (plies are numbered from 0, bottom first)
            msg = exc.message
            raise SceneError(exc.path, f"In ply {p}, {msg[:1].lower()}{msg[1:]}") from None


def _check_thickness(scene: Scene, diag: float) -> None:
    """Each ply (and region override) between MIN_THICKNESS_RATIO and MAX_THICKNESS_RATIO of
    the panel's diagonal, and the whole laminate (each ply at its thickest, and each at its
    thinnest) between MIN_LAMINATE_RATIO and MAX_THICKNESS_RATIO: thicker is no shell,
    thinner beyond the solver (both are units slips, mostly)."""
    u = scene.units
    lo, hi = MIN_THICKNESS_RATIO * diag, MAX_THICKNESS_RATIO * diag
    total = thinnest = 0.0
    for p, ply in enumerate(scene.plies):
        values: list[tuple[tuple, float]] = [(("plies", p, "thickness"), ply.thickness)]
        if ply.fibers.kind == "regions":
            values += [(("plies", p, "fibers", "regions", k, "thickness"), lab.thickness)
                       for k, lab in enumerate(ply.fibers.regions) if lab.thickness is not None]
        for path, t in values:
            if t >= hi:
                raise SceneError(
                    path,
                    f"Ply {p} is {t:g} {u} thick, more than the panel is across ({diag:.3g} "
                    f"{u}); check the units.",
                )
            if t < lo:
                raise SceneError(
                    path,
                    f"Ply {p} is {t:.3g} {u} thick, thinner than {MIN_THICKNESS_RATIO:g} of the "
                    f"panel's diagonal ({lo:.3g} {u}); check the units.",
                )
        total += max(t for _, t in values)
        thinnest += min(t for _, t in values)
    if thinnest < MIN_LAMINATE_RATIO * diag:
        raise SceneError(
            ("plies",),
            f"The laminate is only {thinnest:.3g} {u} thick (where its plies are thinnest), "
            f"thinner than {MIN_LAMINATE_RATIO:g} of the panel's diagonal "
            f"({MIN_LAMINATE_RATIO * diag:.3g} {u}): a shell this thin is beyond the solver "
            "(its membrane is over 1e10 times stiffer than its bending); check the units.",
        )
    if total >= hi:
        raise SceneError(
            ("plies",),
            f"The plies are {total:g} {u} thick together, more than the panel is across "
            f"({diag:.3g} {u}); check the units.",
        )


def _check_pixels(fib: PixelFibers, base) -> None:
    rows = fib.angles
    if len(rows) == 0:
        raise SceneError((*base, "angles"), "The pixel matrix is empty; give at least one row.")
    n0 = len(rows[0])
    for r, row in enumerate(rows):
        if len(row) == 0:
            raise SceneError((*base, "angles", r), f"Row {r} of the pixel matrix is empty.")
        if len(row) != n0:
            raise SceneError(
                (*base, "angles", r),
                f"Row {r} of the pixel matrix has {len(row)} angle{'s' if len(row) != 1 else ''} "
                f"but row 0 has {n0}; "
                "every row needs the same number of columns.",
            )
    bad = np.argwhere(~np.isfinite(np.asarray(rows, dtype=float)))
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise SceneError((*base, "angles", r, c), "Every angle must be a finite number.")


def _check_regions(scene: Scene, p: int, fib: RegionFibers, panel: Polygon, base) -> None:
    if not math.isfinite(fib.default_angle):
        raise SceneError((*base, "default_angle"), "default_angle must be a finite number.")
    maybe_lines = cutter_lines(fib, panel)
    for k, maybe in enumerate(maybe_lines):
        if maybe is None:
            raise SceneError((*base, "cutters", k), f"Cutter {k} needs at least 2 distinct points.")
    lines = [ln for ln in maybe_lines if ln is not None]  # all of them, as checked above
    faces = polygon_faces(panel, lines)
    n_all = len(faces)
    thin = SLIVER_WIDTH * diagonal(panel.bounds)
    for f in faces:
        width = 2.0 * f.area / f.length  # about the width of a long thin face
        if width < thin:
            rep = f.representative_point()
            k = int(np.argmin([ln.distance(rep) for ln in lines]))
            raise SceneError(
                (*base, "cutters", k),
                f"Cutter {k} runs within about {width:.2g} of the outline or of another cutter "
                f"near {fmt_xy(rep.x, rep.y)}, leaving a sliver of a region too thin to mesh; "
                "make the curves meet exactly or keep them apart.",
            )
    n_none = len(polygon_faces(panel, []))
    for k, line in enumerate(lines):
        if len(polygon_faces(panel, [line])) > n_none:
            continue  # splits the panel by itself
        others = lines[:k] + lines[k + 1 :]
        if len(polygon_faces(panel, others)) < n_all:
            continue  # splits it together with other cutters
        where = "lies outside the panel" if not line.intersects(panel) else "splits nothing"
        raise SceneError(
            (*base, "cutters", k),
            f"Cutter {k} {where}: a cutter must cross the panel from edge to edge, "
            "close a loop inside it, or meet other cutters so that it cuts off a region.",
        )
    faces = polygon_faces(panel, lines)
    tree = shapely.STRtree(faces)  # label lookups in O(log faces)
    owner: dict[int, int] = {}
    for k, lab in enumerate(fib.regions):
        path = (*base, "regions", k, "point")
        if not math.isfinite(lab.angle):
            raise SceneError((*base, "regions", k, "angle"), "The angle must be a finite number.")
        x, y = float(lab.point[0]), float(lab.point[1])
        pt = Point(x, y)
        if not panel.contains(pt):
            where = "on the outline of" if panel.boundary.distance(pt) == 0 else "outside"
            raise SceneError(
                path,
                f"Label point {fmt_xy(x, y)} lies {where} the panel; put it inside the region "
                "it labels.",
            )
        hits = [int(i) for i in tree.query(pt, predicate="within")]
        if len(hits) != 1:
            raise SceneError(
                path,
                f"Label point {fmt_xy(x, y)} lies on a cutter; move it inside the region it "
                "labels.",
            )
        i = hits[0]
        if i in owner:
            raise SceneError(
                path,
                f"Label {k} is in the same region as label {owner[i]}; each region takes at "
                "most one label.",
            )
        owner[i] = k
