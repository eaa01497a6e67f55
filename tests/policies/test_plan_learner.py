"""The ``planned`` learner (a team plan as prior, tabular Q-learning on top) on hand-checkable cases."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.engine.legs import Visit
from colmas_app.engine.space import EngineSettings
from colmas_app.evaluation.idleness import IdlenessSummary
from colmas_app.graphs.graph import PatrolGraph
from colmas_app.policies.base import PatrolContext
from colmas_app.policies.plan_learner import PlanLearner
from colmas_app.policies.registry import make_policy
from colmas_app.policies.team_plans import Group, TeamPlan, plan_teams
from colmas_app.scenario.model import (
    LearningSettings,
)
from tests.policies.test_team_plans import CLUSTERS, space_of, square, steady_gaps, two_squares_losing_u2

PLANNED = LearningSettings(learner="planned")


def test_the_registry_builds_it_by_its_learner_name() -> None:
    assert LearningSettings().learner == "planned"
    assert isinstance(make_policy("qlearning", PLANNED), PlanLearner)
    assert isinstance(make_policy("qlearning"), PlanLearner)
    assert not isinstance(make_policy("qlearning", LearningSettings(learner="colmas")), PlanLearner)


def test_one_uav_on_a_square_reaches_the_perimeter_period() -> None:
    # 4 targets on a 1 km square at 10 m/s: the tour is the 4 km perimeter, every target every 400 s
    engine = Engine(space_of(square(0, 0, 1000), [0], [10.0]), make_policy("qlearning", PLANNED), check_choices=True)
    engine.run(40_000)
    assert steady_gaps(engine) == pytest.approx([400.0] * 4, abs=1e-6)
    s = engine.ledger.summary(engine.time_s, steady_from_s=20_000).steady
    assert s is not None and s.average_idleness_s == pytest.approx(200.0, rel=1e-3)


def test_two_far_clusters_keep_each_uav_home() -> None:
    # A (side 100, tour 400 m) holds t0..t3, B (side 200, tour 800 m) t4..t7, 10 km apart; one UAV starts in each
    seen: dict[str, set[int]] = {"u-1": set(), "u-2": set()}

    def log(v: Visit) -> None:
        if v.time_s > 10_000:
            seen[v.uav].add(int(v.target[1:]))

    engine = Engine(space_of(CLUSTERS, [0, 7], [10.0, 10.0]), make_policy("qlearning", PLANNED), check_choices=True,
                    on_visit=log)
    engine.run(40_000)
    assert seen == {"u-1": {0, 1, 2, 3}, "u-2": {4, 5, 6, 7}}
    assert max(steady_gaps(engine)) == pytest.approx(80.0, abs=1e-6)  # B's 800 m tour at 10 m/s


def test_after_a_uav_is_lost_the_other_re_covers_its_targets() -> None:
    learner = make_policy("qlearning", PLANNED)
    engine = Engine(two_squares_losing_u2(PLANNED), learner, check_choices=True)
    engine.run(4000)
    assert isinstance(learner, PlanLearner) and len(learner.plan.groups) == 2
    learned_before = dict(learner.table("u-1"))
    engine.run(60_000)
    assert list(engine.space.uavs) == ["u-1"] and len(learner.plan.groups) == 1
    s = engine.ledger.summary(engine.time_s, steady_from_s=40_000).steady
    assert s is not None and set(s.per_target) == {f"t{i}" for i in range(8)}
    assert all(st.visits >= 5 for st in s.per_target.values())
    # what u-1 learned in its old territory is kept across the change (re-converging from what it knew)
    assert learned_before and all(k in learner.table("u-1") for k in learned_before)


def test_the_plan_source_is_pluggable() -> None:
    # a source that always sends the single UAV round the square the long way (0 → 2 → 1 → 3: diagonals)
    calls: list[int] = []

    def source(ctx: PatrolContext) -> TeamPlan:
        calls.append(len(ctx.target_ids))
        order = (0, 2, 1, 3)
        length = float(sum(ctx.cost_m[a, b] for a, b in zip(order, order[1:] + order[:1], strict=True)))
        return TeamPlan((Group(order, ("u-1",), length, 10.0),))

    learner = PlanLearner(PLANNED, plan_source=source)
    engine = Engine(space_of(square(0, 0, 1000), [0], [10.0]), learner, check_choices=True)
    engine.run(40_000)
    assert calls == [4]
    # 2 diagonals + 2 sides: (2·√2 + 2) km at 10 m/s
    assert max(steady_gaps(engine)) == pytest.approx((2 * np.sqrt(2) + 2) * 100, abs=1e-3)


def test_prior_only_flies_the_plan_and_learning_only_flies_none() -> None:
    space = space_of(CLUSTERS, [0, 7], [10.0, 20.0])
    prior = Engine(space, PlanLearner(PLANNED, learn=False), check_choices=True)
    prior.run(20_000)
    teams = Engine(space_of(CLUSTERS, [0, 7], [10.0, 20.0]), make_policy("teams"), check_choices=True)
    teams.run(20_000)
    assert steady_gaps(prior) == pytest.approx(steady_gaps(teams), abs=1e-9)
    alone = PlanLearner(PLANNED, prior_weight=0.0)
    free = Engine(space_of(CLUSTERS, [0, 7], [10.0, 20.0]), alone, check_choices=True)
    free.run(20_000)
    assert alone.plan.groups == () and all(alone.table(u) for u in ("u-1", "u-2"))


def test_same_seed_same_flight() -> None:
    def visits(seed: int) -> list[tuple[float, str, str]]:
        out: list[tuple[float, str, str]] = []
        engine = Engine(space_of(CLUSTERS, [0, 2], [10.0, 15.0]),
                        make_policy("qlearning", replace(PLANNED, actions=2)), seed=seed,
                        on_visit=lambda v: out.append((round(v.time_s, 6), v.uav, v.target)))
        engine.run(10_000)
        return out

    assert visits(3) == visits(3)


MOVING = Path(__file__).resolve().parents[2] / "scenarios" / "moving_targets.geojson"


def _shared_tour(ctx: PatrolContext) -> TeamPlan:
    """The team planner's plan with one group: every UAV on one tour."""
    return plan_teams(ctx.cost_m, range(len(ctx.target_ids)), ctx.uav_ids, ctx.speed_mps, group_counts=[1])


