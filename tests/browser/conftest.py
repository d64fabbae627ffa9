"""Fixtures for the web page tests: Debian's Chromium driven by Playwright (no browser
download: ``executable_path`` is the system's Chromium, which ``make chromium`` installs
with apt) against a real ``python -m server`` on a free loopback port.

The tests skip, with the reason, when Playwright, Chromium or the page's front-end files
(``make web``) are missing; ``make test`` installs all three first.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

from ..api.conftest import ROOT, LiveServer

CHROMIUM = Path(os.environ.get("MORPH_CHROMIUM", "/usr/bin/chromium"))
#: headless, no GPU: WebGL runs on SwiftShader (ANGLE's CPU renderer), which Chromium only
#: offers for WebGL when asked (--enable-unsafe-swiftshader); no network of its own
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               "--disable-quic", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1400, "height": 900}
#: the 3D view's background (web/src/view.js, scene.background 0xdde1e7)
BACKGROUND = (221, 225, 231)


def skip_reason() -> str | None:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright for Python is not installed (the dev extra: make venv)"
    if not CHROMIUM.is_file():
        return (f"no Chromium at {CHROMIUM}: `make chromium` installs Debian's package as "
                "root (apt-get install chromium)")
    if not (ROOT / "web" / "node_modules" / "three" / "build" / "three.module.js").is_file():
        return "the page's front-end files are not installed: run `make web`"
    return None


def launch(playwright):
    return playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                      args=LAUNCH_ARGS)


@pytest.fixture(scope="session")
def browser():
    reason = skip_reason()
    if reason:
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch(p)
        yield b
        b.close()


@pytest.fixture(scope="session")
def web_server(tmp_path_factory):
    """``python -m server`` without an API key (the loopback default)."""
    if skip_reason():
        pytest.skip(skip_reason())
    base = tmp_path_factory.mktemp("web")
    server = LiveServer(base / "data", workers=1, log_path=base / "server.log").start()
    yield server
    server.stop()


@pytest.fixture
def page(browser, web_server):
    """A fresh tab on ``/``; page errors fail the test."""
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(web_server.url + "/")
    yield pg
    context.close()
    assert not errors, errors


def solved(pg, timeout_ms: float = 30_000) -> None:
    pg.wait_for_selector("body[data-state=solved]", timeout=timeout_ms)


def canvas_pixels(pg) -> np.ndarray:
    """The 3D view's canvas as an (h, w, 3) uint8 array (an element screenshot)."""
    from PIL import Image

    png = pg.locator("#view3d canvas").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def reddish(img: np.ndarray) -> np.ndarray:
    """Pixels of the red end of the colour map (180, 4, 38), shaded: red well above green
    and blue."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 90) & (r - g > 60) & (r - b > 40)


def not_background(img: np.ndarray) -> np.ndarray:
    return np.abs(img.astype(int) - np.array(BACKGROUND)).sum(axis=-1) > 24
