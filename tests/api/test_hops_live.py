"""The Hops endpoint against real servers (``python -m server`` on free loopback ports), driven
through the Hops client emulator (:mod:`tests.api.hops_emulator`), which sends what McNeel's
Hops sends and reads the answers as it does.

Servers (started together, once for the module; a server that does not start fails the
tests): ``main`` (2 workers, an API key, a 200 kB body limit) and ``strict`` (1 worker, no
queue, a 2 ms synchronous time limit: every solve is busy or too slow), and ``doomed``,
which the shutdown test stops.
"""

from __future__ import annotations

import http.client
import json
import math
import os
import signal
import socket
import threading
import time
import urllib.parse

import httpx
import numpy as np
import pytest
import rhino3dm

import solver
from server.hops import build_hops_scene

from .conftest import HAVE_PROC, LiveServer, descendants, long_scene, tiny
from .hops_emulator import (
    NOT_HOPS_RELATED,
    DotNetError,
    Hops,
    HttpResponse,
    dotnet_parse_double,
    http_transport,
    parse_schema,
)

KEY = "hops-test-key"
INPUTS = ["Outline", "Cutters", "Labels", "Thickness", "Shrinkage", "Angles", "Material",
          "Preset", "Estimate error"]
OUTPUTS = ["Mesh", "K1", "K2", "Dir1", "Status", "Residual", "Error"]


def rect(w, h, x=0.0):
    pts = [rhino3dm.Point3d(x - w / 2, -h / 2, 0), rhino3dm.Point3d(x + w / 2, -h / 2, 0),
           rhino3dm.Point3d(x + w / 2, h / 2, 0), rhino3dm.Point3d(x - w / 2, h / 2, 0)]
    return rhino3dm.PolylineCurve(pts + [pts[0]])


def morph(outline, *, thickness=(0.1,), shrinkage=(0.0, 0.01), angles=None, preset="preview",
          **extra) -> dict:
    """The Morph component's inputs as a user wires them (unset ones take their Default)."""
    return {"Outline": outline, "Thickness": list(thickness), "Shrinkage": list(shrinkage),
            "Angles": angles if angles is not None else {"{0}": [0.0], "{1}": [90.0]},
            "Preset": preset, **extra}


def start_all(servers) -> None:
    """Start the servers at the same time; any that does not start fails the caller."""
    errors: list[BaseException] = []

    def run(s):
        try:
            s.start(timeout=60)
        except BaseException as exc:  # reported below, with the server's log
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(s,)) for s in servers]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        for s in servers:
            s.stop(signal.SIGKILL)
        pytest.fail(f"a server did not start: {errors[0]}")


@pytest.fixture(scope="module")
def servers(tmp_path_factory):
    base = tmp_path_factory.mktemp("hops-live")
    specs = {
        "main": (2, {"MORPH_API_KEY": KEY, "MORPH_MAX_BODY_BYTES": "200000"}),
        "strict": (1, {"MORPH_MAX_QUEUED": "0", "MORPH_SYNC_TIMEOUT_S": "0.002"}),
        "doomed": (1, {}),
    }
    live = {name: LiveServer(base / name, workers=w, env=env, log_path=base / f"{name}.log")
            for name, (w, env) in specs.items()}
    start_all(list(live.values()))
    yield live
    for s in live.values():
        s.stop()


def component(server, **kw):
    """A Hops with the document in cm (and main's key unless told), a component on Morph."""
    kw.setdefault("api_key", KEY)
    hops = Hops(units="Centimeters", **kw)
    comp = hops.component(server.url + "/hops/morph")
    assert comp.messages == [], comp.messages
    return hops, comp


