"""The Grasshopper Hops endpoint (server/hops/), with inputs encoded as Hops sends them:
geometry as rhino3dm/RhinoCommon JSON inside a string, numbers and text as JSON text,
points as {"X", "Y", "Z"}; item and list inputs in branch "0" (or "{0}"), trees with
Grasshopper paths. Solves run in the server's worker pool (the app from create_app)."""

from __future__ import annotations

import json
import math
import urllib.parse

import numpy as np
import pytest
import rhino3dm
from fastapi import FastAPI
from fastapi.testclient import TestClient

import solver
from gh_client.inputs import DEFAULT_MATERIAL, DEFAULT_PRESET
from server import hops
from server.app import create_app
from server.common import get_service
from server.config import Settings
from server.middleware import HopsErrors
from server.service import QueueFull, SyncOutcome

from .hops_emulator import Hops, HttpResponse

INPUTS = ["Outline", "Cutters", "Labels", "Thickness", "Shrinkage", "Angles", "Material",
          "Preset", "Estimate error"]
OUTPUTS = ["Mesh", "K1", "K2", "Dir1", "Status", "Residual", "Error"]


# -- encoding as Hops does ---------------------------------------------------------------------


def geo(obj) -> dict:
    return {"type": "Rhino.Geometry." + type(obj).__name__, "data": json.dumps(obj.Encode())}


def num(x) -> dict:
    return {"type": "System.Double", "data": json.dumps(x)}


def txt(s) -> dict:
    return {"type": "System.String", "data": json.dumps(s)}


def pt(x, y, z=0.0) -> dict:
    return {"type": "Rhino.Geometry.Point3d",
            "data": json.dumps(rhino3dm.Point3d(x, y, z).Encode())}


def polyline(points, closed=True):
    pts = [rhino3dm.Point3d(*p) for p in points]
    if closed:
        pts.append(pts[0])
    return rhino3dm.PolylineCurve(pts)


def rect(w, h):
    return polyline([(-w / 2, -h / 2, 0), (w / 2, -h / 2, 0), (w / 2, h / 2, 0),
                     (-w / 2, h / 2, 0)])


def request(outline, *, thickness=(0.1,), shrinkage=(0.0, 0.01), angles=None, cutters=(),
            labels=(), material=None, preset="preview", units="Centimeters", tol=0.001,
            pointer="hops/morph", estimate=None):
    """A solve request as Hops builds it (Outline in "{0}", the other lists in "0")."""
    angles = angles if angles is not None else {"{0}": [0], "{1}": [90]}
    values = [
        {"ParamName": "Outline", "InnerTree": {"{0}": [geo(outline)]}},
        {"ParamName": "Cutters", "InnerTree": {"0": [geo(c) for c in cutters]} if cutters
         else {}},
        {"ParamName": "Labels", "InnerTree": {"0": [pt(*p) for p in labels]} if labels else {}},
        {"ParamName": "Thickness", "InnerTree": {"0": [num(t) for t in thickness]}},
        {"ParamName": "Shrinkage", "InnerTree": {"0": [num(s) for s in shrinkage]}},
        {"ParamName": "Angles", "InnerTree": {k: [num(a) for a in v] for k, v in angles.items()}},
    ]
    if material is not None:
        values.append({"ParamName": "Material", "InnerTree": {"0": [txt(material)]}})
    if preset is not None:
        values.append({"ParamName": "Preset", "InnerTree": {"0": [txt(preset)]}})
    if estimate is not None:
        values.append({"ParamName": "Estimate error", "InnerTree": {"0": [
            {"type": "System.Boolean", "data": json.dumps(estimate)}]}})
    body = {"pointer": pointer, "values": values, "absolutetolerance": tol,
            "angletolerance": 1.0, "modelunits": units, "dataversion": 8, "cachesolve": False}
    return body


def output(answer, name) -> list:
    tree = next(v for v in answer["values"] if v["ParamName"] == name)["InnerTree"]
    return [json.loads(item["data"]) for key in sorted(tree) for item in tree[key]]


