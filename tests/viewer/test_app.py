"""The app without a browser: edits flow session -> scene -> runner; panels edit through the session."""

from __future__ import annotations

import time

import numpy as np
import pytest

from colmas_app.scenario.model import LearningSettings, Zone
from colmas_app.terrain import Terrain
from colmas_app.viewer.app import ViewerApp, is_loopback
from colmas_app.viewer.authoring import add_zone
from colmas_app.viewer.live import uav_poses
from tests.conftest import lonlat
from tests.viewer.conftest import wait_for


def centre_xy(app: ViewerApp, dx: float, dy: float) -> tuple[float, float]:
    t = app.scene.terrain
    return t.width_m / 2 + dx, t.height_m / 2 + dy


def test_clicks_in_each_mode_edit_the_scenario(app: ViewerApp) -> None:
    ed = app.editor
    for mode, group in (("add target", "targets"), ("add UAV", "uavs"), ("add danger zone", "zones")):
        ed.mode.value = mode
        n = len(getattr(app.session.scenario, group))
        ed.click_at(centre_xy(app, 4000, 4000), tolerance_m=100.0)
        assert len(getattr(app.session.scenario, group)) == n + 1
    assert app.session.scenario.uavs[-1].colour not in {u.colour for u in app.session.scenario.uavs[:-1]}
    ed.mode.value = "no-flight target"
    ed.uav.value = "u-2"
    ed.click_at(centre_xy(app, 2010, 1990), tolerance_m=100.0)
    c = app.session.scenario.constraints[-1]
    assert (c.kind, c.uav, c.target) == ("no_flight_target", "u-2", "t-3")
    ed.mode.value = "select"
    ed.click_at(centre_xy(app, -1995, 2003), tolerance_m=100.0)
    assert app.session.selected == "t-4"
    ed.move_selected(centre_xy(app, -2500, 2500))
    assert np.allclose(app.scene.terrain.to_xy(*app.session.scenario.target("t-4").position),
                       centre_xy(app, -2500, 2500), atol=0.01)
    ed.delete_selected()
    assert app.session.scenario.get("t-4") is None and app.session.selected is None
    assert all("t-4" not in (c.from_target, c.to_target, c.target) for c in app.session.scenario.constraints)


def test_properties_panel_edits_the_selected_feature(app: ViewerApp) -> None:
    app.session.select("nfz-1")
    app.properties.widgets["radius"].value = 450.0
    z = app.session.scenario.get("nfz-1")
    assert isinstance(z, Zone) and z.radius_m == 450.0
    app.session.select("u-1")
    app.properties.widgets["colour"].value = (0, 128, 255)
    app.properties.widgets["own_altitude"].value = True
    app.properties.widgets["altitude"].value = 1500.0
    u = app.session.scenario.get("u-1")
    assert u.colour == "#0080ff" and u.altitude_m == 1500.0  # type: ignore[union-attr]
    app.session.undo()
    app.session.undo()
    assert app.properties.widgets["altitude"].disabled  # the panel follows the undo (no own altitude)
    app.session.select("t-1")
    app.properties.widgets["motion"].value = "loop"
    t = app.session.scenario.target("t-1")
    assert t.motion.model == "loop" and t.motion.path and t.motion.speed_mps > 0
    assert app.session.valid, app.session.problems


def test_valid_edits_reach_the_runner_and_invalid_ones_wait(app: ViewerApp) -> None:
    s = app.session.scenario
    s2, zid = add_zone(s, "no_flight_zone", tuple(lonlat(0, 500)), 300.0)  # swallows u-2's start
    app.session.apply(s2, "bad zone")
    assert not app.session.valid and app.runner.scenario == s
    assert app.scene.problem_ids == {"u-2"}  # ringed in red
    assert "feature 'u-2'" in app.problems.text.content and zid in app.problems.text.content
    app.session.undo()
    assert app.session.valid and "No problems" in app.problems.text.content
    s3, _ = add_zone(s, "danger_zone", tuple(lonlat(3000, 3000)), 300.0)
    app.session.apply(s3, "ok zone")
    assert app.runner.scenario == s3


def test_a_zone_dropped_on_a_flying_uav_applies_at_once(app: ViewerApp) -> None:
    app.runner.step(3000.0)
    xy = app.runner.snapshot().uav_xy[0]
    t = app.scene.terrain
    s2, zid = add_zone(app.session.scenario, "no_flight_zone", t.to_lonlat(float(xy[0]), float(xy[1])), 150.0)
    app.session.apply(s2, "zone on u-1")
    assert app.runner.scenario == s2 and app.runner.status != "error"
    app.runner.step(600.0)
    snap = app.runner.snapshot()
    assert snap.status == "paused" and np.hypot(*(snap.uav_xy[0] - xy)) >= 150.0 - 1.0  # it left the zone


