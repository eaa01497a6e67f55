"""The learner: constraint semantics, Q updates against the formulas, determinism, world changes, and
short engine runs that must settle on a pattern (plus the fixed-cycle plans that judge patterns)."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.engine.rewards import ColmasReward, TeamReward, Transition
from colmas_app.experiments.plans import (
    FixedCyclePolicy,
    cover_targets,
    cyclic_reference_s,
    evaluate_patterns,
)
from colmas_app.graphs import build_graph
from colmas_app.graphs.space import GraphSpace
from colmas_app.policies.base import PatrolContext, Policy, UavConstraints
from colmas_app.policies.qlearning import (
    TERRITORY_WEIGHT,
    TRAVEL_WEIGHT,
    QLearningPolicy,
    reward_scales,
)
from colmas_app.policies.registry import make_policy
from colmas_app.scenario import scenario_from_dict
from colmas_app.scenario.model import (
    ExplorationSettings,
    LearningSettings,
)
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world
from colmas_app.world.world import UavSpec
from tests.policies.test_candidates import context_of

GREEDY = ExplorationSettings(rule="greedy")


def drive(policy: Policy, ctx: PatrolContext, decisions: int, *, seed: int = 0) -> list[tuple[str, str | None, str]]:
    """A lean event loop over ``ctx`` (straight legs at each UAV's speed): (uav, at, choice) per decision."""
    policy.reset(ctx, np.random.SeedSequence(seed))
    heap: list[tuple[float, int, str]] = []
    log: list[tuple[str, str | None, str]] = []
    value = area = now = 0.0
    m = len(ctx.target_ids)

    def decide(k: int, uav: str, at: str | None, leg_from: np.ndarray) -> None:
        ctx.heading[uav] = None
        target = policy.choose(uav, at, ctx)
        assert ctx.allowed_next(uav, at)[ctx.index[target]], (uav, at, target)
        log.append((uav, at, target))
        ctx.heading[uav] = target
        heapq.heappush(heap, (ctx.time_s + leg_from[ctx.index[target]] / ctx.speed_mps[uav], k, target))

    for k, u in enumerate(ctx.uav_ids):
        decide(k, u, None, ctx.start_cost_m[u])
    while len(log) < decisions:
        t, k, target = heapq.heappop(heap)
        i = ctx.index[target]
        area += value * (t - now) + 0.5 * m * (t - now) ** 2
        value += m * (t - now) - (t - ctx.last_visit_s[i])
        now = ctx.time_s = t
        ctx.last_visit_s[i] = t
        ctx.idleness_integral = area
        decide(k, ctx.uav_ids[k], target, ctx.cost_m[i])
    return log


def random_context(m: int, n: int, seed: int, **kw: object) -> PatrolContext:
    rng = np.random.default_rng(seed)
    return context_of(rng.uniform(0, 10_000, (m, 2)), n, starts=rng.uniform(0, 10_000, (n, 2)), **kw)  # type: ignore[arg-type]


def all_policies() -> list[Policy]:
    return [QLearningPolicy(), QLearningPolicy(LearningSettings(learner="paper")),
            QLearningPolicy(LearningSettings(exploration=ExplorationSettings(rule="epsilon_greedy")),
                            candidates="nearest")]


@pytest.mark.parametrize("policy", all_policies(), ids=lambda p: p.name)
def test_constraints_hold_in_every_decision(policy: Policy) -> None:
    constraints = {
        "u0": UavConstraints(no_targets={"t2"}, no_paths={("t0", "t1"), ("t1", "t0")}),
        "u1": UavConstraints(desired={"t0": ["t5"], "t1": ["t3", "t4"]}),
        "u2": UavConstraints(),
    }
    ctx = random_context(12, 3, 5, constraints=constraints)
    log = drive(policy, ctx, 3000)
    mine = {u: [(a, b) for w, a, b in log if w == u] for u in ctx.uav_ids}
    assert all(b != "t2" for _, b in mine["u0"])
    assert all((a, b) not in {("t0", "t1"), ("t1", "t0")} for a, b in mine["u0"])
    assert all(b == "t5" for a, b in mine["u1"] if a == "t0")
    assert all(b in ("t3", "t4") for a, b in mine["u1"] if a == "t1")
    for _ in range(20):  # arriving at a target with desired paths out of it, whatever the learner's state
        assert policy.choose("u1", "t0", ctx) == "t5"
        assert policy.choose("u1", "t1", ctx) in ("t3", "t4")
        assert policy.choose("u0", "t0", ctx) not in ("t1", "t2")
    visited = {b for _, _, b in log}
    assert visited == set(ctx.target_ids)


@pytest.mark.parametrize("learner", ["colmas", "paper"])
def test_constraints_through_the_engine(small_doc: dict[str, object], learner: str) -> None:
    world = build_world(scenario_from_dict(small_doc), default_terrain())
    engine = Engine(world, QLearningPolicy(LearningSettings(learner=learner)), check_choices=True)  # type: ignore[arg-type]
    engine.run(40_000)
    u2 = [v.target for v in engine.visits if v.uav == "u-2"]
    assert u2 and "t-1" not in u2
    assert all(not (a == "t-3" and b == "t-4") for a, b in itertools.pairwise(u2))
    u1 = [v.target for v in engine.visits if v.uav == "u-1"]
    assert any(a == "t-1" for a in u1[:-1])
    assert all(b == "t-2" for a, b in itertools.pairwise(u1) if a == "t-1")


def three_targets() -> PatrolContext:
    return context_of(np.array([[0, 0], [1000, 0], [0, 2000]], dtype=float))


def test_paper_update_is_the_formula() -> None:
    alpha, gamma, q_init = 0.5, 0.9, 1.0
    policy = QLearningPolicy(LearningSettings(learner="paper", alpha=alpha, gamma=gamma, initial_q=q_init,
                                              exploration=GREEDY), candidates="nearest")
    ctx = three_targets()
    policy.reset(ctx, np.random.SeedSequence(0))
    assert policy.choose("u0", None, ctx) == "t0"
    ctx.time_s, ctx.idleness_integral = 40.0, 120.0
    first = policy.choose("u0", "t0", ctx)
    assert first == "t1"  # greedy ties go to the nearest candidate
    ctx.time_s, ctx.idleness_integral = 80.0, 4920.0
    idle_s, leg_s = reward_scales(ctx)
    scale = 3 * 0.5 * idle_s * leg_s / ctx.horizon_s
    r = -((4920.0 - 120.0) / ctx.horizon_s) / scale
    team = TeamReward()
    team.reset(ctx)  # the environment's reward object computes the paper's formula
    ctx.rewards["u0"] = team(Transition("u0", 0, 1, 80.0, 80.0, False, 40.0, 4920.0 - 120.0), ctx)
    assert ctx.rewards["u0"] == pytest.approx(r)
    policy.choose("u0", first, ctx)
    q0 = q_init / (1 - gamma)
    expected = (1 - alpha) * q0 + alpha * (r + gamma * q0)
    assert policy.table("u0")[("t0",)] == pytest.approx([expected, q0])
    assert policy.table("u0")[("t1",)] == pytest.approx([q0, q0])


def test_colmas_update_is_the_formula() -> None:
    alpha, gamma = 0.5, 0.5
    policy = QLearningPolicy(LearningSettings(alpha=alpha, gamma=gamma, exploration=GREEDY), candidates="nearest")
    ctx = three_targets()
    policy.reset(ctx, np.random.SeedSequence(0))
    assert policy.choose("u0", None, ctx) == "t0"
    inv = 1.0 / reward_scales(ctx)[0]
    legs = ctx.cost_m / 25.0
    b, k = TERRITORY_WEIGHT, TRAVEL_WEIGHT * 3 / 1  # κ = TRAVEL_WEIGHT · M/n
    ctx.time_s = 100.0
    assert policy.choose("u0", "t0", ctx) == "t1"  # h(t1) = 100 − k·40 beats h(t2) = 100 − k·80 (never visited: weight 1)
    h_prev = (100.0 - k * legs[0, 1]) * inv
    ctx.time_s = 140.0
    r = (140.0 - legs[0, 1] - k * legs[0, 1]) * inv  # found 140 s, not own
    colmas = ColmasReward()
    colmas.reset(ctx)
    ctx.rewards["u0"] = colmas(Transition("u0", 0, 1, 140.0, 140.0, False, float(legs[0, 1]), 0.0), ctx)
    assert ctx.rewards["u0"] == pytest.approx(r)
    assert policy.choose("u0", "t1", ctx) == "t0"  # t0 is now this UAV's own: weight 1 + b
    h_t0 = ((1 + b) * (140.0 - 100.0) - k * legs[1, 0]) * inv
    h_t2 = (140.0 - k * legs[1, 2]) * inv
    expected = alpha * (r + gamma * max(h_t0, h_t2) - h_prev)
    assert policy.table("u0")[("t0",)] == pytest.approx([expected, 0.0])
    assert policy.candidates("u0", "t0") == ("t1", "t2")


@pytest.mark.parametrize("learner", ["colmas", "paper"])
def test_same_seed_same_choices(learner: str) -> None:
    runs = [drive(QLearningPolicy(LearningSettings(learner=learner)), random_context(15, 3, 2), 800, seed=s)  # type: ignore[arg-type]
            for s in (4, 4, 5)]
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_the_colmas_prior_avoids_targets_others_head_to() -> None:
    """Candidates at equal legs, nothing learned yet (Q̃ = 0): the greedy choice is the most idle candidate
    no other UAV heads to, the most idle one when it is free."""
    ctx = context_of(np.array([[0, 0], [1000, 0], [0, 1000], [-1000, 0]], dtype=float), 2)
    rule = QLearningPolicy(LearningSettings(actions=3, exploration=GREEDY), candidates="nearest")
    rule.reset(ctx, np.random.SeedSequence(0))
    ctx.time_s = 500.0
    ctx.last_visit_s[:] = [500.0, 100.0, 300.0, 200.0]
    rule.world_changed(ctx)
    ctx.heading["u1"] = "t1"
    assert rule.choose("u0", "t0", ctx) == "t3"
    ctx.heading["u1"] = None
    assert rule.choose("u0", "t0", ctx) == "t1"


def test_world_change_keeps_what_still_exists_and_explores_again() -> None:
    policy = QLearningPolicy(LearningSettings(exploration=ExplorationSettings(decay=0.99)))
    ctx = random_context(10, 2, 3)
    drive(policy, ctx, 2000)
    before = {u: {key: list(v) for key, v in policy.table(u).items()} for u in ctx.uav_ids}
    cands_before = {u: {key[0]: policy.candidates(u, key[0]) for key in before[u]} for u in ctx.uav_ids}
    keep = [i for i in range(10) if i != 3]
    ids = [ctx.target_ids[i] for i in keep]
    new = PatrolContext(time_s=ctx.time_s, target_ids=ids, cost_m=ctx.cost_m[np.ix_(keep, keep)],
                        last_visit_s=ctx.last_visit_s[keep].copy(), uav_ids=ctx.uav_ids, speed_mps=ctx.speed_mps,
                        heading={u: None for u in ctx.uav_ids}, constraints=ctx.constraints, version=1)
    policy.world_changed(new)
    for u in ctx.uav_ids:
        table = policy.table(u)
        assert ("t3",) not in table
        assert policy.agents[u].explorer.level >= 0.3 * 1.0 - 1e-12
        for key, values in table.items():
            old = dict(zip(cands_before[u][key[0]], before[u][key], strict=True))
            for c, v in zip(policy.candidates(u, key[0]), values, strict=True):
                assert c != "t3"
                if c in old:
                    assert v == old[c]
    new.start_cost_m = {u: ctx.cost_m[keep, 0] for u in ctx.uav_ids}
    log = drive(policy, new, 500)
    assert all(b != "t3" for _, _, b in log)


def test_make_policy_builds_the_learner() -> None:
    # bad learner settings are refused when the scenario is read: tests/scenario/test_hostile_numbers.py
    # (the ``planned`` learner is tests/policies/test_plan_learner.py's)
    assert isinstance(make_policy("qlearning", LearningSettings(learner="colmas")), QLearningPolicy)


# ---------------------------------------------------------------- engine runs and fixed plans

def square_space(side_m: float = 1000.0, speed_mps: float = 10.0, uavs: int = 1) -> GraphSpace:
    pts = [(0.0, 0.0), (side_m, 0.0), (side_m, side_m), (0.0, side_m)]
    ids = [f"t{i}" for i in range(4)]
    edges = [(ids[i], ids[j], math.dist(pts[i], pts[j])) for i, j in itertools.combinations(range(4), 2)]
    graph = build_graph("square", ids, edges, positions=dict(zip(ids, pts, strict=True)))
    specs = {f"u-{k + 1}": UavSpec(f"u-{k + 1}", pts[k], speed_mps, 0.0, 0.0, "#000000") for k in range(uavs)}
    return GraphSpace(graph, specs, start_nodes={u: ids[k] for k, u in enumerate(specs)})


def run_until_converged(engine: Engine, limit_s: float) -> None:
    while engine.time_s < limit_s and not engine.converged():
        engine.run(engine.time_s + 2000.0)


def test_learning_on_1x4_settles_on_the_perimeter() -> None:
    space = square_space()
    engine = Engine(space, QLearningPolicy(), check_choices=True)
    run_until_converged(engine, 300_000)
    assert engine.converged()
    cycle = engine.tracker.pattern("u-1")
    assert cycle is not None and sorted(cycle.targets) == ["t0", "t1", "t2", "t3"]
    assert cycle.targets in {("t0", "t1", "t2", "t3"), ("t0", "t3", "t2", "t1")}
    reference = cyclic_reference_s(space.cost_matrix(), 1, 10.0)
    assert reference == pytest.approx(200.0)
    plan = evaluate_patterns(engine, {"u-1": list(cycle.targets)}).steady
    assert plan is not None and plan.average_idleness_s == pytest.approx(reference, rel=0.02)


def test_learning_on_2x4_patrols_every_target() -> None:
    engine = Engine(square_space(uavs=2), QLearningPolicy(), check_choices=True)
    engine.run(100_000)
    reference = cyclic_reference_s(engine.space.cost_matrix(), 2, 10.0)
    online = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
    assert online is not None and online.average_idleness_s < 1.2 * reference
    assert all(stats.visits > 100 for stats in online.per_target.values())
    assert set(online.visits_by_uav) == {"u-1", "u-2"}


def test_fixed_cycles_join_at_the_nearest_stop_and_keep_the_order() -> None:
    ctx = context_of(np.array([[0, 0], [1000, 0], [1000, 1000], [0, 1000], [500, 500]], dtype=float), 2,
                     starts=np.array([[1000, 900], [0, 0]]))
    plan = FixedCyclePolicy({"u0": ["t0", "t1", "t2", "t3"]})
    log = drive(plan, ctx, 40)
    u0 = [b for u, _, b in log if u == "u0"]
    assert u0[:6] == ["t2", "t3", "t0", "t1", "t2", "t3"]
    u1 = [b for u, _, b in log if u == "u1"]
    assert set(u1) >= {"t4"}  # no cycle: the target unvisited for longest


def test_cover_targets_and_uncovered_plans() -> None:
    cost = np.hypot(*(np.array([[0, 0], [1000, 0], [1000, 1000], [0, 1000]])[:, None, :]
                      - np.array([[0, 0], [1000, 0], [1000, 1000], [0, 1000]])[None, :, :]).transpose(2, 0, 1))
    ids = ["t0", "t1", "t2", "t3"]
    assert cover_targets({"u": ["t0", "t1", "t2"]}, cost, ids) == {"u": ["t0", "t1", "t2", "t3"]}
    assert cover_targets({"u": ["t0", "t1", "t2"]}, cost, ids, {"u": {"t3"}}) == {"u": ["t0", "t1", "t2"]}
    space = square_space()
    covered = evaluate_patterns(lambda: space, {"u-1": ["t0", "t1", "t2"]}, 20_000).steady
    left_out = evaluate_patterns(lambda: square_space(), {"u-1": ["t0", "t1", "t2"]}, 20_000, cover=False).steady
    assert covered is not None and left_out is not None
    assert covered.average_idleness_s == pytest.approx(200.0, rel=0.02)
    assert left_out.per_target["t3"].visits == 0