def decoded_mesh(answer):
    data = output(answer, "Mesh")
    assert len(data) == 1
    mesh = rhino3dm.CommonObject.Decode(data[0])
    assert isinstance(mesh, rhino3dm.Mesh)
    return mesh


def mesh_arrays(mesh):
    V = np.array([[p.X, p.Y, p.Z] for p in (mesh.Vertices.Point3dAt(i)
                                           for i in range(len(mesh.Vertices)))])
    F = np.array([list(mesh.Faces[i])[:3] for i in range(len(mesh.Faces))])
    return V, F


def freeform(w, h):
    return {"kind": "freeform", "boundary": [[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2],
                                             [-w / 2, h / 2]]}


def two_plies(t=0.1, angles=((0, 0.0), (90, 0.01))):
    return [{"thickness": t, "material": "carbon_epoxy",
             "fibers": {"kind": "uniform", "angle": a}, "shrinkage": s} for a, s in angles]


def settings(tmp_path, **kw) -> Settings:
    return Settings.from_env(environ={}, data_dir=tmp_path / "data", workers=1, **kw)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(settings(tmp_path_factory.mktemp("hops")))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def solve(client, body, path="/hops/solve"):
    r = client.post(path, json=body)
    assert r.status_code == 200, r.text
    return r.json()


def ok(client, body, path="/hops/solve"):
    ans = solve(client, body, path)
    assert ans["errors"] == [], ans["errors"]
    assert [v["ParamName"] for v in ans["values"]] == OUTPUTS
    return ans


# -- metadata ---------------------------------------------------------------------------------


def test_metadata(client):
    meta = client.get("/hops/morph").json()
    assert [p["Name"] for p in meta["Inputs"]] == INPUTS
    assert [p["Name"] for p in meta["Outputs"]] == OUTPUTS
    assert meta["Description"]
    fields = {"Name", "Nickname", "Description", "ParamType", "ResultType", "AtLeast", "AtMost"}
    for p in meta["Inputs"]:
        assert fields | {"Default"} <= set(p), p
    for p in meta["Outputs"]:
        assert fields <= set(p), p
    by = {p["Name"]: p for p in meta["Inputs"]}
    # Hops: item = AtLeast 1, AtMost 1; tree = -1, -1; anything else is a list
    assert (by["Outline"]["AtLeast"], by["Outline"]["AtMost"]) == (1, 1)
    assert (by["Angles"]["AtLeast"], by["Angles"]["AtMost"]) == (-1, -1)
    assert by["Cutters"]["AtLeast"] == 0 and by["Labels"]["AtLeast"] == 0  # optional lists
    assert by["Thickness"]["AtLeast"] == 1 and by["Thickness"]["AtMost"] > 1
    assert by["Material"]["Default"] == "carbon_epoxy" and by["Preset"]["Default"] == "preview"
    assert (by["Material"]["Default"], by["Preset"]["Default"]) == (DEFAULT_MATERIAL,
                                                                    DEFAULT_PRESET)
    assert by["Labels"]["ParamType"] == "Point" and by["Angles"]["ParamType"] == "Number"
    outs = {p["Name"]: p for p in meta["Outputs"]}
    assert outs["Mesh"]["ResultType"] == "Rhino.Geometry.Mesh"
    assert outs["Dir1"]["ParamType"] == "Vector"


def test_list(client):
    comps = client.get("/hops").json()
    assert [c["Uri"] for c in comps] == ["/morph", "/fit"]  # relative to the source, /hops
    assert [p["Name"] for p in comps[0]["Inputs"]] == INPUTS


# -- results ----------------------------------------------------------------------------------