def test_learning_parameters_restart_the_run_with_them(app: ViewerApp) -> None:
    app.runner.step(2000.0)
    app.run_panel.actions.value = 2
    assert app.session.scenario.settings.learning.actions == 2
    assert app.runner.snapshot().time_s == 0.0 and app.runner.status == "idle"
    app.run_panel.strategy.value = "cyclic"
    assert app.runner.strategy == "cyclic" and app.session.scenario.settings.learning.strategy == "cyclic"
    app.session.undo()
    assert app.run_panel.strategy.value == LearningSettings().strategy and app.run_panel.actions.value == 2


def test_the_learner_dropdown_switches_the_design_qlearning_runs(app: ViewerApp) -> None:
    from colmas_app.policies.plan_learner import PlanLearner
    from colmas_app.policies.qlearning import QLearningPolicy

    assert app.run_panel.learner.value == "planned" and isinstance(app.runner.engine.policy, PlanLearner)
    app.runner.step(2000.0)
    app.run_panel.learner.value = "colmas"
    assert app.session.scenario.settings.learning.learner == "colmas"
    assert app.runner.snapshot().time_s == 0.0 and app.runner.status == "idle"
    app.runner.step(500.0)
    assert isinstance(app.runner.engine.policy, QLearningPolicy) and app.runner.engine.policy.learner == "colmas"
    app.session.undo()
    assert app.run_panel.learner.value == "planned"


def test_snapshots_move_the_uavs_and_colour_the_targets(app: ViewerApp) -> None:
    ids, start_xy, _ = uav_poses(None, app.session.scenario, app.scene.frame)
    assert ids == ("u-1", "u-2")
    app.runner.step(1500.0)
    snap = wait_for(lambda: app.pump.latest if app.pump.latest and app.pump.latest.time_s > 0 else None,
                    what="a pushed snapshot")
    _, xy, _ = uav_poses(snap, app.session.scenario, app.scene.frame)
    assert np.allclose(xy, snap.uav_xy) and not np.allclose(xy, start_xy)
    assert np.allclose(app.live._uavs.batched_positions[:, :2], xy - [app.scene.frame.centre_x_m,
                                                                         app.scene.frame.centre_y_m], atol=0.5)
    colours = app.scene._targets.batched_colors
    assert colours.shape == (4, 3) and len({tuple(c) for c in colours}) > 1


def test_a_new_terrain_redraws_and_revalidates(app: ViewerApp) -> None:
    flat = Terrain(np.full((40, 50), 300.0) + np.arange(50.0), cell_m=100.0, crs=32616,
                   origin_e=200_000.0, origin_n=3_000_000.0, source="flat")
    old_runner = app.runner
    app.use_terrain(flat, "flat.tif")
    assert app.scene.terrain is flat and app.session.terrain is flat and app.runner is not old_runner
    assert app.session.scenario.settings.terrain.dem == "flat.tif"
    assert not app.session.valid  # every feature is now off the map
    assert "5.0 km × 4.0 km" in app.map_panel.extent.content


def test_exaggeration_rescales_the_terrain_node(app: ViewerApp) -> None:
    z_before = app.live._uavs.batched_positions[0, 2]
    app.map_panel.exaggeration.value = 4.0
    assert tuple(app.scene._terrain_node.scale) == (1.0, 1.0, 4.0)
    assert app.live._uavs.batched_positions[0, 2] == pytest.approx(2 * z_before, rel=1e-4)


def test_two_clients_share_one_session(app: ViewerApp) -> None:
    # The GUI and scene belong to the server (every tab), not to one client.
    assert app.editor.mode._impl.gui_api is app.server.gui
    assert app.scene.scene is app.server.scene


def test_loopback_hosts() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")


def test_the_pump_throttles_to_its_rate(app: ViewerApp) -> None:
    before = app.pump.frames
    app.runner.set_speed(None)
    app.runner.start()
    time.sleep(1.0)
    app.runner.pause()
    assert app.pump.frames - before <= 25  # 20 Hz (+ the pause and start snapshots)


def test_serve_opens_a_file_on_a_free_port(small_doc, write_doc) -> None:
    from colmas_app.viewer.app import serve

    viewer = serve(str(write_doc(small_doc)), port=0)
    try:
        assert viewer.port == viewer.server.get_port() > 0
        assert [t.id for t in viewer.runner.scenario.targets] == ["t-1", "t-2", "t-3", "t-4"]
        assert viewer.session.valid
    finally:
        viewer.stop()
        viewer.stop()  # safe twice


