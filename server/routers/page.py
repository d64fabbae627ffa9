"""``GET /``: the web page to compose, solve and view a panel (issue 17; docs/web.md).

The page's own files are in ``web/src/`` (one HTML, one CSS, a few ES modules); three.js
comes from the npm registry into ``web/node_modules/`` (``make web``) and is served from
there, so nothing is loaded from a CDN. Every file is served from a fixed table
(:func:`files`): a URL never becomes a path. The examples and the lists the form offers
(materials, mesh presets) are written into the page itself, so that the first visit can
submit its example at once, without another round trip.

``/`` and ``/web/...`` are open without the API key (like ``/docs``; they are static files
and public examples): ``server.middleware.OPEN_PATHS`` and ``OPEN_PREFIXES``. The API
calls the page makes need the key when one is configured; the page sends it.

Without ``web/node_modules`` the page cannot run: ``/`` then answers 503 with a short page
saying to run ``make web``. The files are looked up at each request, so ``make web`` on a
running server is enough.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from fastapi import APIRouter
from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response

from solver.laminate.materials import PRESETS
from solver.scene.schema import MESH_PRESETS

#: the repository root: web/ and examples/ are beside server/ (an editable install or a
#: checkout; a wheel has neither, and the page then says what to do)
ROOT = Path(__file__).resolve().parents[2]
#: the front end: web/package.json, web/src/ (page source), web/node_modules/ (make web)
WEB_DIR = ROOT / "web"
EXAMPLES_DIR = ROOT / "examples"
#: the example the page opens with: the paper's setup 1 (a preview solve, ~0.2 s)
FIRST_EXAMPLE = "setup1_bilayer_ribbon"
TITLES = {
    "setup1_bilayer_ribbon": "Setup 1: bilayer ribbon (rolls into a cylinder)",
    "setup2_pixelized_ribbon": "Setup 2: setup 1 as pixels",
    "setup3_frustrated_ribbon": "Setup 3: frustrated ribbon (saddle)",
    "setup4_square_angle": "Setup 4: square plate, fibers 0/45",
    "freeform_regions": "Free form with a hole and three regions",
}

_JS = "text/javascript; charset=utf-8"
#: URL below /web/ -> (path below web/, media type)
_FILES = {
    "app.css": ("src/app.css", "text/css; charset=utf-8"),
    "app.js": ("src/app.js", _JS),
    "view.js": ("src/view.js", _JS),
    "flat.js": ("src/flat.js", _JS),
    "colormap.js": ("src/colormap.js", _JS),
    # three.module.js imports ./three.core.js: both sit in one folder, as in the package
    "vendor/three.module.js": ("node_modules/three/build/three.module.js", _JS),
    "vendor/three.core.js": ("node_modules/three/build/three.core.js", _JS),
    # the import map sends "three/addons/" here, as three's package "exports" do
    "vendor/addons/controls/OrbitControls.js":
        ("node_modules/three/examples/jsm/controls/OrbitControls.js", _JS),
}
#: files without which the page cannot run (installed by make web)
_VENDOR = [k for k in _FILES if k.startswith("vendor/")]

router = APIRouter(include_in_schema=False)


def files() -> dict[str, tuple[Path, str]]:
    return {url: (WEB_DIR / rel, media) for url, (rel, media) in _FILES.items()}


def missing_assets() -> list[str]:
    """The vendored files that are not installed (empty when ``make web`` has run)."""
    table = files()
    return [str(table[k][0]) for k in _VENDOR if not table[k][0].is_file()]


def examples() -> list[dict]:
    """``[{"id", "title", "scene"}]``: examples/*.json, setup 1 first; without the folder
    (an installed wheel) setup 1 from :mod:`solver.cases`."""
    out = []
    if EXAMPLES_DIR.is_dir():
        for path in sorted(EXAMPLES_DIR.glob("*.json")):
            try:
                scene = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            out.append({"id": path.stem, "title": TITLES.get(path.stem, path.stem), "scene": scene})
    if not out:
        from solver import cases

        out.append({"id": FIRST_EXAMPLE, "title": TITLES[FIRST_EXAMPLE], "scene": cases.setup1()})
    out.sort(key=lambda e: e["id"] != FIRST_EXAMPLE)  # stable: the rest stay sorted
    return out


def page_config() -> dict:
    return {"examples": examples(), "materials": list(PRESETS), "mesh_presets": list(MESH_PRESETS)}


def _json_in_html(data) -> str:
    # inside <script type="application/json">: "</" would end the element
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


_NOT_INSTALLED = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>morphsim: run make web</title></head>
<body style="font: 16px/1.5 system-ui, sans-serif; max-width: 40em; margin: 3em auto">
<h1>The web page is not installed</h1>
<p>Its front-end libraries (three.js, from the npm registry) are missing. In the project's
folder run</p>
<pre style="background:#eee; padding: .5em 1em">make web</pre>
<p>(<code>npm ci</code> in <code>web/</code>; <code>make serve</code> does it too), then reload
this page. The API works without it: see <a href="docs">/docs</a>.</p>
<p>Missing: {missing}</p>
</body></html>
"""


@router.api_route("/", methods=["GET", "HEAD"])
async def index() -> Response:
    missing = missing_assets()
    source = WEB_DIR / "src" / "index.html"
    if missing or not source.is_file():
        items = ", ".join(f"<code>{html.escape(p)}</code>" for p in (missing or [str(source)]))
        return HTMLResponse(_NOT_INSTALLED.replace("{missing}", items), status_code=503,
                            headers={"Cache-Control": "no-store"})
    text = source.read_text(encoding="utf-8")
    text = text.replace("{{config}}", _json_in_html(page_config()))
    return HTMLResponse(text, headers={"Cache-Control": "no-cache"})


@router.api_route("/web/{name:path}", methods=["GET", "HEAD"])
async def asset(name: str) -> Response:
    entry = files().get(name)
    if entry is None or not entry[0].is_file():
        hint = " Run make web." if name.startswith("vendor/") else ""
        return JSONResponse({"detail": f"Not Found.{hint}"}, status_code=404)
    path, media = entry
    # no-cache: revalidated on each load (ETag), so an edit or an upgrade shows at once
    return FileResponse(path, media_type=media, headers={"Cache-Control": "no-cache"})