def test_matches_headless(client):
    """The returned mesh decodes with rhino3dm and is the headless result: positions, faces,
    K1, K2, Dir1, residual; vertex colours present."""
    ans = ok(client, request(rect(4, 2)))
    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": two_plies(),
                           "mesh": {"preset": "preview"}}).to_dict()
    mesh = decoded_mesh(ans)
    V, F = mesh_arrays(mesh)
    np.testing.assert_allclose(V, res["mesh"]["vertices"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(F, res["mesh"]["faces"])
    assert mesh.VertexColors.Count == len(V)
    np.testing.assert_allclose(output(ans, "K1"), res["fields"]["k1"], rtol=1e-14, atol=0)
    np.testing.assert_allclose(output(ans, "K2"), res["fields"]["k2"], rtol=1e-14, atol=0)
    dirs = np.array([[d["X"], d["Y"], d["Z"]] for d in output(ans, "Dir1")])
    np.testing.assert_allclose(dirs, res["fields"]["dir1"], atol=1e-14)
    assert output(ans, "Residual") == [pytest.approx(res["residual"], rel=1e-12)]
    (status,) = output(ans, "Status")
    assert status.startswith("converged") and "1/cm" in status
    assert max(output(ans, "K1")) > 0  # the top ply shrinks: bends toward it
    assert output(ans, "Error") == []  # not asked for


def test_error_estimate(client):
    """'Estimate error' true: 'Error' is the headless result.error_estimate.relative, in
    inches too (a relative error is unit-free); the Status says it. Thin plies, so that the
    error (~0.5 %) is well above the mesh-to-mesh noise of the unit conversion."""
    ans = ok(client, request(rect(4, 2), thickness=(0.02,), estimate=True))
    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": two_plies(0.02),
                           "mesh": {"preset": "preview", "estimate_error": True}})
    (err,) = output(ans, "Error")
    assert err == pytest.approx(res.error_estimate.relative, rel=1e-9)
    assert 1e-3 < err < 0.05
    (status,) = output(ans, "Status")
    assert "estimated mesh error" in status
    inch = ok(client, request(rect(4 / 2.54, 2 / 2.54), thickness=(0.02 / 2.54,),
                              units="Inches", estimate=True))
    # the inch outline comes back as 1.9999999999999998 cm: the mesh differs by a vertex
    # (205/58 instead of 204/56), and the estimate with it (0.22 % instead of 0.28 %,
    # measured); a unit bug would be off by 2.54 or more
    assert output(inch, "Error")[0] == pytest.approx(err, rel=0.5)
    ans = ok(client, request(rect(4, 2), estimate=False))
    assert output(ans, "Error") == []
    bad = solve(client, request(rect(4, 2), estimate="maybe"))
    assert bad["errors"] and "Estimate error" in bad["errors"][0]


def test_target_error_preset(client):
    """'Preset' 2% asks for mesh.target_error 0.02: 'Error' is the estimate of the finest
    solve, below the target, and the Status says it."""
    ans = ok(client, request(rect(10, 4), thickness=(0.02,), preset="2%"))
    (err,) = output(ans, "Error")
    assert 0 < err <= 0.02
    (status,) = output(ans, "Status")
    assert "estimated mesh error" in status


def test_solve_routes_and_pointers(client):
    """POST /hops/solve (what Hops derives from .../hops/morph), /solve (root) and
    /hops/morph; pointer as Hops 7 ("morph"), Hops 8 ("hops/morph"), a path or a URL."""
    k1 = None
    for path, pointer in [("/hops/solve", "morph"), ("/solve", "/hops/morph"),
                          ("/solve", "http://127.0.0.1:8000/hops/morph"),
                          ("/hops/morph", None)]:
        ans = ok(client, request(rect(4, 2), pointer=pointer), path)
        k1 = k1 or output(ans, "K1")
        assert output(ans, "K1") == k1
    ans = solve(client, request(rect(4, 2), pointer="/hops/other"), "/solve")
    assert "no Hops component" in ans["errors"][0]


