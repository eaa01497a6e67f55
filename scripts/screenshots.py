"""Screenshots of the editor on the default scenario: idle, running, and top-down (docs/screenshots/).

Starts the editor on the embedded default scenario on a free port, drives Debian's headless Chromium
(1600 x 1000, software WebGL) and saves ``idle.png``, ``running.png`` and ``topdown.png``.

    python scripts/screenshots.py [--out docs/screenshots]
"""

from __future__ import annotations

import time

from editor_page import editor_page, out_dir


def main() -> None:
    out = out_dir(__doc__.splitlines()[0])
    with editor_page(4.0) as (app, page):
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
    print(f"wrote {out}/idle.png, running.png, topdown.png")


if __name__ == "__main__":
    main()
