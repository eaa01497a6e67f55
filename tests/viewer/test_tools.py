"""Server-side tests of the editor's tools: measure and inspect, the feature table, multi-select,
the altitude profile, camera steps (the browser tests are in test_browser_tools.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colmas_app.scenario.model import Uav, Zone
from colmas_app.terrain import Terrain
from colmas_app.viewer.authoring import add_target
from colmas_app.viewer.camera_steps import stepped_view
from colmas_app.viewer.feature_table import ROWS, CellError, edit_cell, table_rows
from colmas_app.viewer.measure import geodesic_segments_m, point_readout
from colmas_app.viewer.profile import altitude_profile


def _ramp() -> Terrain:
    """Elevation 300 m + 1 m per 100 m east (cell centres at 50, 150, ... m): 305 m at x = 550, 345 m at x = 4550."""
    return Terrain(np.full((40, 50), 300.0) + np.arange(50.0), cell_m=100.0, crs=32616, origin_e=500_000.0,
                   origin_n=4_000_000.0)


def test_geodesic_distances_are_the_wgs84_degree_lengths() -> None:
    # One degree of the equator is a·π/180 = 6 378 137 m · π/180; one degree of meridian from the equator 110 574.389 m.
    segs = geodesic_segments_m([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    assert segs[0] == pytest.approx(6_378_137.0 * math.pi / 180.0, abs=1e-3)
    assert segs[1] == pytest.approx(110_574.389, abs=1e-2)
    assert geodesic_segments_m([(0.0, 0.0)]) == []


def test_point_readout_gives_the_ground_and_the_height_above_it() -> None:
    t = _ramp()
    r = point_readout(t, (550.0, 2000.0), altitude_m=400.0)
    assert r.elevation_m == pytest.approx(305.0) and r.height_above_ground_m == pytest.approx(95.0)
    lon, lat = t.to_lonlat(550.0, 2000.0)
    assert (r.lon, r.lat) == pytest.approx((lon, lat))
    assert "305.0 m" in r.markdown("UAV u-1") and "95.0 m" in r.markdown("UAV u-1")


def test_altitude_profile_finds_the_lowest_clearance_on_a_ramp() -> None:
    path = np.array([[550.0, 2000.0], [4550.0, 2000.0], [550.0, 2000.0]])
    prof = altitude_profile(path, _ramp(), 400.0)
    assert len(prof.distance_m) == 80 + 80 + 1  # every 50 m (half a cell) and at every vertex
    assert np.all(np.diff(prof.distance_m) > 0) and prof.distance_m[-1] == pytest.approx(8000.0)
    assert prof.min_clearance_m == pytest.approx(400.0 - 345.0) and prof.at_distance_m == pytest.approx(4000.0)
    assert prof.elevation_m[0] == pytest.approx(305.0) and prof.elevation_m[40] == pytest.approx(325.0)
    with pytest.raises(ValueError, match="at least 2 points"):
        altitude_profile(path[:1], _ramp(), 400.0)


def test_camera_steps_rotate_zoom_and_tilt_about_the_point_looked_at() -> None:
    look = (10.0, 20.0, 0.0)
    pos = (110.0, 20.0, 0.0 + 100.0)  # 45° up, from the east, 141.4 m away
    x, y, z = stepped_view(pos, look, "rotate left", min_distance_m=1.0, max_distance_m=1e6)
    assert (x, y, z) == pytest.approx((10.0 + 100.0 / math.sqrt(2), 20.0 + 100.0 / math.sqrt(2), 100.0))
    assert stepped_view(pos, look, "zoom in", min_distance_m=1.0, max_distance_m=1e6) == pytest.approx((60.0, 20.0, 50.0))
    assert stepped_view(pos, look, "zoom out", min_distance_m=1.0, max_distance_m=150.0)[2] == pytest.approx(
        150.0 / math.sqrt(2))  # clamped to the farthest distance
    up = stepped_view(pos, look, "tilt up", min_distance_m=1.0, max_distance_m=1e6)
    assert math.degrees(math.atan2(up[2], up[0] - 10.0)) == pytest.approx(60.0)
    for _ in range(10):
        pos = stepped_view(pos, look, "tilt down", min_distance_m=1.0, max_distance_m=1e6)
    assert math.degrees(math.atan2(pos[2], math.hypot(pos[0] - 10.0, pos[1] - 20.0))) == pytest.approx(5.0)


def test_table_rows_list_every_feature_with_its_editable_cells(scenario) -> None:
    rows = {r.fid: r for r in table_rows(scenario)}
    assert list(rows) == [f.id for f in scenario.features]
    assert rows["u-1"].label == "u-1 · UAV" and rows["u-1"].value_label == "speed (m/s)" and rows["u-1"].value == 25
    assert rows["nfz-1"].label == "nfz-1 · no-flight zone" and rows["nfz-1"].value == 300
    assert rows["t-1"].value_label is None  # a static target has no speed to edit
    assert rows["c-1"].label == "c-1 · desired path · u-1: t-1 → t-2" and rows["c-1"].lonlat is None
    assert [r.fid for r in table_rows(scenario, "zones")] == ["nfz-1", "dz-1"]


def test_edit_cell_checks_the_value_before_applying_it(scenario, app) -> None:
    t = app.session.terrain
    lon, lat = scenario.get("t-1").position
    moved = edit_cell(scenario, t, "t-1", "lonlat", (lon + 0.001, lat))
    assert moved.get("t-1").position == (lon + 0.001, lat)
    assert edit_cell(scenario, t, "nfz-1", "value", 450.0).get("nfz-1") == Zone(
        id="nfz-1", kind="no_flight_zone", centre=scenario.get("nfz-1").centre, radius_m=450.0)
    assert isinstance(u := edit_cell(scenario, t, "u-2", "value", 33).get("u-2"), Uav) and u.speed_mps == 33.0
    with pytest.raises(CellError, match="off the terrain"):
        edit_cell(scenario, t, "t-1", "lonlat", (lon + 5.0, lat))
    with pytest.raises(CellError, match=r"u-1: a speed of 0 is refused; it must be > 0 and <= 340 m/s"):
        edit_cell(scenario, t, "u-1", "value", 0.0)
    with pytest.raises(CellError, match="radius of -5"):
        edit_cell(scenario, t, "dz-1", "value", -5.0)


def test_table_edits_are_undoable_and_a_refused_one_is_put_back(app) -> None:
    table = app.table
    slot = next(s for s in table.slots if s.row is not None and s.row.fid == "u-1")
    slot.value.value = 31.0  # as a cell edit from the browser arrives
    assert app.session.scenario.get("u-1").speed_mps == 31.0 and app.notices.last == "Table: u-1 changed."
    app.session.select("u-1")
    assert app.properties.widgets["speed"].value == 31.0  # the properties panel shows the same edit
    slot.value.value = 500.0
    assert "u-1: a speed of 500 is refused" in app.notices.last
    assert app.session.scenario.get("u-1").speed_mps == 31.0 and slot.value.value == 31.0
    assert app.session.undo() and app.session.scenario.get("u-1").speed_mps == 25.0
    assert slot.value.value == 25.0  # the table follows undo


def test_table_pages_and_row_clicks_select(app) -> None:
    scenario = app.session.scenario
    for i in range(40):
        lon, lat = scenario.get("t-1").position
        scenario, _ = add_target(scenario, (lon + 0.0001 * (i + 1), lat))
    app.session.apply(scenario, "add many")
    table = app.table
    n = len(scenario.features)
    assert tuple(table.page.options) == tuple(str(i + 1) for i in range(math.ceil(n / ROWS)))
    assert table.count.content == f"{n} features · page 1 of {math.ceil(n / ROWS)}"
    app.session.select("t-30")  # selecting on the map turns the table to that row's page
    page = int(table.page.value)
    assert [r.fid for r in table_rows(scenario)].index("t-30") // ROWS + 1 == page
    slot = next(s for s in table.slots if s.row is not None and s.row.fid == "t-30")
    assert slot.button.color == "orange"
    other = next(s for s in table.slots if s.row is not None and s.row.fid != "t-30")
    other.button.value = True  # a click on the row
    assert app.session.selected == other.row.fid


def test_shift_selection_deletes_in_one_undo_step(app) -> None:
    s = app.session
    s.select("t-1")
    s.toggle("u-2")
    s.toggle("nfz-1")
    assert s.selection == ("t-1", "u-2", "nfz-1") and s.selected == "nfz-1"
    s.toggle("u-2")
    assert s.selection == ("t-1", "nfz-1")
    assert app.editor._marks is not None  # t-1 ringed besides the primary selection
    assert app.editor._drag is None  # a drag would move one of two: no handle
    assert not app.editor.delete_button.disabled
    app.editor.delete_selected()
    assert s.scenario.get("t-1") is None and s.scenario.get("nfz-1") is None and s.selection == ()
    assert s.scenario.get("c-1") is None  # the desired path from t-1 went with it
    assert s.undo()
    assert {"t-1", "nfz-1", "c-1"} <= s.scenario.ids()
    s.toggle("t-2")
    app.editor.escape()
    assert s.selection == ()


def test_the_profile_follows_the_uav_selected_on_the_map(app) -> None:
    assert tuple(app.profile.uav.options) == ("u-1", "u-2") and app.profile.uav.value == "u-1"
    assert "u-1 has no pattern yet" in app.profile.summary.content  # nothing has run
    app.session.select("u-2")
    assert app.profile.uav.value == "u-2" and "u-2 has no pattern yet" in app.profile.summary.content
    app.session.select("t-1")
    assert app.profile.uav.value == "u-2"


def test_the_measure_path_follows_the_vertical_exaggeration(app) -> None:
    f = app.scene.frame
    for dx in (-1000.0, 1000.0):
        app.editor.measure.add((f.centre_x_m + dx, f.centre_y_m + 1200.0))
    z_before = float(app.editor.measure._line.points[0, 0, 2])
    app.map_panel.exaggeration.value = 4.0
    z_after = float(app.editor.measure._line.points[0, 0, 2])
    f2 = app.scene.frame
    assert f2.exaggeration == 4.0 and z_after == pytest.approx(
        float(f2.ground(f.centre_x_m - 1000.0, f.centre_y_m + 1200.0, above_m=0.5 * f2.marker_m)[2]), abs=0.01)
    assert z_after != pytest.approx(z_before)
