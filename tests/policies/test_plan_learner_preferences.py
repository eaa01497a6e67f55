"""The planned learner takes its prior from the user's preferences: bound by the engine to the run's own world."""

from __future__ import annotations

from dataclasses import replace

from colmas_app.engine.engine import Engine
from colmas_app.engine.space import EngineSettings, SpaceBound
from colmas_app.evaluation.features import weight_vector
from colmas_app.policies.plan_learner import PlanLearner
from colmas_app.policies.registry import make_policy
from colmas_app.policies.team_plans import TeamPlan
from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.plan_source import plan_cycles, priced_team_plan, weighted_team_plan
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.load import build_world

AVERSE = PreferenceSettings(danger_time=20.0)


def _walks(plan: TeamPlan, ids: list[str]) -> dict[tuple[str, ...], tuple[str, ...]]:
    """Each group's UAVs → its tour as target ids."""
    return {g.uavs: tuple(ids[i] for i in g.order) for g in plan.groups}


def _world(prefs: PreferenceSettings):  # noqa: ANN202 - a World
    base = random_layout(17, targets=12, uavs=3, danger_zones=2)
    return build_world(base.with_settings(replace(base.settings, preferences=prefs)))


def _value(world, plan: TeamPlan, ids: list[str], prefs: PreferenceSettings) -> tuple[float, float]:  # noqa: ANN001
    """(Σ w·φ, time in danger [s/h]) of a team plan flown as planned."""
    pref = PreferenceContext(world)
    cycles, phases = plan_cycles(plan, ids)
    f = pref.candidate("plan", cycles, phases_s=phases).features
    return pref.planner.objective(weight_vector(prefs), f), f.danger_time_s_per_h


def test_non_default_preferences_give_the_better_of_the_priced_team_plan_and_the_weighted_walks() -> None:
    world = _world(AVERSE)
    policy = make_policy("qlearning")
    assert isinstance(policy, PlanLearner) and isinstance(policy, SpaceBound)
    engine = Engine(world, policy)
    ids = engine.ctx.target_ids
    pref = PreferenceContext(world)
    priced = priced_team_plan(pref, AVERSE, engine.ctx)
    walks = weighted_team_plan(pref, AVERSE, target_ids=ids)
    values = {"priced": _value(world, priced, ids, AVERSE), "walks": _value(world, walks, ids, AVERSE)}
    best = priced if values["priced"][0] <= values["walks"][0] else walks
    assert _walks(policy.plan, ids) == _walks(best, ids)
    # on this layout the team plan for idleness alone crosses a danger zone and the chosen plan does not,
    # at a lower objective than either plan it was chosen from... and than the plan for idleness alone
    team = make_policy("teams")
    Engine(world, team)
    alone = _value(world, team.plan, ids, AVERSE)  # type: ignore[attr-defined]
    assert alone[1] > 100.0 and _value(world, policy.plan, ids, AVERSE)[1] == 0.0
    assert _value(world, policy.plan, ids, AVERSE)[0] == min(v[0] for v in values.values()) < alone[0]


def test_default_preferences_keep_the_team_planners_plan() -> None:
    world = _world(PreferenceSettings())
    policy = make_policy("qlearning")
    assert isinstance(policy, PlanLearner)
    engine = Engine(world, policy)
    ids = engine.ctx.target_ids
    team_plan = make_policy("teams")
    Engine(world, team_plan)
    assert _walks(policy.plan, ids) == _walks(team_plan.plan, ids)  # type: ignore[attr-defined]
    weighted = weighted_team_plan(PreferenceContext(world), PreferenceSettings(), target_ids=ids)
    assert _walks(policy.plan, ids) != _walks(weighted, ids)  # so the first test above can tell them apart


def test_a_plan_source_given_by_the_caller_wins_and_rebinding_follows_the_settings() -> None:
    world = _world(AVERSE)
    calls: list[int] = []

    def mine(ctx):  # noqa: ANN001, ANN202 - a PlanSource
        calls.append(ctx.version)
        return weighted_team_plan(PreferenceContext(world), PreferenceSettings(), target_ids=ctx.target_ids)

    policy = PlanLearner(plan_source=mine)
    Engine(world, policy)
    assert calls, "the caller's plan source was not used"
    # one policy reused: bound to the preferences' plan on the first run, dropped on a run with default weights
    auto = make_policy("qlearning")
    first = Engine(world, auto)
    assert _walks(auto.plan, first.ctx.target_ids) != _walks(mine(first.ctx), first.ctx.target_ids)
    engine = Engine(world, auto, settings=replace(EngineSettings.for_space(world), preferences=PreferenceSettings()))
    team_plan = make_policy("teams")
    Engine(world, team_plan)
    ids = engine.ctx.target_ids
    assert _walks(auto.plan, ids) == _walks(team_plan.plan, ids)  # type: ignore[attr-defined]
