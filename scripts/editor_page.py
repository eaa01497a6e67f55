"""The editor on the embedded default scenario in Debian's headless Chromium, for the screenshot scripts.

``with editor_page(settle_s) as (app, page):`` starts the editor on a free port, opens a
1600 x 1000 page on it (software WebGL) once the canvas is up, and stops both afterwards.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from colmas_app.viewer.app import ViewerApp, open_scenario_for_viewer

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-quic"]


def out_dir(description: str) -> Path:
    """The ``--out`` directory of a screenshot script (created)."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default="docs/screenshots")
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    return out


@contextmanager
def editor_page(settle_s: float) -> Iterator[tuple[ViewerApp, Any]]:
    """(app, page): the editor and a page on it, ``settle_s`` after its canvas appeared."""
    scenario, terrain = open_scenario_for_viewer(None)
    app = ViewerApp(scenario, terrain, port=0)
    from playwright.sync_api import sync_playwright

    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.goto(f"http://127.0.0.1:{app.port}/")
            page.wait_for_selector("canvas", timeout=30_000)
            time.sleep(settle_s)
            yield app, page
            browser.close()
    finally:
        app.stop()
