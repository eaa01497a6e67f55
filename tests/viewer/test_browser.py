"""Real-browser tests: Debian Chromium (software WebGL) drives the editor; the server side is checked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from colmas_app.scenario.geojson_io import parse_scenario
from colmas_app.viewer.shapes import hex_rgb
from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def test_page_renders_the_terrain(app, open_page) -> None:
    page = open_page(app)
    share = wait_for(lambda: (lambda v: v if v > 0.25 else None)(_terrain_share(page.canvas_rgb())),
                     what="terrain colours covering a quarter of the canvas")
    assert share > 0.25


def _terrain_share(rgb: np.ndarray) -> float:
    """Share of canvas pixels that are coloured (not the white/grey background)."""
    spread = rgb.max(axis=2).astype(int) - rgb.min(axis=2).astype(int)
    return float(np.mean(spread > 25))


def _ground(app, dx_m: float, dy_m: float) -> np.ndarray:
    """Scene point on the terrain at an offset from the map centre [m]."""
    t = app.scene.terrain
    return app.scene.frame.ground(t.width_m / 2 + dx_m, t.height_m / 2 + dy_m)


def _metres_between(app, lonlat_a, lonlat_b) -> float:
    t = app.scene.terrain
    ax, ay = t.to_xy(*lonlat_a)
    bx, by = t.to_xy(*lonlat_b)
    return float(np.hypot(ax - bx, ay - by))


def test_click_in_target_mode_adds_a_target_where_clicked(app, open_page) -> None:
    page = open_page(app)
    page.choose("Mode", "add target")
    wait_for(lambda: app.editor.mode.value == "add target", what="the mode to reach the server")
    before = {t.id for t in app.session.scenario.targets}
    aim = _ground(app, 1500.0, -800.0)
    page.click_scene(aim)
    added = wait_for(lambda: [t for t in app.session.scenario.targets if t.id not in before], what="a new target")
    assert len(added) == 1
    t = app.scene.terrain
    expected = t.to_lonlat(t.width_m / 2 + 1500.0, t.height_m / 2 - 800.0)
    # A pixel covers ~20 m here; the click lands within a few pixels of the aim (measured: 20 m).
    assert _metres_between(app, added[0].position, expected) < 80.0
    wait_for(lambda: app.session.selected == added[0].id, what="the new target selected")
    wait_for(lambda: added[0].id in app.scene.target_ids, what="the new target drawn")


def test_two_tabs_share_one_session(app, open_page) -> None:
    first, second = open_page(app), open_page(app, {"width": 900, "height": 500})  # small: faster to render
    assert len(app.server.get_clients()) == 2
    first.choose("Mode", "add UAV")
    wait_for(lambda: second.page.get_by_role("combobox", name="Mode").input_value() == "add UAV",
             what="the other tab to show the mode")
    first.click_scene(_ground(app, -3000.0, 1000.0))
    uav = wait_for(lambda: next((u for u in app.session.scenario.uavs if u.id == "u-3"), None), what="u-3")
    second.page.get_by_text(f"Added {uav.id}").wait_for(timeout=20_000)  # the shared status line


def _target_point(app, target_id: str) -> np.ndarray:
    p = app.scene.anchor_point(target_id, above_m=app.scene.frame.marker_m)
    assert p is not None
    return p


def test_drawing_a_no_flight_path_between_two_targets(app, open_page) -> None:
    page = open_page(app)
    page.choose("Mode", "no-flight path")
    page.choose("Constraint UAV", "u-1")
    wait_for(lambda: app.editor.mode.value == "no-flight path" and app.editor.uav.value == "u-1",
             what="the mode and UAV on the server")
    page.click_scene(_target_point(app, "t-3"))
    wait_for(lambda: app.editor.pending == "t-3", what="t-3 as the path's start")
    page.click_scene(_target_point(app, "t-4"))
    made = wait_for(lambda: [c for c in app.session.scenario.constraints
                             if c.kind == "no_flight_path" and c.uav == "u-1"], what="the new constraint")
    assert (made[0].from_target, made[0].to_target) == ("t-3", "t-4")
    # drawn as a (black) arrow: the scene redraw follows the session change on the GUI thread
    wait_for(lambda: made[0].id in app.scene._constraints, what="the new constraint's arrow")
    # Undo (a GUI button) takes it away again.
    page.page.get_by_role("button", name="Undo").click()
    wait_for(lambda: all(c.id != made[0].id for c in app.session.scenario.constraints), what="undo")


def _start_fast(page) -> None:
    page.app.runner.set_keep_running(True)  # at full speed the small scenario's 20 000 s horizon passes in seconds
    page.tab("Run")
    page.choose("Speed", "as fast as possible")
    page.page.get_by_role("checkbox", name="Keep running").check()  # these tests outlast the horizon
    wait_for(lambda: page.app.run_panel.keep_running.value, what="Keep running to reach the server")
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: page.app.runner.status == "running", what="the run to start")


def test_running_shows_coloured_patterns_and_a_moving_plot(app, open_page) -> None:
    page = open_page(app)
    _start_fast(page)
    colours = {u.id: hex_rgb(u.colour) for u in app.session.scenario.uavs}
    wait_for(lambda: set(app.pump.latest.patterns) == set(colours) if app.pump.latest else False,
             timeout_s=30, what="a pattern for every UAV")
    def drawn() -> set[tuple[int, ...]]:
        lines = app.live._patterns
        return set() if lines is None else {tuple(int(v) for v in c) for c in lines.colors.reshape(-1, 3)}

    wait_for(lambda: drawn() == set(colours.values()), what="every UAV's pattern drawn in its colour")
    first = len(app.run_panel.plot.data[0])
    wait_for(lambda: len(app.run_panel.plot.data[0]) > first + 3, what="the idleness plot to grow")
    t, v = app.run_panel.plot.data
    assert np.all(np.diff(t) > 0) and np.all(np.asarray(v) >= 0)
    assert app.scene._targets is not None
    pause = page.page.get_by_role("button", name="Pause")
    wait_for(lambda: not pause.is_disabled(), what="Pause enabled while running")  # a disabled button's click is dropped
    pause.click(force=True)  # no waiting for a still frame at 3 fps
    wait_for(lambda: app.runner.status == "paused", what="the pause")
    wait_for(lambda: "paused" in app.run_panel.status.content, what="the status line to say paused")


def _segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point c to each segment a[i] -> b[i]."""
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", c - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * d - c).T)


