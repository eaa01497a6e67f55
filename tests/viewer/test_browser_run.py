"""Browser tests of the honest run controls: Start refused without a UAV, the run stopping at its horizon."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest

from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def test_start_is_refused_without_a_uav(scenario, make_app, open_page) -> None:
    for fid in ("c-1", "c-2", "c-3", "u-1", "u-2"):
        scenario = scenario.without(fid)
    app = make_app(scenario)
    page = open_page(app)
    page.tab("Run")
    assert page.page.get_by_role("button", name="Pause").is_disabled()  # nothing runs yet
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: "no UAV" in app.notices.last, what="the refusal")
    assert "add UAV" in app.notices.last
    page.page.get_by_text("Nothing to simulate").first.wait_for(timeout=20_000)
    shown_at = time.monotonic()
    assert app.runner.status == "idle" and app.runner.snapshot().time_s == 0.0
    # A second refusal replaces the toast instead of piling another one up.
    cid = page.client.client_id
    first = app.notices._toasts.get(cid)
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: (t := app.notices._toasts.get(cid)) is not None and t is not first,
             what="the second refusal's toast")
    # this tab's messages reach it in order: once this one shows, the old toast's removal has arrived
    page.client.add_notification("sync", "all sent before this", auto_close_seconds=30.0)
    page.page.get_by_text("all sent before this").first.wait_for(timeout=20_000)
    toasts = page.page.locator(".mantine-Notification-root", has_text="Nothing to simulate")
    # the old toast leaves at once (its exit transition); a piled-up one would stay until it closes by
    # itself 8 s after it showed, so the wait ends before then
    wait_for(lambda: toasts.count() == 1, timeout_s=max(2.0, 7.0 - (time.monotonic() - shown_at)),
             what="one refusal toast (the old one removed, not left to close by itself)")


def test_the_run_stops_at_its_horizon(scenario, make_app, open_page) -> None:
    horizon_s = 4000.0
    scenario = scenario.with_settings(replace(scenario.settings, simulation=replace(
        scenario.settings.simulation, horizon_s=horizon_s)))
    app = make_app(scenario)
    page = open_page(app)
    page.tab("Run")
    page.choose("Speed", "x10000")
    start = page.page.get_by_role("button", name="Start")
    start.click()
    wait_for(lambda: app.runner.status == "running", what="the run to start")
    wait_for(lambda: page.page.get_by_role("button", name="Start").is_disabled(), what="Start disabled while running")
    wait_for(lambda: app.runner.status == "paused", timeout_s=30, what="the run to pause itself")
    t_s = app.runner.snapshot().time_s
    assert horizon_s <= t_s < horizon_s + 1000.0  # x10000 at 30 snapshots/s: ~330 s past it at most
    wait_for(lambda: "Stopped at the horizon" in app.run_panel.status.content, what="the reason in the status")
    wait_for(lambda: page.page.get_by_role("button", name="Pause").is_disabled(), what="Pause disabled when paused")
    assert not start.is_disabled()
    # Start again without Keep running is refused; with it the run goes on.
    start.click()
    wait_for(lambda: "reached its horizon" in app.notices.last, what="the refusal past the horizon")
    assert app.runner.status == "paused"
    page.page.get_by_role("checkbox", name="Keep running").check()
    wait_for(lambda: app.run_panel.keep_running.value, what="Keep running to reach the server")
    start.click()
    wait_for(lambda: app.runner.snapshot().time_s > t_s + 2000.0, what="the run past its horizon")
    pause = page.page.get_by_role("button", name="Pause")
    wait_for(lambda: not pause.is_disabled(), what="Pause enabled while running")  # a disabled button's click is dropped
    pause.click()
    wait_for(lambda: app.runner.status == "paused", what="the pause")
    # Reset would forget the learning: it asks first; Cancel keeps the run.
    paused_at = app.runner.snapshot().time_s
    page.page.get_by_role("button", name="Reset").click()
    dialog = page.page.get_by_role("dialog")
    dialog.get_by_text("what the UAVs have learnt so far is forgotten").wait_for(timeout=20_000)
    dialog.get_by_role("button", name="Cancel").click()
    wait_for(lambda: dialog.count() == 0, what="the dialog to close")
    assert app.runner.snapshot().time_s == paused_at
    page.page.get_by_role("button", name="Reset").click()
    page.page.get_by_role("dialog").get_by_role("button", name="Reset").click()
    wait_for(lambda: app.runner.status == "idle" and app.runner.snapshot().time_s == 0.0, what="the reset")
