"""An exported solution says which targets no pattern visits, and its plan_metrics are those patterns as they are."""

from __future__ import annotations

from colmas_app.experiments.headless import run_headless
from colmas_app.experiments.plans import FixedCyclePolicy
from colmas_app.export.solution import solution_geojson
from tests.policies.test_team_plans import space_of, square


def test_a_target_no_pattern_visits_is_named_and_stays_unvisited_in_plan_metrics() -> None:
    space = space_of(square(0, 0, 100), [0], [10.0])
    # u-1 circles t0 → t1 only: t2 and t3 are never visited
    result = run_headless(space, FixedCyclePolicy({"u-1": ["t0", "t1"]}), strategy="fixed", sim_time_s=20_000)
    assert result.cycles == {"u-1": ["t0", "t1"]}
    assert result.plan is not None
    assert result.plan.per_target["t2"].visits == 0 and result.plan.per_target["t3"].visits == 0
    # the plan's worst idleness is the unvisited targets' whole evaluation, not a covered plan's 20 s
    assert result.plan.worst_idleness_s >= 1000
    sol = solution_geojson(result.engine, None, strategy="fixed", plan=result.plan)
    assert sol["colmas"]["targets_without_pattern"] == ["t2", "t3"]
