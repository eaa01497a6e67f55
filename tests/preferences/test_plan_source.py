"""The weighted planner as a plan source: the team planner's plan shape, the caller's target order."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.evaluation.features import weight_vector
from colmas_app.policies.team_plans import TeamPlan, plan_value
from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.plan_source import weighted_plan_source, weighted_team_plan
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.load import build_world

AVERSE = PreferenceSettings(average_idleness=1.0, danger_time=20.0)


@pytest.fixture(scope="module")
def ctx() -> PreferenceContext:
    return PreferenceContext(build_world(random_layout(12, targets=12, uavs=3)))


def test_a_team_plan_of_one_group_per_uav_whose_closed_form_matches_the_features(ctx) -> None:
    plan = weighted_team_plan(ctx, PreferenceSettings())
    assert isinstance(plan, TeamPlan)
    assert all(len(g.uavs) == 1 for g in plan.groups)
    assert plan.covered() == set(range(12))
    assert sum(len(g.order) for g in plan.groups) == 12  # each target in exactly one group
    cycles = {g.uavs[0]: [ctx.table.target_ids[i] for i in g.order] for g in plan.groups}
    features = ctx.candidate("plan", cycles).features
    # one UAV per group: every target is revisited every P = L/v, so the closed form is the features' figure
    avg, _ = plan_value(plan, np.ones(12), "average")
    assert avg == pytest.approx(features.average_idleness_s, rel=1e-9)


def test_danger_averse_weights_give_a_plan_with_less_danger(ctx) -> None:
    def danger(plan: TeamPlan) -> float:
        cycles = {g.uavs[0]: [ctx.table.target_ids[i] for i in g.order] for g in plan.groups}
        return ctx.candidate("p", cycles).features.danger_time_s_per_h

    default, averse = weighted_team_plan(ctx, PreferenceSettings()), weighted_team_plan(ctx, weight_vector(AVERSE))
    assert danger(default) > 100.0  # this layout's best idleness plan crosses a danger zone
    assert danger(averse) < 0.5 * danger(default)


def test_the_source_follows_the_engines_target_order_and_refuses_bad_input(ctx) -> None:
    world = ctx.world
    engine = Engine(world, None)
    source = weighted_plan_source(world, AVERSE)
    plan = source(engine.ctx)
    ids = engine.ctx.target_ids
    reversed_plan = weighted_team_plan(ctx, AVERSE, target_ids=ids[::-1])
    as_ids = {g.uavs: [ids[i] for i in g.order] for g in plan.groups}
    assert as_ids == {g.uavs: [ids[::-1][i] for i in g.order] for g in reversed_plan.groups}
    with pytest.raises(ValueError, match="every weight is 0"):
        weighted_team_plan(ctx, np.zeros(len(weight_vector(AVERSE))))
    with pytest.raises(ValueError, match="t-3"):
        weighted_team_plan(ctx, AVERSE, target_ids=[t for t in ids if t != "t-3"])


def test_the_preferences_rerun_gives_the_planned_learner_the_preferences_plan() -> None:
    """A scenario naming ``learner: planned``: its re-run under danger-averse weights flies the plan for
    those weights (out of the danger zones), the default-weight run the plan for average idleness alone."""
    from dataclasses import replace

    from colmas_app.preferences.workflow import learn_side_by_side

    base = random_layout(10, targets=12, uavs=3, danger_zones=2)
    learning = replace(base.settings.learning, learner="planned")
    world = build_world(base.with_settings(replace(base.settings, learning=learning)))
    averse, default = learn_side_by_side(PreferenceContext(world), AVERSE, sim_time_s=100_000.0, seed=10)
    assert default.features.danger_time_s_per_h > 100.0  # the plan for idleness alone crosses a zone (696 s/h)
    assert averse.features.danger_time_s_per_h < 0.5 * default.features.danger_time_s_per_h
    assert averse.features.average_idleness_s < 1.25 * default.features.average_idleness_s
