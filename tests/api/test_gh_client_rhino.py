"""gh_client.rhino and gh_client.component under CPython, against small fakes of
``Rhino.Geometry``, ``Rhino.RhinoApp``/``RhinoDoc``, ``System.Drawing.Color``, ``System.Action``
and Grasshopper's ``DataTree``/``GH_Path``, injected into ``sys.modules``."""

from __future__ import annotations

import importlib
import math
import re
import sys
import threading
import types
from pathlib import Path

import pytest

import gh_client
from gh_client.inputs import SceneInputError
from gh_client.worker import forget_worker

ROOT = Path(__file__).resolve().parents[2]

# -- the fakes --------------------------------------------------------------------------------


class Point3d:
    def __init__(self, x, y, z):
        self.X, self.Y, self.Z = float(x), float(y), float(z)

    def __eq__(self, other):
        return (self.X, self.Y, self.Z) == (other.X, other.Y, other.Z)

    def __repr__(self):
        return "Point3d(%g, %g, %g)" % (self.X, self.Y, self.Z)


class Vector3d(Point3d):
    pass


class Line:
    def __init__(self, a, b):
        self.From, self.To = a, b


class Polyline(list):
    @property
    def Count(self):
        return len(self)


class PolylineCurve:
    def __init__(self, points):
        self._pts = [p if isinstance(p, Point3d) else Point3d(*p) for p in points]

    @property
    def IsClosed(self):
        return len(self._pts) > 2 and self._pts[0] == self._pts[-1]

    def TryGetPolyline(self):
        return True, Polyline(self._pts)

    @property
    def PointCount(self):
        return len(self._pts)

    def Point(self, i):
        return self._pts[i]

    def GetLength(self):
        return sum(math.dist((a.X, a.Y, a.Z), (b.X, b.Y, b.Z))
                   for a, b in zip(self._pts, self._pts[1:], strict=False))


class CircleCurve:
    """A smooth closed curve (not a polyline): sampled by ToPolyline."""

    def __init__(self, r=1.0, z=0.0):
        self.r, self.z = r, z
        self.calls = []

    IsClosed = True

    def TryGetPolyline(self):
        return False, None

    def GetLength(self):
        return 2 * math.pi * self.r

    def ToPolyline(self, tol, angle_tol, min_len, max_len):
        self.calls.append(("ToPolyline", tol, angle_tol, min_len, max_len))
        n = max(8, int(math.ceil(math.pi / math.acos(1 - tol / self.r))))
        pts = [(self.r * math.cos(2 * math.pi * i / n), self.r * math.sin(2 * math.pi * i / n),
                self.z) for i in range(n)]
        return PolylineCurve(pts + [pts[0]])


class ArcCurve:
    """An open curve whose ToPolyline fails: sampled by DivideByLength."""

    IsClosed = False

    def TryGetPolyline(self):
        return False, None

    def GetLength(self):
        return math.pi

    def ToPolyline(self, *args):
        return None

    def DivideByLength(self, seg, include_ends):
        n = int(math.pi / seg)
        return [i * seg for i in range(n + 1) if i * seg < math.pi - 1e-9]

    def PointAt(self, t):
        return Point3d(math.cos(t), math.sin(t), 0)

    @property
    def PointAtEnd(self):
        return Point3d(-1, 0, 0)


class _List(list):
    def Add(self, *args):
        self.append(args if len(args) > 1 else args[0])

    def AddFace(self, *args):
        self.append(args)

    @property
    def Count(self):
        return len(self)


class Mesh:
    def __init__(self):
        self.Vertices, self.Faces, self.VertexColors = _List(), _List(), _List()
        self.Normals = types.SimpleNamespace(computed=False)
        self.Normals.ComputeNormals = lambda: setattr(self.Normals, "computed", True)


class Color:
    def __init__(self, r, g, b):
        self.R, self.G, self.B = r, g, b

    @staticmethod
    def FromArgb(r, g, b):
        return Color(r, g, b)


