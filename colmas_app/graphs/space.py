"""The benchmark-graph space: UAVs move along the edges of a :class:`PatrolGraph`, targets are its nodes.

It answers the engine's :class:`~colmas_app.engine.space.Space` questions for the classic patrolling
maps (SimPatrol, ROS patrolling_sim): travel costs are the graph's metric closure, a leg follows a
shortest path at unit speed (lengths are the graph's own unit, "metres" to the engine), and the path
is drawn through the layout positions of the nodes on it. A layout need not preserve edge lengths
(SimPatrol maps have none and get a Kamada–Kawai drawing), so a leg is a :class:`GraphPath`: the
drawn polyline, parametrised by *graph* distance, so travel times stay exact. Nothing moves, there
are no zones (no danger crossings), no perception.

A node flown over on the way to another counts as a visit (SimPatrol's rule, ``passes_nodes``; the
engine logs it at the time the UAV passes). Plans judged in closed form ignore these visits, which
favour some plans more than others; the ``planned`` learner's trials measure them
(:class:`~colmas_app.policies.team_learner.PlanTrials`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from colmas_app.engine.space import EngineSettings, UavSpec
from colmas_app.errors import ColmasError
from colmas_app.graphs.graph import PatrolGraph
from colmas_app.policies.flyover import FlyoverModel
from colmas_app.scenario.model import PALETTE, Constraint, LearningSettings, Scenario
from colmas_app.world.geometry import Path

__all__ = ["GraphPath", "GraphSpace", "graph_settings", "graph_space", "spread_nodes", "GRAPH_SPEED",
           "LAPS_PER_HORIZON"]

GRAPH_SPEED = 1.0
"""UAV speed on a graph [length unit per s]: travel time equals graph distance."""
LAPS_PER_HORIZON = 200.0
"""Default horizon of a graph run, in single-UAV tour lengths (≈ the sum of the shortest edges x M)."""
VISIT_RADIUS = 1e-6
"""Arrival tolerance on a graph (legs end exactly on the node)."""


@dataclass(frozen=True, eq=False)
class GraphPath(Path):
    """A drawn polyline whose length and positions are measured in graph distance, not in drawing units."""

    segment_lengths: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """(K-1,) graph length of each segment of ``points``."""
    via: tuple[str, ...] = ()
    """The node ids at ``points`` (the engine counts the inner ones as visits when flown over)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        seg = np.asarray(self.segment_lengths, dtype=np.float64)
        if seg.shape != (len(self.points) - 1,) or not bool(np.all(seg >= 0)):
            raise ValueError(f"need {len(self.points) - 1} non-negative segment lengths, got {seg.shape}")
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        cum.flags.writeable = False
        object.__setattr__(self, "_cumulative_m", cum)


