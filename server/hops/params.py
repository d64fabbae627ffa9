"""The Morph component as Hops describes it: its inputs, outputs and metadata (the shape
``ghhops_server`` emits for ``GET /hops/morph``).

The functions are listed at :data:`FUNCTION_SOURCE` (``GET /hops``), the URL a user adds
to Hops' Function Sources; each one's ``Uri`` is relative to that source (``/morph``):
Hops' Function Manager appends it to the source URL (HopsFunctionMgr.SeekFunctionMenuDirs,
UriFunctionPathInfo.BuildMenus), giving ``http://host:port/hops/morph``.
"""

from __future__ import annotations

from gh_client.inputs import DEFAULT_MATERIAL, DEFAULT_PRESET, MATERIAL_PRESETS, MESH_PRESETS

__all__ = ["COMPONENT", "COMPONENT_URI", "DESCRIPTION", "FUNCTION_SOURCE", "INPUTS",
           "INPUT_NAMES", "OUTPUTS", "OUTPUT_NAMES", "component_metadata"]

COMPONENT = "morph"
#: The function list's path: the Function Source to give Hops is ``http://host:port/hops``.
FUNCTION_SOURCE = "/hops"
#: The Morph function's path on the server (its metadata; a solve is ``POST /solve``).
COMPONENT_URI = FUNCTION_SOURCE + "/" + COMPONENT
INT32_MAX = 2147483647

DESCRIPTION = ("Morph: the cured shape of a self-morphing fiber-composite panel, with its "
               "principal curvatures. Small panels here; large ones belong in the job API "
               "(POST /v1/jobs).")


def _param(name, nickname, description, param_type, result_type, access, default=None,
           optional=False):
    at_least, at_most = {"item": (1, 1), "list": (1, INT32_MAX), "tree": (-1, -1)}[access]
    if optional and access == "list":
        at_least = 0  # Hops marks the input optional (and does not warn on an empty list)
    return {"Name": name, "Nickname": nickname, "Description": description,
            "ParamType": param_type, "ResultType": result_type,
            "AtLeast": at_least, "AtMost": at_most, "Default": default}


def _or_list(names) -> str:
    """``("a", "b", "c")`` -> ``"a, b or c"``."""
    return ", ".join(names[:-1]) + " or " + names[-1]


INPUTS = [
    _param("Outline", "O", "The flat panel: a closed planar curve drawn parallel to the XY "
           "plane, or a planar surface / Brep (its outer boundary is the outline, its inner "
           "boundaries are holes). Curves are sampled within the document tolerance.",
           "Geometry", "Rhino.Geometry.GeometryBase", "item"),
    _param("Cutters", "C", "Optional curves that split the panel into regions (open ones "
           "cross the outline from edge to edge; closed ones cut out an island).",
           "Curve", "Rhino.Geometry.Curve", "list", optional=True),
    _param("Labels", "L", "Optional label points, one inside each region, in the order of "
           "the angles given for the regions.", "Point", "Rhino.Geometry.Point3d", "list",
           optional=True),
    _param("Thickness", "T", "Each ply's thickness in document units, bottom ply first; one "
           "value for all plies.", "Number", "System.Double", "list"),
    _param("Shrinkage", "S", "Each ply's curing shrinkage across its fibers as a fraction "
           "(0.01 = 1 %, 0 = passive ply), bottom ply first; one value for all plies.",
           "Number", "System.Double", "list"),
    _param("Angles", "A", "Fiber angles in degrees from +x, one branch per ply ({0} = bottom): "
           "one value = uniform; one value per label point = regions; branches {p;0}, {p;1}, "
           "... = rows of a pixel matrix (row 0 at min y).", "Number", "System.Double", "tree"),
    _param("Material", "M", f"Material preset ({', '.join(MATERIAL_PRESETS)}) or a JSON "
           "object of constants.", "Text", "System.String", "item",
           default=DEFAULT_MATERIAL),
    _param("Preset", "P", f"Mesh fineness: {_or_list(MESH_PRESETS)}, an edge length in "
           "document units, or a target error such as 1% (the mesh is refined until the "
           "estimated curvature error is below it; 'Error' shows the estimate).", "Text",
           "System.String", "item", default=DEFAULT_PRESET),
    _param("Estimate error", "E", "Optional: true also solves on a mesh twice as coarse and "
           "returns the estimated curvature error of this mesh in 'Error' (about 1.2-1.5x the "
           "time).", "Boolean", "System.Boolean", "item", default=False),
]

OUTPUTS = [
    {"Name": name, "Nickname": nick, "Description": desc, "ParamType": ptype,
     "ResultType": rtype, "AtLeast": 1, "AtMost": 1 if access == "item" else INT32_MAX}
    for name, nick, desc, ptype, rtype, access in [
        ("Mesh", "Mesh", "The cured shape (the laminate's mid-surface), vertex-coloured by k1: "
         "red bends toward the top ply, blue away, white is flat.", "Mesh",
         "Rhino.Geometry.Mesh", "item"),
        ("K1", "K1", "Larger principal curvature at each mesh vertex, 1/document unit.",
         "Number", "System.Double", "list"),
        ("K2", "K2", "Smaller principal curvature at each mesh vertex, 1/document unit.",
         "Number", "System.Double", "list"),
        ("Dir1", "Dir1", "Unit direction of K1 at each mesh vertex.", "Vector",
         "Rhino.Geometry.Vector3d", "list"),
        ("Status", "Status", "What the solver found (or what is wrong with an input).",
         "Text", "System.String", "item"),
        ("Residual", "Residual", "Remaining force imbalance, relative (about 1e-8 or less when "
         "converged).", "Number", "System.Double", "item"),
        ("Error", "Error", "Estimated relative error of the curvature from the mesh (0.01 = "
         "1 %), when 'Estimate error' is true or 'Preset' is a target error; empty otherwise.",
         "Number", "System.Double",
         "item"),
    ]
]

INPUT_NAMES = [p["Name"] for p in INPUTS]
OUTPUT_NAMES = [p["Name"] for p in OUTPUTS]


def component_metadata() -> dict:
    """The Hops description of ``/hops/morph``; ``Uri`` is relative to
    :data:`FUNCTION_SOURCE`."""
    return {"Uri": COMPONENT_URI[len(FUNCTION_SOURCE):], "Name": COMPONENT, "Nickname": "Morph",
            "Description": DESCRIPTION, "Category": "Morph", "Subcategory": "Simulation",
            "Inputs": INPUTS, "Outputs": OUTPUTS}