def test_trails_skip_fast_forward_hops_and_patterns_close(app: ViewerApp) -> None:
    frame = app.scene.frame
    cx, cy = frame.centre_x_m, frame.centre_y_m
    hop = 2.0 * 25.0 * app.live.trail_sample_s
    trail = np.array([[cx, cy], [cx + 100, cy], [cx + 100 + 10 * hop, cy], [cx + 100 + 10 * hop, cy + 50]])
    square = np.array([[cx, cy], [cx + 1000, cy], [cx + 1000, cy + 1000], [cx, cy + 1000]])
    segs, colours = app.live._segments([(trail, 1000.0, (1, 2, 3), False, hop), (square, 1200.0, (4, 5, 6), True, np.inf)])
    assert len(segs) == 2 + 4  # the long hop and the jump between the two lines are not drawn
    assert np.allclose(segs[-1, 1, :2], [0.0, 0.0]) and np.allclose(segs[0, 0, :2], [0.0, 0.0])
    assert {tuple(c) for c in colours.reshape(-1, 3)} == {(1, 2, 3), (4, 5, 6)}
    assert np.allclose(segs[2:, :, 2], frame.scene_z(1200.0))


def test_dragging_the_handle_moves_the_selected_target(app: ViewerApp) -> None:
    from types import SimpleNamespace

    app.session.select("t-1")
    handle = app.editor._drag
    assert handle is not None
    sx, sy, _ = handle.position
    app.editor._dragged(SimpleNamespace(phase="update", target=SimpleNamespace(position=(sx + 500, sy, 0.0))))
    assert app.session.can_undo is False  # nothing happens until the drag ends
    app.editor._dragged(SimpleNamespace(phase="end", target=SimpleNamespace(position=(sx + 500, sy + 250, 0.0))))
    x, y = app.scene.terrain.to_xy(*app.session.scenario.target("t-1").position)
    assert (x, y) == pytest.approx(app.scene.frame.scene_to_xy(sx + 500, sy + 250), abs=0.01)
    assert np.allclose(app.editor._drag.position[:2], (sx + 500, sy + 250), atol=0.5)  # the handle follows


def test_polygon_zones_are_extruded_with_an_outline(small_doc, make_app) -> None:
    from colmas_app.scenario.geojson_io import scenario_from_dict

    ring = [lonlat(3000, -1000), lonlat(4000, -1000), lonlat(4000, 0), lonlat(3500, 600), lonlat(3000, 0)]
    small_doc["features"].append({"type": "Feature", "id": "dz-poly", "properties": {"kind": "danger_zone"},
                                  "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]}})
    app = make_app(scenario_from_dict(small_doc))
    key, handles = app.scene._zones["dz-poly"]
    mesh, outline = handles[0], handles[1]
    assert len(outline.points) == 5 and mesh.vertices[:, 2].min() == 0.0 and mesh.vertices[:, 2].max() > 0
    assert mesh.opacity == pytest.approx(0.35) and tuple(mesh.color) == (245, 200, 0)
    app.session.select("dz-poly")
    assert app.editor._drag is None  # polygons are not dragged (their vertices would all have to move)


def test_drawing_a_polygon_zone(app: ViewerApp) -> None:
    ed = app.editor
    ed.mode.value = "draw no-flight polygon"
    corners = [centre_xy(app, 3000, 3000), centre_xy(app, 4000, 3000), centre_xy(app, 3500, 4000)]
    n = len(app.session.scenario.zones)
    for k, xy in enumerate(corners):
        assert ed.finish_button.disabled == (k < 3)
        ed.click_at(xy, tolerance_m=100.0)
    assert not ed.finish_button.disabled and len(app.session.scenario.zones) == n  # nothing added yet
    ed.finish_polygon()
    zones = app.session.scenario.zones
    assert len(zones) == n + 1 and zones[-1].kind == "no_flight_zone" and zones[-1].polygon is not None
    t = app.scene.terrain
    got = np.array([t.to_xy(*p) for p in zones[-1].polygon])
    assert np.allclose(got, np.array(corners), atol=0.01)
    assert ed.corners == [] and ed.finish_button.disabled
    assert app.session.selected == zones[-1].id
    # two corners then a mode change: nothing is added and the draft is dropped
    ed.mode.value = "draw danger polygon"
    ed.click_at(centre_xy(app, -4000, -4000), tolerance_m=100.0)
    ed.click_at(centre_xy(app, -3000, -4000), tolerance_m=100.0)
    ed.finish_polygon()
    assert len(app.session.scenario.zones) == n + 1
    ed.mode.value = "select"  # its callback runs on the editor's queue
    wait_for(lambda: ed.corners == [], what="the draft dropped by the mode change")
