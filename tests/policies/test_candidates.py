"""Candidate action graphs: k nearest, tour links, repair to one strongly connected component, per-UAV constraints."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.policies.base import PatrolContext, UavConstraints
from colmas_app.policies.candidates import (
    build_candidates,
    nearest_actions,
    repair,
    strong_components,
    strongly_connected,
    tour_neighbours,
)
from colmas_app.policies.qlearning import shared_tour


def context_of(points: np.ndarray, uavs: int = 1, *, constraints: dict[str, UavConstraints] | None = None,
               speed_mps: float = 25.0, starts: np.ndarray | None = None) -> PatrolContext:
    """A hand-built context: straight-line costs between ``points``, UAVs u0.. (all at ``starts``)."""
    pts = np.asarray(points, dtype=float)
    ids = [f"t{i}" for i in range(len(pts))]
    uids = [f"u{k}" for k in range(uavs)]
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    ctx = PatrolContext(time_s=0.0, target_ids=ids, cost_m=cost, last_visit_s=np.zeros(len(ids)), uav_ids=uids,
                        speed_mps={u: speed_mps for u in uids}, heading={u: None for u in uids},
                        constraints=constraints if constraints is not None else {u: UavConstraints() for u in uids},
                        horizon_s=1e6)
    origin = np.zeros((uavs, 2)) if starts is None else np.asarray(starts, dtype=float)
    for k, u in enumerate(uids):
        ctx.start_cost_m[u] = np.hypot(*(pts - origin[k]).T)
    return ctx


def edges_of(actions: tuple[tuple[int, ...], ...] | list[list[int]], keep: np.ndarray | None = None) -> np.ndarray:
    m = len(actions)
    e = np.zeros((m, m), dtype=bool)
    for i, row in enumerate(actions):
        e[i, list(row)] = True
    if keep is not None:
        e &= keep[:, None] & keep[None, :]
    return e


def connected_on(actions: tuple[tuple[int, ...], ...], keep: np.ndarray) -> bool:
    count, labels = strong_components(edges_of(actions, keep))
    return np.unique(labels[keep]).size == 1


TWO_CLUSTERS = np.array([[0, 0], [1, 0], [0, 1], [100, 0], [101, 0], [100, 1]], dtype=float)


def test_repair_joins_two_clusters_with_their_cheapest_links() -> None:
    ctx = context_of(TWO_CLUSTERS)
    allowed = ~np.eye(6, dtype=bool)
    actions = nearest_actions(ctx.cost_m, allowed, 2)
    assert actions[0] == [1, 2] and actions[3] == [4, 5]
    assert strong_components(edges_of(actions))[0] == 2
    added = repair(ctx.cost_m, actions, allowed, np.ones(6, dtype=bool))
    assert added == 2
    assert 3 in actions[1] and 1 in actions[3]  # (1, 0) ↔ (100, 0): the closest pair, both ways
    assert strong_components(edges_of(actions))[0] == 1


def test_built_sets_are_sorted_cheapest_first_and_never_offer_the_current_target() -> None:
    ctx = context_of(TWO_CLUSTERS)
    sets = build_candidates(ctx, "u0", 2, mode="nearest")
    for i, row in enumerate(sets.actions):
        assert i not in row
        costs = [ctx.cost_m[i, j] for j in row]
        assert costs == sorted(costs)
    assert sets.added == 2 and all(sets.visitable)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(4, 40), k=st.integers(1, 4))
def test_nearest_graphs_are_strongly_connected_after_repair(seed: int, m: int, k: int) -> None:
    pts = np.random.default_rng(seed).uniform(0, 10_000, (m, 2))
    ctx = context_of(pts)
    sets = build_candidates(ctx, "u0", k, mode="nearest")
    assert connected_on(sets.actions, np.ones(m, dtype=bool))
    assert all(len(row) >= min(k, m - 1) for row in sets.actions)


def test_three_nearest_on_25_targets_often_splits_and_is_repaired() -> None:
    split = 0
    for seed in range(10):
        ctx = context_of(np.random.default_rng(seed).uniform(0, 10_000, (25, 2)))
        raw = nearest_actions(ctx.cost_m, ~np.eye(25, dtype=bool), 3)
        split += strong_components(edges_of(raw))[0] > 1
        assert connected_on(build_candidates(ctx, "u0", 3, mode="nearest").actions, np.ones(25, dtype=bool))
    assert split > 0


def test_tour_mode_adds_both_tour_neighbours() -> None:
    pts = np.random.default_rng(4).uniform(0, 10_000, (25, 2))
    ctx = context_of(pts)
    tour = shared_tour(ctx.cost_m)
    sets = build_candidates(ctx, "u0", 3, mode="nearest+tour", tour=tour)
    for p, i in enumerate(tour):
        assert tour[p - 1] in sets.actions[i] and tour[(p + 1) % 25] in sets.actions[i]
        assert len(sets.actions[i]) <= 5
    assert tour_neighbours([2, 0, 1, 3], [True, False, True, True]) == {2: (3, 0), 0: (2, 3), 3: (0, 2)}
    with pytest.raises(ValueError, match="needs a tour"):
        build_candidates(ctx, "u0", 3, mode="nearest+tour")
    with pytest.raises(ValueError, match="unknown candidate mode"):
        build_candidates(ctx, "u0", 3, mode="all")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one action"):
        build_candidates(ctx, "u0", 0, mode="nearest")


@pytest.mark.parametrize("mode", ["nearest", "nearest+tour"])
def test_per_uav_constraints_shape_each_graph(mode: str) -> None:
    pts = np.random.default_rng(7).uniform(0, 10_000, (20, 2))
    probe = context_of(pts)
    near = nearest_actions(probe.cost_m, ~np.eye(20, dtype=bool), 3)
    a, b = 0, near[0][0]  # forbid u0's nearest link out of t0, force u1 out of t0 to a far target
    far = int(np.argmax(probe.cost_m[0]))
    constraints = {
        "u0": UavConstraints(no_targets={"t5", "t6"}, no_paths={(f"t{a}", f"t{b}")}),
        "u1": UavConstraints(desired={"t0": [f"t{far}"], "t3": ["t5"]}, no_targets={"t5"}),
    }
    ctx = context_of(pts, 2, constraints=constraints)
    tour = shared_tour(ctx.cost_m) if mode == "nearest+tour" else None
    s0 = build_candidates(ctx, "u0", 3, mode=mode, tour=tour)  # type: ignore[arg-type]
    assert not s0.visitable[5] and not s0.visitable[6]
    assert all(5 not in row and 6 not in row for row in s0.actions)
    assert b not in s0.actions[a]
    keep0 = np.array(s0.visitable)
    assert connected_on(s0.actions, keep0)
    s1 = build_candidates(ctx, "u1", 3, mode=mode, tour=tour)  # type: ignore[arg-type]
    assert s1.actions[0] == (far,)                    # desired path forced
    assert 5 not in s1.actions[3] and len(s1.actions[3]) >= 3  # a desired path to a forbidden target is ignored
    assert connected_on(s1.actions, np.array(s1.visitable))
    for uav, sets in (("u0", s0), ("u1", s1)):
        for i, row in enumerate(sets.actions):
            ok = ctx.allowed_next(uav, f"t{i}")
            assert all(ok[j] for j in row)


def test_desired_chain_needs_repair_links_back() -> None:
    pts = np.array([[0, 0], [1000, 0], [2000, 0], [3000, 0], [10_000, 0]], dtype=float)
    ctx = context_of(pts, constraints={"u0": UavConstraints(desired={"t0": ["t4"], "t4": ["t3"]})})
    sets = build_candidates(ctx, "u0", 1, mode="nearest")
    assert sets.actions[0] == (4,) and sets.actions[4] == (3,)
    assert connected_on(sets.actions, np.ones(5, dtype=bool))


def test_unreachable_targets_are_left_out_and_the_rest_stays_connected() -> None:
    pts = np.random.default_rng(1).uniform(0, 10_000, (12, 2))
    ctx = context_of(pts)
    ctx.cost_m[:, 11] = np.inf
    ctx.cost_m[11, :] = np.inf
    sets = build_candidates(ctx, "u0", 3, mode="nearest")
    assert not sets.visitable[11] and all(sets.visitable[:11])
    assert all(11 not in row for row in sets.actions)
    assert connected_on(sets.actions, np.array(sets.visitable))


def test_strongly_connected_on_hand_checked_graphs() -> None:
    cycle = np.zeros((4, 4), dtype=bool)
    cycle[[0, 1, 2, 3], [1, 2, 3, 0]] = True
    everyone = np.ones(4, dtype=bool)
    assert strongly_connected(cycle, everyone)
    path = cycle.copy()
    path[3, 0] = False  # 0 → 1 → 2 → 3, no way back
    assert not strongly_connected(path, everyone)
    assert strongly_connected(path, np.array([False, False, True, False]))  # one node alone
    assert not strongly_connected(cycle, np.array([True, True, False, True]))  # 1 → 2 → 3 is cut
    for edges in (cycle, path):
        assert strongly_connected(edges, everyone) == (strong_components(edges)[0] == 1)