def test_units_mm_cm_inches(client):
    """A panel drawn in mm gives curvature per mm, consistent with the same panel in cm; one
    in inches is solved in cm and converted back (lengths / 2.54, curvature * 2.54)."""
    mm = ok(client, request(rect(40, 20), thickness=[1.0], units="Millimeters"))
    cm = ok(client, request(rect(4, 2), thickness=[0.1], units="Centimeters"))
    k_mm, k_cm = np.array(output(mm, "K1")), np.array(output(cm, "K1"))
    assert len(k_mm) == len(k_cm)
    np.testing.assert_allclose(10.0 * k_mm, k_cm, rtol=1e-9, atol=1e-12 * abs(k_cm).max())
    V_mm, _ = mesh_arrays(decoded_mesh(mm))
    V_cm, _ = mesh_arrays(decoded_mesh(cm))
    np.testing.assert_allclose(V_mm, 10.0 * V_cm, atol=1e-9)
    assert "1/mm" in output(mm, "Status")[0]

    inch = ok(client, request(rect(2, 1), thickness=[0.05], units="Inches"))
    res = solver.simulate({"units": "cm", "surface": freeform(5.08, 2.54),
                           "plies": two_plies(t=0.127), "mesh": {"preset": "preview"}}).to_dict()
    np.testing.assert_allclose(output(inch, "K1"), np.array(res["fields"]["k1"]) * 2.54,
                               rtol=1e-9)
    V_in, _ = mesh_arrays(decoded_mesh(inch))
    np.testing.assert_allclose(V_in, np.array(res["mesh"]["vertices"]) / 2.54, atol=1e-12)
    assert "1/in" in output(inch, "Status")[0]
    # the same numbers in feet: a panel 12 times larger, whose curvature per foot is the
    # smaller panel's curvature per inch (shape depends on ratios only)
    feet = ok(client, request(rect(2, 1), thickness=[0.05], units="Feet"))
    np.testing.assert_allclose(output(feet, "K1"), output(inch, "K1"), rtol=1e-6)
    assert "1/ft" in output(feet, "Status")[0]


def test_tree_branch_keys(client):
    """Branch keys "0" (ghhops style), "{1;0}".."{1;2}" (pixel rows of ply 1)."""
    angles = {"0": [0], "{1;0}": [0, 90], "{1;1}": [90, 0], "{1;2}": [45, 45]}
    ans = ok(client, request(rect(4, 2), angles=angles))
    plies = two_plies()
    plies[1]["fibers"] = {"kind": "pixels", "angles": [[0, 90], [90, 0], [45, 45]]}
    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": plies,
                           "mesh": {"preset": "preview"}}).to_dict()
    np.testing.assert_allclose(output(ans, "K1"), res["fields"]["k1"], rtol=1e-12)


def test_grafted_single_ply_warns(client):
    """{0;0}, {0;1} (a grafted list without Simplify) is one ply with two pixel rows; the
    answer says how to get one branch per ply."""
    ans = ok(client, request(rect(4, 2), angles={"{0;0}": [0], "{0;1}": [90]},
                             shrinkage=[0.01]))
    assert any("Simplify" in w for w in ans["warnings"]), ans["warnings"]
    plies = [{"thickness": 0.1, "material": "carbon_epoxy", "shrinkage": 0.01,
              "fibers": {"kind": "pixels", "angles": [[0], [90]]}}]
    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": plies,
                           "mesh": {"preset": "preview"}}).to_dict()
    np.testing.assert_allclose(output(ans, "K1"), res["fields"]["k1"], rtol=1e-12)


def test_regions_cutters_labels(client):
    """Cutters (list of curves), Labels (list of points), one angle per label point."""
    cutter = rhino3dm.LineCurve(rhino3dm.Point3d(0, -2, 0), rhino3dm.Point3d(0, 2, 0))
    ans = ok(client, request(rect(4, 2), cutters=[cutter], labels=[(-1, 0, 0), (1, 0, 0)],
                             angles={"{0}": [0], "{1}": [0, 90]}))
    plies = two_plies()
    plies[1]["fibers"] = {"kind": "regions", "cutters": [[[0, -2], [0, 2]]],
                          "regions": [{"point": [-1, 0], "angle": 0},
                                      {"point": [1, 0], "angle": 90}], "default_angle": 0}
    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": plies,
                           "mesh": {"preset": "preview"}}).to_dict()
    np.testing.assert_allclose(output(ans, "K1"), res["fields"]["k1"], rtol=1e-12)