class GraphSpace:
    """A :class:`~colmas_app.engine.space.Space` over a patrol graph (see the module docstring)."""

    scenario: Scenario | None = None
    """A graph is not built from a scenario (its settings come from :func:`graph_settings`)."""

    def __init__(self, graph: PatrolGraph, uavs: dict[str, UavSpec], *, seed: int = 0,
                 start_nodes: dict[str, str] | None = None, constraints: tuple[Constraint, ...] = ()) -> None:
        self.graph = graph
        self.constraints = constraints
        """Per-UAV constraints on the nodes (no-flight targets and paths, desired paths)."""
        self.seed = seed
        self.version = 1
        self.visit_radius_m = VISIT_RADIUS
        self.passes_nodes = True
        """Legs fly over nodes, and those count as visits (the compiled fast path does not model that)."""
        self.uavs = dict(uavs)
        self._ids = list(graph.node_ids)
        layout = graph.layout()
        self._xy = np.array([layout[n] for n in self._ids], dtype=float).reshape(len(self._ids), 2)
        self._dist = np.asarray(graph.distance_matrix(), dtype=float)
        self._paths: dict[tuple[int, int], GraphPath] = {}
        """Shortest paths already drawn, by (from node, to node)."""
        self._start_of: dict[str, int] = {}
        for u, spec in self.uavs.items():
            given = (start_nodes or {}).get(u)
            self._start_of[u] = graph.index(given) if given is not None else self._nearest_node(
                np.asarray(spec.start_xy, dtype=float))
        self._node_of = dict(self._start_of)
        """Per UAV, the node its latest leg ends at (where it is when it plans the next leg)."""

    # ------------------------------------------------------------------ Space protocol
    @property
    def target_ids(self) -> list[str]:
        return list(self._ids)

    def target_position(self, target: str) -> np.ndarray:
        return self._xy[self.graph.index(target)].copy()

    def cost_matrix(self) -> np.ndarray:
        return self._dist

    def costs_from(self, uav: str, xy: np.ndarray) -> np.ndarray:
        return self._dist[self._where(uav, xy)].copy()

    def costs_from_many(self, queries: Sequence[tuple[str, np.ndarray]]) -> list[np.ndarray]:
        return [self.costs_from(u, xy) for u, xy in queries]

    def plan(self, uav: str, xy: np.ndarray, target: str, *, from_target: str | None = None) -> Path:
        src = self.graph.index(from_target) if from_target is not None else self._where(uav, xy)
        dst = self.graph.index(target)
        self._node_of[uav] = dst
        path = self._paths.get((src, dst))
        if path is None:
            nodes = [self.graph.index(n) for n in self.graph.shortest_path(self._ids[src], target)]
            seg = np.array([self._dist[a, b] for a, b in zip(nodes, nodes[1:], strict=False)], dtype=float)
            path = self._paths[(src, dst)] = GraphPath(self._xy[nodes], seg, tuple(self._ids[k] for k in nodes))
        return path

    def moving(self) -> bool:
        return False

    def advance_targets(self, dt_s: float) -> None:
        """Nodes never move."""

    def flyover_model(self) -> FlyoverModel:
        """The shortest paths as legs fly them, for judging tours with their fly-overs
        (:mod:`colmas_app.policies.flyover`); indexed as ``target_ids``."""
        return FlyoverModel(self._dist, self.graph.predecessors())

    def nodes_on(self, path: Path) -> tuple[str, ...]:
        return path.via if isinstance(path, GraphPath) else ()

    def danger_crossings(self, path: Path, flown_m: float | None = None) -> int:
        return 0

    def perceive(self, uav: str, xy: np.ndarray) -> list[str]:
        return []

    def update(self, scenario: Scenario) -> None:
        raise ColmasError("a benchmark graph has no features to edit: timed events and live edits need a scenario file")

    def fork(self, seed: np.random.SeedSequence) -> GraphSpace:
        """This graph with every UAV back at its start node (nothing moves, so ``seed`` is not needed)."""
        twin = copy.copy(self)
        twin._node_of = dict(self._start_of)
        return twin

    # ------------------------------------------------------------------ helpers
    def _nearest_node(self, xy: np.ndarray) -> int:
        return int(np.argmin(np.hypot(*(self._xy - xy[None, :]).T)))

    def _where(self, uav: str, xy: np.ndarray) -> int:
        """The node the UAV is at: the end of its latest leg when ``xy`` is there, else the node nearest ``xy``."""
        known = self._node_of.get(uav)
        p = np.asarray(xy, dtype=float)
        if known is not None and float(np.hypot(*(self._xy[known] - p))) <= 1e-9 * (1.0 + float(np.abs(p).max())):
            return known
        return self._nearest_node(p)


def spread_nodes(dist: np.ndarray, count: int, rng: np.random.Generator) -> list[int]:
    """``count`` nodes spread over the graph: a random first node, then each one farthest from those
    chosen (farthest-point sampling on the metric); with more UAVs than nodes the list repeats."""
    m = dist.shape[0]
    sym = np.minimum(dist, dist.T)
    chosen = [int(rng.integers(m))]
    while len(chosen) < min(count, m):
        gap = sym[chosen].min(axis=0)
        gap[chosen] = -1.0
        chosen.append(int(np.argmax(gap)))
    return [chosen[k % len(chosen)] for k in range(count)]


def graph_settings(graph: PatrolGraph, *, seed: int = 0, horizon_s: float | None = None,
                   learning: LearningSettings | None = None, warmup_fraction: float = 0.5) -> EngineSettings:
    """The engine settings of a run on ``graph``: ``horizon_s`` defaults to :data:`LAPS_PER_HORIZON` times a
    lower bound of one UAV's tour (M x the mean shortest leg out of a node)."""
    if horizon_s is None:
        dist = np.asarray(graph.distance_matrix(), dtype=float)
        m = dist.shape[0]
        off = np.where(np.eye(m, dtype=bool), np.inf, dist)
        shortest = off.min(axis=1) if m > 1 else np.ones(1)
        horizon_s = LAPS_PER_HORIZON * float(np.sum(shortest[np.isfinite(shortest)]))
    return EngineSettings(name=graph.name, seed=seed, horizon_s=float(horizon_s), warmup_fraction=warmup_fraction,
                          learning=learning if learning is not None else LearningSettings())


def graph_space(graph: PatrolGraph, n_uavs: int, *, seed: int = 0) -> GraphSpace:
    """A graph space with ``n_uavs`` UAVs (``u-1``...) starting at nodes spread over the graph (by ``seed``)."""
    if n_uavs < 1:
        raise ValueError(f"a patrol needs at least one UAV, got {n_uavs}")
    dist = np.asarray(graph.distance_matrix(), dtype=float)
    layout = graph.layout()
    starts = spread_nodes(dist, n_uavs, np.random.default_rng(np.random.SeedSequence(seed)))
    uavs: dict[str, UavSpec] = {}
    start_nodes: dict[str, str] = {}
    for k, node in enumerate(starts):
        uid = f"u-{k + 1}"
        start_nodes[uid] = graph.node_ids[node]
        x, y = layout[graph.node_ids[node]]
        uavs[uid] = UavSpec(uid, (float(x), float(y)), GRAPH_SPEED, 0.0, 0.0, PALETTE[k % len(PALETTE)])
    return GraphSpace(graph, uavs, seed=seed, start_nodes=start_nodes)