class GH_Path:
    def __init__(self, *indices):
        self.Indices = list(indices)


class DataTree:
    def __init__(self):
        self.Paths, self.Branches = [], []

    def Add(self, item, path):
        key = tuple(path.Indices)
        for p, b in zip(self.Paths, self.Branches, strict=True):
            if tuple(p.Indices) == key:
                b.append(item)
                return
        self.Paths.append(path)
        self.Branches.append([item])

    @classmethod
    def of(cls, branches):
        t = cls()
        for path, values in branches:
            t.Paths.append(GH_Path(*path))
            t.Branches.append(list(values))
        return t


class _Generic:
    def __getitem__(self, t):
        return DataTree


class Goo:
    """A Grasshopper goo (GH_Number ...)."""

    def __init__(self, value):
        self.Value = value


class FakeRhino:
    def __init__(self):
        self.ui_queue = []
        self.doc = types.SimpleNamespace(ModelUnitSystem="Centimeters",
                                         ModelAbsoluteTolerance=0.001)

    def run_ui(self):
        while self.ui_queue:
            self.ui_queue.pop(0)()


@pytest.fixture
def fake(monkeypatch):
    fr = FakeRhino()
    Rhino = types.ModuleType("Rhino")
    geo = types.ModuleType("Rhino.Geometry")
    for cls in (Point3d, Vector3d, Line, Polyline, PolylineCurve, Mesh):
        setattr(geo, cls.__name__, cls)
    Rhino.Geometry = geo
    Rhino.RhinoApp = types.SimpleNamespace(InvokeOnUiThread=fr.ui_queue.append)
    Rhino.RhinoDoc = type("RhinoDoc", (), {"ActiveDoc": property(lambda s: fr.doc)})()
    System = types.ModuleType("System")
    System.Action = lambda fn: fn
    drawing = types.ModuleType("System.Drawing")
    drawing.Color = Color
    System.Drawing = drawing
    gh = types.ModuleType("Grasshopper")
    gh.DataTree = _Generic()
    kernel = types.ModuleType("Grasshopper.Kernel")
    data = types.ModuleType("Grasshopper.Kernel.Data")
    data.GH_Path = GH_Path
    kernel.Data = data
    kernel.GH_RuntimeMessageLevel = types.SimpleNamespace(Remark="remark", Warning="warning",
                                                          Error="error")
    gh.Kernel = kernel
    mods = {"Rhino": Rhino, "Rhino.Geometry": geo, "System": System,
            "System.Drawing": drawing, "Grasshopper": gh, "Grasshopper.Kernel": kernel,
            "Grasshopper.Kernel.Data": data}
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    monkeypatch.delitem(sys.modules, "gh_client.rhino", raising=False)
    monkeypatch.delattr(gh_client, "rhino", raising=False)
    fr.rh = importlib.import_module("gh_client.rhino")
    yield fr
    sys.modules.pop("gh_client.rhino", None)
    if hasattr(gh_client, "rhino"):
        delattr(gh_client, "rhino")


RECT = [(-5, -2, 0), (5, -2, 0), (5, 2, 0), (-5, 2, 0), (-5, -2, 0)]

RESULT = {
    "version": 1, "status": "converged", "message": "stable equilibrium", "iterations": 4,
    "residual": 1e-10, "timing": {"total_s": 0.3},
    "mesh": {"vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0.5]],
             "faces": [[0, 1, 2], [0, 2, 3]], "rest": [[0, 0], [1, 0], [1, 1], [0, 1]]},
    "plies": [],
    "fields": {"k1": [0.2, 0.1, 0.0, -0.1], "k2": [0, 0, 0, -0.2],
               "mean": [0.1, 0.05, 0.0, -0.15], "gaussian": [0.0, 0.0, 0.0, 0.02],
               "dir1": [[1, 0, 0]] * 4, "dir2": [[0, 1, 0]] * 4, "region": [0, 0]},
    "summary": {"k1": 0.1, "k2": 0.0, "dir1_angle": 0.0},
}