def test_curved_outline_within_tolerance():
    """A NURBS circle is sampled so that no chord strays more than absolutetolerance."""
    circle = rhino3dm.Circle(rhino3dm.Point3d(0, 0, 0), 2.0).ToNurbsCurve()
    counts = []
    for tol in (0.01, 0.001, 0.0001):
        scene, unit, factor, _ = hops.build_hops_scene(request(circle, tol=tol))
        b = scene["surface"]["boundary"]
        assert all(abs(math.hypot(*p) - 2.0) < 1e-9 for p in b)
        sagitta = max(2.0 - math.sqrt(4.0 - (math.dist(b[i], b[(i + 1) % len(b)]) / 2) ** 2)
                      for i in range(len(b)))
        assert sagitta <= tol
        counts.append(len(b))
    assert counts[0] < counts[1] < counts[2] < 1000
    assert (unit, factor) == ("cm", 1.0)


def test_polycurve_keeps_corners():
    poly = rhino3dm.PolyCurve()
    poly.Append(rhino3dm.LineCurve(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(2, 0, 0)))
    poly.Append(rhino3dm.Arc(rhino3dm.Point3d(2, 0, 0), rhino3dm.Point3d(3, 1, 0),
                             rhino3dm.Point3d(2, 2, 0)).ToNurbsCurve())
    poly.Append(rhino3dm.LineCurve(rhino3dm.Point3d(2, 2, 0), rhino3dm.Point3d(0, 0, 0)))
    scene, *_ = hops.build_hops_scene(request(poly))
    b = scene["surface"]["boundary"]
    for corner in ([0, 0], [2, 0], [2, 2]):
        assert min(math.dist(corner, p) for p in b) < 1e-12


def test_surfaces_and_breps(client):
    """A planar surface, a trimmed plane and a Brep with a hole: outer boundary = outline,
    inner boundary = hole."""
    plane = rhino3dm.PlaneSurface(rhino3dm.Plane.WorldXY(), rhino3dm.Interval(-2, 2),
                                  rhino3dm.Interval(-1, 1))
    a = ok(client, request(plane))
    b = ok(client, request(rect(4, 2)))
    np.testing.assert_allclose(output(a, "K1"), output(b, "K1"), rtol=1e-12)

    disc = rhino3dm.Brep.CreateTrimmedPlane(
        rhino3dm.Plane.WorldXY(), rhino3dm.Circle(rhino3dm.Point3d(0, 0, 0), 2).ToNurbsCurve())
    scene, *_ = hops.build_hops_scene(request(disc))
    assert len(scene["surface"]["boundary"]) > 50 and not scene["surface"].get("holes")

    # a 6 x 6 square with a 2 x 2 hole, as a planar polysurface (one face per quad)
    m = rhino3dm.Mesh()
    for y in (0, 2, 4, 6):
        for x in (0, 2, 4, 6):
            m.Vertices.Add(x, y, 0)
    for j in range(3):
        for i in range(3):
            if (i, j) != (1, 1):
                v = 4 * j + i
                m.Faces.AddFace(v, v + 1, v + 5, v + 4)
    brep = rhino3dm.Brep.CreateFromMesh(m, True)
    scene, *_ = hops.build_hops_scene(request(brep))
    assert len(scene["surface"]["holes"]) == 1
    hole = np.array(scene["surface"]["holes"][0])
    assert hole.min(axis=0).tolist() == [2, 2] and hole.max(axis=0).tolist() == [4, 4]
    ans = ok(client, request(brep, thickness=[0.2]))
    V, _ = mesh_arrays(decoded_mesh(ans))
    assert len(V) == len(output(ans, "K1")) > 10


