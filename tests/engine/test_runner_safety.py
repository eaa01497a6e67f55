"""The live runner survives: errors and stalls become a status, commands are prompt, horizon and memory bounded."""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Any

import pytest

from colmas_app.engine.runner import SimulationRunner, default_policy_factory
from colmas_app.limits import MAX_STALLED_DECISIONS
from colmas_app.scenario.geojson_io import scenario_from_dict
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import default_terrain


def _wait(condition: Any, what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.01)


@pytest.fixture
def scenario(small_doc: dict[str, Any]) -> Scenario:
    return scenario_from_dict(small_doc)


def _with_horizon(s: Scenario, horizon_s: float) -> Scenario:
    return s.with_settings(replace(s.settings, simulation=replace(s.settings.simulation, horizon_s=horizon_s)))


class SlowPolicy:
    """A real policy whose every decision takes ``delay_s`` of wall time (a heavy learner on a slow machine)."""

    def __init__(self, inner: Any, delay_s: float) -> None:
        self.inner = inner
        self.delay_s = delay_s

    def choose(self, *args: Any) -> Any:
        time.sleep(self.delay_s)
        return self.inner.choose(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class FailingPolicy(SlowPolicy):
    def __init__(self, inner: Any, fail_after: int) -> None:
        super().__init__(inner, 0.0)
        self.left = fail_after

    def choose(self, *args: Any) -> Any:
        self.left -= 1
        if self.left < 0:
            raise ZeroDivisionError("float division by zero")
        return self.inner.choose(*args)


def test_an_engine_exception_becomes_an_error_status_and_reset_recovers(scenario: Scenario) -> None:
    policies: list[FailingPolicy] = []

    def factory(name: str, s: Scenario) -> Any:
        policies.append(FailingPolicy(default_policy_factory(name, s), 30 if not policies else 10**9))
        return policies[-1]

    # a horizon the run cannot reach while the test looks: at full speed the 20 000 s of the fixture's went by
    # between two polls on a loaded machine, and the run was (rightly) paused at the horizon
    runner = SimulationRunner(_with_horizon(scenario, 1e9), default_terrain(), policy_factory=factory)
    try:
        runner.start()
        _wait(lambda: runner.status == "error", "the error status")
        snap = runner.snapshot()
        assert snap.status == "error" and "ZeroDivisionError: float division by zero" in snap.message
        assert runner._thread.is_alive()
        runner.start()  # refused while in error
        assert runner.status == "error"
        runner.reset()
        assert runner.status == "idle" and runner.message == ""
        runner.start()
        _wait(lambda: runner.engine.decisions > 100, "decisions after the reset")
        assert runner.status == "running"
    finally:
        runner.close()


def test_the_watchdog_stops_a_run_whose_simulated_time_stands_still(scenario: Scenario) -> None:
    runner = SimulationRunner(scenario, default_terrain())
    try:
        e = runner.engine
        e.watchdog.max_decisions, e.watchdog.min_step_s = 50, 1e9  # any run now counts as standing still
        runner.start()
        _wait(lambda: runner.status == "error", "the watchdog")
        assert "the simulation stalled" in runner.message
        assert runner._thread.is_alive()
        runner.reset()
        assert runner.status == "idle" and runner.engine is not e
    finally:
        runner.close()


def test_pause_and_reset_take_effect_within_a_decision_when_decisions_are_slow(scenario: Scenario) -> None:
    def factory(name: str, s: Scenario) -> Any:
        return SlowPolicy(default_policy_factory(name, s), 0.2)

    runner = SimulationRunner(scenario, default_terrain(), policy_factory=factory, speed=1e6)
    try:
        runner.start()
        _wait(lambda: runner.engine.decisions >= 2, "slow decisions")
        pausing = threading.Thread(target=runner.pause)
        pausing.start()
        pausing.join(timeout=10)  # without the interrupt, the 0.25 s wall stretch = 250 000 simulated s
        assert not pausing.is_alive() and runner.status == "paused"
        n = runner.engine.decisions
        time.sleep(0.5)
        assert runner.engine.decisions == n
        runner.start()
        _wait(lambda: runner.engine.decisions > n, "the run resumed")
        resetting = threading.Thread(target=runner.reset)
        resetting.start()
        resetting.join(timeout=10)
        assert not resetting.is_alive() and runner.status == "idle" and runner.engine.time_s == 0.0
    finally:
        runner.close()


def test_a_live_run_pauses_at_its_horizon_unless_told_to_keep_running(scenario: Scenario) -> None:
    runner = SimulationRunner(_with_horizon(scenario, 3000.0), default_terrain())
    try:
        runner.start()
        _wait(lambda: runner.status == "paused", "the horizon")
        assert runner.engine.time_s == 3000.0 and "reached the horizon (3,000 simulated s)" in runner.message
        runner.start()  # still at the horizon: pauses again at once
        _wait(lambda: runner.status == "paused", "the horizon again")
        assert runner.engine.time_s == 3000.0
        runner.set_keep_running(True)
        runner.start()
        _wait(lambda: runner.engine.time_s > 6000.0, "running past the horizon")
        assert runner.status == "running"
    finally:
        runner.close()


def test_a_long_live_run_keeps_a_bounded_number_of_visits_but_counts_them_all(scenario: Scenario) -> None:
    runner = SimulationRunner(_with_horizon(scenario, 1e9), default_terrain(), visits_kept=200)
    try:
        runner.start()
        _wait(lambda: runner.engine.visit_count > 2200, "a few thousand visits")
        runner.pause()
        assert len(runner.engine.visits) <= 200 + 200 // 4 + 1
        assert runner.engine.ledger.kept().events <= 2 * (200 + 200 // 4 + 1)  # the idleness history too
        assert runner.snapshot().visits == runner.engine.visit_count > len(runner.engine.visits)
        assert runner.solution()["type"] == "FeatureCollection"  # the export still works on the kept visits
    finally:
        runner.close()


def test_two_targets_at_one_point_trip_the_watchdog_instead_of_running_away() -> None:
    from tests.conftest import point_feature

    doc = {"type": "FeatureCollection", "colmas": {"schema": 1, "name": "co-located"},
           "features": [point_feature("t-1", "target", 500, 0), point_feature("t-2", "target", 500, 0),
                        point_feature("u-1", "uav", 0, 0, speed_mps=20)]}
    runner = SimulationRunner(scenario_from_dict(doc), default_terrain())
    try:
        runner.start()
        _wait(lambda: runner.status != "running", "the watchdog")
        assert runner.status == "error" and "the simulation stalled" in runner.message
        assert runner.engine.visit_count < 2 * MAX_STALLED_DECISIONS
    finally:
        runner.close()
