"""``GET /`` and ``/web/...`` without a browser (in-process, no solve workers): open without
the API key, a fixed table of files, the examples written into the page, and a clear page
instead of a 500 when ``make web`` has not run."""

from __future__ import annotations

import json
import re

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.routers import page as page_module

from ..api.conftest import ROOT


@pytest.fixture
def client(tmp_path):
    # no ``with``: the lifespan (solve workers) is not started; these routes need none
    settings = Settings.from_env(environ={}, data_dir=tmp_path / "data", workers=1,
                                 api_key="s3cret")
    return TestClient(create_app(settings), raise_server_exceptions=False)


def installed() -> bool:
    return not page_module.missing_assets()


def test_page_and_files_are_open_with_an_api_key(client):
    if not installed():
        pytest.skip("the page's front-end files are not installed: run `make web`")
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert client.head("/").status_code == 200
    for name in ("app.js", "view.js", "flat.js", "colormap.js", "app.css",
                 "vendor/three.module.js", "vendor/three.core.js",
                 "vendor/addons/controls/OrbitControls.js"):
        r = client.get(f"/web/{name}")
        assert r.status_code == 200, name
        want = "text/css" if name.endswith(".css") else "text/javascript"
        assert r.headers["content-type"].startswith(want), name
    # the API itself still wants the key
    assert client.get("/v1/schema/scene").status_code == 401
    assert client.post("/v1/jobs", json={}).status_code == 401


def test_only_the_files_of_the_table(client):
    for path in ("/web/index.html", "/web/%2e%2e/pyproject.toml", "/web/../../pyproject.toml",
                 "/web/vendor/three.webgpu.js", "/web/src/app.js", "/web/"):
        # 404, or 401 where the client resolved the dots and the path left /web/
        assert client.get(path).status_code in (401, 404), path


def test_examples_are_in_the_page(client):
    if not installed():
        pytest.skip("the page's front-end files are not installed: run `make web`")
    text = client.get("/").text
    m = re.search(r'<script type="application/json" id="config">(.*?)</script>', text, re.S)
    assert m is not None
    config = json.loads(m.group(1))
    ids = [e["id"] for e in config["examples"]]
    assert ids[0] == "setup1_bilayer_ribbon"  # the page opens with setup 1
    assert sorted(ids) == sorted(p.stem for p in (ROOT / "examples").glob("*.json"))
    first = json.loads((ROOT / "examples" / "setup1_bilayer_ribbon.json").read_text())
    assert config["examples"][0]["scene"] == first
    assert "carbon_epoxy" in config["materials"] and "preview" in config["mesh_presets"]


def test_without_node_modules_the_page_says_make_web(client, tmp_path, monkeypatch):
    monkeypatch.setattr(page_module, "WEB_DIR", tmp_path / "web")
    r = client.get("/")
    assert r.status_code == 503 and r.headers["content-type"].startswith("text/html")
    assert "make web" in r.text
    r = client.get("/web/vendor/three.module.js")
    assert r.status_code == 404 and "make web" in r.json()["detail"]
