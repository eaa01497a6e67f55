"""Screenshots of the editor's tools on the default scenario (docs/screenshots/).

``measure.png``: the Edit tab in measure mode with a three-point path drawn over the terrain, its
ground distances, and the feature table open with two features shift-selected. ``hover.png``: the
Run tab after a short run, the idleness plot hovered; ``profile.png``: the altitude profile of u-1's
pattern below it. The measure points and the selection are set on the server (as clicks set them); the plot
is hovered with the mouse. Debian's headless Chromium, 1600 x 1000, software WebGL.

    python scripts/tools_screenshots.py [--out docs/screenshots]
"""

from __future__ import annotations

import time

from editor_page import editor_page, out_dir


def main() -> None:
    out = out_dir(__doc__.splitlines()[0])
    with editor_page(3.0) as (app, page):
        targets = [t.id for t in app.session.scenario.targets]
        app.session.select(targets[0])
        app.session.toggle(targets[1])
        app.editor.mode.value = "measure"
        for fid in targets[2:5]:
            xy = app.session.terrain.to_xy(*app.session.scenario.target(fid).position)
            app.editor.measure.add((float(xy[0]), float(xy[1])))
        page.get_by_text("Feature table", exact=True).click()
        time.sleep(3.0)
        page.screenshot(path=str(out / "measure.png"))
        page.get_by_role("tab", name="Run").click()
        page.get_by_role("checkbox", name="Keep running").check()
        page.get_by_role("button", name="Start").click()
        time.sleep(10.0)
        app.runner.pause()
        page.get_by_text("Altitude profile", exact=True).click()
        time.sleep(2.0)
        box = page.locator(".uplot", has_text="Average idleness").first.locator(".u-over").bounding_box()
        assert box is not None
        page.mouse.move(box["x"] + 0.6 * box["width"], box["y"] + 0.5 * box["height"])
        time.sleep(1.0)
        page.screenshot(path=str(out / "hover.png"))
        page.locator(".uplot", has_text="Terrain clearance").first.scroll_into_view_if_needed()
        time.sleep(1.0)
        page.screenshot(path=str(out / "profile.png"))
    print(f"wrote {out}/measure.png, hover.png, profile.png")


if __name__ == "__main__":
    main()
