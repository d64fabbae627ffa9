"""A result (wire format v1 dict) as a file: JSON, OBJ, PLY, GLB (trimesh) or 3DM (rhino3dm).

What each format holds (also in ``docs/service.md``):

- Colours: every vertex of the mid-surface is coloured by its principal curvature k1 on a
  diverging map: white at k1 = 0, red (180, 4, 38) at +K, blue (59, 76, 192) at -K, clipped
  beyond. K is the 95th percentile of |k1| over the vertices (robust to boundary spikes);
  K and the units are written into each file (header comment, glTF ``extras``, 3DM user
  strings).
- ``obj``: the mid-surface in scene units. Colours as extra vertex columns
  (``v x y z r g b``, r g b in [0, 1], the common extension trimesh, MeshLab, Blender and
  Rhino read). OBJ has no other per-vertex attributes: k1 itself is in the other formats.
- ``ply``: binary little-endian PLY, the mid-surface in scene units; per vertex ``red green
  blue alpha`` (uchar) and the float attributes ``k1 k2 mean gaussian`` (1/units).
- ``glb``: binary glTF 2.0. glTF is metres and +Y up, so coordinates are converted to
  metres and rotated from the scene's +Z up: (x, y, z) -> (x, z, -y). Node ``mid_surface``
  has ``COLOR_0`` and the custom attributes ``_K1``, ``_K2`` (1/m); nodes ``ply_0``,
  ``ply_1``, ... are the ply sheets (bottom first).
- ``3dm``: Rhino model with its unit system set from the scene's units; layer
  ``mid-surface`` holds the coloured mid-surface mesh, layers ``ply 0``, ``ply 1``, ... the ply
  sheets. The mid-surface object carries user strings ``morph.units``,
  ``morph.k1_scale``, ``morph.summary`` (JSON) and ``morph.k1`` (JSON list, one per vertex).

Nothing here computes geometry: positions, faces and curvatures come from the result.
"""

from __future__ import annotations

import io
import json
import os
import tempfile

import numpy as np

FORMATS = ("json", "obj", "ply", "glb", "3dm")
MEDIA_TYPES = {
    "json": "application/json",
    "obj": "model/obj",
    "ply": "application/x-ply",
    "glb": "model/gltf-binary",
    "3dm": "application/x-3dm",
}
#: metres per scene unit
UNIT_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
RED = np.array([180, 4, 38], dtype=float)
BLUE = np.array([59, 76, 192], dtype=float)
WHITE = np.array([255, 255, 255], dtype=float)
PERCENTILE = 95.0


def k1_scale(k1: np.ndarray) -> float:
    """K: the 95th percentile of |k1| (1 if the panel is flat)."""
    if k1.size == 0:
        return 1.0
    k = float(np.percentile(np.abs(k1), PERCENTILE))
    return k if k > 0 and np.isfinite(k) else 1.0


def k1_colors(k1: np.ndarray, scale: float) -> np.ndarray:
    """(n, 4) uint8 RGBA: white at 0, red at +scale, blue at -scale."""
    t = np.clip(k1 / scale, -1.0, 1.0)[:, None]
    rgb = np.where(t >= 0, WHITE + t * (RED - WHITE), WHITE - t * (BLUE - WHITE))
    out = np.empty((len(k1), 4), dtype=np.uint8)
    out[:, :3] = np.rint(rgb).astype(np.uint8)
    out[:, 3] = 255
    return out


def _arrays(result: dict):
    mesh = result["mesh"]
    V = np.asarray(mesh["vertices"], dtype=float).reshape(-1, 3)
    F = np.asarray(mesh["faces"], dtype=np.int64).reshape(-1, 3)
    f = result["fields"]
    k1 = np.asarray(f["k1"], dtype=float)
    return V, F, k1, f


def render(result: dict, fmt: str, *, units: str = "cm") -> bytes:
    """The result in ``fmt`` (one of :data:`FORMATS`)."""
    if fmt == "json":
        return json.dumps(result, allow_nan=False, separators=(",", ":")).encode()
    if fmt == "obj":
        return to_obj(result, units)
    if fmt == "ply":
        return to_ply(result, units)
    if fmt == "glb":
        return to_glb(result, units)
    if fmt == "3dm":
        return to_3dm(result, units)
    raise ValueError(f"unknown format {fmt!r}")


def _header(result: dict, units: str, scale: float) -> str:
    s = result.get("summary", {})
    return (
        f"morph result: mid-surface in {units}; vertex colour = principal curvature k1 "
        f"(white 0, red +{scale:.6g}, blue -{scale:.6g} 1/{units}, clipped); "
        f"status {result.get('status')}; summary k1 {s.get('k1', 0):.6g} "
        f"k2 {s.get('k2', 0):.6g} 1/{units}, dir1_angle {s.get('dir1_angle', 0):.6g} deg"
    )


def _trimesh(V, F, colors=None, attributes=None):
    import trimesh

    m = trimesh.Trimesh(vertices=V, faces=F, process=False, validate=False)
    if colors is not None:
        m.visual = trimesh.visual.ColorVisuals(mesh=m, vertex_colors=colors)
    if attributes:
        for k, v in attributes.items():
            m.vertex_attributes[k] = v
    return m


def to_obj(result: dict, units: str) -> bytes:
    V, F, k1, _ = _arrays(result)
    scale = k1_scale(k1)
    m = _trimesh(V, F, k1_colors(k1, scale))
    text = m.export(file_type="obj", include_normals=False, include_texture=False,
                    header=_header(result, units, scale), digits=10)
    return text.encode() if isinstance(text, str) else bytes(text)


