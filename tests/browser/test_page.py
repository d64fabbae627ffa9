"""The web page (``GET /``, docs/web.md) in a real browser: the first visit solves setup 1
and shows it in colour, the field switch recolours it, the server's 422 messages land by
the field they name, the downloads are files trimesh and rhino3dm read, and the API key
is sent when the server wants one."""

from __future__ import annotations

import io
import json

import httpx
import numpy as np

from ..api.conftest import LiveServer
from .conftest import VIEWPORT, canvas_pixels, not_background, reddish, solved

FIELD_RENDERS = "Number(document.body.dataset.renders || 0)"


def test_first_visit_shows_solved_setup1(page, web_server):
    solved(page)
    assert page.input_value("#example") == "setup1_bilayer_ribbon"
    img = canvas_pixels(page)
    # the panel covers a good part of the view, in the red of the colour map (k1 > 0)
    assert not_background(img).mean() > 0.05
    assert reddish(img).mean() > 0.03
    job = page.evaluate("document.body.dataset.job")
    rec = httpx.get(f"{web_server.url}/v1/jobs/{job}").json()
    assert rec["state"] == "done" and rec["result"]["status"] == "converged"
    summary = page.inner_text("#summary")
    assert "converged" in summary and f"{rec['result']['summary']['k1']:.4g}" in summary
    assert "1/cm" in page.inner_text("#cb-max")
    # the flat panel: coloured, with its outline drawn
    from PIL import Image

    flat = np.asarray(Image.open(io.BytesIO(page.locator("#flat").screenshot())).convert("RGB"))
    assert reddish(flat).mean() > 0.1
    assert (flat.astype(int).sum(axis=-1) < 200).sum() > 100  # the dark outline
    ms = int(page.evaluate("document.body.dataset.firstSolvedMs"))
    print(f"first visit: solved panel {ms} ms after navigation start")


def test_switching_field_and_ticks_recolours(page):
    solved(page)
    before = canvas_pixels(page)
    # the dir1 ticks (near-black lines over the red panel) go off and on
    dark = lambda img: (img.astype(int).sum(axis=-1) < 150).sum()  # noqa: E731
    n = page.evaluate(FIELD_RENDERS)
    page.uncheck("#ticks")
    page.wait_for_function(f"{FIELD_RENDERS} > {n}")
    assert dark(before) > 200 and dark(canvas_pixels(page)) < 0.2 * dark(before)
    n = page.evaluate(FIELD_RENDERS)
    page.check("#ticks")
    page.wait_for_function(f"{FIELD_RENDERS} > {n}")

    n = page.evaluate(FIELD_RENDERS)
    page.check("input[name=field][value=k2]")
    page.wait_for_function(f"{FIELD_RENDERS} > {n}")
    after = canvas_pixels(page)
    changed = (np.abs(before.astype(int) - after.astype(int)).sum(axis=-1) > 30).mean()
    assert changed > 0.03
    # setup 1 is a cylinder: k2 ~ 0 is white where k1 was red, and the panel still shows
    # (shaded, with the grey dir2 ticks)
    assert reddish(after).sum() < 0.2 * reddish(before).sum()
    assert not_background(after).mean() > 0.02
    assert page.inner_text("#cb-range").startswith("k2")


