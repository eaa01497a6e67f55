"""Baseline strategies on tiny instances with hand-known optima, constraints, determinism and the registry."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from colmas_app.engine.engine import Engine, Visit
from colmas_app.errors import ColmasError
from colmas_app.evaluation.idleness import IdlenessSummary
from colmas_app.graphs import PatrolGraph, build_graph
from colmas_app.graphs.maps import load_map
from colmas_app.graphs.space import GraphSpace, graph_space
from colmas_app.policies.base import PatrolContext, UavConstraints
from colmas_app.policies.baselines import (
    CyclicPolicy,
    HpccPolicy,
    NearestPolicy,
    PartitionPolicy,
    ReactivePolicy,
)
from colmas_app.policies.registry import BASELINES, STRATEGIES, check_strategy, make_policy
from colmas_app.policies.tours import Tour, TourFollower, split_tour
from colmas_app.scenario.model import Constraint
from colmas_app.world.world import UavSpec

SPEED = 10.0


def euclidean_space(points: list[tuple[float, float]], starts: list[int], *, speed: float = SPEED,
                    constraints: tuple[Constraint, ...] = ()) -> GraphSpace:
    """Free flight between points (a complete graph with straight-line lengths), UAVs u-1.. at ``starts``."""
    ids = [f"t{i}" for i in range(len(points))]
    edges = [(ids[i], ids[j], math.dist(points[i], points[j])) for i, j in itertools.combinations(range(len(ids)), 2)]
    graph = build_graph("points", ids, edges, positions=dict(zip(ids, points, strict=True)))
    uavs = {f"u-{k + 1}": UavSpec(f"u-{k + 1}", points[s], speed, 0.0, 0.0, "#000000") for k, s in enumerate(starts)}
    return GraphSpace(graph, uavs, start_nodes={u: ids[s] for u, s in zip(uavs, starts, strict=True)},
                      constraints=constraints)


def run(space: GraphSpace, strategy: str, horizon_s: float, *, seed: int = 0) -> Engine:
    engine = Engine(space, make_policy(strategy), seed=seed, check_choices=True)
    engine.run(horizon_s)
    return engine


def steady(engine: Engine, fraction: float = 0.5) -> IdlenessSummary:
    s = engine.ledger.summary(engine.time_s, steady_from_s=fraction * engine.time_s).steady
    assert s is not None
    return s


SQUARE = [(0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0)]


@pytest.mark.parametrize("strategy", ["cyclic", "partition"])
def test_square_one_uav_period_is_perimeter_over_speed(strategy: str) -> None:
    e = run(euclidean_space(SQUARE, [0]), strategy, 20_000)
    s = steady(e)
    assert s.worst_idleness_s == pytest.approx(4000.0 / SPEED, rel=1e-9)
    assert s.average_idleness_s == pytest.approx(4000.0 / SPEED / 2, rel=1e-9)


@pytest.mark.parametrize("starts", [[0, 0], [0, 2], [3, 3]])
def test_square_two_uavs_cyclic_halves_the_period(starts: list[int]) -> None:
    e = run(euclidean_space(SQUARE, starts), "cyclic", 20_000)
    assert steady(e).worst_idleness_s == pytest.approx(2000.0 / SPEED, rel=1e-9)


@pytest.mark.parametrize("starts", [[0, 1], [1, 0], [0, 3]])
def test_square_adjacent_starts_are_spaced_exactly(starts: list[int]) -> None:
    # from adjacent corners no entry route shifts the phases by exactly half a lap: the second UAV loiters
    e = run(euclidean_space(SQUARE, starts), "cyclic", 20_000)
    assert steady(e).worst_idleness_s == pytest.approx(2000.0 / SPEED, rel=1e-9)


LINE = [(100.0 * i, 0.0) for i in range(5)]


def test_line_one_uav_sweeps_end_to_end() -> None:
    # the best closed walk is there and back (800 m); every target is on it once
    for strategy in ("cyclic", "partition"):
        s = steady(run(euclidean_space(LINE, [2]), strategy, 20_000))
        assert s.worst_idleness_s == pytest.approx(800.0 / SPEED, rel=1e-9), strategy


def test_line_two_uavs_optimum() -> None:
    # two UAVs on five points 100 m apart: no plan beats a worst idleness of 400 m / v
    for strategy in ("cyclic", "partition"):
        s = steady(run(euclidean_space(LINE, [0, 4]), strategy, 20_000))
        assert s.worst_idleness_s == pytest.approx(400.0 / SPEED, rel=1e-9), strategy


def test_nearest_ping_pongs_and_abandons_targets() -> None:
    e = run(euclidean_space(LINE, [0]), "nearest", 5_000)
    assert {v.target for v in e.visits} == {"t0", "t1"}
    assert steady(e).worst_idleness_s == pytest.approx(5_000.0)


CLUSTERS = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0),
            (10_000.0, 0.0), (10_100.0, 0.0), (10_100.0, 100.0), (10_000.0, 100.0)]


@pytest.mark.parametrize("starts", [[6, 1], [1, 6]])
def test_two_far_clusters_partition_beats_cyclic_and_stays_home(starts: list[int]) -> None:
    part = run(euclidean_space(CLUSTERS, starts), "partition", 50_000)
    cyc = run(euclidean_space(CLUSTERS, starts), "cyclic", 50_000)
    sp, sc = steady(part), steady(cyc)
    assert sp.worst_idleness_s == pytest.approx(400.0 / SPEED, rel=1e-9)
    assert sc.worst_idleness_s > 20 * sp.worst_idleness_s
    assert sp.average_idleness_s < sc.average_idleness_s
    late = [v for v in part.visits if v.time_s > 25_000]
    # each UAV patrols the cluster it starts in (t0..t3 near the origin, t4..t7 10 km away)
    home = {0: {"t0", "t1", "t2", "t3"}, 1: {"t4", "t5", "t6", "t7"}}
    for k, s in enumerate(starts):
        assert {v.target for v in late if v.uav == f"u-{k + 1}"} == home[s // 4]
    assert all(v.target in home[starts[int(v.uav[-1]) - 1] // 4] for v in part.visits)


def ring_graph(lengths: list[float]) -> PatrolGraph:
    ids = [f"n{i}" for i in range(len(lengths))]
    return build_graph("ring", ids, [(ids[i], ids[(i + 1) % len(ids)], w) for i, w in enumerate(lengths)])


@pytest.mark.parametrize("n", [1, 2, 3])
def test_cyclic_on_ring_is_exactly_l_over_n(n: int) -> None:
    """All UAVs take off from one node and the strategy spaces them evenly in time by their entries.

    (A UAV cannot wait, so only detours shift its phase: on a ring whose edge lengths share a common
    factor the reachable phases are a lattice, and starts must be compatible with it; a common base is.)
    """
    lengths = [1.0, 2.0, 3.0] * 4
    graph = ring_graph(lengths)
    layout = graph.layout()
    total = sum(lengths)
    for start in ("n0", "n5"):
        uavs = {f"u-{k}": UavSpec(f"u-{k}", layout[start], 1.0, 0.0, 0.0, "#000000") for k in range(n)}
        space = GraphSpace(graph, uavs, start_nodes={u: start for u in uavs})
        s = steady(run(space, "cyclic", 1008.0))  # 42 laps: the steady window holds whole periods
        assert s.worst_idleness_s == pytest.approx(total / n, rel=1e-6)
        assert s.average_idleness_s == pytest.approx(total / n / 2, rel=1e-6)


@pytest.mark.parametrize("n", [1, 5, 10])
def test_cyclic_on_simpatrol_map_a(n: int) -> None:
    space = graph_space(load_map("map_a"), n, seed=0)
    s = steady(run(space, "cyclic", 3000.0))
    assert s.worst_idleness_s == pytest.approx(304.3 / n, rel=0.02)


# ---------------------------------------------------------------------------------------- constraints
HEX = [(1000.0 * math.cos(a), 1000.0 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 7)[:-1]]
HEX_CONSTRAINTS = (
    Constraint("c-1", "no_flight_target", "u-1", target="t3"),
    Constraint("c-2", "no_flight_path", "u-2", from_target="t0", to_target="t1"),
    Constraint("c-3", "no_flight_path", "u-2", from_target="t2", to_target="t3"),
    Constraint("c-4", "desired_path", "u-1", from_target="t1", to_target="t4"),
)


def pairs(visits: list[Visit], uav: str) -> list[tuple[str, str]]:
    mine = [v.target for v in visits if v.uav == uav]
    return list(zip(mine, mine[1:], strict=False))


@pytest.mark.parametrize("strategy", BASELINES)
def test_every_baseline_honours_the_constraints(strategy: str) -> None:
    space = euclidean_space(HEX, [0, 3], constraints=HEX_CONSTRAINTS)
    e = run(space, strategy, 20_000)
    assert "t3" not in {v.target for v in e.visits if v.uav == "u-1"}
    assert not {("t0", "t1"), ("t2", "t3")} & set(pairs(e.visits, "u-2"))
    u1 = pairs(e.visits, "u-1")
    assert all(b == "t4" for a, b in u1 if a == "t1")
    if strategy in ("cyclic", "partition", "hpcc", "reactive"):
        late = {v.target for v in e.visits if v.time_s > 10_000}
        assert late == {f"t{i}" for i in range(6)}, "a covering strategy left a target unvisited"


def test_constraints_shape_the_single_uav_tour() -> None:
    # one UAV, the link t0-t1 forbidden: the tour avoids it and the UAV still sees every target each lap
    forbid = (Constraint("c-1", "no_flight_path", "u-1", from_target="t0", to_target="t1"),
              Constraint("c-2", "no_flight_path", "u-1", from_target="t1", to_target="t0"))
    e = run(euclidean_space(HEX, [2], constraints=forbid), "cyclic", 20_000)
    s = steady(e)
    assert len(s.per_target) == 6 and all(t.visits > 0 for t in s.per_target.values())
    assert not {("t0", "t1"), ("t1", "t0")} & set(pairs(e.visits, "u-1"))


def test_desired_path_against_the_tour_does_not_bounce() -> None:
    # tour 0..5; "from t1 go to t0" runs backwards: the UAV detours to t0 and resumes at t2
    ids = [f"t{i}" for i in range(6)]
    cost = np.array([[min(abs(i - j), 6 - abs(i - j)) for j in range(6)] for i in range(6)], dtype=float)
    ctx = PatrolContext(0.0, ids, cost, np.zeros(6), ["u"], {"u": 1.0}, {"u": None},
                        {"u": UavConstraints(desired={"t1": ["t0"]})})
    follower = TourFollower(Tour.of(range(6), cost), place=0, expected=None)
    follower.expected = 1
    walk = []
    at = "t0"
    for _ in range(10):
        nxt = ids[follower.next_stop(ctx, "u", at)]
        follower.arrived(ctx.index[nxt])
        walk.append(nxt)
        at = nxt
    assert walk[:6] == ["t1", "t0", "t2", "t3", "t4", "t5"]


def test_split_tour_cuts_between_clusters() -> None:
    pts = np.array(CLUSTERS)
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    pieces = split_tour(Tour.of([0, 1, 2, 3, 4, 5, 6, 7], cost), cost, 2)
    assert sorted(sorted(p) for p in pieces) == [[0, 1, 2, 3], [4, 5, 6, 7]]


def test_world_change_rederives_the_tour() -> None:
    ids = ["a", "b", "c", "d"]
    pts = np.array(SQUARE)
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    ctx = PatrolContext(0.0, ids, cost.copy(), np.zeros(4), ["u"], {"u": 1.0}, {"u": None}, {})
    ctx.start_cost_m["u"] = cost[0].copy()
    policy = CyclicPolicy()
    policy.reset(ctx, np.random.SeedSequence(0))
    assert policy.tour.length_m == pytest.approx(4000.0)
    walled = cost.copy()
    walled[0, 1] = walled[1, 0] = 5000.0  # a zone appears between a and b
    changed = PatrolContext(10.0, ids, walled, np.zeros(4), ["u"], {"u": 1.0}, {"u": "b"}, {}, version=2)
    policy.world_changed(changed)
    order = list(policy.tour.order)
    links = {frozenset((order[k], order[(k + 1) % 4])) for k in range(4)}
    assert frozenset((0, 1)) not in links
    assert policy.choose("u", "b", changed) in ids


def _two_clusters_partitioned(speeds: dict[str, float]) -> tuple[PatrolContext, PartitionPolicy]:
    """The two far squares, UAV a starting in the second (at t5) and b in the first (at t2), ``partition`` reset."""
    pts = np.array(CLUSTERS)
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    ids = [f"t{i}" for i in range(8)]
    ctx = PatrolContext(0.0, ids, cost, np.zeros(8), ["a", "b"], speeds, {"a": None, "b": None}, {})
    ctx.start_cost_m.update({"a": cost[5].copy(), "b": cost[2].copy()})
    policy = PartitionPolicy()
    policy.reset(ctx, np.random.SeedSequence(0))
    return ctx, policy


def test_partition_assigns_each_uav_its_nearest_piece() -> None:
    _, policy = _two_clusters_partitioned({"a": 1.0, "b": 1.0})
    assert sorted(policy.pieces["a"]) == [4, 5, 6, 7]
    assert sorted(policy.pieces["b"]) == [0, 1, 2, 3]


def test_partition_plan_is_the_plan_the_partition_baseline_flies() -> None:
    # the planned learner tries it under ``worst`` while targets move: each UAV its piece's tour, 400 m round a 100 m
    # square, at its own speed
    from colmas_app.policies.tour_baselines import partition_plan

    ctx, policy = _two_clusters_partitioned({"a": 20.0, "b": 30.0})
    plan = partition_plan(ctx, policy.seed)
    assert {g.uavs: sorted(g.order) for g in plan.groups} == {("a",): [4, 5, 6, 7], ("b",): [0, 1, 2, 3]}
    for g in plan.groups:
        assert g.order == policy.followers[g.uavs[0]].tour.order
        assert g.length_m == pytest.approx(400.0) and g.pace_mps == g.top_mps == ctx.speed_mps[g.uavs[0]]


def test_nearest_from_start_and_ties() -> None:
    ids = ["a", "b", "c"]
    cost = np.array([[0, 1, 1], [1, 0, 2], [1, 2, 0]], dtype=float)
    ctx = PatrolContext(0.0, ids, cost, np.zeros(3), ["u"], {"u": 1.0}, {"u": None}, {})
    ctx.start_cost_m["u"] = np.array([5.0, 3.0, 3.0])
    policy = NearestPolicy()
    assert policy.choose("u", None, ctx) == "b"
    assert policy.choose("u", "a", ctx) == "b"
    ctx.constraints["u"] = UavConstraints(no_targets={"b"})
    assert policy.choose("u", "a", ctx) == "c"


def line_context(m: int, uavs: list[str]) -> PatrolContext:
    ids = [f"t{i}" for i in range(m)]
    cost = np.abs(np.subtract.outer(np.arange(m), np.arange(m))).astype(float) * 100.0
    return PatrolContext(0.0, ids, cost, np.zeros(m), uavs, {u: 1.0 for u in uavs}, {u: None for u in uavs}, {})


def test_reactive_goes_to_the_neighbour_it_saw_longest_ago() -> None:
    ctx = line_context(5, ["u"])
    policy = ReactivePolicy(k=2)
    policy.reset(ctx, np.random.SeedSequence(0))
    ctx.time_s = 10.0
    assert policy.choose("u", "t2", ctx) == "t1"  # neighbours t1, t3 never seen: the nearer-first tie
    ctx.time_s = 20.0
    assert policy.choose("u", "t1", ctx) == "t0"  # t2 seen at 10 s, t0 never
    ctx.time_s = 30.0
    ctx.last_visit_s[:] = 30.0  # the shared idleness does not matter: its own memory does
    assert policy.choose("u", "t0", ctx) == "t2"  # t1 seen at 20 s, t2 at 10 s


def test_hpcc_coordinates_goals_and_routes_through_idle_targets() -> None:
    ctx = line_context(7, ["a", "b"])
    ctx.time_s = 100.0
    ctx.last_visit_s[:] = [0.0, 90.0, 90.0, 100.0, 90.0, 90.0, 0.0]
    policy = HpccPolicy()
    policy.reset(ctx, np.random.SeedSequence(0))
    first = policy.choose("a", "t3", ctx)
    ctx.heading["a"] = first
    second = policy.choose("b", "t3", ctx)
    assert {policy.goals["a"], policy.goals["b"]} == {"t0", "t6"}  # the two stale ends, one each
    assert first in {"t2", "t4"} and second in {"t2", "t4"} and first != second  # on the way, one step


# ---------------------------------------------------------------------------------------- determinism, registry
@pytest.mark.parametrize("strategy", BASELINES)
def test_same_seed_same_run(strategy: str) -> None:
    a = run(euclidean_space(CLUSTERS, [0, 5]), strategy, 5_000, seed=3)
    b = run(euclidean_space(CLUSTERS, [0, 5]), strategy, 5_000, seed=3)
    assert a.visits == b.visits


def test_random_depends_on_the_seed() -> None:
    a = run(euclidean_space(CLUSTERS, [0, 5]), "random", 5_000, seed=1)
    b = run(euclidean_space(CLUSTERS, [0, 5]), "random", 5_000, seed=2)
    assert a.visits != b.visits


def test_unknown_strategy_lists_the_valid_names() -> None:
    with pytest.raises(ColmasError) as err:
        make_policy("cylic")
    text = str(err.value)
    assert all(name in text for name in STRATEGIES)
    assert "Did you mean 'cyclic'" in text
    with pytest.raises(ColmasError):
        check_strategy("")


def test_registry_makes_every_baseline() -> None:
    for name in BASELINES:
        assert make_policy(name).name == name