# -- errors: always 200, text in `errors` -------------------------------------------------------


def _tilted():
    return polyline([(0, 0, 0), (4, 0, 0), (4, 2, 3), (0, 2, 3)])


ERRORS = [
    ("negative thickness", dict(thickness=[0.1, -0.1]), ["Thickness", "greater than 0"]),
    ("open outline", dict(outline=polyline([(0, 0, 0), (4, 0, 0), (4, 2, 0)], closed=False)),
     ["Outline", "not closed"]),
    ("angle count", dict(cutters=[rhino3dm.LineCurve(rhino3dm.Point3d(0, -2, 0),
                                                     rhino3dm.Point3d(0, 2, 0))],
                         labels=[(-1, 0, 0), (1, 0, 0)], angles={"{0}": [0], "{1}": [0, 45, 90, 5]}),
     ["Angles", "label points"]),
    ("angles without labels", dict(angles={"{0}": [0, 90]}), ["Angles", "Graft, then Simplify"]),
    ("thickness count", dict(thickness=[0.1, 0.1, 0.1]), ["Thickness", "3 values for 2 plies"]),
    ("shrinkage percent", dict(shrinkage=[0, 3]), ["Shrinkage", "fraction"]),
    ("unknown material", dict(material="unobtainium"),
     ["Material: is 'unobtainium', which is not a material preset"]),
    ("bad preset", dict(preset="ultra"), ["Preset", "ultra"]),
    ("units", dict(units="Yards"), ["Units", "Yards"]),
    ("not flat", dict(outline=_tilted()), ["Outline", "flat"]),
    ("label outside", dict(cutters=[rhino3dm.LineCurve(rhino3dm.Point3d(0, -2, 0),
                                                       rhino3dm.Point3d(0, 2, 0))],
                           labels=[(-1, 0, 0), (9, 9, 0)], angles={"{0}": [0], "{1}": [0, 90]}),
     ["Labels[1]", "outside"]),
    ("too many vertices", dict(preset="0.005"), ["Preset", "/v1/jobs"]),
    ("no angles", dict(angles={}), ["Angles"]),
    ("deep path", dict(angles={"{0;0;1}": [0]}), ["Angles", "{0;0;1}"]),
]


@pytest.mark.parametrize("case,kw,words", ERRORS, ids=[c[0] for c in ERRORS])
def test_errors(client, case, kw, words):
    outline = kw.pop("outline", rect(4, 2))
    ans = solve(client, request(outline, **kw))
    assert ans["errors"], ans
    text = ans["errors"][0]
    for w in words:
        assert w in text, text
    assert [v["ParamName"] for v in ans["values"]] == OUTPUTS
    assert output(ans, "Mesh") == [] and output(ans, "K1") == []
    assert output(ans, "Status")[0].startswith("error: ")
    assert len(set(ans["errors"])) == len(ans["errors"])


@pytest.mark.parametrize("body", [
    b"this is not json", b"", b"[1, 2]", b'{"values": 3}',
    b'{"values": [{"ParamName": "Outline", "InnerTree": {"0": [{"type": '
    b'"Rhino.Geometry.Curve", "data": "{\\"archive3dm\\": 60, \\"data\\": \\"xx\\"}"}]}}]}',
    b'{"values": [{"ParamName": "Outline", "InnerTree": {"0": [{"type": '
    b'"Rhino.Geometry.Point3d", "data": "{\\"X\\": 1, \\"Y\\": 2, \\"Z\\": 0}"}]}}]}',
    b'{"values": [{"ParamName": "Thickness", "InnerTree": {"0": [{"type": "System.Double", '
    b'"data": "0.1"}]}}]}',
], ids=["text", "empty", "array", "values-not-list", "bad-geometry", "point-outline",
        "no-outline"])