# -- conversions ------------------------------------------------------------------------------


def test_polyline_curve_uses_try_get_polyline(fake):
    pts, closed = fake.rh.curve_points(PolylineCurve(RECT))
    assert closed and pts[0] == pts[-1] == [-5.0, -2.0, 0.0] and len(pts) == 5


def test_smooth_curve_is_sampled_with_tolerance(fake):
    c = CircleCurve(r=2.0)
    pts, closed = fake.rh.curve_points(c, tolerance=0.01)
    assert closed and pts[0] == pts[-1]
    assert c.calls[0][1] == 0.01 and c.calls[0][2] == pytest.approx(0.0873)
    # every chord stays within the tolerance of the circle
    n = len(pts) - 1
    assert 2.0 * (1 - math.cos(math.pi / n)) <= 0.01 + 1e-12
    pts2, _ = fake.rh.curve_points(CircleCurve(r=2.0))  # default: 1/1000 of the length
    assert len(pts2) < len(pts)


def test_fallback_divide_by_length(fake):
    pts, closed = fake.rh.curve_points(ArcCurve())
    assert not closed and pts[0] == [1.0, 0.0, 0.0] and pts[-1] == [-1.0, 0.0, 0.0]
    assert len(pts) > 100


def test_outline_rings_and_cutters(fake):
    rings = fake.rh.outline_rings([PolylineCurve(RECT), CircleCurve(r=1)])
    assert len(rings) == 2
    with pytest.raises(SceneInputError) as ei:
        fake.rh.outline_rings(ArcCurve())
    assert ei.value.input == "Outline" and "not closed" in str(ei.value)
    cuts = fake.rh.cutter_polylines([PolylineCurve([(0, -3, 0), (0, 3, 0)]), None])
    assert cuts == [[[0.0, -3.0, 0.0], [0.0, 3.0, 0.0]]]
    assert fake.rh.cutter_polylines(None) == []


def test_points_lists_and_trees(fake):
    assert fake.rh.points_xyz([Point3d(1, 2, 3), Goo(Point3d(4, 5, 6))]) == [
        [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    assert fake.rh.points_xyz(Point3d(1, 2, 3)) == [[1.0, 2.0, 3.0]]
    assert fake.rh.to_list(None) == [] and fake.rh.to_list(0.1) == [0.1]
    assert fake.rh.to_list("carbon_epoxy") == ["carbon_epoxy"]
    tree = DataTree.of([((0,), [Goo(0.0)]), ((1, 0), [Goo(90.0), 45.0]), ((1, 1), ["30"])])
    assert fake.rh.tree_branches(tree) == [((0,), [0.0]), ((1, 0), [90.0, 45.0]),
                                           ((1, 1), ["30"])]
    assert fake.rh.tree_branches([[0], [90]]) == [((0,), [0]), ((1,), [90])]
    assert fake.rh.tree_branches([15.0]) == [((0,), [15.0])]
    assert fake.rh.tree_branches(None) is None


def test_document_units(fake):
    assert fake.rh.document_units() == "Centimeters"
    assert fake.rh.document_tolerance() == 0.001
    fake.doc = None
    assert fake.rh.document_units() is None


def test_result_mesh_colours(fake):
    mesh, (lo, hi) = fake.rh.result_mesh(RESULT, "k1")
    assert (lo, hi) == (-0.2, 0.2)
    assert list(mesh.Vertices) == [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.5),
                                   (0.0, 1.0, 0.5)]
    assert list(mesh.Faces) == [(0, 1, 2), (0, 2, 3)]
    cols = [(c.R, c.G, c.B) for c in mesh.VertexColors]
    assert cols[0] == (178, 24, 43) and cols[2] == (247, 247, 247)
    assert mesh.Normals.computed
    mesh, (lo, hi) = fake.rh.result_mesh(RESULT, "gaussian", lo=0, hi=0.02)
    assert (lo, hi) == (0.0, 0.02)
    assert (mesh.VertexColors[0].R, mesh.VertexColors[0].B) == (33, 172)  # the low end
    with pytest.raises(ValueError):
        fake.rh.result_mesh(RESULT, "k7")


def test_direction_lines_and_fields_tree(fake):
    lines = fake.rh.direction_lines(RESULT, length=0.5)
    assert len(lines) == 4
    assert (lines[2].From, lines[2].To) == (Point3d(0.75, 1, 0.5), Point3d(1.25, 1, 0.5))
    tree = fake.rh.fields_tree(RESULT, ("k1", "k2"))
    assert [p.Indices for p in tree.Paths] == [[0], [1]]
    assert tree.Branches == [RESULT["fields"]["k1"], RESULT["fields"]["k2"]]


def test_ui_thread_helpers(fake):
    comp = FakeComponent("ui")
    fake.rh.expire_later(comp)
    fake.rh.show_message(comp, "running: iteration 3")
    assert comp.expired == [] and comp.Message == ""  # nothing until the UI thread runs
    fake.run_ui()
    assert comp.expired == [True] and comp.Message == "running: iteration 3"
    assert comp.redrawn == [True]
    fake.rh.runtime_message(comp, "warning", "careful")
    assert comp.runtime == [("warning", "careful")]


def test_only_rhino_py_imports_rhino():
    pattern = re.compile(r"^\s*(import|from)\s+(Rhino|Grasshopper|scriptcontext|"
                         r"rhinoscriptsyntax|ghpythonlib)\b", re.M)
    importers = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "gh_client").rglob("*.py")
                       if pattern.search(p.read_text()))
    assert importers == ["gh_client/rhino.py"]