def to_ply(result: dict, units: str) -> bytes:
    V, F, k1, f = _arrays(result)
    scale = k1_scale(k1)
    attrs = {name: np.asarray(f[name], dtype=np.float64) for name in ("k1", "k2", "mean", "gaussian")}
    m = _trimesh(V, F, k1_colors(k1, scale), attrs)
    data = bytes(m.export(file_type="ply", encoding="binary", include_attributes=True))
    head, sep, body = data.partition(b"end_header\n")
    lines = [ln for ln in head.split(b"\n") if not ln.startswith(b"comment ")]
    lines.insert(2, b"comment " + _header(result, units, scale).encode("ascii", "replace"))
    return b"\n".join(lines) + sep + body


def to_glb(result: dict, units: str) -> bytes:
    import trimesh

    V, F, k1, f = _arrays(result)
    s = UNIT_SCALE.get(units, 1e-2)
    k1_scale_units = k1_scale(k1)

    def yup(X):
        X = np.asarray(X, dtype=float).reshape(-1, 3) * s
        return np.c_[X[:, 0], X[:, 2], -X[:, 1]]

    attrs = {"_K1": (k1 / s).astype(np.float32),
             "_K2": (np.asarray(f["k2"], dtype=float) / s).astype(np.float32)}
    scene = trimesh.Scene()
    mid = _trimesh(yup(V), F, k1_colors(k1, k1_scale_units), attrs)
    scene.add_geometry(mid, node_name="mid_surface", geom_name="mid_surface")
    grey = np.tile(np.array([[200, 200, 200, 255]], dtype=np.uint8), (len(V), 1))
    for p, ply in enumerate(result.get("plies", [])):
        scene.add_geometry(_trimesh(yup(ply["vertices"]), F, grey),
                           node_name=f"ply_{p}", geom_name=f"ply_{p}")
    scene.metadata["morph"] = {"units": "m", "scene_units": units,
                               "k1_scale_per_m": k1_scale_units / s,
                               "summary": result.get("summary", {})}
    return bytes(scene.export(file_type="glb", include_normals=False))


_RHINO_UNITS = {"mm": "Millimeters", "cm": "Centimeters", "m": "Meters"}


def rhino_mesh(V, F, colors=None):
    """A rhino3dm Mesh of vertices ``V`` (n, 3) and faces ``F`` (m, 3), optional vertex
    colours (n, >=3). Double-precision vertices (``Vertices.Add`` would round to float32)."""
    import rhino3dm

    m = rhino3dm.Mesh()
    add_v = m.Vertices.AddPoint3d
    for x, y, z in V.tolist():
        add_v(x, y, z)
    add_f = m.Faces.AddFace
    for i, j, k in F.tolist():
        add_f(i, j, k)
    if colors is not None:
        add_c = m.VertexColors.Add
        for r, g, b in colors[:, :3].tolist():
            add_c(r, g, b)
    m.Normals.ComputeNormals()
    m.Compact()
    return m


def to_3dm(result: dict, units: str) -> bytes:
    import rhino3dm

    V, F, k1, _ = _arrays(result)
    scale = k1_scale(k1)
    model = rhino3dm.File3dm()
    # rhino3dm's bundled stubs declare these settable properties read-only ([misc]) and
    # give AddMesh no attributes argument ([call-arg]); the library accepts both.
    model.Settings.ModelUnitSystem = getattr(  # type: ignore[misc]
        rhino3dm.UnitSystem, _RHINO_UNITS.get(units, "Centimeters"))
    model.ApplicationName = "morphsim server"  # type: ignore[misc]
    mid_layer = model.Layers.AddLayer("mid-surface", (255, 255, 255, 255))
    attrs = rhino3dm.ObjectAttributes()
    attrs.LayerIndex = mid_layer  # type: ignore[misc]
    attrs.Name = "mid-surface"  # type: ignore[misc]
    attrs.SetUserString("morph.units", units)
    attrs.SetUserString("morph.k1_scale", repr(scale))
    attrs.SetUserString("morph.summary", json.dumps(result.get("summary", {})))
    attrs.SetUserString("morph.k1", json.dumps(k1.tolist()))
    model.Objects.AddMesh(rhino_mesh(V, F, k1_colors(k1, scale)), attrs)  # type: ignore[call-arg]
    for p, ply in enumerate(result.get("plies", [])):
        layer = model.Layers.AddLayer(f"ply {p}", (160, 160, 160, 255))
        a = rhino3dm.ObjectAttributes()
        a.LayerIndex = layer  # type: ignore[misc]
        a.Name = f"ply {p}"  # type: ignore[misc]
        ply_mesh = rhino_mesh(np.asarray(ply["vertices"], dtype=float).reshape(-1, 3), F)
        model.Objects.AddMesh(ply_mesh, a)  # type: ignore[call-arg]
    fd, path = tempfile.mkstemp(suffix=".3dm")
    os.close(fd)
    try:
        if not model.Write(path, 0):
            raise RuntimeError("rhino3dm could not write the model")
        with open(path, "rb") as fh:
            return fh.read()
    finally:
        os.unlink(path)


__all__ = ["FORMATS", "MEDIA_TYPES", "k1_colors", "k1_scale", "render"]
_ = io  # keep the import list stable for tools
