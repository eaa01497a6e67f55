"""Browser tests of the Map panel: top-down north-up view, fit to terrain, go to coordinates, the legend."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.viewer.map_panel import parse_lonlat
from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def _forward(cam) -> np.ndarray:
    d = np.asarray(cam.look_at, dtype=float) - np.asarray(cam.position, dtype=float)
    return d / np.linalg.norm(d)


def test_map_views_move_the_tab_camera(app, open_page) -> None:
    page = open_page(app)
    page.tab("Map")
    cam = page.client.camera
    page.page.get_by_role("button", name="Top-down, north up").click()
    wait_for(lambda: _forward(cam)[2] < -0.999, what="the camera looking straight down")
    assert cam.position[1] < cam.look_at[1]  # viewed from (just) south: north at the top of the screen
    t = app.scene.terrain
    page.page.get_by_role("button", name="Fit to terrain").click()
    wait_for(lambda: np.allclose(cam.look_at, (0.0, 0.0, 0.0), atol=1.0) and _forward(cam)[2] > -0.99,
             what="the camera on the whole terrain")
    box = page.canvas_box()
    for cx, cy in ((0, 0), (t.width_m, 0), (0, t.height_m), (t.width_m, t.height_m)):  # every corner in view
        x, y = page.project(app.scene.frame.ground(cx * 0.999, cy * 0.999))
        assert box["x"] <= x <= box["x"] + box["width"] and box["y"] <= y <= box["y"] + box["height"], (cx, cy)
    lon, lat = t.to_lonlat(t.width_m * 0.25, t.height_m * 0.75)
    box = page.page.locator("xpath=//*[normalize-space(text())='Go to lon, lat']/following::input[1]")
    box.fill(f"{lon:.6f}, {lat:.6f}")
    box.press("Enter")
    want = (t.width_m * 0.25 - t.width_m / 2, t.height_m * 0.75 - t.height_m / 2)
    wait_for(lambda: np.allclose(np.asarray(cam.look_at)[:2], want, atol=5.0), what="the camera on the coordinates")
    # Layers: hiding the zones hides their nodes, and a click there no longer picks them.
    page.page.get_by_text("Layers", exact=True).click()
    page.page.get_by_role("checkbox", name="Zones").uncheck()
    wait_for(lambda: not app.scene.layers["zones"].visible, what="the zones layer hidden")
    assert app.scene.pick_shapes().cylinders == [] and app.scene.pick_shapes().spheres
    page.page.get_by_text("Legend", exact=True).click()
    page.page.get_by_text("no-flight zone, up to just above the flight altitude").wait_for(timeout=20_000)


def test_coordinates_are_parsed_or_refused() -> None:
    assert parse_lonlat("-84.25, 36.21") == (-84.25, 36.21)
    assert parse_lonlat("7 46") == (7.0, 46.0)
    with pytest.raises(Exception, match="longitude then latitude"):
        parse_lonlat("north")
    with pytest.raises(Exception, match="within -180"):
        parse_lonlat("200, 10")
