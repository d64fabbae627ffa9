"""Per-ply fields on the mesh: fiber angle, thickness, shrinkage and material, per face.

Index layout: every array is (P, m), ply p (bottom first) by mesh face f.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..geometry.arrangement import cutter_lines, polygon_faces
from ..geometry.meshing import PanelMesh
from ..geometry.panel import panel_polygon
from ..scene.schema import Scene, ShrinkageSplit
from .clt import green_from_stretch, plane_stress_Q, rotate_stiffness
from .materials import FIELDS as MATERIAL_FIELDS
from .materials import Material, resolve_material

__all__ = ["PlyFields", "eigenstrains", "ply_fields"]


@dataclass
class PlyFields:
    """Per ply p (bottom first) and mesh face f: arrays of shape (P, m).

    ``angle`` is the fiber angle in degrees (counter-clockwise from +x, reduced exactly to
    (-180, 180) with ``fmod``: fibers are axial; NaN for an isotropic
    ply, i.e. fibers of kind "isotropic"); ``isotropic`` marks those plies. ``shrink_transverse``
    and ``shrink_fiber`` are the eigenstrain magnitudes across and along the fiber (positive
    shrinks); for an isotropic ply both equal its scalar shrinkage. ``thickness`` (scene units)
    and the material constants (MPa, kg/m^3, 1/K; see :class:`solver.laminate.materials.Material`)
    include region-label overrides.
    """

    angle: np.ndarray
    thickness: np.ndarray
    shrink_transverse: np.ndarray
    shrink_fiber: np.ndarray
    isotropic: np.ndarray
    E1: np.ndarray
    E2: np.ndarray
    G12: np.ndarray
    nu12: np.ndarray
    density: np.ndarray
    alpha1: np.ndarray
    alpha2: np.ndarray
    materials: list = field(default_factory=list)  # per ply: the ply's own Material

    @property
    def n_plies(self) -> int:
        return int(self.angle.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.angle.shape[1])

    def Q(self) -> np.ndarray:
        """(P, m, 3, 3) reduced stiffness in each ply's material frame (see ``Material.Q``)."""
        return plane_stress_Q(self.E1, self.E2, self.G12, self.nu12)

    def Qbar(self) -> np.ndarray:
        """(P, m, 3, 3) reduced stiffness in the panel's (x, y) frame, engineering shear.

        ``Qbar = T^T Q T`` where T maps panel strains [exx, eyy, gxy] to material strains for
        a fiber at ``angle`` (isotropic plies: angle 0, which makes no difference).
        """
        return rotate_stiffness(self.Q(), np.deg2rad(np.nan_to_num(self.angle, nan=0.0)))


def _shrinkage(ply) -> tuple[float, float]:
    s = ply.shrinkage
    if isinstance(s, ShrinkageSplit):
        return float(s.transverse), float(s.fiber)
    s = float(s)
    return (s, s) if ply.fibers.kind == "isotropic" else (s, 0.0)


def _region_to_ply_face(regions: list[Polygon], ply_faces: list[Polygon]) -> np.ndarray:
    """For each arrangement face, the index of the ply face that contains it (-1 if none)."""
    out = np.full(len(regions), -1, dtype=np.int64)
    if not regions or not ply_faces:
        return out
    pts = shapely.point_on_surface(np.array(regions, dtype=object))
    tree = shapely.STRtree(ply_faces)
    a, b = tree.query(pts, predicate="within")
    out[a[::-1]] = b[::-1]  # first hit wins
    missing = np.flatnonzero(out < 0)
    if len(missing):  # numerically on a boundary: take the nearest face
        out[missing] = tree.query_nearest(pts[missing], all_matches=False)[1]
    return out


