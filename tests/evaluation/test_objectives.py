"""The objectives of runs and plans, on hand-computed visit histories."""

from __future__ import annotations

import math
import typing

import pytest

from colmas_app.evaluation.idleness import IdlenessLedger
from colmas_app.evaluation.objectives import OBJECTIVES, gap_objective, objective_figures, run_objective
from colmas_app.scenario.model import Objective


def test_option_list_comes_from_the_literal() -> None:
    assert OBJECTIVES == typing.get_args(Objective) == ("average", "worst", "weighted")


def test_run_objectives_on_a_hand_made_history() -> None:
    led = IdlenessLedger(["a", "b"])
    for t in (10.0, 20.0, 30.0, 40.0):
        led.visit("a", t)
        if t in (20.0, 40.0):
            led.visit("b", t)
    s = led.summary(40.0)
    # a: period 10 → 5 s on average; b: period 20 → 10 s; worst 20 s
    assert objective_figures(s) == {"average": pytest.approx(7.5), "worst": pytest.approx(20.0),
                                    "weighted": pytest.approx(7.5)}
    assert run_objective(s, "weighted", {"b": 3.0}) == pytest.approx((5 + 3 * 10) / 4)


def test_plan_gaps_uneven_and_missing() -> None:
    # gaps 10 and 30: idleness (10²+30²)/(2·40) = 12.5 s on average, 30 s worst
    assert gap_objective({"a": [10.0, 30.0]}, "average") == pytest.approx(12.5)
    assert math.isinf(gap_objective({"a": [10.0], "b": []}, "worst"))
    with pytest.raises(ValueError, match="objective"):
        gap_objective({"a": [1.0]}, "median")


def test_priority_and_objective_are_read_written_and_checked(small_doc) -> None:  # type: ignore[no-untyped-def]
    from colmas_app.errors import ScenarioError
    from colmas_app.scenario import dumps_scenario, parse_scenario, scenario_from_dict

    small_doc["features"][1]["properties"]["priority"] = 4
    small_doc["colmas"]["learning"] = {"objective": "weighted"}
    s = scenario_from_dict(small_doc)
    assert [t.priority for t in s.targets] == [1.0, 4.0, 1.0, 1.0]
    assert s.settings.learning.objective == "weighted"
    again = parse_scenario(dumps_scenario(s))
    assert again == s
    small_doc["features"][1]["properties"]["priority"] = -1
    small_doc["colmas"]["learning"] = {"objective": "wrost"}
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(small_doc)
    text = str(err.value)
    assert "priority" in text and "must be > 0" in text and "worst" in text


def test_compare_ranks_by_the_scenarios_objective() -> None:
    from colmas_app.engine.space import EngineSettings
    from colmas_app.experiments.compare import compare, format_table, to_json
    from colmas_app.scenario.model import LearningSettings
    from tests.policies.test_team_plans import CLUSTERS, space_of

    result = compare(lambda: space_of(CLUSTERS, [0, 7], [10.0, 20.0]), ["cyclic", "teams"], seeds=[0],
                     horizon_s=20_000, settings=EngineSettings(learning=LearningSettings(objective="worst")))
    assert result.objective == "worst" and result.best() == "teams"
    # the hand-computed optimum of tests/policies/test_team_plans.py: both tours take 40 s
    assert result.strategies["teams"].mean("steady_worst_idleness_s") == pytest.approx(40.0, abs=1e-6)
    assert "ratio = worst idleness" in format_table(result)
    assert to_json(result)["objective"] == "worst"