def test_with_moving_targets_the_plan_gives_each_uav_its_own_tour() -> None:
    # moving_targets: 2 UAVs, 6 targets of which 2 move. Static, the planner's best is one shared tour; while
    # targets move the learner asks it for one tour per UAV (the plan it tries against the open policy, flown
    # second), and converges (tests/test_scenarios.py)
    from colmas_app.world.load import open_scenario

    _, space = open_scenario(MOVING)
    learner = make_policy("qlearning")
    assert isinstance(learner, PlanLearner)
    Engine(space, learner)
    plan = learner.trials.candidates[-1]
    assert sorted(len(g.uavs) for g in plan.groups) == [1, 1] and learner.trials.candidates[0].groups == ()
    team = make_policy("teams")
    Engine(space, team)
    assert [len(g.uavs) for g in team.plan.groups] == [2]  # type: ignore[attr-defined]


def test_with_moving_targets_the_teams_learned_baseline_tries_only_plans_of_one_tour_per_uav() -> None:
    # the baseline runs trials too: on moving_targets (seed 2) its trial kept the shared tour (259.0 s measured),
    # which then bunched up as the targets drifted (496.7 s; 394.1 s over seeds 0-2). Now, as the planned learner's
    # plan, every candidate it tries gives each UAV its own tour (268.9 s over seeds 0-2); static, it keeps a shared one
    from colmas_app.policies.team_learner import TeamLearner
    from colmas_app.world.load import open_scenario

    _, space = open_scenario(MOVING)
    baseline = make_policy("teams_learned")
    assert isinstance(baseline, TeamLearner)
    Engine(space, baseline, seed=2)
    assert baseline.candidates and all(sorted(len(g.uavs) for g in c.groups) == [1, 1] for c in baseline.candidates)
    static = TeamLearner()
    static.reset(Engine(space, make_policy("teams")).ctx, np.random.SeedSequence(2))  # never bound: as if static
    assert any(len(g.uavs) == 2 for c in static.candidates for g in c.groups)


