"""The mesh size a scene gets: a preset's edge length is also bounded by the curvature the
plies want.

The discretization's curvature error is about ERROR_COEFF (k h)^2
(:mod:`solver.geometry.meshing`), so a preset sized by the panel's area alone misses its
accuracy on a strongly curved panel (a 1 m panel of 0.5 mm plies rolls to k L ~ 20), and
Newton slows down there too (docs/model.md). The curvature is known before any solve: the
natural curvature K* of classical lamination theory of the plies' stack.
:func:`expected_curvature` averages the tensor K* over the panel's area (sampled on a
:data:`GRID` x :data:`GRID` grid, the stacks deduplicated) and returns the larger principal
magnitude of the mean, the curvature the linear-theory start bends the panel to
(:mod:`solver.initial_guess`); :func:`solver.geometry.meshing.size_choice` turns it into h.

Why the mean and not the largest: a panel of mixed angles (pixels, regions) is frustrated,
and bends about as much as its mean, not as its most curved stack. Measured
(``bench/slender.py``): the 30 x 20 cm free-form panel cut into regions at 90/30/-60/0 has
stacks of up to 0.48 /cm, a mean of 0.21 and a shape of 0.22; the 25 cm plate of 5 x 5
mixed-angle pixels up to 0.37, a mean of 0.19 and a shape of 0.09. A panel whose parts
want very different curvatures (half of it rolling, half passive) gets the mean's bound,
so its most curved part has a larger error than the preset's; ``mesh.target_error``
measures and refines instead.

Everything that sizes a mesh before meshing goes through here, so the vertex estimate and
the 413 know the finer mesh: :func:`estimate_vertices` (``solver.estimate_vertices``) and
:func:`too_many_vertices`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import cast

import numpy as np
import shapely
from shapely.geometry import Polygon

from . import effects
from .geometry import meshing
from .geometry.meshing import PanelMesh
from .geometry.panel import panel_polygon
from .laminate.build import build_laminate
from .laminate.clt import principal
from .laminate.fields import PlyFields, ply_fields
from .scene.checks import parse_scene
from .scene.schema import Scene

__all__ = ["GRID", "MeshSize", "estimate_vertices", "expected_curvature", "mesh_size",
           "too_many_vertices"]

#: sample grid (GRID x GRID cell centres over the panel's bounding box) of varying plies
GRID = 32


@dataclass(frozen=True)
class MeshSize:
    """The edge length a scene's mesh is built for, and why.

    Attributes
    ----------
    size : float
        Target edge length h, scene units.
    bound : {"given", "area", "width", "curvature"}
        What set it: ``mesh.size``, the preset's fraction of sqrt(area), elements across the
        narrowest width, or the curvature bound k h <= ``kh_max``.
    curvature : float
        The expected curvature magnitude, :func:`expected_curvature` (1 / scene unit).
    kh_max : float or None
        The bound on curvature x size (None for a given size).
    """

    size: float
    bound: str
    curvature: float
    kh_max: float | None

    def to_dict(self) -> dict:
        return dict(size=self.size, bound=self.bound, expected_curvature=self.curvature,
                    kh=self.curvature * self.size, kh_max=self.kh_max)


class _Samples:
    """Sample points posing as a mesh's faces for :func:`solver.laminate.fields.ply_fields`
    (which reads ``n_faces``, ``centroids()``, ``regions`` and ``face_region``)."""

    def __init__(self, points: np.ndarray, need_regions: bool):
        self.points = points
        self.n_faces = len(points)
        self.face_region = np.arange(len(points))
        self.regions = list(shapely.points(points)) if need_regions else []

    def centroids(self) -> np.ndarray:
        return self.points


def _sample_points(sc: Scene, panel: Polygon) -> np.ndarray:
    """(k, 2) points inside the panel, uniform over its area (one if every ply is uniform)."""
    inside = np.asarray(panel.representative_point().coords, dtype=float).reshape(1, 2)
    if all(p.fibers.kind in ("uniform", "isotropic") for p in sc.plies):
        return inside
    minx, miny, maxx, maxy = panel.bounds
    y = miny + (np.arange(GRID) + 0.5) * (maxy - miny) / GRID
    x = minx + (np.arange(GRID) + 0.5) * (maxx - minx) / GRID
    P = np.stack(np.meshgrid(x, y), axis=-1).reshape(-1, 2)
    P = P[shapely.contains_xy(panel, P[:, 0], P[:, 1])]
    return P if len(P) else inside


def _unique_stacks(f: PlyFields) -> tuple[PlyFields, np.ndarray]:
    """The samples with distinct ply stacks (every per-ply field equal), and how many
    samples each stands for."""
    arrays = {k.name: getattr(f, k.name) for k in fields(f) if k.name != "materials"}
    key = np.concatenate([np.nan_to_num(np.asarray(v, dtype=float), nan=1e300)
                          for v in arrays.values()], axis=0)
    _, idx, count = np.unique(key, axis=1, return_index=True, return_counts=True)
    return replace(f, **{k: v[:, idx] for k, v in arrays.items()}), count


def expected_curvature(scene, *, panel: Polygon | None = None, active=None) -> float:
    """The larger principal magnitude of the area-mean natural curvature (1 / scene unit).

    Classical lamination theory's free curvature K* of the stacks over the panel (module
    doc), with the active effects' stretches (thermal). A saddle that cannot form (a
    frustrated stack on a large panel) keeps its larger magnitude, which is about what the
    panel's cylinder takes. 0 for a panel without active plies, and for a laminate that
    cannot be computed (the solve reports that).
    """
    sc = scene if isinstance(scene, Scene) else parse_scene(scene)
    panel = panel_polygon(sc) if panel is None else panel
    active = effects.active(sc.effects) if active is None else active
    try:
        pts = _sample_points(sc, panel)
        need_regions = any(p.fibers.kind == "regions" for p in sc.plies)
        samples = cast(PanelMesh, _Samples(pts, need_regions))  # duck-typed faces
        f, count = _unique_stacks(ply_fields(sc, samples))
        lam = build_laminate(sc, f, active)
        K = count @ lam.s_star[:, 3:] / count.sum()  # (K11, K22, 2 K12), area mean
        k1, k2, _ = principal(K)
        k = float(max(abs(k1), abs(k2)))
    except Exception:  # an uncomputable laminate: the solve itself says what is wrong
        return 0.0
    return k if math.isfinite(k) else 0.0


def mesh_size(scene, *, panel: Polygon | None = None, active=None,
              curvature: float | None = None) -> MeshSize:
    """The edge length ``scene`` gets (:class:`MeshSize`)."""
    sc = scene if isinstance(scene, Scene) else parse_scene(scene)
    panel = panel_polygon(sc) if panel is None else panel
    if curvature is None:
        curvature = expected_curvature(sc, panel=panel, active=active)
    h, bound = meshing.size_choice(sc, panel, curvature)
    kh_max = None if bound == "given" else meshing.kh_bound(sc.mesh)
    return MeshSize(h, bound, curvature, kh_max)


def estimate_vertices(scene, *, limit: int | None = None) -> int:
    """An upper bound of the mesh's vertex count, without meshing it
    (:func:`solver.geometry.meshing.estimate_vertices` at the size :func:`mesh_size` picks)."""
    sc = scene if isinstance(scene, Scene) else parse_scene(scene)
    return meshing.estimate_vertices(sc, limit=limit, curvature=expected_curvature(sc))


def too_many_vertices(scene, est: int, limit: int, *, sync: bool = False) -> str:
    """The 413 sentence of :func:`solver.geometry.meshing.too_many_vertices`, sized as the
    mesh would be."""
    sc = scene if isinstance(scene, Scene) else parse_scene(scene)
    return meshing.too_many_vertices(sc, est, limit, sync=sync,
                                     curvature=expected_curvature(sc))