def ply_fields(scene: Scene, mesh: PanelMesh) -> PlyFields:
    """Fiber angle, thickness, shrinkage and material constants per ply and mesh face.

    Uniform fibers: the angle everywhere. Pixels: the angle of the pixel holding the
    triangle's centroid. Regions: the angle of the label in the triangle's region of that
    ply, else ``default_angle``; a label's ``thickness`` and ``material`` override the ply's
    in its region.
    """
    panel = panel_polygon(scene)
    P, m = len(scene.plies), mesh.n_faces
    names = ("angle", "thickness", "shrink_transverse", "shrink_fiber", *MATERIAL_FIELDS)
    arr = {k: np.empty((P, m)) for k in names}
    iso = np.zeros((P, m), dtype=bool)
    mats = []
    cent = mesh.centroids()
    for p, ply in enumerate(scene.plies):
        mat: Material = resolve_material(ply.material)
        mats.append(mat)
        st, sf = _shrinkage(ply)
        arr["shrink_transverse"][p] = st
        arr["shrink_fiber"][p] = sf
        arr["thickness"][p] = ply.thickness
        for k in MATERIAL_FIELDS:
            arr[k][p] = getattr(mat, k)
        fib = ply.fibers
        if fib.kind == "uniform":
            arr["angle"][p] = fib.angle
        elif fib.kind == "isotropic":
            arr["angle"][p] = np.nan
            iso[p] = True
        elif fib.kind == "pixels":
            a = np.asarray(fib.angles, dtype=float)
            R, C = a.shape
            minx, miny, maxx, maxy = panel.bounds
            col = np.floor((cent[:, 0] - minx) / ((maxx - minx) / C)).astype(np.int64)
            row = np.floor((cent[:, 1] - miny) / ((maxy - miny) / R)).astype(np.int64)
            arr["angle"][p] = a[np.clip(row, 0, R - 1), np.clip(col, 0, C - 1)]
        elif fib.kind == "regions":
            faces = polygon_faces(panel, [ln for ln in cutter_lines(fib, panel) if ln is not None])
            n_pf = len(faces)
            # per ply face: angle, thickness and material constants
            f_angle = np.full(n_pf, float(fib.default_angle))
            f_thick = np.full(n_pf, float(ply.thickness))
            f_mat = {k: np.full(n_pf, float(getattr(mat, k))) for k in MATERIAL_FIELDS}
            if fib.regions and n_pf:
                pts = shapely.points(np.asarray([lab.point for lab in fib.regions], dtype=float))
                a_, b_ = shapely.STRtree(faces).query(pts, predicate="within")
                for k_lab, i_face in zip(a_, b_, strict=True):
                    lab = fib.regions[k_lab]
                    f_angle[i_face] = lab.angle
                    if lab.thickness is not None:
                        f_thick[i_face] = lab.thickness
                    if lab.material is not None:
                        lm = resolve_material(lab.material)
                        for k in MATERIAL_FIELDS:
                            f_mat[k][i_face] = getattr(lm, k)
            r2f = _region_to_ply_face(mesh.regions, faces)
            face_of_tri = r2f[mesh.face_region]
            arr["angle"][p] = f_angle[face_of_tri]
            arr["thickness"][p] = f_thick[face_of_tri]
            for k in MATERIAL_FIELDS:
                arr[k][p] = f_mat[k][face_of_tri]
    # fibers are axial: reduce exactly modulo 180 degrees (fmod is exact in floating point;
    # deg2rad of 1e20 would keep no digits of the angle), identity for |angle| < 180
    arr["angle"] = np.fmod(arr["angle"], 180.0)
    return PlyFields(isotropic=iso, materials=mats, **arr)


def eigenstrains(fields: PlyFields, stretch=None) -> np.ndarray:
    """Green eigenstrain (P, m, 3) of every ply at every face, in the material frame.

    Shrinkage s (positive = shrinks) is a stretch 1 - s; its Green strain is
    ((1 - s)^2 - 1) / 2. Along the fiber: ``shrink_fiber``; across: ``shrink_transverse``.
    ``stretch`` (optional): extra multiplicative stretches (along, across), each (P, m),
    that effects compose in (the thermal effect's 1 + alpha delta_T).
    """
    l1 = 1.0 - np.asarray(fields.shrink_fiber, dtype=float)
    l2 = 1.0 - np.asarray(fields.shrink_transverse, dtype=float)
    if stretch is not None:
        l1, l2 = l1 * stretch[0], l2 * stretch[1]
    e = np.zeros(fields.thickness.shape + (3,))
    e[..., 0] = green_from_stretch(l1)
    e[..., 1] = green_from_stretch(l2)
    return e
