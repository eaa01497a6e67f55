"""GraphSpace: graph distances as travel times whatever the drawing, spread starts, the Space questions."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.errors import ColmasError
from colmas_app.graphs import PatrolGraph, build_graph
from colmas_app.graphs.space import GraphPath, GraphSpace, graph_settings, graph_space, spread_nodes
from colmas_app.policies.baselines import NearestPolicy
from colmas_app.scenario.model import Scenario
from colmas_app.world.geometry import Path


def ring(m: int, length: float = 1.0) -> PatrolGraph:
    ids = [f"n{i}" for i in range(m)]
    return build_graph("ring", ids, [(ids[i], ids[(i + 1) % m], length) for i in range(m)])


def distorted() -> PatrolGraph:
    # no positions: the layout is a Kamada-Kawai drawing, which cannot keep 1, 1 and 10 (10 > 1 + 1)
    return build_graph("tri", ["a", "b", "c"], [("a", "b", 1.0), ("b", "c", 1.0), ("a", "c", 10.0)])


def test_graph_path_is_measured_in_graph_distance() -> None:
    path = GraphPath(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]), np.array([1.0, 2.0]))
    assert isinstance(path, Path)
    assert path.length_m == pytest.approx(3.0)
    assert path.point_at(1.0) == pytest.approx((3.0, 4.0))
    assert path.point_at(2.0) == pytest.approx((3.0, 2.0))
    assert path.point_at(99.0) == pytest.approx((3.0, 0.0))
    with pytest.raises(ValueError):
        GraphPath(np.zeros((3, 2)), np.array([1.0]))


def test_legs_follow_shortest_paths_with_graph_lengths() -> None:
    g = distorted()
    space = graph_space(g, 1, seed=0)
    xy = space.target_position("a")
    path = space.plan("u-1", xy, "c", from_target="a")
    assert path.length_m == pytest.approx(2.0)  # through b, not the 10-long edge
    assert np.allclose(path.points[1], space.target_position("b"))
    assert np.allclose(path.point_at(path.length_m), space.target_position("c"))
    assert space.costs_from("u-1", xy) == pytest.approx([0.0, 1.0, 2.0])
    assert space.cost_matrix()[0, 2] == pytest.approx(2.0)


def test_engine_travel_times_are_graph_distances() -> None:
    g = distorted()
    space = graph_space(g, 1, seed=0)
    engine = Engine(space, NearestPolicy(), settings=graph_settings(g, horizon_s=50.0))
    engine.run(50.0)
    times = [v.time_s for v in engine.visits]
    gaps = np.diff(times)
    assert np.allclose(gaps, 1.0)  # nearest ping-pongs along 1-long edges
    assert engine.distance_m["u-1"] == pytest.approx(50.0)


def test_graph_space_spreads_uavs_and_needs_no_scenario() -> None:
    g = ring(12)
    space = graph_space(g, 3, seed=4)
    assert graph_settings(g, horizon_s=123.0).horizon_s == 123.0 and space.visit_radius_m < 1e-3
    assert space.scenario is None
    assert space.target_ids == list(g.node_ids)
    starts = [space._node_of[u] for u in space.uavs]
    assert len(set(starts)) == 3
    d = g.distance_matrix()
    assert min(d[a, b] for a in starts for b in starts if a != b) >= 3.0  # well spread on a 12-ring
    for u, spec in space.uavs.items():
        assert spec.speed_mps == 1.0
        assert np.allclose(spec.start_xy, space.target_position(g.node_ids[space._node_of[u]]))
    again = graph_space(g, 3, seed=4)
    assert [s.start_xy for s in again.uavs.values()] == [s.start_xy for s in space.uavs.values()]


def test_more_uavs_than_nodes_share_nodes() -> None:
    rng = np.random.default_rng(0)
    d = np.asarray(ring(3).distance_matrix())
    chosen = spread_nodes(d, 7, rng)
    assert len(chosen) == 7 and set(chosen) == {0, 1, 2}
    with pytest.raises(ValueError):
        graph_space(ring(3), 0)


def test_default_horizon_scales_with_the_graph() -> None:
    small = graph_settings(ring(6)).horizon_s
    large = graph_settings(ring(6, 10.0)).horizon_s
    assert large == pytest.approx(10 * small) and small > 0


def test_nothing_moves_no_zones_no_perception() -> None:
    space = graph_space(ring(5), 2, seed=1)
    assert not space.moving()
    space.advance_targets(10.0)
    path = space.plan("u-1", np.array(space.uavs["u-1"].start_xy), "n3")
    assert space.danger_crossings(path) == 0
    assert space.perceive("u-1", np.zeros(2)) == []
    with pytest.raises(ColmasError, match="no features to edit"):
        space.update(Scenario())


def test_position_lookup_without_a_hint() -> None:
    g = ring(8)
    space = GraphSpace(g, {})
    xy = space.target_position("n5") + 1e-3
    assert space.costs_from("nobody", xy)[5] == 0.0


def test_nodes_flown_over_count_as_visits() -> None:
    """SimPatrol's convention: a UAV passing through a node on its shortest path visits it."""
    from colmas_app.engine.engine import Engine
    from colmas_app.graphs.graph import build_graph
    from colmas_app.graphs.space import graph_space
    from colmas_app.policies.base import PatrolContext

    line = build_graph("line", ["a", "b", "c", "d"], [("a", "b", 1.0), ("b", "c", 1.0), ("c", "d", 1.0)])

    class EndToEnd:
        name = "end_to_end"

        def reset(self, ctx: PatrolContext, seed: object) -> None:
            pass

        def world_changed(self, ctx: PatrolContext) -> None:
            pass

        def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
            return "a" if at == "d" else "d"

    space = graph_space(line, 1, seed=0)
    e = Engine(space, EndToEnd())
    e.run(20.0)
    seen = [v.target for v in e.visits]
    assert {"b", "c"} <= set(seen)
    times = {v.target: [w.time_s for w in e.visits if w.target == v.target] for v in e.visits}
    assert all(b > a for ts in times.values() for a, b in zip(ts, ts[1:], strict=False))
    # every node is visited: the ledger's worst idleness is the round trip for the ends, half for the middle
    s = e.ledger.summary(20.0, steady_from_s=10.0).steady
    assert s is not None and s.per_target["b"].visits >= 2 and s.per_target["c"].visits >= 2
