"""The Hops client emulator (:mod:`tests.api.hops_emulator`) against a canned HTTP server:
each rule of its docstring, with the answers that trigger it."""

from __future__ import annotations

import json
import math
import threading
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
import rhino3dm

from .hops_emulator import (
    NOT_HOPS_RELATED,
    UNABLE_TO_CONNECT,
    DotNetError,
    Hops,
    NotEmulated,
    dotnet_double,
    dotnet_json,
    dotnet_parse_double,
    parse_schema,
)

DESCRIPTION = {
    "Description": "test", "Inputs": [
        {"Name": "C", "Nickname": "C", "ParamType": "Curve", "AtLeast": 1, "AtMost": 1},
        {"Name": "N", "ParamType": "Number", "AtLeast": 1, "AtMost": 2147483647},
        {"Name": "P", "ParamType": "Point", "AtLeast": 0, "AtMost": 2147483647},
        {"Name": "T", "ParamType": "Number", "AtLeast": -1, "AtMost": -1},
        {"Name": "S", "ParamType": "Text", "AtLeast": 1, "AtMost": 1, "Default": "x y"},
        {"Name": "B", "ParamType": "Boolean", "AtLeast": 1, "AtMost": 1, "Default": False},
    ],
    "Outputs": [{"Name": "Out", "ParamType": "Number"}, {"Name": "Msg", "ParamType": "Text"}],
}


def ok_answer(path="{0}", n=2):
    return {"values": [
        {"ParamName": "Out", "InnerTree": {path: [{"type": "System.Double", "data": "0.5"}] * n}},
        {"ParamName": "Msg", "InnerTree": {path: [{"type": "System.String",
                                                   "data": '"a \\u00e9 b"'}]}},
    ], "errors": [], "warnings": ["careful"]}


class Canned:
    """A loopback server answering each (method, path) with a canned (status, headers, body);
    it records the requests."""

    def __init__(self):
        self.routes: dict = {}
        self.seen: list = []
        canned = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):
                pass

            def _answer(self, method):
                n = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(n) if n else b""
                path = urllib.parse.urlsplit(self.path).path
                canned.seen.append((method, path, dict(self.headers), body))
                status, headers, data = canned.routes.get((method, path), (404, {}, b""))
                if callable(data):
                    data = data(body)
                self.send_response(status)
                for k, v in headers.items():
                    self.send_header(k, v)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def do_GET(self):
                self._answer("GET")

            def do_POST(self):
                self._answer("POST")

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02},
                         daemon=True).start()

    def json(self, method, path, obj, status=200, ctype="application/json"):
        self.routes[(method, path)] = (status, {"Content-Type": ctype} if ctype else {},
                                       json.dumps(obj).encode() if obj is not None else b"")


@pytest.fixture
def canned():
    c = Canned()
    c.json("GET", "/f", DESCRIPTION)
    yield c
    c.httpd.shutdown()
    c.httpd.server_close()


def line():
    return rhino3dm.LineCurve(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(1, 0, 0))


DATA = {"C": line(), "N": [0.1, 2.0], "T": {"{0}": [1.0], "{1;2}": [1e-05]}}


# -- .NET formats ---------------------------------------------------------------------------------


@pytest.mark.parametrize("x,text", [(0.1, "0.1"), (90.0, "90.0"), (1e-05, "1E-05"),
                                    (0.0001, "0.0001"), (1e15, "1E+15"),
                                    (1e14, "100000000000000.0"), (-2.5, "-2.5"),
                                    (1.5e-07, "1.5E-07"), (0.0, "0.0"), (123.456, "123.456"),
                                    (1.7976931348623157e308, "1.7976931348623157E+308")])
def test_dotnet_double(x, text):
    assert dotnet_double(x) == text
    assert float(text) == x


def test_dotnet_json():
    assert dotnet_json({"a": None, "b": [1, 2.0, True], "c": 'q"\u2028'}) == \
        '{"a":null,"b":[1,2.0,true],"c":"q\\"\\u2028"}'


def test_dotnet_parse_double():
    assert dotnet_parse_double("0.5") == 0.5 and dotnet_parse_double("1,234.5") == 1234.5
    assert dotnet_parse_double("0.5", "de-DE") == 5.0  # "." is the group separator
    assert dotnet_parse_double("0,5", "de-DE") == 0.5
    assert dotnet_parse_double("123E-4", "de-DE") == dotnet_parse_double("123E-4") == 0.0123
    assert math.isnan(dotnet_parse_double("NaN"))
    for bad in ("NaN", "Infinity", "abc", ""):
        with pytest.raises(DotNetError, match="FormatException"):
            dotnet_parse_double(bad, "de-DE")


