"""Screenshots of the editor on the default scenario: idle, running, and top-down (docs/screenshots/).

Starts the editor on the embedded default scenario on a free port, drives Debian's headless Chromium
(1600 x 1000, software WebGL) and saves ``idle.png``, ``running.png`` and ``topdown.png``.

    python scripts/screenshots.py [--out docs/screenshots]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from colmas_app.viewer.app import ViewerApp, open_scenario_for_viewer

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-quic"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/screenshots")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenario, terrain = open_scenario_for_viewer(None)
    app = ViewerApp(scenario, terrain, port=0)
    from playwright.sync_api import sync_playwright

    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.goto(f"http://127.0.0.1:{app.port}/")
            page.wait_for_selector("canvas", timeout=30_000)
            time.sleep(4.0)
            page.screenshot(path=str(out / "idle.png"))
            page.get_by_role("tab", name="Run").click()
            page.get_by_role("checkbox", name="Keep running").check()
            page.get_by_role("button", name="Start").click()
            time.sleep(8.0)
            app.runner.pause()
            time.sleep(2.0)
            page.screenshot(path=str(out / "running.png"))
            page.get_by_role("tab", name="Map").click()
            page.get_by_role("button", name="Top-down, north up").click()
            time.sleep(3.0)
            page.screenshot(path=str(out / "topdown.png"))
            browser.close()
    finally:
        app.stop()
    print(f"wrote {out}/idle.png, running.png, topdown.png")


if __name__ == "__main__":
    main()