def test_bad_input_shows_the_servers_message_by_its_field(page, web_server):
    solved(page)
    page.fill('[data-loc="plies.0.thickness"]', "-1")
    page.click("#solve")
    page.wait_for_selector("body[data-state=invalid]")
    scene = json.loads(page.input_value("#scene-json"))
    r = httpx.post(f"{web_server.url}/v1/jobs", json=scene)
    assert r.status_code == 422
    [want] = r.json()["detail"]
    assert want["loc"] == ["body", "plies", 0, "thickness"]
    err = page.locator('tr[data-loc="plies.0"] + tr.err-row .err')
    assert err.inner_text() == want["msg"]
    assert err.get_attribute("data-for") == "plies.0.thickness"
    assert "invalid" in page.get_attribute('[data-loc="plies.0.thickness"]', "class")
    assert page.is_hidden("#errors")  # every message found its field

    # pasted JSON: a typo in a field name, by its ply and in the general box
    scene["plies"][0]["thickness"] = 0.1
    scene["plies"][1]["shrinkge"] = 0.01
    page.click("#json-box summary")
    page.fill("#scene-json", json.dumps(scene))
    page.click("#solve")
    page.wait_for_selector("body[data-state=invalid] #errors:not([hidden])")
    [want] = httpx.post(f"{web_server.url}/v1/jobs", json=scene).json()["detail"]
    assert want["msg"] in page.inner_text("#errors")
    assert page.locator('tr[data-loc="plies.1"] + tr.err-row .err').inner_text() == want["msg"]

    # not JSON at all: the server's sentence in the general box
    page.fill("#scene-json", '{"plies": [')
    assert "does not parse" in page.inner_text("#errors")
    page.click("#solve")
    page.wait_for_selector("body[data-state=invalid]")
    r = httpx.post(f"{web_server.url}/v1/jobs", content=b'{"plies": [')
    assert r.status_code == 400 and r.json()["detail"] in page.inner_text("#errors")


def test_downloads_are_readable(page, web_server, tmp_path):
    import rhino3dm
    import trimesh

    solved(page)
    job = page.evaluate("document.body.dataset.job")
    result = httpx.get(f"{web_server.url}/v1/jobs/{job}/result").json()
    n, m = len(result["mesh"]["vertices"]), len(result["mesh"]["faces"])
    for fmt in ("obj", "ply", "glb", "3dm", "json"):
        with page.expect_download() as info:
            page.click(f'.downloads button[data-format="{fmt}"]')
        d = info.value
        assert d.suggested_filename == f"morph-{job}.{fmt}"
        path = tmp_path / d.suggested_filename
        d.save_as(path)
        if fmt in ("obj", "ply"):
            mesh = trimesh.load(path, file_type=fmt, process=False)
            assert mesh.vertices.shape == (n, 3) and len(mesh.faces) == m
        elif fmt == "glb":
            mid = trimesh.load(path, file_type="glb", process=False).geometry["mid_surface"]
            assert len(mid.vertices) == n
        elif fmt == "3dm":
            model = rhino3dm.File3dm.Read(str(path))
            assert len(model.Objects[0].Geometry.Vertices) == n
        else:
            assert json.loads(path.read_text())["summary"] == result["summary"]


def test_api_key_is_sent_when_the_server_wants_one(browser, tmp_path):
    server = LiveServer(tmp_path / "data", workers=1, env={"MORPH_API_KEY": "s3cret"},
                        log_path=tmp_path / "server.log").start()
    context = browser.new_context(viewport=VIEWPORT)
    try:
        # the page and its files are open; the API is not
        assert httpx.get(server.url + "/").status_code == 200
        assert httpx.get(server.url + "/web/vendor/three.module.js").status_code == 200
        assert httpx.get(server.url + "/v1/schema/scene").status_code == 401
        pg = context.new_page()
        pg.goto(server.url + "/")
        pg.wait_for_selector("body[data-state=invalid]")
        assert "API key" in pg.inner_text("#status")
        pg.fill("#api-key", "s3cret")
        pg.click("#solve")
        solved(pg)
        # kept in localStorage: a reload solves at once
        pg.reload()
        solved(pg)
        assert pg.input_value("#api-key") == "s3cret"
    finally:
        context.close()
        server.stop()


def test_free_form_example(page, web_server):
    solved(page)
    first = page.evaluate("document.body.dataset.job")
    page.select_option("#example", "freeform_regions")
    assert page.is_disabled("#surface-length")  # a free-form outline comes from the JSON
    assert "1 hole" in page.inner_text("#freeform-note")
    page.click("#solve")
    solved(page)
    job = page.evaluate("document.body.dataset.job")
    assert job != first
    result = httpx.get(f"{web_server.url}/v1/jobs/{job}/result").json()
    assert len(set(result["fields"]["region"])) == 3
    assert f"{len(result['mesh']['vertices'])} vertices" in page.inner_text("#summary")