def test_parse_schema():
    assert parse_schema("") is None and parse_schema("[1]") is None and parse_schema("x") is None
    assert parse_schema('{"detail": "no"}') == {"values": [], "errors": [], "warnings": [],
                                                "pointer": None}
    assert parse_schema('{"errors": null}')["errors"] is None


# -- the Path: two GETs, what they make of the answers ------------------------------------------


def test_path_gets_twice_and_builds_the_parameters(canned):
    hops = Hops(api_key="k")
    comp = hops.component(canned.url + "/f")
    assert comp.messages == [] and comp.path_type == "Server"
    assert [(m, p) for m, p, _, _ in canned.seen] == [("GET", "/f"), ("GET", "/f")]
    assert not any("RhinoComputeKey" in h for _, _, h, _ in canned.seen)
    assert [(p.name, p.access, p.optional) for p in comp.inputs] == [
        ("C", "item", False), ("N", "list", False), ("P", "list", True), ("T", "tree", False),
        ("S", "item", False), ("B", "item", False)]
    assert comp.outputs == ["Out", "Msg"]


@pytest.mark.parametrize("status,ctype,body,outcome", [
    (404, "application/json", None, NOT_HOPS_RELATED),  # ghhops_server's unknown path
    (404, None, None, UNABLE_TO_CONNECT),  # no Content-Type: MediaType on null, caught
    (404, "application/json", {"detail": "Not Found"}, "NullReferenceException"),
    (401, "application/json", {"detail": "key"}, "NullReferenceException"),
    (200, "application/json", {"Inputs": [], "Outputs": [], "Errors": ["e1", "e2"],
                               "Warnings": ["w"]}, "e1"),
    (404, "text/html", {"x": 1}, NotEmulated),  # a GrasshopperDefinition URL
])
def test_path_answers(canned, status, ctype, body, outcome):
    canned.json("GET", "/g", body, status=status, ctype=ctype)
    if outcome is NotEmulated:
        with pytest.raises(NotEmulated):
            Hops().component(canned.url + "/g")
    elif outcome.endswith("Exception"):
        with pytest.raises(DotNetError, match=outcome):
            Hops().component(canned.url + "/g")
    else:
        assert Hops().component(canned.url + "/g").messages == [("error", outcome)]


def test_unreachable_path():
    comp = Hops().component("http://127.0.0.1:9/f")  # discard port: refused
    assert comp.messages == [("error", UNABLE_TO_CONNECT)]


def test_function_manager(canned):
    canned.json("GET", "/src", [{"Uri": "/a"}, {"Uri": "/sub/b"}])
    canned.json("GET", "/abs", [{"Uri": "/abs/a"}])
    canned.json("GET", "/names", [{"Name": "n"}])
    hops = Hops()
    assert hops.available_functions(canned.url + "/src") == [
        ("a", canned.url + "/src/a"), ("sub/b", canned.url + "/src/sub/b")]
    # a Uri that repeats the source's path is appended all the same
    assert hops.available_functions(canned.url + "/abs") == [("abs/a", canned.url + "/abs/abs/a")]
    assert hops.available_functions(canned.url + "/names") == [("n", canned.url + "/names/n")]
    canned.json("GET", "/empty", [])
    assert hops.available_functions(canned.url + "/empty") == []


# -- a solve: the request, the cache, the answer -------------------------------------------------


def test_request_text_and_url(canned):
    canned.json("POST", "/solve", ok_answer())
    hops = Hops(api_key="k", units="Centimeters")
    comp = hops.component(canned.url + "/f")
    sol = comp.solve(DATA)
    assert sol.errors == [] and sol.posts == 1
    method, path, headers, body = canned.seen[-1]
    assert (method, path) == ("POST", "/solve")  # the root, not /f's folder
    assert headers["RhinoComputeKey"] == "k"
    assert headers["Content-Type"] == "application/json; charset=utf-8"
    text = body.decode()
    assert text.startswith('{"absolutetolerance":0.001,"angletolerance":1.0,'
                           '"modelunits":"Centimeters","dataversion":7,"algo":null,'
                           '"pointer":"f","cachesolve":true,"values":[{"ParamName":"C",'
                           '"InnerTree":{"{0}":[{"type":"Rhino.Geometry.LineCurve","data":"{')
    assert text.endswith('{"ParamName":"N","InnerTree":{"{0}":[{"type":"System.Double",'
                         '"data":"0.1"},{"type":"System.Double","data":"2.0"}]}},'
                         '{"ParamName":"P","InnerTree":{}},'
                         '{"ParamName":"T","InnerTree":{"{0}":[{"type":"System.Double",'
                         '"data":"1.0"}],"{1;2}":[{"type":"System.Double","data":"1E-05"}]}},'
                         '{"ParamName":"S","InnerTree":{"{0}":[{"type":"System.String",'
                         '"data":"\\"x y\\""}]}},'
                         '{"ParamName":"B","InnerTree":{"{0}":[{"type":"System.Boolean",'
                         '"data":"false"}]}}],"warnings":[],"errors":[]}')
    assert sol.values("Out") == [0.5, 0.5]
    assert sol.values("Msg") == ["a \\u00e9 b"]  # JSON escapes are not undone
    assert sol.warnings == ["careful"]


