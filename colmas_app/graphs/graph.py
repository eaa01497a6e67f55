"""The patrol graph of a classic benchmark map: nodes, weighted edges, its metric closure and a layout.

A :class:`PatrolGraph` is what the importers produce and what a graph space moves along: patrol
targets are its nodes, travel follows its edges, and ``distance_matrix()`` is the metric closure
(shortest-path length between every pair), in metres when the file has a scale, else in the file's
own length unit. :func:`build_graph` checks a graph before it is handed out: unknown end nodes,
non-positive lengths and graphs that are not (strongly) connected are refused with every problem named.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from colmas_app.errors import Problem, ScenarioError

__all__ = ["PatrolGraph", "build_graph"]

Edge = tuple[str, str, float]


@dataclass(frozen=True)
class PatrolGraph:
    """A patrol graph; build it with :func:`build_graph` (or an importer) so that it is checked."""

    name: str
    """The map's name (the file's label, else its stem)."""
    node_ids: tuple[str, ...]
    """Node ids in file order; row/column order of :meth:`distance_matrix`."""
    edges: tuple[Edge, ...]
    """Undirected edges (u, v, length); parallel edges may occur, the shortest one counts."""
    positions: dict[str, tuple[float, float]] | None = None
    """Node positions in metres when the format has them (patrolling_sim), else None (SimPatrol)."""
    arcs: tuple[Edge, ...] = field(default=())
    """One-way edges (from, to, length): SimPatrol ``oriented``/``directed`` edges, or patrolling_sim
    neighbours listed in one direction only (or with different costs each way)."""

    @property
    def directed(self) -> bool:
        """True when the graph has one-way edges (travel costs may then be asymmetric)."""
        return bool(self.arcs)

    def index(self, node_id: str) -> int:
        """Row of ``node_id`` in :meth:`distance_matrix`."""
        try:
            return self._index[node_id]
        except KeyError:
            raise ValueError(f"no node {node_id!r} in graph {self.name!r}") from None

    @cached_property
    def _index(self) -> dict[str, int]:
        return {node: i for i, node in enumerate(self.node_ids)}

    @cached_property
    def _adjacency(self) -> csr_matrix:
        return _adjacency(self.node_ids, self.edges, self.arcs)

    @cached_property
    def _closure(self) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
        dist, pred = dijkstra(self._adjacency, directed=True, return_predecessors=True)
        dist.setflags(write=False)
        return dist, pred

    def to_networkx(self) -> nx.Graph:
        """A networkx Graph (DiGraph when there are one-way edges) with ``length`` on the edges and
        ``pos`` (metres) on the nodes when the file had positions; parallel edges keep the shortest."""
        graph: nx.Graph = nx.DiGraph() if self.directed else nx.Graph()
        graph.graph["name"] = self.name
        for node in self.node_ids:
            if self.positions is not None:
                graph.add_node(node, pos=self.positions[node])
            else:
                graph.add_node(node)
        both = [(u, v, w) for u, v, w in self.edges]
        if self.directed:
            both += [(v, u, w) for u, v, w in self.edges]
        for u, v, w in both + list(self.arcs):
            if u == v:
                continue
            if not graph.has_edge(u, v) or graph[u][v]["length"] > w:
                graph.add_edge(u, v, length=w)
        return graph

    def distance_matrix(self) -> NDArray[np.float64]:
        """Metric closure: shortest-path length from row node to column node (read-only array)."""
        return self._closure[0]

    def predecessors(self) -> NDArray[np.int32]:
        """(M, M) the node before the column node on the shortest path from the row node, the one
        :meth:`shortest_path` returns (read-only array)."""
        pred = self._closure[1]
        pred.setflags(write=False)
        return pred

    def shortest_path(self, u: str, v: str) -> list[str]:
        """Node ids of a shortest path from ``u`` to ``v``, both included."""
        src, dst = self.index(u), self.index(v)
        pred = self._closure[1][src]
        path = [dst]
        while path[-1] != src:
            path.append(int(pred[path[-1]]))
        return [self.node_ids[i] for i in reversed(path)]

    def layout(self) -> dict[str, tuple[float, float]]:
        """Positions for drawing: the file's own, else a deterministic Kamada–Kawai layout of the metric
        closure, scaled so that drawn edge lengths match the edge lengths on average (least squares)."""
        return dict(self._layout)

    @cached_property
    def _layout(self) -> dict[str, tuple[float, float]]:
        if self.positions is not None:
            return dict(self.positions)
        n = len(self.node_ids)
        if n == 1:
            return {self.node_ids[0]: (0.0, 0.0)}
        dist = self.distance_matrix()
        sym = np.minimum(dist, dist.T)
        graph = nx.Graph()
        graph.add_nodes_from(range(n))
        shortest = {i: {j: float(sym[i, j]) for j in range(n)} for i in range(n)}
        raw = nx.kamada_kawai_layout(graph, dist=shortest, pos=nx.circular_layout(graph))
        xy = np.array([raw[i] for i in range(n)], dtype=np.float64)
        pairs = [(self.index(u), self.index(v), w) for u, v, w in self.edges + self.arcs if u != v]
        drawn = np.array([np.hypot(*(xy[i] - xy[j])) for i, j, _ in pairs])
        lengths = np.array([w for _, _, w in pairs])
        scale = float(drawn @ lengths / (drawn @ drawn)) if pairs and float(drawn @ drawn) > 0 else 1.0
        xy = (xy - xy.mean(axis=0)) * scale
        return {node: (float(x), float(y)) for node, (x, y) in zip(self.node_ids, xy, strict=True)}


def _adjacency(node_ids: Sequence[str], edges: Iterable[Edge], arcs: Iterable[Edge]) -> csr_matrix:
    index = {node: i for i, node in enumerate(node_ids)}
    best: dict[tuple[int, int], float] = {}
    links = [(u, v, w) for u, v, w in edges] + [(v, u, w) for u, v, w in edges] + list(arcs)
    for u, v, w in links:
        i, j = index[u], index[v]
        if i != j and w < best.get((i, j), math.inf):
            best[(i, j)] = w
    n = len(node_ids)
    if not best:
        return csr_matrix((n, n))
    rows, cols = zip(*best, strict=True)
    return csr_matrix((list(best.values()), (rows, cols)), shape=(n, n))


def build_graph(
    name: str,
    node_ids: Sequence[str],
    edges: Sequence[Edge],
    *,
    arcs: Sequence[Edge] = (),
    positions: dict[str, tuple[float, float]] | None = None,
    source: str = "graph",
    places: dict[int, str] | None = None,
) -> PatrolGraph:
    """Check and build a :class:`PatrolGraph`; raise one ScenarioError naming every problem.

    ``source`` names the file in the messages; ``places`` optionally maps the index of an edge in
    ``edges + arcs`` to where it came from (``edge 'e3'``, ``line 12``).
    """
    problems: list[Problem] = []
    nodes = tuple(node_ids)
    seen: set[str] = set()
    for node in nodes:
        if node in seen:
            problems.append(Problem(source, "", f"node {node!r} is defined twice: give each node one id"))
        seen.add(node)
    if not nodes:
        problems.append(Problem(source, "", "the graph has no nodes: is this a patrol map?"))
    all_links = list(edges) + list(arcs)
    for k, (u, v, w) in enumerate(all_links):
        place = f"{source}, {places[k]}" if places and k in places else f"{source}, edge {u!r}–{v!r}"
        for end, node in (("source", u), ("target", v)):
            if node not in seen:
                problems.append(Problem(place, end, f"names node {node!r}, which is not defined"))
        if not (math.isfinite(w) and w > 0):
            problems.append(Problem(place, "length", f"must be a positive finite length, got {w}"))
    if positions is not None:
        for node in nodes:
            if node not in positions:
                problems.append(Problem(source, "", f"node {node!r} has no position"))
    if problems:
        raise ScenarioError(problems)
    adjacency = _adjacency(nodes, edges, arcs)
    count, labels = connected_components(adjacency, directed=True, connection="strong")
    if count > 1:
        kind = "strongly connected" if arcs else "connected"
        parts = []
        for label in np.argsort(-np.bincount(labels), kind="stable")[:5]:
            members = np.flatnonzero(labels == label)
            parts.append(f"{members.size} node{'s' if members.size != 1 else ''} incl. {nodes[members[0]]!r}")
        more = f", and {count - 5} more" if count > 5 else ""
        problems.append(
            Problem(
                source,
                "",
                f"the graph is not {kind}: {count} components ({'; '.join(parts)}{more}); every node "
                "must be reachable from every other for a patrol: add the missing edges",
            )
        )
        raise ScenarioError(problems)
    return PatrolGraph(
        name=name,
        node_ids=nodes,
        edges=tuple((u, v, float(w)) for u, v, w in edges),
        positions=None if positions is None else {n: positions[n] for n in nodes},
        arcs=tuple((u, v, float(w)) for u, v, w in arcs),
    )