# -- the component's solution -----------------------------------------------------------------


class FakeComponent:
    def __init__(self, guid):
        self.InstanceGuid = guid
        self.Message = ""
        self.expired, self.redrawn, self.runtime = [], [], []

    def ExpireSolution(self, recompute):
        self.expired.append(recompute)

    def OnDisplayExpired(self, redraw):
        self.redrawn.append(redraw)

    def AddRuntimeMessage(self, level, text):
        self.runtime.append((level, text))


class FakeClient:
    def __init__(self):
        self.submitted, self.cancelled = [], []
        self.polls = 2
        self.gate = threading.Event()  # status() waits for it: the test decides when

    def submit(self, scene):
        self.submitted.append(scene)
        return "job-%d" % len(self.submitted)

    def status(self, job_id):
        self.gate.wait(5)
        self.polls -= 1
        return {"state": "done"} if self.polls <= 0 else {"state": "running",
                                                          "progress": {"iteration": 1}}

    def result(self, job_id):
        return RESULT

    def cancel(self, job_id):
        self.cancelled.append(job_id)


def inputs(**kw):
    d = {"Outline": PolylineCurve(RECT), "Cutters": None, "Labels": None,
         "Thickness": [0.1], "Shrinkage": [0.0, 0.01],
         "Angles": DataTree.of([((0,), [0.0]), ((1,), [90.0])]),
         "Material": None, "Preset": None, "Server": "http://127.0.0.1:8000", "Run": True}
    d.update(kw)
    return d


@pytest.fixture
def component(request):
    comp = FakeComponent("guid-%s" % request.node.name)
    yield types.SimpleNamespace(Component=comp)
    forget_worker(comp.InstanceGuid)


def _wait_done(ghenv, fake):
    from gh_client.worker import get_worker

    w = get_worker(ghenv.Component.InstanceGuid, lambda: None)
    w.join(5)
    fake.run_ui()


