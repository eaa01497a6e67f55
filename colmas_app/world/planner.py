"""Exact shortest flight paths around no-flight zones (the paper's "A* planner", §4).

:class:`Planner` builds the tangent graph of its obstacles once (:mod:`colmas_app.world.tangent_graph`)
and answers single queries with A* (heuristic: straight-line distance to the goal) and all-pairs
queries with ``scipy.sparse.csgraph.dijkstra``. When every pair of points is in sight of each other
(no zone between any two: the common case of open terrain) the straight lines are the answer, and
neither the graph nor scipy is needed; the graph is built on first need. Paths keep ``clearance_m`` from every zone, except
for the short escape leg of an end point that lies within the clearance of a zone. Lengths are those
of the flown polylines, so ``cost_matrix(points)[i, j] == path(points[i], points[j]).length_m``.
Obstacles are fixed per planner: a live edit builds a new one (20 circles take a few ms).
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike

from colmas_app.world.geometry import (
    INSIDE_TOL_M,
    Circle,
    FloatArray,
    NoPathError,
    Obstacle,
    Path,
    ZoneSet,
    describe_zone,
    segments_blocked,
)
from colmas_app.world.tangent_graph import BaseGraph, Graph, GrownZones, build_base, extend

__all__ = ["Planner", "PathTable"]

_ESCAPE_OUT_M = 1e-7
"""How far beyond a grown circle an escaping end point is put, so it is unambiguously outside [m]."""


class PathTable:
    """Shortest paths between every pair of a set of points, from one all-pairs search (``graph`` None:
    every pair is in sight, and each path is the straight line)."""

    def __init__(self, planner: Planner, points: FloatArray, graph: Graph | None, src: np.ndarray, dst: np.ndarray,
                 starts: FloatArray, lengths: FloatArray, predecessors: np.ndarray, rows: np.ndarray) -> None:
        self._planner = planner
        self.points = points
        """(N, 2) the query points [m]."""
        self.lengths = lengths
        """(N, N) path lengths [m]; inf where no path exists."""
        self._graph, self._src, self._dst, self._starts = graph, src, dst, starts
        self._pred, self._rows = predecessors, rows

    def __len__(self) -> int:
        return len(self.points)

    def path_between(self, i: int, j: int) -> Path:
        """The path from point i to point j (raises :class:`NoPathError` when there is none)."""
        a, b = self.points[i], self.points[j]
        if i == j and math.isfinite(self.lengths[i, j]):
            return Path(np.array([a, a]))
        if not math.isfinite(self.lengths[i, j]):
            raise self._planner.explain(a, b)
        if self._graph is None:
            return Path(np.array([a, b]))
        pred = self._pred[self._rows[i]]
        nodes = [int(self._dst[j])]
        while nodes[-1] != self._src[i]:
            nodes.append(int(pred[nodes[-1]]))
            assert nodes[-1] >= 0, "broken predecessor chain"
        return self._planner.trace(self._graph, nodes[::-1], a, b, self._starts[i], self._starts[j])


def terrain_frame(bounds_m: tuple[float, float, float, float], clearance_m: float) -> list[shapely.Polygon]:
    """Four boxes overlapping at the corners that close the outside of ``bounds_m`` (x0, y0, x1, y1) off:
    with them among the obstacles, no path leaves the terrain (it is refused like a no-flight zone)."""
    x0, y0, x1, y1 = bounds_m
    d = 2.0 * max(x1 - x0, y1 - y0)
    m = clearance_m + 1.0
    return [shapely.box(x0 - d, y0 - d, x0 - m, y1 + d), shapely.box(x1 + m, y0 - d, x1 + d, y1 + d),
            shapely.box(x0 - d, y0 - d, x1 + d, y0 - m), shapely.box(x0 - d, y1 + m, x1 + d, y1 + d)]


class Planner:
    """Exact shortest paths that never enter a zone (nor come within ``clearance_m`` of one).

    With ``bounds_m`` (x0, y0, x1, y1: the terrain's extent) paths also stay over the terrain.

    ``arc_step_deg`` is the largest turn [deg] of one polyline leg flown around a circle. ``names``
    label the obstacles in error messages (feature ids); by default they are described by position.
    """

    def __init__(self, obstacles: Sequence[Obstacle], *, clearance_m: float = 1.0, arc_step_deg: float = 2.0,
                 names: Sequence[str] | None = None,
                 bounds_m: tuple[float, float, float, float] | None = None) -> None:
        if not (math.isfinite(clearance_m) and clearance_m >= 0):
            raise ValueError(f"clearance_m must be a number >= 0, got {clearance_m}")
        if not (0.0 < arc_step_deg <= 45.0):
            raise ValueError(f"arc_step_deg must be in (0, 45], got {arc_step_deg}")
        if names is not None and len(names) != len(obstacles):
            raise ValueError(f"names has {len(names)} entries for {len(obstacles)} obstacles")
        if bounds_m is not None:
            frame = terrain_frame(bounds_m, clearance_m)
            obstacles = [*obstacles, *frame]
            if names is not None:
                names = [*names, *["the edge of the terrain"] * len(frame)]
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self.clearance_m = float(clearance_m)
        self.names = tuple(names) if names is not None else None
        self._real = ZoneSet(self.obstacles)
        self._obs = GrownZones(list(self.obstacles), self.clearance_m, math.radians(arc_step_deg))
        self._last: PathTable | None = None

    @functools.cached_property
    def _base(self) -> BaseGraph:
        """The tangent graph of the obstacles alone (built on the first query that needs a graph)."""
        return build_base(self._obs)

    @property
    def zones(self) -> ZoneSet:
        """The planner's obstacles (not grown), prepared for tests."""
        return self._real

    # ------------------------------------------------------------------ queries
    def path(self, a: ArrayLike, b: ArrayLike) -> Path:
        """The shortest path from a to b; :class:`NoPathError` when an end is inside a zone or walled in."""
        pa, pb = _point(a, "a"), _point(b, "b")
        ends = np.array([pa, pb])
        starts, valid, problem = self._starts(ends)
        if problem[0] is not None:
            raise problem[0]
        if problem[1] is not None:
            raise problem[1]
        if np.array_equal(pa, pb):
            return Path(np.array([pa, pb]))
        if np.array_equal(starts, ends) and not segments_blocked(self._obs.zones, pa, pb)[0]:
            return Path(ends)  # in sight of each other: the straight line is the shortest path (no graph search)
        graph, src, dst = extend(self._base, self._obs, starts, valid)
        nodes = _astar(graph, int(src[0]), int(dst[1]))
        if nodes is None:
            raise self.explain(pa, pb)
        return self.trace(graph, nodes, pa, pb, starts[0], starts[1])

    def reachable(self, a: ArrayLike, b: ArrayLike) -> bool:
        """Whether a path from a to b exists."""
        try:
            self.path(a, b)
        except NoPathError:
            return False
        return True

    def paths(self, points: ArrayLike) -> PathTable:
        """All-pairs shortest paths among ``points``; the last table is also kept for :meth:`path_between`."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        n = len(pts)
        starts, valid, _ = self._starts(pts)
        pairs_free = None
        if valid.all() and np.array_equal(starts, pts):
            i, j = np.triu_indices(n, k=1)
            pairs_free = ~segments_blocked(self._obs.zones, pts[i], pts[j])
            if pairs_free.all():  # all in sight: straight lines
                lengths = np.zeros((n, n))
                lengths[i, j] = lengths[j, i] = np.hypot(*(pts[j] - pts[i]).T)
                none = np.zeros(0, dtype=np.intp)
                self._last = PathTable(self, pts, None, none, none, starts, lengths, none, np.arange(n))
                return self._last
        graph, src, dst = extend(self._base, self._obs, starts, valid, pairs_free)
        rows = np.full(n, -1, dtype=np.intp)
        rows[valid] = np.arange(int(valid.sum()))
        lengths = np.full((n, n), np.inf)
        pred = np.zeros((0, len(graph.pos)), dtype=np.int32)
        if valid.any():
            from scipy.sparse.csgraph import dijkstra

            dist, pred = dijkstra(graph.csr(), directed=True, indices=src[valid], return_predecessors=True)
            offset = np.hypot(*(starts - pts).T)
            sub = dist[:, dst[valid]] + offset[valid][:, None] + offset[valid][None, :]
            np.fill_diagonal(sub, 0.0)
            lengths[np.ix_(valid, valid)] = sub
        self._last = PathTable(self, pts, graph, src, dst, starts, lengths, pred, rows)
        return self._last

    def cost_matrix(self, points: ArrayLike) -> FloatArray:
        """(N, N) shortest path lengths [m] between the points; inf where unreachable (or inside a zone)."""
        return self.paths(points).lengths

    def path_between(self, i: int, j: int) -> Path:
        """The path between points i and j of the last :meth:`paths` / :meth:`cost_matrix` call."""
        if self._last is None:
            raise RuntimeError("path_between needs a cost_matrix() or paths() call first")
        return self._last.path_between(i, j)

    # ------------------------------------------------------------------ internals
    def _label(self, k: int) -> str:
        if self.names is not None:
            return f"'{self.names[k]}'"
        return f"#{k} ({describe_zone(self.obstacles[k])})"

    def _starts(self, pts: FloatArray) -> tuple[FloatArray, np.ndarray, list[NoPathError | None]]:
        """Graph positions of query points (escaped from the clearance band), validity, and each failure."""
        starts = pts.copy()
        valid = np.ones(len(pts), dtype=bool)
        problems: list[NoPathError | None] = [None] * len(pts)
        if len(pts) == 0:
            return starts, valid, problems
        real = self._real.inside(pts)
        grown = self._obs.zones.inside(pts)
        for i in np.flatnonzero(real.any(axis=1) | grown.any(axis=1)):
            p = pts[i]
            if real[i].any():
                ks = [int(k) for k in np.flatnonzero(real[i])]
                labels = ", ".join(self._label(k) for k in ks)
                problems[i] = NoPathError(
                    f"point ({p[0]:.1f}, {p[1]:.1f}) m lies inside no-flight zone {labels}: "
                    "move the point out of the zone or shrink the zone", point=(float(p[0]), float(p[1])), zones=ks)
                valid[i] = False
                continue
            escape = self._escape(p, np.flatnonzero(grown[i]))
            if escape is None:
                ks = sorted({self._obs.owner[int(k)] for k in np.flatnonzero(grown[i])})
                labels = ", ".join(self._label(k) for k in ks)
                problems[i] = NoPathError(
                    f"point ({p[0]:.1f}, {p[1]:.1f}) m is wedged within clearance_m={self.clearance_m:g} m of "
                    f"zones {labels}: move it away from them or lower clearance_m", point=(float(p[0]), float(p[1])),
                    zones=ks)
                valid[i] = False
            else:
                starts[i] = escape
        return starts, valid, problems

    def _escape(self, p: FloatArray, grown_zones: np.ndarray) -> FloatArray | None:
        """The nearest point clear of every grown zone reachable in a straight leg that enters no real zone."""
        candidates = []
        for k in grown_zones:
            zone = self._obs.grown[int(k)]
            if isinstance(zone, Circle):
                c = np.array([zone.x, zone.y])
                d = p - c
                norm = float(np.hypot(*d))
                u = d / norm if norm > 0 else np.array([1.0, 0.0])
                candidates.append(c + u * (zone.radius_m + _ESCAPE_OUT_M))
            else:
                line = shapely.shortest_line(zone.boundary, shapely.Point(p))
                candidates.append(np.asarray(line.coords[0], dtype=np.float64))
        cand = np.array(candidates).reshape(-1, 2)
        ok = ~self._obs.zones.inside_any(cand)
        ok &= ~self._real.segments_blocked(np.repeat(p[None, :], len(cand), axis=0), cand)
        if not ok.any():
            return None
        cand = cand[ok]
        return cand[int(np.argmin(np.hypot(*(cand - p).T)))]

    def trace(self, graph: Graph, nodes: list[int], a: FloatArray, b: FloatArray, start_a: FloatArray,
              start_b: FloatArray) -> Path:
        """The polyline of a node sequence (arcs expanded), with escape legs at either end."""
        arr = np.asarray(nodes, dtype=np.intp)
        e = graph.edges
        idx = graph.edge_index(arr[:-1], arr[1:])
        pieces = [a[None, :]]
        if not np.array_equal(a, start_a):
            pieces.append(start_a[None, :])
        for k, v in zip(idx.tolist(), arr[1:].tolist(), strict=True):
            c = int(e.arc_circle[k])
            if c >= 0:
                pieces.append(self._obs.arc_points(c, float(e.arc_start[k]), float(e.arc_sweep[k])))
            pieces.append(graph.pos[v][None, :])
        if not np.array_equal(b, start_b):
            pieces.append(b[None, :])
        return Path(np.concatenate(pieces))

    def explain(self, a: FloatArray, b: FloatArray) -> NoPathError:
        """A :class:`NoPathError` that says which end is walled in, and by which zones."""
        for which, p in (("goal", b), ("start", a)):
            ks = self._walls_around(p)
            if ks:
                labels = ", ".join(self._label(k) for k in ks)
                return NoPathError(
                    f"no flight path from ({a[0]:.1f}, {a[1]:.1f}) to ({b[0]:.1f}, {b[1]:.1f}) m: the {which} point "
                    f"({p[0]:.1f}, {p[1]:.1f}) is walled in by no-flight zones {labels} (with clearance_m="
                    f"{self.clearance_m:g} m): open a gap between them or move the point",
                    point=(float(p[0]), float(p[1])), zones=ks)
        return NoPathError(f"no flight path from ({a[0]:.1f}, {a[1]:.1f}) to ({b[0]:.1f}, {b[1]:.1f}) m around the "
                           "no-flight zones: move the points or open a gap", point=(float(b[0]), float(b[1])))

    def _walls_around(self, p: FloatArray) -> list[int]:
        """Zones bounding the enclosed pocket of free space that contains p (empty if p is not enclosed)."""
        shapes = []
        for z in self._obs.grown:
            if isinstance(z, Circle):
                n = 64
                shapes.append(shapely.Point(z.x, z.y).buffer((z.radius_m - INSIDE_TOL_M) / math.cos(math.pi / n) + 1e-3,
                                                             quad_segs=n // 4))
            else:
                shapes.append(z)
        union = shapely.union_all(shapes)
        here = shapely.Point(p)
        for part in shapely.get_parts(union):
            for ring in part.interiors:
                pocket = shapely.Polygon(ring)
                if pocket.contains(here):
                    edge = ring.buffer(1e-2)
                    return sorted({self._obs.owner[k] for k, s in enumerate(shapes) if s.intersects(edge)})
        return []


def _point(p: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(p, dtype=np.float64).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite (x, y) point in metres, got {p!r}")
    return arr


def _astar(graph: Graph, source: int, target: int) -> list[int] | None:
    """A* over the graph's CSR arrays with the straight-line distance to the target as heuristic."""
    indptr = graph.indptr
    indices = graph.edges.v
    weights = graph.edges.w
    gx, gy = graph.pos[target]
    h = np.hypot(graph.pos[:, 0] - gx, graph.pos[:, 1] - gy).tolist()
    best = {source: 0.0}
    parent = {source: -1}
    heap = [(h[source], 0.0, source)]
    done: set[int] = set()
    while heap:
        _, g_u, u = heapq.heappop(heap)
        if u == target:
            nodes = [u]
            while parent[nodes[-1]] >= 0:
                nodes.append(parent[nodes[-1]])
            return nodes[::-1]
        if u in done:
            continue
        done.add(u)
        lo, hi = int(indptr[u]), int(indptr[u + 1])
        for v, w in zip(indices[lo:hi].tolist(), weights[lo:hi].tolist(), strict=True):
            g_v = g_u + w
            if g_v < best.get(v, math.inf):
                best[v] = g_v
                parent[v] = u
                heapq.heappush(heap, (g_v + h[v], g_v, v))
    return None
