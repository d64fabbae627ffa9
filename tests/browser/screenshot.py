"""The screenshot in docs/web.md, and the page's first-load time to a solved panel.

Starts ``python -m server`` on a free loopback port, opens ``/`` in Debian's Chromium
(headless, as the tests do) a few times in fresh browser contexts and prints how long the
first visit took to show the solved setup 1 (from the navigation's start, the page's own
``performance.now()``; and wall time around ``goto`` as Playwright sees it); then solves the
free-form example and writes a screenshot of the page.

    .venv/bin/python -m tests.browser.screenshot [docs/web.png] [--loads 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from ..api.conftest import ROOT, LiveServer
from .conftest import VIEWPORT, launch, skip_reason


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(ROOT / "docs" / "web.png"))
    ap.add_argument("--loads", type=int, default=5)
    ap.add_argument("--example", default="freeform_regions")
    args = ap.parse_args()
    reason = skip_reason()
    if reason:
        raise SystemExit(reason)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        server = LiveServer(Path(tmp) / "data", workers=1, log_path=Path(tmp) / "server.log")
        server.start()
        try:
            with sync_playwright() as p:
                browser = launch(p)
                page_ms, wall_ms = [], []
                for _ in range(args.loads):
                    context = browser.new_context(viewport=VIEWPORT)
                    page = context.new_page()
                    t0 = time.perf_counter()
                    page.goto(server.url + "/")
                    page.wait_for_selector("body[data-state=solved]", timeout=30_000)
                    wall_ms.append(1000 * (time.perf_counter() - t0))
                    page_ms.append(float(page.evaluate("document.body.dataset.firstSolvedMs")))
                    context.close()
                print(f"first visit to a solved setup 1, {args.loads} loads: median "
                      f"{statistics.median(page_ms):.0f} ms from navigation start (page), "
                      f"{statistics.median(wall_ms):.0f} ms around goto (min "
                      f"{min(wall_ms):.0f}, max {max(wall_ms):.0f})")

                context = browser.new_context(viewport=VIEWPORT)
                page = context.new_page()
                page.goto(server.url + "/")
                page.wait_for_selector("body[data-state=solved]", timeout=30_000)
                page.select_option("#example", args.example)
                page.click("#solve")
                page.wait_for_selector("body[data-state=solved]", timeout=30_000)
                page.screenshot(path=args.out)
                context.close()
                browser.close()
        finally:
            server.stop()
    print(f"wrote {args.out} ({Path(args.out).stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
