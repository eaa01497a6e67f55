"""Team plans and the ``teams`` strategy on instances with hand-computed optima (speeds, clusters, objectives)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.graphs import build_graph
from colmas_app.graphs.space import GraphSpace
from colmas_app.policies.registry import make_policy
from colmas_app.policies.team_plans import candidate_plans, plan_teams, plan_value
from colmas_app.scenario.model import (
    Event,
    LearningSettings,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    Uav,
)
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world
from colmas_app.world.world import UavSpec, World


def square(x: float, y: float, side: float) -> list[tuple[float, float]]:
    return [(x, y), (x + side, y), (x + side, y + side), (x, y + side)]


# two far squares: A of side 100 (tour 400 m), B of side 200 (tour 800 m), 10 km apart
CLUSTERS = square(0, 0, 100) + square(10_000, 0, 200)


def cost_of(points: list[tuple[float, float]]) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))


def space_of(points: list[tuple[float, float]], starts: list[int], speeds: list[float]) -> GraphSpace:
    ids = [f"t{i}" for i in range(len(points))]
    edges = [(ids[i], ids[j], math.dist(points[i], points[j])) for i, j in itertools.combinations(range(len(ids)), 2)]
    graph = build_graph("points", ids, edges, positions=dict(zip(ids, points, strict=True)))
    uavs = {f"u-{k + 1}": UavSpec(f"u-{k + 1}", points[s], v, 0.0, 0.0, "#000000")
            for k, (s, v) in enumerate(zip(starts, speeds, strict=True))}
    return GraphSpace(graph, uavs, start_nodes={u: ids[s] for u, s in zip(uavs, starts, strict=True)})


def test_speeds_decide_who_takes_the_larger_cluster() -> None:
    """worst: the 20 m/s UAV on B (800/20 = 40 s) and the 10 m/s one on A (400/10 = 40 s); swapped it is 80 s."""
    speeds = {"slow": 10.0, "fast": 20.0}
    plan = plan_teams(cost_of(CLUSTERS), range(8), ["slow", "fast"], speeds, objective="worst")
    assert plan_value(plan, np.ones(8), "worst")[0] == pytest.approx(40.0)
    owner = {u: set(g.order) for g in plan.groups for u in g.uavs}
    assert owner == {"slow": {0, 1, 2, 3}, "fast": {4, 5, 6, 7}}


def test_a_third_uav_joins_a_cluster_and_shares_its_tour() -> None:
    """average, three 10 m/s UAVs: one cluster gets two (P = L/(2v)), best on B: A 40 s, B 40 s, avg 20 s;
    on A it would be A 20 s, B 80 s, avg 25 s. One shared tour over both: ≈ 20 600/30 = 687 s."""
    speeds = dict.fromkeys(["a", "b", "c"], 10.0)
    plan = plan_teams(cost_of(CLUSTERS), range(8), list(speeds), speeds, objective="average")
    assert plan_value(plan, np.ones(8), "average")[0] == pytest.approx(20.0)
    assert sorted(len(g.uavs) for g in plan.groups) == [1, 2]
    shared = plan_teams(cost_of(CLUSTERS), range(8), list(speeds), speeds, group_counts=[1])
    assert plan_value(shared, np.ones(8), "average")[0] > 300


def test_priorities_move_the_second_uav() -> None:
    """weighted: with A's targets at priority 10 the spare UAV goes to A (A 20 s, B 80 s) rather than B."""
    speeds = dict.fromkeys(["a", "b", "c"], 10.0)
    w = np.array([10.0] * 4 + [1.0] * 4)
    plan = plan_teams(cost_of(CLUSTERS), range(8), list(speeds), speeds, objective="weighted", weights=w)
    # (40·20 + 4·80) / (2·44) = 12.727…; the other way (40·40 + 4·40) / 88 = 20
    assert plan_value(plan, w, "weighted")[0] == pytest.approx((40 * 20 + 4 * 80) / 88)


