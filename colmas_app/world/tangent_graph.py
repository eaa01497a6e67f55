"""The tangent (reduced visibility) graph behind :class:`colmas_app.world.planner.Planner`.

Nodes are tangent points on circles and the convex corners of polygons; edges are free straight
legs (circle-circle bitangents, corner-circle tangents, corner-corner segments, each tangent to the
obstacles at both ends) and free arcs between consecutive nodes around each circle. Arc weights are
the lengths of the polylines actually flown (see :mod:`colmas_app.world.tangents`). Query points are
added on demand with *separate* source and destination copies, so a shortest path from one query
point never passes through another one's nodes and all-pairs results equal single queries exactly.
Everything is built with numpy over whole edge sets; the graph is directed (each leg both ways).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

from colmas_app.world.geometry import BoolArray, Circle, FloatArray, Obstacle, ZoneSet
from colmas_app.world.tangents import (
    TWO_PI,
    IntArray,
    arc_lengths,
    arc_polyline,
    arc_polylines,
    arcs_covered,
    bitangents,
    convex_vertices,
    coverage,
    point_tangents,
)

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["GrownZones", "Edges", "Graph", "BaseGraph", "build_base", "extend"]

_KEY = 8.0
"""Per-circle offset of the sort key ``circle * _KEY + angle`` (angles lie in [0, 2 pi) < _KEY)."""

class GrownZones:
    """Zones grown by the clearance and prepared for the graph (circles as arrays, polygons as corners)."""

    def __init__(self, obstacles: list[Obstacle], clearance_m: float, step_rad: float) -> None:
        self.step_rad = step_rad
        self.owner: list[int] = []
        """Index in the planner's obstacle sequence of each grown zone."""
        grown: list[Obstacle] = []
        for k, ob in enumerate(obstacles):
            if isinstance(ob, Circle):
                grown.append(Circle(ob.x, ob.y, ob.radius_m + clearance_m))
                self.owner.append(k)
                continue
            shape = ob if ob.is_valid else shapely.make_valid(ob)
            big = shapely.buffer(shape, clearance_m, join_style="mitre", mitre_limit=5.0) if clearance_m > 0 else shape
            for part in shapely.get_parts(big):
                if isinstance(part, shapely.Polygon) and not part.is_empty:
                    grown.append(shapely.geometry.polygon.orient(part, 1.0))
                    self.owner.append(k)
        self.grown = grown
        self.zones = ZoneSet(grown)
        self.centres = self.zones.centres
        self.radii = self.zones.radii
        psi, alpha = coverage(self.centres, self.radii, self.radii * (1.0 / math.cos(step_rad / 2.0) - 1.0))
        # keep, per circle, only the columns of the circles that cover part of it (padded with -1)
        width = max(1, int((alpha >= 0).sum(axis=1).max(initial=0)))
        cols = np.argsort(alpha < 0, axis=1, kind="stable")[:, :width]
        self.psi = np.take_along_axis(psi, cols, axis=1)
        self.alpha = np.take_along_axis(alpha, cols, axis=1)
        polys = [grown[i] for i in self.zones.polygon_index]
        corners: list[FloatArray] = []
        prev: list[FloatArray] = []
        nxt: list[FloatArray] = []
        for poly in polys:
            assert isinstance(poly, shapely.Polygon)
            for ring in (poly.exterior, *poly.interiors):
                xy = np.asarray(ring.coords, dtype=np.float64)[:-1]
                keep, p, q = convex_vertices(xy)
                corners.append(xy[keep])
                prev.append(p)
                nxt.append(q)
        corner_xy, corner_prev, corner_next = (np.concatenate(c).reshape(-1, 2) if c else np.zeros((0, 2))
                                               for c in (corners, prev, nxt))
        free = ~self.zones.inside_any(corner_xy)
        self.corner_xy = corner_xy[free]
        self.corner_prev = corner_prev[free]
        self.corner_next = corner_next[free]
        reach = self.radii / math.cos(step_rad / 2.0)
        self.near_polygon = np.zeros(len(self.radii), dtype=bool)
        """Circles whose arcs may touch a polygon (only those arcs get the slower shapely test)."""
        for poly in polys:
            x0, y0, x1, y1 = poly.bounds
            self.near_polygon |= ((self.centres[:, 0] + reach > x0) & (self.centres[:, 0] - reach < x1)
                                  & (self.centres[:, 1] + reach > y0) & (self.centres[:, 1] - reach < y1))

    def circle_xy(self, circle: IntArray, angle: FloatArray) -> FloatArray:
        return self.centres[circle] + self.radii[circle, None] * np.column_stack([np.cos(angle), np.sin(angle)])

    def tangent_at_corner(self, corner: IntArray, other_xy: FloatArray) -> BoolArray:
        """Whether a leg from each corner towards ``other_xy`` keeps both neighbouring edges on one side."""
        v = self.corner_xy[corner]
        d = other_xy - v
        p = self.corner_prev[corner] - v
        n = self.corner_next[corner] - v
        s1 = d[:, 0] * p[:, 1] - d[:, 1] * p[:, 0]
        s2 = d[:, 0] * n[:, 1] - d[:, 1] * n[:, 0]
        return s1 * s2 >= 0.0

    def corner_tangency(self, points: FloatArray) -> BoolArray:
        """(K, corners) whether the leg from each corner to each point is tangent at the corner (chunked)."""
        m = len(self.corner_xy)
        out = np.empty((len(points), m), dtype=bool)
        cx, cy = self.corner_xy[:, 0], self.corner_xy[:, 1]
        px, py = self.corner_prev[:, 0] - cx, self.corner_prev[:, 1] - cy
        nx, ny = self.corner_next[:, 0] - cx, self.corner_next[:, 1] - cy
        step = max(1, (1 << 20) // max(1, m))
        for s in range(0, len(points), step):
            dx = points[s:s + step, 0:1] - cx
            dy = points[s:s + step, 1:2] - cy
            out[s:s + step] = (dx * py - dy * px) * (dx * ny - dy * nx) >= 0.0
        return out

    def arcs_free(self, circle: IntArray, start: FloatArray, sweep: FloatArray) -> BoolArray:
        """Whether the polyline flown along each arc stays out of every grown zone."""
        free = ~arcs_covered(circle, start, sweep, self.psi, self.alpha)
        check = np.flatnonzero(free & self.near_polygon[circle])
        if check.size:
            coords, owner = arc_polylines(self.centres[circle[check]], self.radii[circle[check]], start[check],
                                          sweep[check], self.step_rad)
            free[check[self.zones.polygons_hit(shapely.linestrings(coords, indices=owner))]] = False
        return free

    def arc_points(self, circle: int, start: float, sweep: float) -> FloatArray:
        return arc_polyline(self.centres[circle], float(self.radii[circle]), start, sweep, self.step_rad)


@dataclass
class Edges:
    """A batch of directed edges; ``arc_circle`` is -1 for straight legs."""

    u: IntArray
    v: IntArray
    w: FloatArray
    arc_circle: IntArray
    arc_start: FloatArray
    arc_sweep: FloatArray

    @staticmethod
    def legs(u: IntArray, v: IntArray, a: FloatArray, b: FloatArray) -> Edges:
        """Straight legs from node u (at a) to node v (at b)."""
        z = np.zeros(len(u))
        return Edges(u, v, np.hypot(*(b - a).T), np.full(len(u), -1, dtype=np.intp), z, z)

    @staticmethod
    def arcs(obs: GrownZones, u: IntArray, v: IntArray, circle: IntArray, start: FloatArray, sweep: FloatArray) -> Edges:
        """Arcs around ``circle`` from node u (at angle ``start``) to node v, sweeping ``sweep`` (> 0 counter-clockwise)."""
        return Edges(u, v, arc_lengths(obs.radii[circle], sweep, obs.step_rad), circle, start, sweep)

    def reverse(self) -> Edges:
        """The same legs and arcs flown the other way."""
        back_start = np.mod(self.arc_start + self.arc_sweep, TWO_PI)
        return Edges(self.v, self.u, self.w, self.arc_circle, back_start, -self.arc_sweep)

    def both_ways(self) -> Edges:
        return Edges.concat([self, self.reverse()])

    @staticmethod
    def concat(parts: list[Edges]) -> Edges:
        if not parts:
            z = np.zeros(0)
            i = np.zeros(0, dtype=np.intp)
            return Edges(i, i, z, i, z, z)
        return Edges(*(np.concatenate([getattr(p, f) for p in parts])
                       for f in ("u", "v", "w", "arc_circle", "arc_start", "arc_sweep")))


_FIELDS = ("u", "v", "w", "arc_circle", "arc_start", "arc_sweep")
_KEY_SHIFT = np.int64(1 << 31)
"""Edge key ``u * _KEY_SHIFT + v``: independent of the node count, so extending a graph keeps its keys."""


def _unique_sorted(e: Edges) -> tuple[Edges, NDArray[np.int64]]:
    """The edges sorted by (u, v) keeping the lightest of any parallel ones, and their keys."""
    keys = e.u.astype(np.int64) * _KEY_SHIFT + e.v
    order = np.lexsort((e.w, keys))
    keys = keys[order]
    first = np.concatenate([[True], keys[1:] != keys[:-1]]) if len(keys) else np.zeros(0, dtype=bool)
    pick = order[first]
    return Edges(*(getattr(e, f)[pick] for f in _FIELDS)), keys[first]


@dataclass
class Graph:
    """Node positions and unique directed edges sorted by (u, v), in CSR order (``indptr``)."""

    pos: FloatArray
    edges: Edges
    keys: NDArray[np.int64]
    indptr: IntArray
    """Node u's edges are ``edges[indptr[u]:indptr[u + 1]]``."""

    @staticmethod
    def _of(pos: FloatArray, e: Edges, keys: NDArray[np.int64]) -> Graph:
        return Graph(pos, e, keys, np.searchsorted(e.u, np.arange(len(pos) + 1)))

    def csr(self) -> sp.csr_matrix:
        """The edge weights as the sparse matrix scipy's all-pairs search takes (scipy loads on first use)."""
        import scipy.sparse as sp

        n = len(self.pos)
        return sp.csr_matrix((self.edges.w, self.edges.v, self.indptr), shape=(n, n))

    @staticmethod
    def assemble(pos: FloatArray, parts: list[Edges]) -> Graph:
        e, keys = _unique_sorted(Edges.concat(parts))
        return Graph._of(pos, e, keys)

    def extended(self, pos: FloatArray, parts: list[Edges]) -> Graph:
        """This graph with more nodes (``pos`` holds all of them) and more edges, none parallel to an existing one."""
        new, new_keys = _unique_sorted(Edges.concat(parts))
        at = np.searchsorted(self.keys, new_keys)
        e = Edges(*(np.insert(getattr(self.edges, f), at, getattr(new, f)) for f in _FIELDS))
        return Graph._of(pos, e, np.insert(self.keys, at, new_keys))

    def edge_index(self, u: IntArray, v: IntArray) -> IntArray:
        want = u.astype(np.int64) * _KEY_SHIFT + v
        idx = np.searchsorted(self.keys, want)
        assert np.all(self.keys[idx] == want), "path uses a missing edge"
        return idx


@dataclass
class BaseGraph:
    """The graph of the obstacles alone, plus the angular order of its nodes around each circle."""

    graph: Graph
    ring_keys: FloatArray
    """Sorted ``circle * _KEY + angle`` of the circle nodes."""
    ring_nodes: IntArray
    ring_lo: IntArray
    """Per circle, the slice ``ring_lo[c]:ring_hi[c]`` of ``ring_keys`` on that circle."""
    ring_hi: IntArray


def _free_circle_ends(obs: GrownZones, circle: IntArray, angle: FloatArray) -> tuple[FloatArray, BoolArray]:
    xy = obs.circle_xy(circle, angle)
    return xy, ~obs.zones.inside_any(xy)


def _ring_arcs(obs: GrownZones, nodes: IntArray, circle: IntArray, angle: FloatArray) -> tuple[Edges, FloatArray, IntArray]:
    """Free counter-clockwise arcs between consecutive nodes around each circle (and the sorted ring)."""
    keys = circle * _KEY + angle
    order = np.argsort(keys, kind="stable")
    keys, nodes, circle, angle = keys[order], nodes[order], circle[order], angle[order]
    nxt = np.arange(1, len(keys) + 1)
    last = np.concatenate([circle[1:] != circle[:-1], [True]]) if len(keys) else np.zeros(0, dtype=bool)
    group_first = np.searchsorted(circle, circle, side="left")
    nxt[last] = group_first[last]
    sweep = np.where(last, angle[nxt] + TWO_PI - angle, angle[nxt] - angle) if len(keys) else np.zeros(0)
    ok = nxt != np.arange(len(keys))
    ok[ok] = obs.arcs_free(circle[ok], angle[ok], sweep[ok])
    arcs = Edges.arcs(obs, nodes[ok], nodes[nxt[ok]], circle[ok], angle[ok], sweep[ok])
    return arcs, keys, nodes


def build_base(obs: GrownZones) -> BaseGraph:
    m = len(obs.corner_xy)
    n = len(obs.radii)
    ci, cj, ai, aj = bitangents(obs.centres, obs.radii)
    pi_xy, ok_i = _free_circle_ends(obs, ci, ai)
    pj_xy, ok_j = _free_circle_ends(obs, cj, aj)
    ok = ok_i & ok_j
    ci, cj, ai, aj, pi_xy, pj_xy = ci[ok], cj[ok], ai[ok], aj[ok], pi_xy[ok], pj_xy[ok]
    kc, cc, ac = point_tangents(obs.corner_xy, obs.centres, obs.radii)
    kc_xy, ok_c = _free_circle_ends(obs, cc, ac)
    ok_c &= obs.tangent_at_corner(kc, kc_xy)
    kc, cc, ac, kc_xy = kc[ok_c], cc[ok_c], ac[ok_c], kc_xy[ok_c]
    tangency = obs.corner_tangency(obs.corner_xy)
    k1, k2 = np.nonzero(np.triu(tangency & tangency.T, k=1))
    a = np.concatenate([pi_xy, obs.corner_xy[kc], obs.corner_xy[k1]])
    b = np.concatenate([pj_xy, kc_xy, obs.corner_xy[k2]])
    free = ~obs.zones.segments_blocked(a, b)
    n_cc, n_kc = len(ci), len(kc)
    f_cc, f_kc, f_kk = free[:n_cc], free[n_cc:n_cc + n_kc], free[n_cc + n_kc:]
    # circle nodes: both ends of free bitangents, then the circle ends of free corner tangents
    n_b = int(f_cc.sum())
    node_i = m + np.arange(n_b)
    node_j = m + n_b + np.arange(n_b)
    node_c = m + 2 * n_b + np.arange(int(f_kc.sum()))
    ring_nodes = np.concatenate([node_i, node_j, node_c])
    ring_circle = np.concatenate([ci[f_cc], cj[f_cc], cc[f_kc]])
    ring_angle = np.concatenate([ai[f_cc], aj[f_cc], ac[f_kc]])
    pos = np.concatenate([obs.corner_xy, pi_xy[f_cc], pj_xy[f_cc], kc_xy[f_kc]]).reshape(-1, 2)
    legs = [Edges.legs(node_i, node_j, pi_xy[f_cc], pj_xy[f_cc]),
            Edges.legs(kc[f_kc], node_c, obs.corner_xy[kc[f_kc]], kc_xy[f_kc]),
            Edges.legs(k1[f_kk], k2[f_kk], obs.corner_xy[k1[f_kk]], obs.corner_xy[k2[f_kk]])]
    arcs, ring_keys, ring_sorted = _ring_arcs(obs, ring_nodes, ring_circle, ring_angle)
    graph = Graph.assemble(pos, [e.both_ways() for e in [*legs, arcs]])
    bounds = np.arange(n + 1) * _KEY
    lo = np.searchsorted(ring_keys, bounds[:-1])
    hi = np.searchsorted(ring_keys, bounds[1:])
    return BaseGraph(graph, ring_keys, ring_sorted, lo, hi)


def extend(base: BaseGraph, obs: GrownZones, points: FloatArray, valid: BoolArray,
           pairs_free: BoolArray | None = None) -> tuple[Graph, IntArray, IntArray]:
    """The base graph plus query points: returns the graph and each point's source and destination node.

    ``points`` are graph positions (clear of every grown zone where ``valid``); invalid points get
    nodes without edges. ``pairs_free``, when the caller has it, says which straight legs between the
    valid points (in ``np.triu_indices(valid.sum(), 1)`` order) enter no zone.
    """
    g = base.graph
    nb = len(g.pos)
    mq = len(points)
    src = nb + np.arange(mq)
    dst = nb + mq + np.arange(mq)
    vq = np.flatnonzero(valid)
    # candidate legs: query -> circle tangent, query -> corner, query -> query
    tq, tc, ta = point_tangents(points[vq], obs.centres, obs.radii)
    tq = vq[tq]
    t_xy, ok_t = _free_circle_ends(obs, tc, ta)
    tq, tc, ta, t_xy = tq[ok_t], tc[ok_t], ta[ok_t], t_xy[ok_t]
    qk, kk = np.nonzero(obs.corner_tangency(points[vq]))
    qk = vq[qk]
    a_idx, b_idx = np.triu_indices(len(vq), k=1)
    qa, qb = vq[a_idx], vq[b_idx]
    if pairs_free is None:
        a = np.concatenate([points[tq], points[qk], points[qa]])
        b = np.concatenate([t_xy, obs.corner_xy[kk], points[qb]])
        free = ~obs.zones.segments_blocked(a, b)
    else:
        a = np.concatenate([points[tq], points[qk]])
        b = np.concatenate([t_xy, obs.corner_xy[kk]])
        free = np.concatenate([~obs.zones.segments_blocked(a, b), pairs_free])
    n_t, n_k = len(tq), len(qk)
    f_t, f_k, f_q = free[:n_t], free[n_t:n_t + n_k], free[n_t + n_k:]
    tq, tc, ta, t_xy = tq[f_t], tc[f_t], ta[f_t], t_xy[f_t]
    qk, kk, qa, qb = qk[f_k], kk[f_k], qa[f_q], qb[f_q]
    nt = len(tq)
    t_out = nb + 2 * mq + np.arange(nt)
    t_in = t_out + nt
    pos = np.concatenate([g.pos, points, points, t_xy, t_xy]).reshape(-1, 2)
    parts = [
        Edges.legs(src[tq], t_out, points[tq], t_xy), Edges.legs(t_in, dst[tq], t_xy, points[tq]),
        Edges.legs(src[qk], kk, points[qk], obs.corner_xy[kk]), Edges.legs(kk, dst[qk], obs.corner_xy[kk], points[qk]),
        Edges.legs(src[qa], dst[qb], points[qa], points[qb]), Edges.legs(src[qb], dst[qa], points[qb], points[qa]),
    ]
    parts += _tangent_arcs(base, obs, tq, tc, ta, t_out, t_in)
    return g.extended(pos, parts), src, dst


def _tangent_arcs(base: BaseGraph, obs: GrownZones, owner: IntArray, circle: IntArray, angle: FloatArray,
                  t_out: IntArray, t_in: IntArray) -> list[Edges]:
    """Arcs from query tangent points to their neighbouring base nodes, and between tangent points of one gap.

    Arcs leave from a tangent point's source copy and arrive at its destination copy.
    """
    parts: list[Edges] = []
    if len(owner) == 0:
        return parts
    keys = circle * _KEY + angle
    lo, hi = base.ring_lo[circle], base.ring_hi[circle]
    has = hi > lo
    pos = np.searchsorted(base.ring_keys, keys)
    nxt = np.where(pos < hi, pos, lo)
    prv = np.where(pos > lo, pos - 1, hi - 1)
    rel = angle.copy()
    h = np.flatnonzero(has)
    if h.size:
        ang_next = base.ring_keys[nxt[h]] - circle[h] * _KEY
        ang_prev = base.ring_keys[prv[h]] - circle[h] * _KEY
        rel[h] = np.mod(angle[h] - ang_prev, TWO_PI)
        cs = np.concatenate([circle[h], circle[h]])
        st = np.concatenate([angle[h], angle[h]])
        sw = np.concatenate([np.mod(ang_next - angle[h], TWO_PI), -rel[h]])
        nodes = np.concatenate([base.ring_nodes[nxt[h]], base.ring_nodes[prv[h]]])
        ok = obs.arcs_free(cs, st, sw)
        out = Edges.arcs(obs, np.concatenate([t_out[h], t_out[h]])[ok], nodes[ok], cs[ok], st[ok], sw[ok])
        parts += [out, replace(out.reverse(), v=np.concatenate([t_in[h], t_in[h]])[ok])]
    # pairs of tangent points in one gap between base nodes (the whole circle when it has none)
    gap = np.where(has, circle * (len(base.ring_keys) + 1) + nxt, -1 - circle)
    order = np.lexsort((rel, gap))
    gs, rs = gap[order], rel[order]
    starts = np.flatnonzero(np.concatenate([[True], gs[1:] != gs[:-1]]))
    sizes = np.diff(np.concatenate([starts, [len(gs)]]))
    size_of = np.repeat(sizes, sizes)
    x = np.repeat(np.arange(len(gs)), size_of)
    y = np.repeat(np.repeat(starts, sizes), size_of) + (np.arange(len(x)) - np.repeat(np.cumsum(size_of) - size_of, size_of))
    keep = (y > x) & (owner[order[x]] != owner[order[y]])
    x, y = x[keep], y[keep]
    if len(x) == 0:
        return parts
    ox, oy = order[x], order[y]
    span = rs[y] - rs[x]
    whole = ~has[ox]

    def cat(arr: np.ndarray) -> np.ndarray:
        return np.concatenate([arr, arr[whole]])

    cs, st = cat(circle[ox]), cat(angle[ox])
    sw = np.concatenate([span, span[whole] - TWO_PI])
    ok = obs.arcs_free(cs, st, sw)
    fwd = Edges.arcs(obs, cat(t_out[ox])[ok], cat(t_in[oy])[ok], cs[ok], st[ok], sw[ok])
    parts += [fwd, replace(fwd.reverse(), u=cat(t_out[oy])[ok], v=cat(t_in[ox])[ok])]
    return parts
