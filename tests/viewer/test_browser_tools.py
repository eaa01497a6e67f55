"""Browser tests of the editor's tools: shift multi-select, measure and inspect, the feature table,
the plot's hover readout and the altitude profile, camera steps."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from colmas_app.viewer.measure import geodesic_segments_m
from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def _ground(app, dx: float, dy: float) -> np.ndarray:
    """The scene point on the terrain dx, dy metres from the map centre (bare terrain in the small scenario)."""
    f = app.scene.frame
    return f.ground(f.centre_x_m + dx, f.centre_y_m + dy)


def _marker(app, fid: str) -> np.ndarray:
    return app.scene.anchor_point(fid, above_m=app.scene.frame.marker_m)


def test_shift_click_builds_a_selection_that_delete_removes_and_one_undo_restores(app, open_page) -> None:
    page = open_page(app)
    page.click_scene(_marker(app, "t-4"))
    wait_for(lambda: app.session.selected == "t-4", what="t-4 selected by a click")
    page.click_scene(_marker(app, "t-2"), modifiers=["Shift"])
    wait_for(lambda: app.session.selection == ("t-4", "t-2"), what="t-2 added by shift+click")
    ids, pts, _ = app.scene.uav_markers  # a UAV is picked by its glyph at flight altitude
    page.click_scene(pts[ids.index("u-1")], modifiers=["Shift"])
    wait_for(lambda: app.session.selection == ("t-4", "t-2", "u-1"), what="u-1 added by shift+click")
    page.click_scene(_marker(app, "t-2"), modifiers=["Shift"])
    wait_for(lambda: app.session.selection == ("t-4", "u-1"), what="t-2 taken out by a second shift+click")
    wait_for(lambda: page.page.get_by_role("button", name="Delete selected").is_enabled(), what="Delete enabled")
    page.page.keyboard.press("Delete")
    wait_for(lambda: app.session.scenario.get("t-4") is None and app.session.scenario.get("u-1") is None,
             what="both deleted by the Delete key")
    assert app.session.scenario.get("t-2") is not None and app.session.selection == ()
    wait_for(lambda: page.page.get_by_role("button", name="Undo").is_enabled(), what="Undo enabled")
    page.page.keyboard.press("Control+z")
    wait_for(lambda: {"t-4", "u-1", "c-1", "c-2"} <= app.session.scenario.ids(), what="one Ctrl+Z restoring both")
    page.click_scene(_marker(app, "t-1"))
    wait_for(lambda: app.session.selected == "t-1", what="t-1 selected")
    page.click_scene(_marker(app, "t-3"), modifiers=["Shift"])
    wait_for(lambda: len(app.session.selection) == 2, what="two selected")
    page.page.keyboard.press("Escape")
    wait_for(lambda: app.session.selection == (), what="Esc to clear the whole selection")


def test_measure_and_inspect_clicks_read_the_terrain(app, open_page) -> None:
    page = open_page(app)
    page.choose("Mode", "measure")
    wait_for(lambda: app.editor.mode.value == "measure", what="measure mode on the server")
    for dx in (-1000.0, 1000.0, 1000.0):
        n = len(app.editor.measure.points)
        page.click_scene(_ground(app, dx, 1200.0 if n < 2 else -1200.0))
        try:
            wait_for(lambda n=n: len(app.editor.measure.points) > n, what=f"measure point {n + 1}")
        except pytest.fail.Exception:  # say what the server saw: a missed click or one that missed the map
            pytest.fail(f"measure point {n + 1} did not arrive: points {app.editor.measure.points}, "
                        f"hint {app.editor.hint.content!r}")
        app.editor.queue.drain()  # a click's second report (on the zone) is handled by now, or skipped
        assert len(app.editor.measure.points) == n + 1, f"click {n + 1} added more than one point: " \
            f"{app.editor.measure.points}"
    segs = geodesic_segments_m(app.editor.measure.lonlats)
    assert segs[0] == pytest.approx(2000.0, rel=0.03) and segs[1] == pytest.approx(2400.0, rel=0.03)
    content = app.editor.readout.content
    assert f"Measured **{sum(segs) / 1000:,.3f} km** over 2 segments" in content
    page.page.get_by_text("Measured", exact=False).first.wait_for(timeout=20_000)  # the page shows it too
    assert app.editor.measure._line is not None and len(app.editor.measure._line.points) == 2 * 32
    page.page.keyboard.press("Escape")
    wait_for(lambda: app.editor.measure.points == [] and app.editor.measure._line is None, what="Esc to end it")
    # Inspect: the readout's elevation is the DEM's bilinear value at the clicked lon/lat.
    page.choose("Mode", "inspect")
    wait_for(lambda: app.editor.mode.value == "inspect", what="inspect mode on the server")
    page.click_scene(_ground(app, 500.0, 1500.0))
    text = wait_for(lambda: app.editor.readout.content, what="the readout")
    m = re.search(r"\*\*(-?\d+\.\d+), (-?\d+\.\d+)\*\* · elevation \*\*([\d,.]+) m\*\*", text)
    assert m, text
    t = app.session.terrain
    x, y = t.to_xy(float(m.group(1)), float(m.group(2)))
    assert float(m.group(3).replace(",", "")) == pytest.approx(t.elevation_at(x, y), abs=0.2)
    # where the click lands: at this grazing view one pixel spans ~30 m of ground along the view, and
    # under a loaded CPU the camera report the click is projected with can trail the page by a pixel or two
    assert abs(x - (t.width_m / 2 + 500.0)) < 60 and abs(y - (t.height_m / 2 + 1500.0)) < 200
    assert "The flight altitude at" in text and "above this ground" in text
    assert app.session.selected is None  # an inspect click selects nothing


def test_the_feature_table_selects_by_row_and_edits_a_cell(app, open_page) -> None:
    page = open_page(app)
    page.page.get_by_text("Feature table", exact=True).click()  # open the folder
    row = page.page.get_by_role("button", name="u-1 · UAV", exact=True)
    row.click()
    wait_for(lambda: app.session.selected == "u-1", what="u-1 selected by its row")
    speed = page.page.locator("xpath=//button[normalize-space(.)='u-1 · UAV']/following::input[3]")
    speed.fill("30")
    speed.press("Enter")
    wait_for(lambda: app.session.scenario.get("u-1").speed_mps == 30.0, what="the speed edited in the table")
    # the panel follows in the session's change listener, after autosave and the redraw (read at once in CI: 25)
    wait_for(lambda: app.properties.widgets["speed"].value == 30.0, what="the properties panel following the edit")
    speed.fill("1000")
    speed.press("Enter")
    wait_for(lambda: "u-1: a speed of 1000 is refused" in app.notices.last, what="the refusal")
    assert app.session.scenario.get("u-1").speed_mps == 30.0
    wait_for(lambda: speed.input_value() == "30", what="the refused cell put back")
    page.page.get_by_role("button", name="Undo").click()
    wait_for(lambda: app.session.scenario.get("u-1").speed_mps == 25.0, what="Undo of the table edit")
    wait_for(lambda: speed.input_value() == "25", what="the table following the undo")


def test_plot_hover_shows_time_and_idleness_and_the_profile_shows_clearance(app, open_page) -> None:
    page = open_page(app)
    page.tab("Run")
    page.choose("Speed", "x10000")
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: app.pump.latest is not None and "u-1" in app.pump.latest.patterns
             and len(app.run_panel.plot.data[0]) > 20, timeout_s=60, what="u-1's pattern and a plot")
    app.runner.pause()
    wait_for(lambda: app.runner.status == "paused", what="the pause")
    chart = """() => { const c = Object.values(window.__viserTestpoints.uplots).map(p => p.chart)
        .find(u => u.root.textContent.includes("Average idleness")); return c ? c.data[0].length : -1; }"""
    wait_for(lambda: page.page.evaluate(chart) == len(app.run_panel.plot.data[0]) > 20,
             what="the page's plot holding the server's last points")
    plot = page.page.locator(".uplot", has_text="Average idleness").first
    box = plot.locator(".u-over").bounding_box()
    page.page.mouse.move(box["x"] + 0.6 * box["width"], box["y"] + 0.5 * box["height"])

    def hovered() -> tuple[re.Match[str] | None, int | None, float, float]:
        # the legend and the chart's data at the cursor read in one step (a late plot update between two
        # reads would pair one point's legend with the next point's data)
        text, idx, xs, ys = page.page.evaluate("""() => {
            const c = Object.values(window.__viserTestpoints.uplots).map(p => p.chart)
                .find(u => u.root.textContent.includes("Average idleness"));
            const i = c.cursor.idx;
            return [c.root.querySelector(".u-legend").innerText, i, c.data[0][i], c.data[1][i]]; }""")
        return re.search(r"time \(h\)\s*([\d.]+).*average idleness \(s\)\s*([\d.,]+)", text, re.S), idx, xs, ys

    m, idx, xs, ys = wait_for(lambda: (r := hovered())[0] and r, what="numbers in the hover readout")
    assert idx is not None and float(m.group(1)) == pytest.approx(xs, abs=0.001)
    assert float(m.group(2).replace(",", "")) == pytest.approx(ys, abs=0.001)
    # The altitude profile of u-1's current pattern (its folder opened), minimum clearance printed.
    page.page.get_by_text("Altitude profile", exact=True).click()
    prof = wait_for(lambda: app.profile.profile, what="the profile of u-1")
    low = prof.min_clearance_m
    assert low == pytest.approx(prof.altitude_m - float(np.max(prof.elevation_m)))
    page.page.get_by_text(f"minimum terrain clearance {low:,.0f} m", exact=False).first.wait_for(timeout=20_000)
    d, z, alt = app.profile.plot.data
    assert len(d) == len(prof.distance_m) > 2 and np.all(np.asarray(alt) == prof.altitude_m)


def test_camera_steps_rotate_and_zoom_the_clicking_tab(app, open_page) -> None:
    page = open_page(app)
    page.tab("Map")
    cam = page.client.camera
    p0, c0 = np.asarray(cam.position), np.asarray(cam.look_at)
    az0, r0 = math.atan2(*(p0 - c0)[1::-1]), float(np.linalg.norm(p0 - c0))
    page.page.get_by_role("button", name="rotate left").click()

    def turned() -> bool:
        v = np.asarray(cam.position) - np.asarray(cam.look_at)
        return abs(math.remainder(math.atan2(v[1], v[0]) - az0 - math.pi / 4, 2 * math.pi)) < 0.01

    wait_for(turned, what="the camera turned 45° left")
    assert np.allclose(cam.look_at, c0, atol=1.0)
    page.page.get_by_role("button", name="zoom in").click()
    wait_for(lambda: abs(float(np.linalg.norm(np.asarray(cam.position) - np.asarray(cam.look_at))) - r0 / 2) < 0.01 * r0,
             what="the camera at half the distance")