def test_component_solution_cycle(fake, component):
    from gh_client.component import solve

    client = FakeClient()
    out = solve(component, inputs(), rh=fake.rh, client_factory=lambda s, k: client,
                poll_interval=0.01)
    assert out["Mesh"] is None and out["Status"].startswith("Computing")
    client.gate.set()
    _wait_done(component, fake)
    assert component.Component.expired == [True]  # once, when the result arrived
    sent = client.submitted[0]
    assert sent["units"] == "cm" and sent["mesh"] == {"preset": "preview"}
    assert [p["fibers"]["angle"] for p in sent["plies"]] == [0.0, 90.0]

    out = solve(component, inputs(), rh=fake.rh, client_factory=lambda s, k: client)
    assert len(client.submitted) == 1  # same inputs: no new job
    assert out["Mesh"].Vertices.Count == 4 and len(out["Mesh"].VertexColors) == 4
    assert out["K1"] == RESULT["fields"]["k1"] and out["K2"] == RESULT["fields"]["k2"]
    assert len(out["Dir1"]) == 4 and out["Residual"] == 1e-10
    assert "converged: stable equilibrium" in out["Status"]
    assert "k1 = 0.1 1/cm" in out["Status"] and "colours: k1" in out["Status"]
    assert component.Component.Message == "converged in 0.3 s"

    out = solve(component, inputs(Run=False), rh=fake.rh, client_factory=lambda s, k: client)
    assert out["Mesh"] is not None and "Run is off" in out["Status"]


def test_component_input_error(fake, component):
    from gh_client.component import solve

    out = solve(component, inputs(Thickness=[0.1, 0.1, 0.1]), rh=fake.rh,
                client_factory=lambda s, k: FakeClient())
    assert out["Status"].startswith("Thickness: 3 values for 2 plies")
    assert component.Component.Message == "input error"
    assert component.Component.runtime[0][0] == "warning"
    assert out["Mesh"] is None


def test_component_in_inches_scales_both_ways(fake, component):
    from gh_client.component import solve

    fake.doc.ModelUnitSystem = "Inches"
    client = FakeClient()
    client.gate.set()
    solve(component, inputs(Field="mean", Min=-1, Max=1, Scale=0.2), rh=fake.rh,
          client_factory=lambda s, k: client, poll_interval=0.01)
    _wait_done(component, fake)
    sent = client.submitted[0]
    assert sent["units"] == "cm" and sent["plies"][0]["thickness"] == pytest.approx(0.254)
    assert sent["surface"]["boundary"][1] == [pytest.approx(12.7), pytest.approx(-5.08)]
    out = solve(component, inputs(Field="mean", Min=-1, Max=1, Scale=0.2), rh=fake.rh,
                client_factory=lambda s, k: client)
    assert out["K1"][0] == pytest.approx(0.2 * 2.54)  # 1/in
    assert out["Mesh"].Vertices[1] == (pytest.approx(1 / 2.54), 0.0, 0.0)
    assert "1/in" in out["Status"] and "colours: mean from -1 (blue) to 1 (red)" in out["Status"]
    assert out["Dir1"][0].To.X == pytest.approx(0.1)


def test_component_estimate_error(fake, component):
    """Optional EstimateError input: sent as mesh.estimate_error; the estimate (in the
    result) is shown in Status; a non-boolean text is an input error."""
    from gh_client.component import solve

    result = dict(RESULT, error_estimate={
        "relative": 0.0123, "k1": 0.101, "k2": 0.0, "coarse_k1": 0.097, "coarse_k2": 0.0,
        "size": 0.5, "coarse_size": 1.0, "coarse_vertices": 50, "coarse_status": "converged",
        "order": 2.0, "reliable": True, "time_s": 0.05, "message": "Richardson"})
    client = FakeClient()
    client.result = lambda job_id: result
    client.gate.set()
    solve(component, inputs(EstimateError=True), rh=fake.rh,
          client_factory=lambda s, k: client, poll_interval=0.01)
    _wait_done(component, fake)
    assert client.submitted[0]["mesh"] == {"preset": "preview", "estimate_error": True}
    out = solve(component, inputs(EstimateError=True), rh=fake.rh,
                client_factory=lambda s, k: client)
    assert "estimated discretization error 1.23 %" in out["Status"]
    out = solve(component, inputs(EstimateError="perhaps"), rh=fake.rh,
                client_factory=lambda s, k: client)
    assert out["Status"].startswith("EstimateError:")
