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


def test_take_the_runs_patterns_edit_them_and_rerun_the_learner(make_app) -> None:
    from tests.viewer.conftest import wait_for

    scenario = random_layout(31, targets=6, uavs=2, danger_zones=1)
    app = make_app(scenario)
    panel, edit = app.preferences, app.preferences.editing
    edit.take()
    assert "no patterns to take yet" in panel.status.content and panel.drawn == {}
    app.runner.step(20_000.0)  # a brief run: both UAVs settle into a pattern
    wait_for(lambda: len(app.runner.snapshot().patterns) == 2, what="both UAVs' patterns")
    run = {u: list(p.targets) for u, p in app.runner.snapshot().patterns.items()}
    edit.take()
    assert "Took the patterns of the" in panel.status.content
    taken = panel.drawn
    assert {u: [t for t in w if t in run[u]] for u, w in taken.items()} == run  # the run's, plus any it missed
    assert sorted({t for w in taken.values() for t in w}) == sorted(t.id for t in scenario.targets)
    assert set(edit.target.options) == {t.id for t in scenario.targets}
    # move u-1's first target to u-2, then one of u-2's targets later
    target = next(t for t in taken["u-1"] if taken["u-1"].count(t) == 1)
    app.session.select(target)  # selecting it on the map picks it for editing
    assert edit.target.value == target
    edit.to_uav.value = "u-2"
    assert len(set(taken["u-1"])) > 2  # u-1 keeps two targets or more
    edit.move()
    assert target in panel.drawn["u-2"] and target not in panel.drawn["u-1"]
    assert f"Moved {target} from u-1 to u-2" in panel.status.content
    moved = panel.drawn["u-2"]
    k = moved.index(target)
    edit.shift(1)
    assert panel.drawn["u-2"].index(target) == (k + 1) % len(moved)
    assert "later in u-2's cycle" in panel.status.content
    assert {key.split("/")[-1] for key in panel._lines if key.startswith("drawn/")} == {"u-1", "u-2"}
    # the re-run: the learner under danger-averse weights next to the default weights
    for name in panel.sliders:
        panel.sliders[name].value = 0.0
    panel.sliders["average_idleness"].value = 0.2
    panel.sliders["danger_time"].value = 1.0
    panel.rerun()
    wait_for(lambda: panel.planned is not None and not panel.busy, timeout_s=120, what="the learner's re-run")
    assert panel.planned.name == "learner, these weights" and panel.default_plan.name == "learner, default weights"
    assert "| time in danger zones [s/h] |" in panel.result.content
    assert "weighted reward" in panel.status.content
    assert panel.planned.features.danger_time_s_per_h <= panel.default_plan.features.danger_time_s_per_h
    edit.take()  # the run's patterns still win over the last plan
    assert "Took the patterns of the" in panel.status.content