def test_banned_target_leaves_the_group_of_the_uav_banned_from_it() -> None:
    speeds = {"slow": 10.0, "fast": 20.0}
    plan = plan_teams(cost_of(CLUSTERS), range(8), ["slow", "fast"], speeds, objective="worst", banned={"slow": {0}})
    owner = {u: set(g.order) for g in plan.groups for u in g.uavs}
    assert 0 in owner["fast"] and 0 not in owner["slow"]
    assert plan.covered() == set(range(8))


def steady_gaps(engine: Engine) -> list[float]:
    s = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
    assert s is not None
    return [st.interval_max_s for st in s.per_target.values()]


def test_teams_flies_the_planned_optimum_in_the_engine() -> None:
    engine = Engine(space_of(CLUSTERS, [0, 7], [10.0, 20.0]),
                    make_policy("teams", LearningSettings(objective="worst")), check_choices=True)
    engine.run(20_000)
    assert max(steady_gaps(engine)) == pytest.approx(40.0, abs=1e-6)


def test_paced_cyclic_keeps_even_spacing_with_mixed_speeds() -> None:
    """One 4 km square tour, UAVs at 10 and 15 m/s: paced at 10 m/s every gap is 4000/(2·10) = 200 s;
    unpaced (``cyclic``) the fast UAV catches up and the gaps spread (up to 4000/15 = 267 s)."""
    points = square(0, 0, 1000)
    paced = Engine(space_of(points, [0, 2], [10.0, 15.0]), make_policy("cyclic_paced"), check_choices=True)
    paced.run(20_000)
    gaps = steady_gaps(paced)
    assert max(gaps) == pytest.approx(200.0, abs=1e-6)
    plain = Engine(space_of(points, [0, 2], [10.0, 15.0]), make_policy("cyclic"), check_choices=True)
    plain.run(20_000)
    assert max(steady_gaps(plain)) > 200.0 + 1.0


def test_a_much_faster_member_flies_unpaced() -> None:
    """10 and 30 m/s: pacing would give 200 s, the fast one alone 4000/30 = 133 s, so both fly at full speed."""
    engine = Engine(space_of(square(0, 0, 1000), [0, 2], [10.0, 30.0]), make_policy("cyclic_paced"),
                    check_choices=True)
    engine.run(20_000)
    assert max(steady_gaps(engine)) <= 4000 / 30 + 1e-6


def two_squares_losing_u2(learning: LearningSettings | None = None) -> World:
    """A geographic world: two 400 m squares of targets 6 km apart, u-1 and u-2 one at each; u-2 leaves
    at 5000 s (a timed event)."""
    terrain = default_terrain()
    cx, cy = terrain.width_m / 2, terrain.height_m / 2

    def lonlat(x: float, y: float) -> tuple[float, float]:
        lon, lat = terrain.to_lonlat(cx + x, cy + y)
        return float(lon), float(lat)

    pts = square(-3000, 0, 400) + square(3000, 0, 400)
    scenario = Scenario(settings=Settings(simulation=SimulationSettings(horizon_s=1e5),
                                          learning=learning or LearningSettings(),
                                          events=(Event(at_s=5000.0, remove="u-2"),)),
                        targets=tuple(Target(f"t{i}", lonlat(*p)) for i, p in enumerate(pts)),
                        uavs=(Uav("u-1", lonlat(-3000, 0)), Uav("u-2", lonlat(3000, 0))))
    return build_world(scenario, terrain)


def test_losing_a_uav_mid_run_replans_and_keeps_every_target() -> None:
    """u-2 leaves at 5000 s; u-1 alone then covers both clusters."""
    engine = Engine(two_squares_losing_u2(), make_policy("teams"), check_choices=True)
    engine.run(4000)
    assert len({len(g.uavs) for g in engine.policy.plan.groups}) == 1 and len(engine.policy.plan.groups) == 2
    engine.run(60_000)
    assert list(engine.space.uavs) == ["u-1"]
    assert len(engine.policy.plan.groups) == 1
    s = engine.ledger.summary(engine.time_s, steady_from_s=40_000).steady
    assert s is not None and set(s.per_target) == {f"t{i}" for i in range(8)}
    assert all(st.visits >= 5 for st in s.per_target.values())