def test_a_zone_added_while_running_is_flown_around(scenario, make_app, open_page) -> None:
    # One UAV patrolling t-1 <-> t-2 flies straight along y = -2000 m, where the new zone goes (on bare
    # terrain: a click on a drawn feature, such as the arrow c-1 or dz-1, would select it instead).
    for fid in ("c-1", "u-2", "t-3", "t-4"):
        scenario = scenario.without(fid)
    app = make_app(scenario)
    page = open_page(app)
    # GUI steps go first: the software-rendered page is slow while a run streams.
    page.choose("Mode", "add no-flight zone")
    wait_for(lambda: app.editor.mode.value == "add no-flight zone", what="the mode on the server")
    _start_fast(page)
    wait_for(lambda: app.pump.latest is not None and "u-1" in app.pump.latest.patterns, timeout_s=30,
             what="u-1's pattern")
    page.click_scene(_ground(app, -1000.0, -2000.0))
    zone = wait_for(lambda: next((z for z in app.session.scenario.zones if z.kind == "no_flight_zone"
                                  and z.id != "nfz-1"), None), what="the new zone")
    wait_for(lambda: zone in app.runner.scenario.zones, timeout_s=20, what="the runner to take the zone")
    t = app.scene.terrain
    centre = np.array(t.to_xy(*zone.centre))
    assert zone.radius_m is not None and np.hypot(*(centre - [t.width_m / 2 - 1000, t.height_m / 2 - 2000])) < 100
    # The pattern is re-planned around the zone, and the UAV never enters it afterwards.
    version = app.runner.snapshot().version

    def replanned():
        snap = app.pump.latest
        if snap is None or snap.version < version or "u-1" not in snap.patterns:
            return None
        return snap.patterns["u-1"].polyline

    poly = wait_for(replanned, timeout_s=20, what="a re-planned pattern")
    assert np.min(_segment_distance(centre, poly[:-1], poly[1:])) >= zone.radius_m - 1.0
    assert len(poly) > 3  # it bends around the zone instead of going straight
    seen = []
    for _ in range(20):
        snap = app.pump.latest
        seen.append(float(np.hypot(*(snap.uav_xy[0] - centre))))
        page.page.wait_for_timeout(50)
    assert min(seen) >= zone.radius_m - 1.0
    app.runner.pause()