def test_points_and_https_authority():
    """The solve goes to http://<authority>/solve, the port only if not the default; a point
    is {"X","Y","Z"} in Json.NET's doubles."""
    from .hops_emulator import Component, _uri_parts

    hops = Hops()
    assert _uri_parts("https://example.com/hops/morph") == ("example.com", "/hops/morph")
    assert _uri_parts("http://h:8000/a/b?x=1") == ("h:8000", "/a/b")
    c = Component(hops)
    c.inputs = []
    p = type("P", (), {"param_type": "point"})()
    assert c._encode(p, (1, 2)) == {"type": "Rhino.Geometry.Point3d",
                                     "data": '{"X":1.0,"Y":2.0,"Z":0.0}'}


@pytest.mark.parametrize("status,cached", [(200, True), (503, False), (500, False)])
def test_cache_only_200(canned, status, cached):
    answer = ok_answer()
    answer["errors"] = ["bad"]
    canned.json("POST", "/solve", answer, status=status)
    hops = Hops()
    comp = hops.component(canned.url + "/f")
    first, second = comp.solve(DATA), comp.solve(DATA)
    assert first.errors == ["bad"] == second.errors
    assert (second.posts, second.cache_hits) == ((0, 1) if cached else (1, 0))
    assert len(hops.cache) == (1 if cached else 0)
    off = hops.component(canned.url + "/f", cache_in_memory=False)
    assert off.solve(DATA).posts == 1


@pytest.mark.parametrize("status,body,outcome", [
    (503, {"detail": "busy"}, []),  # read as an empty Schema: nothing shown
    (503, None, "NullReferenceException"),  # not a Schema: schema.Values on null
    (500, None, "NullReferenceException"),  # schema.Errors on null
    (408, None, ["Request timeout: {url}/f"]),
])
def test_answers_that_are_not_schemas(canned, status, body, outcome):
    canned.json("POST", "/solve", body, status=status)
    sol = Hops().component(canned.url + "/f").solve(DATA)
    if isinstance(outcome, str):
        assert sol.errors and sol.errors[0].startswith("Solution exception:" + outcome)
    else:
        assert sol.errors == [e.format(url=canned.url) for e in outcome]


def test_wrong_number_of_outputs_rebuilds(canned):
    answer = ok_answer()
    answer["values"] = answer["values"][:1]
    canned.json("POST", "/solve", answer)
    hops = Hops()
    comp = hops.component(canned.url + "/f")
    comp.solve(DATA)
    assert [m for m, p, _, _ in canned.seen if p == "/f"] == ["GET"] * 3
    assert hops.cache == {}


def test_iterations_and_output_paths(canned):
    """Grafted curves: one request per branch, each under its branch's path; one-branch
    answers go where their key says (a tree input has several branches), a single item to
    the iteration's own branch."""
    def echo(body):  # answer each request under its C's key
        key = next(iter(json.loads(body)["values"][0]["InnerTree"]))
        return json.dumps(ok_answer(key)).encode()
    canned.routes[("POST", "/solve")] = (200, {"Content-Type": "application/json"}, echo)
    hops = Hops()
    comp = hops.component(canned.url + "/f")
    data = dict(DATA, C={"{0;0}": [line()], "{0;1}": [line()], "{0;2}": [line()]})
    sol = comp.solve(data)
    assert sol.posts == 3
    assert sorted(sol.tree("Out")) == [(0, 0), (0, 1), (0, 2)]
    assert all(len(v) == 2 for v in sol.tree("Out").values())
    assert sorted(sol.tree("Msg")) == [(0, 0), (0, 1), (0, 2)]

    canned.json("POST", "/solve", ok_answer("{0}"))  # every answer at {0}: merged
    assert comp.solve(data).cache_hits == 3  # the same requests: the cached answers
    hops.clear_cache()
    sol = comp.solve(data)
    assert list(sol.tree("Out")) == [(0,)] and len(sol.tree("Out")[(0,)]) == 6
    assert sorted(sol.tree("Msg")) == [(0, 0), (0, 1), (0, 2)]  # SetData: GH's own branch


def test_missing_input_and_list_count(canned):
    comp = Hops().component(canned.url + "/f")
    sol = comp.solve({"N": [1.0], "T": {"{0}": [1.0]}})
    assert sol.warnings == ["Input parameter C failed to collect data"] and sol.posts == 0
