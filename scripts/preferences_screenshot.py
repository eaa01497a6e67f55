"""Take the README's screenshot of the Preferences tab (Playwright + Debian's Chromium).

Starts the editor on a generated layout (8 targets, 2 UAVs, one danger zone), draws a danger-avoiding
patrol for each UAV through the panel, learns the weights, re-runs the Q-learner with them (weighted
reward, next to the default weights), and saves the browser view to docs/preferences.png.

    python scripts/preferences_screenshot.py [OUT.png]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.recovery import PROFILES, profile_weights
from colmas_app.terrain import default_terrain
from colmas_app.viewer.app import ViewerApp
from colmas_app.world.load import build_world

OUT = Path(__file__).resolve().parents[1] / "docs" / "preferences.png"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    scenario = random_layout(23, targets=8, uavs=2, danger_zones=1)
    expert = PreferenceContext(build_world(scenario)).plan(profile_weights(PROFILES["danger-averse"]))
    app = ViewerApp(scenario, default_terrain(), host="127.0.0.1", port=0)
    try:
        panel = app.preferences
        terrain = app.scene.terrain
        for uav, walk in expert.cycles.items():
            panel.start_drawing(uav)
            for t in walk:
                x, y = terrain.to_xy(*scenario.target(t).position)
                panel.click_at((float(x), float(y)))
            panel.close_cycle()
        for step in (panel.learn, panel.rerun):
            step()
            while panel.busy:
                time.sleep(0.2)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=["--headless", "--no-sandbox"])
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(f"http://127.0.0.1:{app.port}/")
            page.wait_for_selector("canvas", timeout=30_000)
            page.get_by_role("tab", name="Preferences").click()
            time.sleep(4.0)  # software WebGL: let the terrain and lines render
            page.screenshot(path=str(out))
            browser.close()
        print(f"saved {out}")
    finally:
        app.stop()


if __name__ == "__main__":
    main()
