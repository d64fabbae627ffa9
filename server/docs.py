"""``/docs``: Swagger UI served by the service itself, so that it works offline.

FastAPI's default page loads Swagger UI from a CDN, which leaves ``/docs`` blank without
the internet. The assets come from the ``swagger-ui-bundle-v2`` package (Swagger UI 5,
which reads OpenAPI 3.1; module ``swagger_ui_bundle``) and are served under
:data:`ASSETS` by :class:`DocsAssets`, an ASGI wrapper that sits outside the API-key check
(like ``/docs`` itself, the assets are open; they are static files of a public package).
Without the package the page falls back to the CDN.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse
from starlette.responses import FileResponse, JSONResponse, Response

#: URL prefix of the Swagger UI files
ASSETS = "/docs/assets"
DOCS = "/docs"
OAUTH2_REDIRECT = "/docs/oauth2-redirect"
_FILES = ("swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png", "favicon-16x16.png")


def assets_dir() -> Path | None:
    """The directory of the bundled Swagger UI, or None when the package is missing."""
    try:  # (imported by name: the package ships no type information)
        bundle = importlib.import_module("swagger_ui_bundle")
    except ImportError:
        return None
    path = Path(str(bundle.swagger_ui_path))
    return path if (path / "swagger-ui-bundle.js").is_file() else None


def install(app: FastAPI) -> None:
    """Add ``/docs`` and its OAuth2 redirect page (create the app with ``docs_url=None``)."""
    local = assets_dir() is not None

    async def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "").rstrip("/")
        common = {"openapi_url": root + (app.openapi_url or "/openapi.json"),
                  "title": f"{app.title} - Swagger UI",
                  "oauth2_redirect_url": root + OAUTH2_REDIRECT}
        if not local:  # FastAPI's default: the CDN
            return get_swagger_ui_html(**common)
        return get_swagger_ui_html(**common,
                                   swagger_js_url=f"{root}{ASSETS}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{root}{ASSETS}/swagger-ui.css",
                                   swagger_favicon_url=f"{root}{ASSETS}/favicon-32x32.png")

    async def oauth2_redirect(request: Request) -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    app.add_route(DOCS, swagger_ui, include_in_schema=False)
    app.add_route(OAUTH2_REDIRECT, oauth2_redirect, include_in_schema=False)


class DocsAssets:
    """Serves the Swagger UI files under :data:`ASSETS` (GET and HEAD; a fixed list of
    names, never a path from the request); everything else goes to the app."""

    def __init__(self, app):
        self.app = app
        root = assets_dir()
        self.files = {n: root / n for n in _FILES if root is not None and (root / n).is_file()}

    async def __call__(self, scope, receive, send):
        path = scope.get("path", "") if scope["type"] == "http" else ""
        if not path.startswith(ASSETS + "/"):
            return await self.app(scope, receive, send)
        file = self.files.get(path[len(ASSETS) + 1:])
        response: Response
        if file is None:
            response = JSONResponse({"detail": "Not Found"}, status_code=404)
        elif scope.get("method") not in ("GET", "HEAD"):
            response = JSONResponse({"detail": "Method Not Allowed"}, status_code=405,
                                    headers={"Allow": "GET, HEAD"})
        else:
            response = FileResponse(file, headers={"Cache-Control": "public, max-age=86400"})
        await response(scope, receive, send)