def test_garbage_is_never_500(client, body):
    r = client.post("/solve", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 200
    ans = r.json()
    assert ans["errors"] and isinstance(ans["errors"][0], str)


def test_unknown_input_is_a_warning(client):
    body = request(rect(4, 2))
    body["values"].append({"ParamName": "Colour", "InnerTree": {"0": [txt("red")]}})
    ans = ok(client, body)
    assert any("Colour" in w for w in ans["warnings"])


def test_size_limits(tmp_path):
    """Over the vertex limit: an error pointing to the job API; close to it: a warning."""
    for limit, refused in ((120, True), (300, False)):
        app = create_app(settings(tmp_path / str(limit), sync_max_vertices=limit))
        with TestClient(app) as c:
            ans = solve(c, request(rect(4, 2)))  # preview: about 200 vertices
        if refused:
            assert "/v1/jobs" in ans["errors"][0] and "120" in ans["errors"][0]
        else:
            assert ans["errors"] == [] and any("/v1/jobs" in w for w in ans["warnings"])
    assert hops.predicted_seconds(5_000) < hops.BUDGET_FRACTION * hops.HOPS_TIMEOUT_S
    assert hops.predicted_seconds(200_000) > hops.HOPS_TIMEOUT_S


class StubService:
    """Stands in for the SolveService: answers every solve with ``outcome``."""

    def __init__(self, outcome, settings):
        self.outcome = outcome
        self.settings = settings
        self.solves = []

    async def solve(self, scene, *, fmt, units, estimate, disconnected=None):
        self.solves.append((scene, fmt, units, estimate))
        if isinstance(self.outcome, Exception):
            raise self.outcome
        return self.outcome


@pytest.mark.parametrize("outcome,status,words", [
    (SyncOutcome("timeout", message="The solve ran longer than 60 s and was stopped."),
     504, ["stopped", "(60 s)", "100 s by default", "/v1/jobs"]),
    (QueueFull(7), 503, ["busy", "7 s"]),
    (SyncOutcome("invalid", detail=[{"loc": ["body", "plies", 1, "thickness"],
                                     "msg": "plies[1].thickness: is too thick", "type": "x"}]),
     200, ["Thickness[1]: is too thick."]),
    (SyncOutcome("unavailable", message="No worker could be started"), 503, ["No worker"]),
    (SyncOutcome("error", message="The worker process stopped unexpectedly"), 500,
     ["stopped unexpectedly"]),
], ids=["timeout", "busy", "invalid", "unavailable", "error"])
def test_service_outcomes(tmp_path, outcome, status, words):
    """The service's answer, whatever it is, becomes a Hops error with the text in errors:
    200 (cacheable) only for what the same request always gets, 503 / 504 / 500 for the
    rest; the solve goes to the service with the scene, its units and its size estimate."""
    stub = StubService(outcome, Settings(data_dir=tmp_path))
    app = FastAPI()
    app.include_router(hops.router)
    app.dependency_overrides[get_service] = lambda: stub
    with TestClient(app) as c:
        r = c.post("/hops/solve", json=request(rect(4, 2)))
    assert r.status_code == status, r.text
    ans = r.json()
    for w in words:
        assert w in ans["errors"][0], ans["errors"]
    assert output(ans, "Status")[0].startswith("error: ")
    assert ("retry-after" in r.headers) == (status == 503)
    ((scene, fmt, units, estimate),) = stub.solves
    assert (fmt, units, scene["units"]) == ("json", "cm", "cm") and 50 < estimate < 1000


# -- the OpenAPI document -----------------------------------------------------------------------


def test_openapi_lists_the_routes(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/hops", "/hops/morph", "/hops/solve", "/solve"} <= set(paths)
    assert not paths["/hops/solve"]["post"].get("parameters")  # the service is no parameter



# -- through the Hops client emulator, in-process ------------------------------------------------


def _transport(client):
    """The emulator's HTTP over a TestClient (``http://testserver/...``)."""
    def transport(method, url, headers, body, timeout):
        u = urllib.parse.urlsplit(url)
        r = client.request(method, u.path + (f"?{u.query}" if u.query else ""),
                           headers=headers, content=body)
        return HttpResponse(r.status_code, {k.lower(): v for k, v in r.headers.items()},
                            r.content)
    return transport


def test_non_finite_values_are_left_out(tmp_path):
    """A result with NaN and infinite values (the worker does not send them today; the
    renderer must not pass them on): each is left out of its output with a warning naming
    the vertices, nothing non-finite is on the wire, and a German Hops reads every number."""
    scene, *_ = hops.build_hops_scene(request(rect(4, 2)))
    res = solver.simulate(scene).to_dict()
    n = len(res["fields"]["k1"])
    res["fields"]["k1"][3] = float("nan")
    res["fields"]["k1"][7] = float("inf")
    res["fields"]["dir1"][5] = [float("nan"), 0.0, 0.0]
    res["residual"] = float("nan")
    stub = StubService(SyncOutcome("done", payload=json.dumps(res).encode()),
                       Settings(data_dir=tmp_path))
    app = FastAPI()
    app.include_router(hops.router)
    app.dependency_overrides[get_service] = lambda: stub
    with TestClient(app) as c:
        emu = Hops(units="Centimeters", culture="de-DE", transport=_transport(c))
        comp = emu.component("http://testserver/hops/morph")
        sol = comp.solve({"Outline": rect(4, 2), "Thickness": [0.1], "Shrinkage": [0.0, 0.01],
                          "Angles": {"{0}": [0.0], "{1}": [90.0]}})
    body = emu.requests("POST")[0].response.body
    json.loads(body, parse_constant=lambda c: pytest.fail(f"{c} on the wire"))
    assert sol.errors == [], sol.messages
    assert len(sol.values("K1")) == n - 2 and len(sol.values("K2")) == n
    assert len(sol.values("Dir1")) == n - 1 and sol.values("Residual") == []
    assert all(math.isfinite(v) for v in sol.values("K1"))
    ws = sol.warnings
    assert any(w.startswith("K1: 2 of") and "vertices 3, 7" in w for w in ws), ws
    assert any(w.startswith("Dir1: 1 of") and "vertices 5" in w for w in ws), ws
    assert any(w.startswith("Residual: the value is not a finite number") for w in ws), ws


def test_hops_errors_middleware():
    """On Hops paths: a 422 (FastAPI's detail list) and an exception (500) become Schemas with
    the message in errors on a POST; a GET error has an empty body; other paths are left
    alone."""
    app = FastAPI()

    @app.get("/hops/q")
    async def q_get(n: int):
        return {"n": n}

    @app.post("/hops/q")
    async def q_post(n: int):
        return {"n": n}

    @app.post("/hops/boom")
    async def boom():
        raise RuntimeError("boom")

    @app.post("/v1/q")
    async def other(n: int):
        return {"n": n}

    app.add_middleware(HopsErrors)
    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.post("/hops/q?n=x")
        assert r.status_code == 422 and r.json()["errors"] and r.json()["values"] == []
        assert "integer" in r.json()["errors"][0] and r.json()["detail"]
        r = c.get("/hops/q?n=x")
        assert (r.status_code, r.content, r.headers["content-type"]) == (422, b"",
                                                                         "application/json")
        assert c.get("/hops/q?n=2").json() == {"n": 2}
        r = c.post("/hops/boom")
        assert r.status_code == 500 and r.json()["errors"] == [
            "The server failed on this request (an internal error); it has been logged."]
        r = c.post("/v1/q?n=x")
        assert r.status_code == 422 and "errors" not in r.json()


def test_result_warnings_are_hops_warnings():
    from server.hops.outputs import render

    res = solver.simulate({"units": "cm", "surface": freeform(4, 2), "plies": two_plies(),
                           "mesh": {"preset": "preview"}}).to_dict()
    res["warnings"] = ["The panel passes through itself (3 mesh edges cross the surface)."]
    _, warnings = render(res, "cm", 1.0)
    assert "The panel passes through itself (3 mesh edges cross the surface)." in warnings