def test_learner_tries_its_candidates_and_keeps_the_best_measured() -> None:
    from colmas_app.policies.team_learner import TeamLearner

    learner = TeamLearner("worst")
    engine = Engine(space_of(CLUSTERS, [0, 7], [10.0, 20.0]), learner, check_choices=True)
    engine.run(40_000)
    assert learner.trial == -1 and len(learner.measured) == len(learner.candidates) >= 2
    # the trials measured the hand-computed optimum (40 s) for the planner's best, and it is flown
    assert min(learner.measured) == pytest.approx(40.0, abs=1e-6)
    assert plan_value(learner.plan, np.ones(8), "worst")[0] == pytest.approx(40.0)
    assert learner.model_error == pytest.approx(1.0, abs=1e-6)
    assert max(steady_gaps(engine)) == pytest.approx(40.0, abs=1e-6)
    # the closed form proved right, so a change is answered without new trials
    learner.world_changed(engine.ctx)
    assert len(learner.candidates) == 1 and learner.trial == -1


def test_a_priority_change_event_moves_the_spare_uav() -> None:
    """weighted, three UAVs on the two far squares (A side 400 m, B side 800 m): with equal priorities the
    spare UAV helps on B; at 8000 s an event raises A's targets to priority 10 and it moves to A."""
    from dataclasses import replace

    terrain = default_terrain()
    cx, cy = terrain.width_m / 2, terrain.height_m / 2

    def lonlat(x: float, y: float) -> tuple[float, float]:
        lon, lat = terrain.to_lonlat(cx + x, cy + y)
        return float(lon), float(lat)

    pts = square(-4000, 0, 400) + square(3000, 0, 800)
    targets = tuple(Target(f"t{i}", lonlat(*p)) for i, p in enumerate(pts))
    raised = tuple(Event(at_s=8000.0, add=replace(t, priority=10.0)) for t in targets[:4])
    scenario = Scenario(settings=Settings(simulation=SimulationSettings(horizon_s=1e5), events=raised,
                                          learning=LearningSettings(objective="weighted")),
                        targets=targets, uavs=tuple(Uav(f"u-{k}", lonlat(0, 0)) for k in range(3)))
    world = build_world(scenario, terrain)
    policy = make_policy("teams", scenario.settings.learning)
    engine = Engine(world, policy, check_choices=True)

    def team_on_a() -> int:  # the UAVs flying A's targets (two on A may share its tour or fly a half each)
        return sum(len(g.uavs) for g in engine.policy.plan.groups if set(g.order) & {0, 1, 2, 3})

    engine.run(7000)
    assert team_on_a() == 1
    engine.run(9000)
    assert team_on_a() == 2


def test_plans_tied_on_the_objective_are_ranked_by_the_tie_break() -> None:
    # exp2 (2 UAVs, 4 targets): a pair each, or the four shared, give the same average idleness, 181.12 s, up to
    # 3e-6 s of float noise; the first in the list used to be flown, with a worst idleness of 402 s. Tied within
    # 1e-7 the worst idleness decides: the shared tour, 362 s
    from pathlib import Path

    from colmas_app.world.load import open_scenario

    _, world = open_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "exp2_2uavs_4targets.geojson")
    cost = world.cost_matrix()
    speeds = {u: s.speed_mps for u, s in world.uavs.items()}
    plans = candidate_plans(cost, range(len(world.target_ids)), list(world.uavs), speeds)
    values = [plan_value(p, np.ones(4), "average") for p in plans]
    assert len(plans) == 2 and values[0][0] == pytest.approx(values[1][0], rel=1e-7)
    assert len(plans[0].groups) == 1 and values[0][1] == pytest.approx(362.2, abs=0.1)
    assert values[1][1] == pytest.approx(402.0, abs=0.1)