def test_under_worst_while_targets_move_partitions_plan_is_tried_in_place_of_the_open_policy() -> None:
    # the moving layout (benchmarks/layouts.py: 12 targets, 4 of them moving, 3 UAVs) under ``worst``, seeds 0-30: the
    # open policy measured at best 1.17 x the plans' shortest worst gap, and partition's plan (pieces of one tour) drifts
    # best in some seeds. It is tried instead, where it groups the targets otherwise than the planner's plans (seed 0);
    # the same groups flown by other UAVs (seed 7) would be a trial lost to boarding. Under ``average`` the open policy
    # is still tried against the planner's plans, and partition's is not
    from benchmarks.layouts import layout
    from colmas_app.policies.tour_baselines import partition_plan
    from colmas_app.terrain import default_terrain
    from colmas_app.world.load import build_world

    def pieces(plan: TeamPlan) -> list[tuple[int, ...]]:
        return sorted(tuple(sorted(g.order)) for g in plan.groups)

    def trials(objective: str, seed: int) -> tuple[list[TeamPlan], TeamPlan]:
        scenario = layout("moving", seed, objective=objective, horizon_s=100_000.0)
        settings = EngineSettings.from_scenario(scenario)
        learner = PlanLearner(settings.learning)
        engine = Engine(build_world(scenario, default_terrain()), learner, settings=settings, seed=seed)
        return learner.trials.candidates, partition_plan(engine.ctx, learner.seed)

    tried, part = trials("worst", 0)
    assert tried[0] == part and len(tried) == 2 and pieces(tried[1]) != pieces(part)
    assert all(sorted(len(g.uavs) for g in c.groups) == [1, 1, 1] for c in tried)
    tried, part = trials("worst", 7)
    assert len(tried) == 1 and tried[0] != part and pieces(tried[0]) == pieces(part)
    tried, part = trials("average", 0)
    assert tried[0].groups == () and part not in tried and all(c.groups for c in tried[1:])


def test_on_a_stale_shared_tour_the_learned_part_beats_the_plan_it_starts_from() -> None:
    # moving_targets flown on one shared tour of 6 targets, 2 of which move (the plan source given): the tour
    # goes stale, the team flies unpaced and bunches up (a member heads to the stop the other is flying to).
    # There the plan's bonus lapses and the open set (the plan's stop and the k nearest) is ranked by h + Q̃.
    # Measured at seed 0: the plan 336.9 s, Q̃ frozen at 0 (h alone) 280.0 s, both 260.9 s: the learned Q̃
    # adds beyond h. (The default asks for one tour per UAV while targets move: 268.2 s, converged.)
    from colmas_app.world.load import open_scenario

    def steady(**options: bool) -> tuple[float, int]:
        scenario, space = open_scenario(MOVING)
        settings = EngineSettings.for_space(space)
        learner = PlanLearner(replace(settings.learning, learner="planned"), plan_source=_shared_tour, **options)
        engine = Engine(space, learner, settings=settings, seed=0)
        engine.run(scenario.settings.simulation.horizon_s)
        s = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
        assert s is not None
        return s.average_idleness_s, len(learner.skips_s)

    plan, plan_skips = steady(learn=False)
    frozen, _ = steady(update=False)
    both, skips = steady()
    assert plan_skips == 0 and skips > 0
    assert both < 0.85 * plan and both < 0.97 * frozen


def test_an_unpaced_member_leaving_for_another_groups_target_boards_its_tour_again() -> None:
    # group 0: a 1 km square t0..t3 flown by u-1 (10 m/s) and u-2 (30 m/s): 2·10 < 30, so it flies unpaced and
    # its members get the open set, whose nearest include group 1's t4..t6 (u-3's, 200 m east of the square)
    points = square(0, 0, 1000) + [(1200.0, 0.0), (1200.0, 500.0), (1200.0, 1000.0)]

    def source(ctx: PatrolContext) -> TeamPlan:
        a, b = (0, 1, 2, 3), (4, 5, 6)

        def length(order: tuple[int, ...]) -> float:
            return float(sum(ctx.cost_m[x, y] for x, y in zip(order, order[1:] + order[:1], strict=True)))

        return TeamPlan((Group(a, ("u-1", "u-2"), length(a), 10.0, 30.0), Group(b, ("u-3",), length(b), 10.0)))

    learner = PlanLearner(PLANNED, plan_source=source)
    left: list[str] = []
    engine = Engine(space_of(points, [0, 2, 5], [10.0, 30.0, 10.0]), learner, check_choices=True,
                    on_visit=lambda v: left.append(v.target) if v.uav != "u-3" and v.target in {"t4", "t5", "t6"}
                    else None)
    engine.run(20_000)
    assert left, "the open set never took another group's target"
    s = engine.ledger.summary(engine.time_s, steady_from_s=10_000).steady
    assert s is not None and all(st.visits > 0 for st in s.per_target.values())


