"""Browser test of the Preferences tab: draw a patrol for two UAVs, learn the weights, see them, re-plan."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.evaluation.features import FEATURE_NAMES
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.workflow import WEIGHT_MEANINGS
from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def _draw(page, app, uav: str, targets: list[str]) -> None:
    page.choose("Patrol UAV", uav)
    wait_for(lambda: app.preferences.uav.value == uav, what=f"{uav} chosen on the server")
    page.page.get_by_role("button", name="Draw patrol").click()
    wait_for(lambda: app.preferences.drawing == uav, what=f"drawing {uav}")
    for k, t in enumerate(targets):
        p = app.scene.anchor_point(t)  # the marker centre (its top is under the label)
        assert p is not None
        page.click_scene(p)
        wait_for(lambda k=k: len(app.preferences.drawn[uav]) == k + 1,
                 what=f"{t} added to {uav}'s patrol ({app.preferences.status.content}; {app.preferences.drawn})")
    page.page.get_by_role("button", name="Close cycle").click()
    wait_for(lambda: app.preferences.drawing is None, what=f"{uav}'s cycle closed")


def test_draw_two_patrols_learn_and_replan(make_app, open_page) -> None:
    scenario = random_layout(31, targets=6, uavs=2, danger_zones=1)
    app = make_app(scenario)
    page = open_page(app)
    page.tab("Preferences")
    xy = {t.id: t.position for t in scenario.targets}
    west = sorted(xy, key=lambda t: xy[t][0])[:3]
    east = [t for t in xy if t not in west]
    _draw(page, app, "u-1", west)
    _draw(page, app, "u-2", east)
    assert app.preferences.drawn == {"u-1": west, "u-2": east}
    page.page.get_by_text(f"u-1: {' → '.join(west)}").wait_for(timeout=20_000)
    page.page.get_by_role("button", name="Learn preferences").click()
    wait_for(lambda: "Learned in" in app.preferences.status.content, timeout_s=120, what="the learned weights")
    weights = app.preferences.weights()
    assert weights.sum() == pytest.approx(1.0, abs=0.05) and np.all(weights >= 0)
    page.page.get_by_text("Learned in").wait_for(timeout=20_000)  # the status line, in the page
    for name in FEATURE_NAMES:  # every slider labelled with its meaning
        assert page.page.get_by_text(WEIGHT_MEANINGS[name], exact=True).count() >= 1
    page.page.get_by_role("button", name="Plan with these weights").click()
    wait_for(lambda: app.preferences.planned is not None, timeout_s=120, what="the plan under the weights")
    planned = app.preferences.planned
    assert sorted(t for c in planned.cycles.values() for t in c) == sorted(xy)
    page.page.get_by_text("default weights").first.wait_for(timeout=20_000)
    assert set(k.split("/")[-1] for k in app.preferences._lines if k.startswith("planned/")) <= {"u-1", "u-2"}
    page.page.get_by_role("button", name="Save weights to scenario").click()
    wait_for(lambda: app.session.scenario.settings.preferences.average_idleness == round(float(weights[0]), 4)
             or app.session.scenario.settings.preferences != scenario.settings.preferences,
             what="the weights saved into the scenario")


def test_take_the_runs_patterns_move_and_reorder_then_learn(make_app, open_page) -> None:
    scenario = random_layout(31, targets=6, uavs=2, danger_zones=1)
    app = make_app(scenario)
    page = open_page(app)
    # run briefly: until both UAVs repeat a tour, then pause
    page.tab("Run")
    page.choose("Speed", "x10000")
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: len(app.runner.snapshot().patterns) == 2 and app.runner.snapshot().time_s > 10_000,
             timeout_s=60, what="both UAVs' patterns")
    pause = page.page.get_by_role("button", name="Pause")
    wait_for(lambda: not pause.is_disabled(), what="Pause enabled while running")
    pause.click()
    wait_for(lambda: app.runner.status == "paused", what="the pause")
    run = {u: list(p.targets) for u, p in app.runner.snapshot().patterns.items()}
    page.tab("Preferences")
    page.page.get_by_role("button", name="Take current patterns").click()
    panel = app.preferences
    wait_for(lambda: "Took the patterns of the paused run" in panel.status.content, what="the patterns taken")
    taken = {u: list(w) for u, w in panel.drawn.items()}
    assert {u: [t for t in w if t in run[u]] for u, w in taken.items()} == run
    page.page.get_by_text("Took the patterns of the paused run").wait_for(timeout=20_000)
    # move one of u-1's targets to u-2
    target = next(t for t in taken["u-1"] if taken["u-1"].count(t) == 1)
    page.choose("Edit target", target)
    wait_for(lambda: panel.editing.target.value == target, what=f"{target} chosen on the server")
    page.choose("To UAV", "u-2")
    wait_for(lambda: panel.editing.to_uav.value == "u-2", what="u-2 chosen on the server")
    page.page.get_by_role("button", name="Move target").click()
    wait_for(lambda: target in panel.drawn["u-2"] and target not in panel.drawn["u-1"],
             what=f"{target} moved to u-2 ({panel.status.content})")
    page.page.get_by_text(f"Moved {target} from u-1 to u-2").wait_for(timeout=20_000)
    # and one stop earlier in u-2's cycle
    walk = list(panel.drawn["u-2"])
    k = walk.index(target)
    page.page.get_by_role("button", name="Earlier").click()
    wait_for(lambda: panel.drawn["u-2"].index(target) == (k - 1) % len(walk), what=f"{target} one stop earlier")
    page.page.get_by_text(f"u-2: {' → '.join(panel.drawn['u-2'])}").wait_for(timeout=20_000)
    assert {k.split("/")[-1] for k in panel._lines if k.startswith("drawn/")} == {"u-1", "u-2"}
    # learn from the edited patterns and see the weights
    page.page.get_by_role("button", name="Learn preferences").click()
    wait_for(lambda: "Learned in" in panel.status.content, timeout_s=120, what="the learned weights")
    weights = panel.weights()
    assert weights.sum() == pytest.approx(1.0, abs=0.05) and np.all(weights >= 0)
    page.page.get_by_text("Learned in").wait_for(timeout=20_000)
    # re-run the learner with these weights: its patterns beside the default weights' run
    page.page.get_by_role("button", name="Re-run learner with these weights").click()
    wait_for(lambda: panel.planned is not None and panel.planned.name == "learner, these weights" and not panel.busy,
             timeout_s=120, what=f"the learner's re-run ({panel.status.content})")
    page.page.get_by_text("learner, default weights").first.wait_for(timeout=20_000)
