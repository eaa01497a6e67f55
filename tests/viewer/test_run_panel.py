"""Server-side checks of the run controls: refusals and constraints that cannot act."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from colmas_app.scenario.model import Scenario
from colmas_app.viewer.run_panel import start_refusal, unapplied_constraints


def test_start_refusal_names_what_is_missing(scenario: Scenario) -> None:
    assert start_refusal(scenario, valid=True) is None
    assert "problems" in (start_refusal(scenario, valid=False) or "")
    no_targets = Scenario(settings=scenario.settings, uavs=scenario.uavs)
    assert "no target" in (start_refusal(no_targets, valid=True) or "")
    empty = Scenario(settings=scenario.settings)
    message = start_refusal(empty, valid=True) or ""
    assert "no UAV and no target" in message and "add UAV" in message


def test_a_desired_path_whose_uav_never_reaches_its_start_is_reported(scenario: Scenario) -> None:
    # c-1: u-1 desired path t-1 -> t-2; c-2: u-2 no-flight path t-3 -> t-4.
    def snap(**patterns: tuple[str, ...]) -> Any:
        return SimpleNamespace(patterns={u: SimpleNamespace(targets=t) for u, t in patterns.items()})

    assert unapplied_constraints(scenario, snap(**{"u-1": ("t-1", "t-2"), "u-2": ("t-3", "t-4")})) == []
    lines = unapplied_constraints(scenario, snap(**{"u-1": ("t-3", "t-4"), "u-2": ("t-1", "t-2")}))
    assert len(lines) == 2 and lines[0].startswith("c-1 (desired path t-1 → t-2 for u-1) never applies")
    assert unapplied_constraints(scenario, snap()) == []  # no pattern yet: nothing to say