def test_one_uav_on_a_tour_longer_than_stable_decisions_converges() -> None:
    # 250 targets on a circle of 20 km radius, one UAV at 25 m/s: a lap is 250 decisions (5 027 s), more than
    # stable_decisions (200). The pattern window (2.25 × 250 = 563) holds it twice; convergence must also read
    # that far back to see every target visited (reading 200 visits it never could)
    points = [(20_000.0 * math.cos(2 * math.pi * k / 250), 20_000.0 * math.sin(2 * math.pi * k / 250))
              for k in range(250)]
    engine = Engine(space_of(points, [0], [25.0]), make_policy("qlearning", PLANNED))
    engine.run(40_000)
    assert engine.tracker.window == 563 and engine.tracker.stable("u-1")
    assert engine.converged()


def test_on_a_graph_a_skip_that_flies_over_the_stop_anyway_is_not_offered() -> None:
    # DIAG_labs, one agent: the plan's tour of 27 stops; some legs pass through the next stop on the way to
    # the one after it, so skipping it is the same flight (a pass-through is a visit). Offered, such skips were
    # taken at random (16 in a run) and each shifted the cycle's phase: the patterns never settled
    from colmas_app.graphs import load_graph
    from colmas_app.graphs.space import graph_settings, graph_space

    graph = load_graph(Path(__file__).resolve().parents[2] / "colmas_app" / "data" / "maps" / "patrolling_sim"
                       / "DIAG_labs.graph")
    settings = graph_settings(graph)
    learner = make_policy("qlearning", settings.learning)
    assert isinstance(learner, PlanLearner)
    engine = Engine(graph_space(graph, 1, seed=0), learner, settings=settings, seed=0)
    engine.run(settings.horizon_s)
    assert learner.skips_s == [] and engine.converged()
    plan = Engine(graph_space(graph, 1, seed=0), make_policy("teams"), settings=settings, seed=0)
    plan.run(settings.horizon_s)
    half = settings.warmup_fraction * settings.horizon_s
    mine = engine.ledger.summary(engine.time_s, steady_from_s=half).steady
    theirs = plan.ledger.summary(plan.time_s, steady_from_s=half).steady
    assert mine is not None and theirs is not None
    assert mine.average_idleness_s == pytest.approx(theirs.average_idleness_s, rel=1e-9)


def fly_map(graph: PatrolGraph, uavs: int, *, learn: bool = True) -> tuple[PlanLearner, Engine, IdlenessSummary]:
    """The planned learner over a whole default horizon on ``graph``: the learner, the engine, the steady figures."""
    from colmas_app.graphs.space import graph_settings, graph_space

    settings = graph_settings(graph)
    learner = PlanLearner(settings.learning, learn=learn)
    engine = Engine(graph_space(graph, uavs, seed=0), learner, settings=settings, seed=0)
    engine.run(settings.horizon_s)
    steady = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * settings.horizon_s).steady
    assert steady is not None
    return learner, engine, steady


def fly_graph(graph: PatrolGraph, uavs: int, *, learn: bool) -> tuple[PlanLearner, float]:
    """:func:`fly_map`'s learner and steady average idleness (the run must have converged)."""
    learner, engine, steady = fly_map(graph, uavs, learn=learn)
    assert engine.converged()
    return learner, steady.average_idleness_s


