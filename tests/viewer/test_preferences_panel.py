"""The Preferences panel without a browser: loading an expert file, drawing rules, saving weights."""

from __future__ import annotations

import json

from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.expert import solution_document
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.recovery import PROFILES, profile_weights
from colmas_app.world.load import build_world


def test_load_expert_solution_and_bad_files(make_app) -> None:
    scenario = random_layout(31, targets=6, uavs=2, danger_zones=1)
    app = make_app(scenario)
    ctx = PreferenceContext(build_world(scenario))
    cycles = ctx.planner.plan(profile_weights(PROFILES["danger-averse"]))
    panel = app.preferences
    panel.load_expert(json.dumps(solution_document(ctx.table, cycles)).encode())
    assert panel.drawn == {u: c for u, c in cycles.items() if c}
    assert "Loaded 2 patrols" in panel.status.content
    panel.load_expert(b"{not json")
    assert "Cannot read" in panel.status.content
    panel.load_expert(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": None, "properties": {"kind": "pattern", "uav": "u-9"}}]}).encode())
    assert "u-9" in panel.status.content
    assert panel.drawn == {u: c for u, c in cycles.items() if c}  # a bad file changes nothing


def test_drawing_needs_a_uav_and_two_targets_and_weights_save(app) -> None:
    panel = app.preferences
    panel.start_drawing("u-404")
    assert panel.drawing is None and "Add a UAV" in panel.status.content
    panel.start_drawing("u-1")
    t = app.scene.terrain
    x, y = t.to_xy(*app.session.scenario.target("t-1").position)
    panel.click_at((float(x), float(y)))
    panel.click_at((float(x), float(y)))  # the same target twice in a row counts once
    panel.close_cycle()
    assert panel.drawing == "u-1" and "at least two" in panel.status.content
    panel.learn()
    assert "Draw a patrol first" in panel.status.content
    x2, y2 = t.to_xy(*app.session.scenario.target("t-2").position)
    panel.click_at((float(x2), float(y2)))
    panel.close_cycle()
    assert panel.drawn["u-1"] == ["t-1", "t-2"] and panel.drawing is None
    panel.learn()
    assert "visit every target first (missing: t-3, t-4)" in panel.status.content
    panel.sliders["danger_time"].value = 0.5
    panel.save()
    assert app.session.scenario.settings.preferences.danger_time == 0.5
    assert app.session.can_undo