def test_export_downloads_the_solution_as_geojson(app, open_page) -> None:
    app.runner.step(20_000.0)  # some patrolling to export (the GUI's Step goes one decision at a time)
    page = open_page(app)
    page.tab("Files")
    with page.page.expect_download(timeout=20_000) as info:
        page.page.get_by_role("button", name="Export solution").click()
    download = info.value
    assert download.suggested_filename == "solution.geojson"
    doc = json.loads(Path(download.path()).read_text())
    assert doc["type"] == "FeatureCollection" and doc["features"]
    kinds = {f["properties"].get("kind") for f in doc["features"]}
    assert kinds & {"pattern", "target"}
    for f in doc["features"]:
        coords = np.asarray(f["geometry"]["coordinates"], dtype=float).reshape(-1, 3) if f["geometry"] else None
        if coords is not None:
            assert np.all(np.abs(coords[:, 0]) <= 180) and np.all(np.abs(coords[:, 1]) <= 90)


def test_saving_downloads_a_scenario_that_reads_back(app, open_page) -> None:
    page = open_page(app)
    page.tab("Files")
    with page.page.expect_download(timeout=20_000) as info:
        page.page.get_by_role("button", name="Save scenario").click()
    assert parse_scenario(Path(info.value.path()).read_bytes()) == app.session.scenario


def test_an_invalid_upload_shows_its_problems_and_changes_nothing(app, open_page, tmp_path) -> None:
    before = app.session.scenario
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "t-1", "geometry": {"type": "Point", "coordinates": [36.3, -184.2]},
         "properties": {"kind": "target"}},
        {"type": "Feature", "id": "u-1", "geometry": {"type": "Point", "coordinates": [-84.2, 36.3]},
         "properties": {"kind": "uav", "speed_mps": -3}}]}))
    page = open_page(app)
    page.tab("Files")
    with page.page.expect_file_chooser() as chooser:
        page.page.get_by_role("button", name="Load scenario").click()
    chooser.value.set_files(str(bad))
    page.page.get_by_text("bad.geojson was not loaded").wait_for(timeout=20_000)
    report = app.files.report.content
    assert "feature 't-1'" in report and "feature 'u-1'" in report and "speed_mps" in report
    assert app.session.scenario is before and not app.session.can_undo


def _write_dem(path: Path, *, crs: str | None) -> None:
    """A 60 x 50 GeoTIFF of a smooth hill (EPSG:4326, ~90 m cells) near the default terrain, or without CRS."""
    import rasterio
    from rasterio.transform import from_origin

    y, x = np.mgrid[0:50, 0:60]
    z = (500 + 300 * np.exp(-((x - 30) ** 2 + (y - 25) ** 2) / 200.0)).astype("float32")
    with rasterio.open(path, "w", driver="GTiff", width=60, height=50, count=1, dtype="float32", crs=crs,
                       transform=from_origin(-84.30, 36.32, 0.001, 0.001)) as dst:
        dst.write(z[None])


def _upload(page, button: str, path: Path) -> None:
    with page.page.expect_file_chooser() as chooser:
        page.page.get_by_role("button", name=button).click()
    chooser.value.set_files(str(path))


def test_dem_upload_checks_the_file_then_switches_terrain(app, open_page, tmp_path) -> None:
    old = app.scene.terrain
    _write_dem(tmp_path / "nocrs.tif", crs=None)
    _write_dem(tmp_path / "hill.tif", crs="EPSG:4326")
    page = open_page(app)
    page.tab("Files")
    _upload(page, "Upload DEM (GeoTIFF)", tmp_path / "nocrs.tif")
    page.page.get_by_text("nocrs.tif was not used").wait_for(timeout=20_000)
    assert "no CRS" in app.files.report.content and "/tmp" not in app.files.report.content
    assert app.scene.terrain is old and app.session.terrain is old
    _upload(page, "Upload DEM (GeoTIFF)", tmp_path / "hill.tif")
    # the session switches terrain and scenario under its lock, one after the other: wait for both (read at once,
    # CI once saw the new terrain with the old scenario) and for the scene, which follows in the change listener
    wait_for(lambda: app.session.terrain is not old and app.session.scenario.settings.terrain.dem == "hill.tif"
             and app.scene.terrain is app.session.terrain, timeout_s=20, what="the new terrain, scenario and scene")
    t = app.session.terrain
    assert 750 < t.max_elevation_m < 801 and app.files.report.content == ""