def test_where_fly_overs_count_the_trials_pick_the_plan_that_flies_best() -> None:
    # DIAG_labs, 4 agents: the closed form ignores fly-over visits, and the plans it offers fly from 12.8 s to 16.3 s.
    # Before the planner searched both extreme shapes alone it ranked a plan with a shared tour best (two UAVs on one
    # tour, two alone, flying 13.3 s), and only the trials found one tour per UAV at 12.8 s; now the planner's best is
    # a tour each (12.78 s). The learner flies each candidate (the planner's best plans, both extreme shapes as planned
    # and polished, the worst gap's best), measures each on what was flown (fly-overs included), keeps the best; the
    # prior alone (learn=False) runs no trials
    from colmas_app.graphs.maps import load_map

    graph = load_map("DIAG_labs")
    prior, prior_avg = fly_graph(graph, 4, learn=False)
    learned, learned_avg = fly_graph(graph, 4, learn=True)
    assert prior.trials.candidates == [] and len(prior.plan.groups) == 4
    trials = learned.trials
    assert not trials.running and len(trials.measured) == len(trials.candidates) >= 3
    assert max(trials.measured) > 1.2 * min(trials.measured)  # the closed form's candidates fly far apart
    assert trials.best == int(np.argmin(trials.measured)) and learned.plan is trials.candidates[trials.best]
    assert len(learned.plan.groups) == 4 and learned_avg <= 1.001 * prior_avg
    # what the trial measured is what is flown from then on (counting only arrivals it measured 15.4 s)
    assert min(trials.measured) == pytest.approx(learned_avg, rel=0.01)


def test_the_worst_gaps_tour_each_is_a_candidate_and_can_win_on_both_figures() -> None:
    # cumberland, 8 agents: the worst-gap planner's plan with a tour per UAV flies 16.41 s on average and a worst gap
    # of 46.1 s; the average's own best plans fly 16.63 s / 60.3 s at best, and cyclic's worst (the best worst of
    # any baseline) is 48.4 s. Among the candidates the trials measure it best and the learner keeps it
    from colmas_app.graphs.maps import load_map

    learner, engine, steady = fly_map(load_map("cumberland"), 8)
    assert engine.converged()
    assert len(learner.plan.groups) == 8 and learner.trials.best == int(np.argmin(learner.trials.measured))
    assert steady.average_idleness_s < 16.5 and steady.worst_idleness_s < 48.0


def test_while_targets_move_the_open_policy_is_tried_against_the_plan_and_its_learning_is_what_wins() -> None:
    # moving_targets (2 UAVs, 6 targets, 2 of them moving): the one-per-UAV plan's tours go stale, so the learner
    # flies the open policy (h + Q̃ over the k nearest, no plan) and then the plan, and keeps the better measured.
    # Measured at seed 2: the plan alone 268.1 s; the learner 252.9 s (worst 633 s), the open policy having won
    # its trial (249.0 s against 269.9 s); with Q̃ frozen at 0 (h alone) the very same trial is flown and won, and
    # then 272.8 s with a worst gap of 1 004 s: what the open policy goes on to fly well is what Q̃ learns.
    from colmas_app.world.load import open_scenario

    def fly(**options: bool) -> tuple[PlanLearner, IdlenessSummary]:
        scenario, space = open_scenario(MOVING)
        settings = EngineSettings.for_space(space)
        learner = PlanLearner(replace(settings.learning, learner="planned"), **options)
        engine = Engine(space, learner, settings=settings, seed=2)
        engine.run(scenario.settings.simulation.horizon_s)
        s = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
        assert s is not None
        return learner, s

    _, prior = fly(learn=False)
    learner, both = fly()
    frozen_learner, frozen = fly(update=False)
    assert [len(c.groups) for c in learner.trials.candidates] == [0, 2] and len(learner.trials.measured) == 2
    assert learner.trials.best == 0 and learner.plan.groups == () and not learner.planned
    assert frozen_learner.trials.best == 0 and frozen_learner.trials.measured == learner.trials.measured
    assert both.average_idleness_s < 0.96 * prior.average_idleness_s
    assert both.worst_idleness_s < 1.02 * prior.worst_idleness_s
    assert frozen.average_idleness_s > 1.05 * both.average_idleness_s
    assert frozen.worst_idleness_s > 1.4 * both.worst_idleness_s