def idle(server, timeout=20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        h = httpx.get(server.url + "/healthz").json()
        if h["running"] == 0 and h["queued"] == 0:
            return
        time.sleep(0.05)
    raise AssertionError(f"{server.url} still busy after {timeout} s")


def last_post(hops) -> HttpResponse:
    (ex,) = hops.requests("POST")[-1:]
    assert ex.response is not None, ex.error
    return ex.response


# -- the wire: description, request, answer, cache ----------------------------------------------


def test_describe_solve_and_cache(servers):
    """Setting the Path GETs it twice, without a key; a solve POSTs compact JSON in the
    inputs' order to /solve at the server's root with the pointer "hops/morph"; the answer
    is the headless result; a 200 is cached: the same solve again sends nothing."""
    main = servers["main"]
    hops, comp = component(main)
    gets = hops.requests("GET")
    assert [urllib.parse.urlsplit(e.url).path for e in gets] == ["/hops/morph"] * 2
    assert not any("RhinoComputeKey" in e.headers for e in gets)  # a key set, GETs open
    assert [p.name for p in comp.inputs] == INPUTS and comp.outputs == OUTPUTS
    assert [p.access for p in comp.inputs] == ["item", "list", "list", "list", "list", "tree",
                                              "item", "item", "item"]

    sol = comp.solve(morph(rect(4, 2)))
    assert sol.errors == [] and sol.posts == 1, sol.messages
    (post,) = hops.requests("POST")
    assert post.url == main.url + "/solve" and post.headers["RhinoComputeKey"] == KEY
    assert post.body is not None and post.body.startswith(
        b'{"absolutetolerance":0.001,"angletolerance":1.0,"modelunits":"Centimeters",'
        b'"dataversion":7,"algo":null,"pointer":"hops/morph","cachesolve":true,"values":[')
    sent = json.loads(post.body)
    assert [v["ParamName"] for v in sent["values"]] == INPUTS
    by = {v["ParamName"]: v["InnerTree"] for v in sent["values"]}
    assert by["Thickness"] == {"{0}": [{"type": "System.Double", "data": "0.1"}]}
    assert by["Angles"]["{1}"] == [{"type": "System.Double", "data": "90.0"}]
    assert by["Preset"] == {"{0}": [{"type": "System.String", "data": '"preview"'}]}
    assert by["Estimate error"] == {"{0}": [{"type": "System.Boolean", "data": "false"}]}
    assert by["Outline"]["{0}"][0]["type"] == "Rhino.Geometry.PolylineCurve"
    assert by["Cutters"] == {} and by["Labels"] == {}
    assert last_post(hops).status == 200

    (mesh,) = sol.values("Mesh")
    k1 = sol.values("K1")
    assert isinstance(mesh, rhino3dm.Mesh) and len(k1) == len(mesh.Vertices) > 100
    assert len(sol.values("Dir1")) == len(k1) and len(sol.values("Residual")) == 1
    (status,) = sol.values("Status")
    assert status.startswith("converged") and "1/cm" in status
    scene, *_ = build_hops_scene(sent)
    want = solver.simulate(scene).to_dict()
    np.testing.assert_allclose(k1, want["fields"]["k1"], rtol=1e-8,
                               atol=1e-10 * max(map(abs, k1)))

    again = comp.solve(morph(rect(4, 2)))
    assert (again.posts, again.cache_hits) == (0, 1) and len(hops.requests("POST")) == 1
    assert again.values("K1") == k1
    hops.clear_cache()  # "Clear Hops Memory Cache": asked again
    assert comp.solve(morph(rect(4, 2))).posts == 1


def test_numbers_read_alike_in_every_culture(servers):
    """Hops reads numbers with double.Parse in the user's culture: the answer's numbers come
    out the same for a German user (decimal comma) as for an English one."""
    main = servers["main"]
    _, en = component(main, culture="en-US")
    _, de = component(main, culture="de-DE")
    a, b = en.solve(morph(rect(4, 2))), de.solve(morph(rect(4, 2)))
    assert a.errors == [] and b.errors == []
    for name in ("K1", "K2", "Residual"):
        assert a.values(name) == b.values(name) and len(a.values(name)) > 0
    assert 0.01 < max(a.values("K1")) < 0.1  # about 0.043 1/cm, not 43: not misread
    # what the usual "0.043" would have been in German: why the server writes "43E-3"
    assert dotnet_parse_double("0.043", "de-DE") == 43.0


def test_nan_result_is_500_not_cached(servers):
    """Constants of 1e300 overflow: the residual is NaN, which the worker's JSON refuses, so
    the solve fails (an internal failure, 500, not cached), and no NaN reaches Hops. (NaN
    values that do reach the Hops renderer are left out with a warning: test_hops.py.)"""
    huge = json.dumps({"E1": 1e300, "E2": 1e300, "G12": 1e300, "nu12": 0.3, "density": 1})
    hops, comp = component(servers["main"], culture="de-DE")
    sol = comp.solve(morph(rect(4, 2), preset="1", Material=huge))
    r = last_post(hops)
    assert r.status == 500
    json.loads(r.body, parse_constant=lambda c: pytest.fail(f"{c} on the wire"))
    assert sol.errors and "solver failed" in sol.errors[0], sol.messages
    (status,) = sol.values("Status")
    assert status.isascii() and '"' not in status and "\\" not in status
    assert hops.cache == {}


# -- Function Manager and paths ---------------------------------------------------------------


def test_function_manager(servers):
    """The documented Function Source, http://host:port/hops, lists morph and fit; a menu
    entry is the function's metadata URL; the server's root is never asked for."""
    main = servers["main"]
    hops = Hops(units="Centimeters", api_key=KEY)
    menu = hops.available_functions(main.url + "/hops")
    assert menu == [("morph", main.url + "/hops/morph"), ("fit", main.url + "/hops/fit")]
    comp = hops.component(menu[0][1])
    assert comp.messages == [] and comp.outputs == OUTPUTS
    assert all(urllib.parse.urlsplit(e.url).path != "/" for e in hops.exchanges)
    # the same with a trailing slash, as users type it
    assert hops.available_functions(main.url + "/hops/") == menu


@pytest.mark.parametrize("which", ["main", "strict"])
def test_mistyped_path_is_not_hops_related(servers, which):
    """/hops/Morph: an empty 404 with a JSON type, which Hops reports as "not Hops related"
    (with or without an API key on the server: the GETs are open); a JSON error (what any
    other path gets) would be read as a description without inputs: NullReferenceException."""
    server = servers[which]
    hops = Hops(api_key=KEY)
    comp = hops.component(server.url + "/hops/Morph")
    assert comp.messages == [("error", NOT_HOPS_RELATED)]
    gets = hops.requests("GET")
    assert len(gets) == 2
    for e in gets:
        assert e.response is not None
        assert e.response.status == 404 and e.response.body == b""
        assert e.response.headers["content-type"] == "application/json"
    with pytest.raises(DotNetError, match="NullReferenceException"):
        Hops().component(server.url + "/nothing")  # {"detail": ...}: 404, or 401 on main


# -- error answers ------------------------------------------------------------------------------


def test_every_error_answer_is_a_schema(servers):
    """401, 413 (through the emulator), 404 and 405 (raw): a Schema with the message in
    errors on POSTs, an empty body on GETs."""
    main = servers["main"]
    hops, comp = component(main, api_key="")  # no key: the GETs pass, the POST does not
    sol = comp.solve(morph(rect(4, 2)))
    assert last_post(hops).status == 401
    assert sol.errors and "API key" in sol.errors[0] and "RhinoComputeKey" in sol.errors[0]
    assert hops.cache == {}

    hops, comp = component(main)
    circle = rhino3dm.Circle(rhino3dm.Point3d(0, 0, 0), 2.0)
    many = [circle.PointAt(2 * math.pi * i / 20000) for i in range(20000)]
    sol = comp.solve(morph(rhino3dm.PolylineCurve(many + [many[0]])))
    assert last_post(hops).status == 413
    assert sol.errors and "larger than the limit" in sol.errors[0], sol.messages
    assert hops.cache == {}

    for method, path, status in [("POST", "/hops/nothing", 404), ("POST", "/hops", 405),
                                 ("GET", "/solve", 405), ("GET", "/hops/morph/x", 404)]:
        r = httpx.request(method, main.url + path, content=b"{}" if method == "POST" else None,
                          headers={"X-API-Key": KEY})
        assert r.status_code == status, (method, path, r.text)
        assert r.headers["content-type"] == "application/json"
        if method == "GET":
            assert r.content == b""
        else:
            schema = parse_schema(r.text)
            assert schema is not None and schema["errors"] and schema["values"] == [], r.text


def test_api_key(servers):
    """With MORPH_API_KEY: the RhinoComputeKey header (what Hops sends, on POSTs only) opens
    the Hops solve; the Hops GETs need no key; a wrong key is a 401 with the message; the
    other routes still want X-API-Key or Bearer."""
    main = servers["main"]
    hops, comp = component(main)
    assert not any("RhinoComputeKey" in e.headers for e in hops.requests("GET"))
    sol = comp.solve(morph(rect(4, 2)))
    assert sol.errors == [] and sol.values("Status")[0].startswith("converged"), sol.messages
    assert hops.requests("POST")[0].headers["RhinoComputeKey"] == KEY

    hops, comp = component(main, api_key="wrong")
    sol = comp.solve(morph(rect(4, 2)))
    assert last_post(hops).status == 401 and "API key" in sol.errors[0]

    assert httpx.get(main.url + "/hops").status_code == 200
    r = httpx.post(main.url + "/v1/simulate", json=tiny(), headers={"RhinoComputeKey": KEY})
    assert r.status_code == 401
    r = httpx.post(main.url + "/v1/simulate", json=tiny(), headers={"X-API-Key": KEY},
                   timeout=60)
    assert r.status_code == 200


# -- what is cached and what is not --------------------------------------------------------------


def test_input_errors_are_200_and_cached(servers):
    """Bad input is deterministic: 200 with the errors, cached like a result."""
    hops, comp = component(servers["main"])
    sol = comp.solve(morph(rect(4, 2), thickness=(-0.1,)))
    assert last_post(hops).status == 200
    assert sol.errors and sol.errors[0].startswith("Thickness")
    assert sol.values("Status")[0].startswith("error: Thickness")
    assert comp.solve(morph(rect(4, 2), thickness=(-0.1,))).posts == 0
    # a text that Hops would show with escapes (non-ASCII, quotes, backslashes): plain ASCII
    sol = comp.solve(morph(rect(4, 2), Material='caf\u00e9 "x" \\'))
    (status,) = sol.values("Status")
    assert "Material" in status and status.isascii() and '"' not in status
    assert "\\" not in status and all(e.isascii() for e in sol.errors)


def test_busy_is_503_and_not_cached(servers):
    """Queue full: 503 with Retry-After and the message in errors; not cached, so the next
    solve asks again."""
    strict = servers["strict"]
    idle(strict)
    job = httpx.post(strict.url + "/v1/jobs", json=long_scene()).json()["id"]
    try:
        deadline = time.monotonic() + 20
        while httpx.get(f"{strict.url}/v1/jobs/{job}").json()["state"] != "running":
            assert time.monotonic() < deadline, "the job did not start"
            time.sleep(0.05)
        hops, comp = component(strict)
        for attempt in (1, 2):
            sol = comp.solve(morph(rect(4, 2), preset="4"))  # within strict's size budget
            r = last_post(hops)
            assert r.status == 503 and int(r.headers["retry-after"]) >= 1
            assert sol.errors and "busy" in sol.errors[0], sol.messages
            assert sol.values("Status")[0].startswith("error: The server is busy")
            assert (sol.posts, len(hops.requests("POST")), hops.cache) == (1, attempt, {})
    finally:
        httpx.delete(f"{strict.url}/v1/jobs/{job}", timeout=30)


def test_timeout_is_504_not_cached_with_its_warning(servers):
    """A solve past the synchronous time limit: 504, the message (and the size warning given
    before it) shown, not cached."""
    strict = servers["strict"]
    idle(strict)
    hops, comp = component(strict)
    for attempt in (1, 2):
        sol = comp.solve(morph(rect(4, 2), preset="4"))
        assert last_post(hops).status == 504
        assert sol.errors and "time limit of 0.002 s" in sol.errors[0], sol.messages
        assert "/v1/jobs" in sol.errors[0]
        assert any(w.startswith("Preset: the mesh will have about") for w in sol.warnings)
        assert (len(hops.requests("POST")), hops.cache) == (attempt, {})


@pytest.mark.skipif(not HAVE_PROC, reason="needs /proc to find the worker process")
def test_worker_failure_is_500_not_cached(servers):
    """The worker dies mid-solve (killed here, as the OOM killer would): 500 with the
    message, not cached."""
    main = servers["main"]
    idle(main)
    pid = main.proc.pid
    before = set(descendants(pid))
    hops, comp = component(main)
    out: dict = {}
    t = threading.Thread(target=lambda: out.update(sol=comp.solve(morph(rect(4, 2),
                                                                        preset="accurate"))))
    t.start()
    deadline, new = time.monotonic() + 20, []
    while not new and time.monotonic() < deadline:
        new = [p for p in descendants(pid) if p not in before]
        time.sleep(0.01)
    assert new, "no worker process appeared"
    for p in new:
        os.kill(p, signal.SIGKILL)
    t.join(60)
    sol = out["sol"]
    assert last_post(hops).status == 500
    assert sol.errors and "worker process" in sol.errors[0], sol.messages
    assert hops.cache == {}


def test_shutting_down_is_503(servers):
    """A solve that arrives while the server stops: 503 with the message, not cached. (Its
    request is in flight when SIGTERM comes, so that uvicorn still serves it.)"""
    server = servers["doomed"]
    try:
        def transport(method, url, headers, body, timeout):
            if method != "POST":
                return http_transport(method, url, headers, body, timeout)
            u = urllib.parse.urlsplit(url)
            sock = socket.create_connection((u.hostname, u.port), timeout=timeout)
            head = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
            sock.sendall(f"POST {u.path} HTTP/1.1\r\nHost: {u.netloc}\r\n{head}Content-Length: "
                         f"{len(body)}\r\n\r\n".encode() + body[:10])
            time.sleep(0.3)  # the server has the request's head: the request is in flight
            server.proc.send_signal(signal.SIGTERM)
            time.sleep(0.5)  # the service refuses new work now; uvicorn waits for this one
            sock.sendall(body[10:])
            r = http.client.HTTPResponse(sock)
            r.begin()
            resp = HttpResponse(r.status, {k.lower(): v for k, v in r.getheaders()}, r.read())
            sock.close()
            return resp

        hops = Hops(units="Centimeters", transport=transport)
        comp = hops.component(server.url + "/hops/morph")
        sol = comp.solve(morph(rect(4, 2)))
        r = last_post(hops)
        assert r.status == 503 and r.headers["retry-after"] == "5"
        assert sol.errors and "shutting down" in sol.errors[0], sol.messages
        assert hops.cache == {}
    finally:
        server.stop()


# -- iterations and messages ----------------------------------------------------------------


def test_grafted_outlines_give_one_branch_per_panel(servers):
    """Three grafted outlines: three requests, and every output has one branch per panel,
    {0;0}, {0;1}, {0;2}, each with that panel's values."""
    hops, comp = component(servers["main"])
    outlines = {"{0;0}": [rect(4, 2)], "{0;1}": [rect(6, 2)], "{0;2}": [rect(3, 3)]}
    sol = comp.solve(morph(outlines))
    assert sol.errors == [] and sol.posts == 3, sol.messages
    sent = sorted(next(v["InnerTree"] for v in json.loads(e.body)["values"]
                       if v["ParamName"] == "Outline").popitem()[0]
                  for e in hops.requests("POST"))
    assert sent == ["{0;0}", "{0;1}", "{0;2}"]
    paths = [(0, 0), (0, 1), (0, 2)]
    for name in ("Mesh", "K1", "K2", "Dir1", "Status", "Residual"):
        assert sorted(sol.tree(name)) == paths, (name, sorted(sol.tree(name)))
    sizes = []
    for p in paths:
        (mesh,) = sol.tree("Mesh")[p]
        assert len(sol.tree("K1")[p]) == len(sol.tree("Dir1")[p]) == len(mesh.Vertices)
        sizes.append(len(mesh.Vertices))
    assert len(set(sizes)) == 3


def test_warning_then_error_both_shown(servers):
    """A warning (grafted angles without Simplify) and then an error (negative thickness):
    both reach the component."""
    hops, comp = component(servers["main"])
    sol = comp.solve(morph(rect(4, 2), thickness=(-0.1,), shrinkage=(0.01,),
                           angles={"{0;0}": [0.0], "{0;1}": [90.0]}))
    assert sol.errors and sol.errors[0].startswith("Thickness"), sol.messages
    assert any("Simplify" in w for w in sol.warnings), sol.messages