def test_the_best_plan_is_refined_again_until_that_no_longer_improves_it(monkeypatch: pytest.MonkeyPatch) -> None:
    # the benchmarks' mixed-speed layout, seed 2 (5 UAVs at 15/25/40 m/s, 50 targets): one pass of moves and re-dealing left a
    # plan that one more pass from its solved tours improves by 5 % (closed form 269.94 s → 256.43 s; flown by the
    # learner 270.0 s → 256.5 s average idleness)
    from colmas_app.policies import team_plans
    from tests.benchmark_modules import benchmark_module

    layouts = benchmark_module("layouts")
    world = build_world(layouts.layout("mixed", 2), check=False)
    cost = world.cost_matrix()
    speeds = {u: s.speed_mps for u, s in world.uavs.items()}
    ones = np.ones(len(world.target_ids))

    def best(**options: object) -> float:
        return plan_value(candidate_plans(cost, range(len(ones)), list(world.uavs), speeds, **options)[0],
                          ones, "average")[0]

    monkeypatch.setattr(team_plans, "_KICKS", 0)  # the repeats alone (the kicks find this plan too)
    repeated = best()
    monkeypatch.setattr(team_plans, "_REPEATS", 0)
    once = best()
    assert repeated < 0.97 * once
    # a fixed point: refined again from its own groups, the plan the planner gives is not improved
    monkeypatch.setattr(team_plans, "_REPEATS", 4)
    plan = candidate_plans(cost, range(len(ones)), list(world.uavs), speeds)[0]
    again = best(start=[(g.order, g.uavs) for g in plan.groups])
    assert again == pytest.approx(repeated, rel=1e-9)
    # the kicks (targets moved at random, refined again) go further here: 247.8 s; the same under the same seed
    monkeypatch.setattr(team_plans, "_KICKS", 8)
    kicked = best()
    assert kicked < 0.98 * repeated and kicked == best()
    assert best(seed=1) <= repeated


def test_kicks_never_leave_a_plan_worse_and_keep_every_target_once() -> None:
    # 40 random points, 4 UAVs at two speeds: whatever the kicks move, the plan returned is no worse than the one
    # kicked, and covers every target exactly once
    from colmas_app.policies import team_plans

    rng = np.random.default_rng(7)
    cost = cost_of([tuple(p) for p in rng.uniform(0, 5000, (40, 2)).tolist()])
    speeds = {"a": 10.0, "b": 10.0, "c": 25.0, "d": 25.0}
    plans = candidate_plans(cost, range(40), list(speeds), speeds)
    for plan in plans:
        assert sorted(t for g in plan.groups for t in g.order) == list(range(40))
    prob = team_plans._Problem(cost, list(range(40)), list(speeds), speeds, {}, np.ones(40), "average", 0)
    for plan in plans:
        kicked = prob.kicked(plan, np.random.default_rng(3))
        assert plan_value(kicked, np.ones(40), "average") <= plan_value(plan, np.ones(40), "average")
        assert sorted(t for g in kicked.groups for t in g.order) == list(range(40))


def test_the_best_plan_is_never_worse_than_either_extreme_shape_planned_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    # the benchmarks' mixed-speed layout, seed 4, objective worst: the search over every group count refined only
    # the best three counts after cutting and kicked them from one random stream, and returned a plan of 4 groups
    # with a worst gap of 581.5 s, where one tour per UAV searched alone (partition_time) gives 524.8 s. Both extreme
    # shapes are now searched alone too (and remembered: asked again, the same plan comes back without a search)
    from colmas_app.policies import team_plans
    from tests.benchmark_modules import benchmark_module

    layouts = benchmark_module("layouts")
    world = build_world(layouts.layout("mixed", 4, objective="worst"), check=False)
    cost = world.cost_matrix()
    speeds = {u: s.speed_mps for u, s in world.uavs.items()}
    ones = np.ones(len(world.target_ids))
    uavs = list(world.uavs)
    seed = 3166742020  # the teams policy's seed in that run

    def value(**options: object) -> float:
        plans = candidate_plans(cost, range(len(ones)), uavs, speeds, objective="worst", seed=seed, **options)
        return plan_value(plans[0], ones, "worst")[0]

    best, shared, own = value(), value(group_counts=[1]), value(group_counts=[len(uavs)])
    assert own == pytest.approx(524.8, abs=0.1) and best == pytest.approx(own)
    assert best <= shared
    calls: list[object] = []
    real = team_plans._search
    monkeypatch.setattr(team_plans, "_search", lambda *a, **k: calls.append(k.get("group_counts")) or real(*a, **k))
    assert value(group_counts=[len(uavs)]) == own and calls == []