def test_after_a_change_the_open_policy_gives_way_to_the_re_planned_plan() -> None:
    # moving_targets, seed 2 (the open policy wins its trial), a target added at 30 000 s: tried again there, the
    # open policy won at 260.6 s and then flew 309 s with a worst gap of 1 727 s; the plan flies 275 s and 750 s
    from colmas_app.scenario.model import Event, Target
    from colmas_app.terrain import default_terrain
    from colmas_app.world.load import build_world, open_scenario

    scenario, _ = open_scenario(MOVING)
    first = scenario.targets[0].position
    added = Event(at_s=30_000.0, add=Target("t-new", (first[0] + 0.01, first[1] + 0.005)))
    scenario = replace(scenario, settings=replace(scenario.settings, events=(added,)))
    settings = EngineSettings.from_scenario(scenario)
    learner = PlanLearner(replace(settings.learning, learner="planned"))
    engine = Engine(build_world(scenario, default_terrain(), check=False), learner, settings=settings, seed=2)
    engine.run(29_000.0)
    assert learner.plan.groups == () and learner.trials.best == 0
    learned = {u: dict(a.q) for u, a in learner.agents.items()}
    engine.run(31_000.0)
    assert sorted(len(g.uavs) for g in learner.plan.groups) == [1, 1] and not learner.trials.running
    assert "t-new" in {t for g in learner.plan.groups for t in (engine.ctx.target_ids[j] for j in g.order)}
    assert all(set(q) <= set(learner.agents[u].q) for u, q in learned.items())  # what Q̃ learnt is kept


def test_the_open_policy_is_kept_only_when_better_on_both_figures_beyond_a_trials_precision() -> None:
    # measured on the moving layout: seed 1, the open policy 0.1 % better on average (worst gap 1 627 s against
    # 681 s), kept, flew 285.3 s / 2 069 s; seeds 5 and 8, 9 % and 2.2 % better with worst gaps 1.05 and 1.56 × the
    # plan's, kept, flew worst gaps of 1 358 and 2 013 s and never converged. On moving_targets (seeds 1, 2) it is
    # better on both, and kept. The precision is SETTLED (2 %), what a trial settles to.
    from colmas_app.policies.team_learner import SETTLED, best_measured, trial_choice

    learner = PlanLearner(PLANNED)
    assert learner.trials.open_margin == SETTLED == 0.02
    tie = learner.trials.tie
    assert best_measured([251.5, 251.8], [1627.0, 681.0], tie) == 0  # as a plan would be: kept
    assert trial_choice([251.5, 251.8], [1627.0, 681.0], [False, True], tie, SETTLED) == 1
    assert trial_choice([240.9, 264.9], [857.0, 813.0], [False, True], tie, SETTLED) == 1
    assert trial_choice([238.6, 243.9], [901.0, 578.0], [False, True], tie, SETTLED) == 1
    assert trial_choice([258.1, 265.3], [623.0, 614.0], [False, True], tie, SETTLED) == 0  # moving_targets
    assert trial_choice([249.0, 269.9], [583.0, 618.0], [False, True], tie, SETTLED) == 0
    assert trial_choice([5.0, 4.0, 4.5], [9.0, 9.0, 1.0], [True, True, True], tie, SETTLED) == 1  # plans: as before


def test_without_fly_overs_the_planned_learner_runs_no_trials() -> None:
    # on a geographic space the closed form is exact for paced teams (trials on 6 generated layouts, 3 seeds
    # each, kept the planner's best every time and only delayed convergence): the plan is flown at once
    from colmas_app.world.load import open_scenario

    scenario, world = open_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "paper_25targets_5uavs.geojson")
    learner = make_policy("qlearning", scenario.settings.learning)
    assert isinstance(learner, PlanLearner) and not world.passes_nodes
    engine = Engine(world, learner, settings=EngineSettings.from_scenario(scenario))
    engine.run(3000)
    assert learner.trials.candidates == [] and not learner.trials.running


def test_a_trial_lasts_until_its_plan_has_settled() -> None:
    # DIAG_labs, 8 agents: the closed form's best (a tour each, laps of 17 s) takes about 6 laps to board from
    # the start. Judged after a fixed 5 laps it measured 9.3 s, lost to a plan that flies at 7.6 s, and the run
    # flew that one; measured once two laps agree it is 4.5 s, as it flies
    from colmas_app.graphs.maps import load_map

    learner, engine, steady = fly_map(load_map("DIAG_labs"), 8)
    trials = learner.trials
    assert len(trials.candidates) >= 3 and trials.best == len(trials.candidates) - 1  # the closed form's best
    assert len(learner.plan.groups) == 8
    assert trials.measured[trials.best] == pytest.approx(steady.average_idleness_s, rel=0.02)
    assert trials.end_s - trials.start_s < 0.25 * engine.settings.horizon_s
