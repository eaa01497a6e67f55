"""Tours for the tour-based baselines: the tour to patrol, its arc positions, and following it under constraints.

A :class:`Tour` is a closed visiting order of target indices with the arc position of every stop
(distance flown from the first stop along the tour, on the real travel costs ``ctx.cost_m``).
:func:`build_tour` solves it with :func:`colmas_app.policies.tsp.solve_tour` on a *planning* cost in
which the constraints shape the tour: links some UAV may not fly (``no_flight_path``) are penalised,
desired paths are free, so a single UAV rarely has to leave its tour (paper §5, Figure 4).

A :class:`TourFollower` is one UAV on a tour. Its rule: from the last tour stop reached, the next
stop is the first one along the tour that the UAV may choose (no-flight targets and no-flight paths
are skipped). When a desired path forces another target, the UAV makes a *detour* there and then
resumes from where it left the tour, so a desired path that runs against the tour never makes it
bounce back and forth. :func:`split_tour` cuts a tour into contiguous groups of balanced closed length
(the partition baseline).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from colmas_app.policies.base import PatrolContext, UavConstraints
from colmas_app.policies.tsp import solve_tour

__all__ = [
    "Tour",
    "TourFollower",
    "allowed_ignoring_desired",
    "build_tour",
    "closed_length",
    "patrol_set",
    "planning_targets",
    "split_tour",
]


@dataclass(frozen=True)
class Tour:
    """A closed visiting order over some targets (indices into ``ctx.target_ids``)."""

    order: tuple[int, ...]
    """Target indices in visiting order; the last leads back to the first."""
    arc_m: tuple[float, ...]
    """Distance [m] along the tour from ``order[0]`` to each stop."""
    length_m: float
    """Closed length L [m] (back to the first stop included)."""
    position: dict[int, int] = field(default_factory=dict, compare=False)
    """Target index → its place in ``order``."""

    def __post_init__(self) -> None:
        self.position.update({t: p for p, t in enumerate(self.order)})

    @classmethod
    def of(cls, order: Sequence[int], cost_m: np.ndarray) -> Tour:
        """The tour visiting ``order`` with arcs measured on ``cost_m``."""
        seq = [int(i) for i in order]
        legs = [float(cost_m[a, b]) for a, b in zip(seq, seq[1:] + seq[:1], strict=True)] if len(seq) > 1 else [0.0]
        arc = np.concatenate([[0.0], np.cumsum(legs[:-1])]) if seq else np.zeros(0)
        return cls(tuple(seq), tuple(float(a) for a in arc), float(sum(legs)) if seq else 0.0)


def closed_length(order: Sequence[int], cost_m: np.ndarray) -> float:
    """Length [m] of the closed walk through ``order`` (0 for fewer than two stops)."""
    if len(order) < 2:
        return 0.0
    seq = np.asarray(order, dtype=int)
    return float(cost_m[seq, np.roll(seq, -1)].sum())


def patrol_set(ctx: PatrolContext, uavs: Sequence[str]) -> np.ndarray:
    """(M,) bool: targets some UAV of ``uavs`` may visit, in the largest mutually reachable group."""
    m = len(ctx.target_ids)
    cost = np.asarray(ctx.cost_m, dtype=float)
    if m == 0:
        return np.zeros(0, dtype=bool)
    finite = np.isfinite(cost)
    hub = int(np.argmax(finite.sum(axis=1)))
    keep = finite[hub] & finite[:, hub]
    anyone = np.zeros(m, dtype=bool)
    for u in uavs:
        c = ctx.constraints.get(u)
        banned = c.no_targets if c is not None else set()
        anyone |= np.array([t not in banned for t in ctx.target_ids], dtype=bool)
    return keep & anyone


def planning_targets(ctx: PatrolContext) -> tuple[list[int], dict[str, set[int]]]:
    """What the team planner plans over: the patrol set of the whole team (target indices) and each UAV's
    no-flight targets (indices)."""
    nodes = np.flatnonzero(patrol_set(ctx, list(ctx.uav_ids))).tolist()
    banned = {u: {ctx.index[t] for t in c.no_targets if t in ctx.index} for u, c in ctx.constraints.items()}
    return nodes, banned


def _planning_cost(ctx: PatrolContext, uavs: Sequence[str]) -> np.ndarray:
    """Symmetric cost the TSP solves: real costs, forbidden links penalised, desired links free."""
    cost = np.array(ctx.cost_m, dtype=float)
    finite = np.isfinite(cost)
    top = float(cost[finite].max()) if finite.any() else 1.0
    cost[~finite] = 2.0 * top
    cost = 0.5 * (cost + cost.T)
    for u in uavs:
        c = ctx.constraints.get(u)
        if c is None:
            continue
        for a, b in c.no_paths:
            if a in ctx.index and b in ctx.index:
                i, j = ctx.index[a], ctx.index[b]
                cost[i, j] = cost[j, i] = cost[i, j] + top
        for a, targets in c.desired.items():
            for b in targets:
                if a in ctx.index and b in ctx.index:
                    i, j = ctx.index[a], ctx.index[b]
                    cost[i, j] = cost[j, i] = 0.0
    np.fill_diagonal(cost, 0.0)
    return cost


def _desired_links(ctx: PatrolContext, uavs: Sequence[str]) -> list[tuple[int, int]]:
    links: list[tuple[int, int]] = []
    for u in uavs:
        c = ctx.constraints.get(u)
        if c is not None:
            links += [(ctx.index[a], ctx.index[b]) for a, bs in c.desired.items() for b in bs
                      if a in ctx.index and b in ctx.index]
    return links


def build_tour(ctx: PatrolContext, nodes: Sequence[int], uavs: Sequence[str], *, seed: int = 0) -> Tour:
    """A short tour over ``nodes`` (target indices) shaped by the constraints of ``uavs``.

    Of the two directions the one following more desired paths wins, then the shorter on the real
    (possibly asymmetric) costs.
    """
    cost = np.asarray(ctx.cost_m, dtype=float)
    nodes = [int(i) for i in nodes]
    if len(nodes) <= 2:
        return Tour.of(nodes, cost)
    plan = _planning_cost(ctx, uavs)
    local = solve_tour(plan[np.ix_(nodes, nodes)], seed=seed)
    forward = [nodes[k] for k in local]
    backward = forward[:1] + forward[:0:-1]
    links = _desired_links(ctx, uavs)

    def score(order: Sequence[int]) -> tuple[int, float]:
        succ = {a: b for a, b in zip(order, [*order[1:], *order[:1]], strict=True)}
        return -sum(succ.get(a) == b for a, b in links), closed_length(order, cost)

    return Tour.of(min((forward, backward), key=score), cost)


def allowed_ignoring_desired(ctx: PatrolContext, uav: str, at: str | None) -> np.ndarray:
    """``ctx.allowed_next`` as if ``uav`` had no desired path out of ``at`` (the tour rule's own choice)."""
    c = ctx.constraints.get(uav)
    if c is None or at is None or not c.desired.get(at):
        return ctx.allowed_next(uav, at)
    stripped = UavConstraints(no_targets=c.no_targets, no_paths=c.no_paths, desired={})
    return replace(ctx, constraints={**ctx.constraints, uav: stripped}).allowed_next(uav, at)


@dataclass
class TourFollower:
    """One UAV following a tour (see the module docstring for the rule)."""

    tour: Tour
    place: int | None = None
    """Place in ``tour.order`` of the last tour stop reached by following the tour (None: not on it yet)."""
    expected: int | None = None
    """The target the tour rule sent the UAV to (arriving there advances ``place``)."""

    def arrived(self, at: int | None, *, board: bool = False) -> None:
        """The UAV reached target ``at``; with ``board``, a tour stop reached off the tour puts it on the tour."""
        if at is not None and (at == self.expected or (board and self.place is None and at in self.tour.position)):
            self.place = self.tour.position[at]
        self.expected = None

    def next_stop(self, ctx: PatrolContext, uav: str, at: str | None) -> int:
        """The next target (index) under the rule; joins the tour at its nearest allowed stop when off it."""
        allowed = ctx.allowed_next(uav, at)
        costs = ctx.costs_from(uav, at)
        order = self.tour.order
        if self.place is None:
            on_tour = [t for t in order if allowed[t]]
            if on_tour:
                self.expected = min(on_tour, key=lambda t: (costs[t], t))
                return self.expected
            return _nearest(allowed, costs, uav, at)
        free = allowed_ignoring_desired(ctx, uav, at)
        n = len(order)
        ahead = [order[(self.place + k) % n] for k in range(1, n + 1)]
        step = next((t for t in ahead if free[t]), None)
        if step is not None and allowed[step]:
            self.expected = step
            return step
        detour = next((t for t in ahead if allowed[t]), None)
        return detour if detour is not None else _nearest(allowed, costs, uav, at)


def _nearest(allowed: np.ndarray, costs: np.ndarray, uav: str, at: str | None) -> int:
    """The cheapest allowed target (ties by index)."""
    idx = np.flatnonzero(allowed)
    if idx.size == 0:
        where = f"target {at!r}" if at is not None else "where it is (inside a zone, or walled in?)"
        raise ValueError(f"{uav} may not fly to any target from {where}")
    return int(idx[np.argmin(costs[idx])]) if np.isfinite(costs[idx]).any() else int(idx[0])


def split_tour(tour: Tour, cost_m: np.ndarray, groups: int) -> list[list[int]]:
    """Cut ``tour`` into ``groups`` contiguous pieces minimising the longest closed piece.

    Every rotation is cut at equal arc length, the best is then improved by moving single boundary
    stops while the longest closed piece (its stops in tour order, closed back to its first) shrinks.
    """
    order = list(tour.order)
    n = len(order)
    groups = max(1, min(groups, n))
    if groups == 1:
        return [order]
    if groups == n:
        return [[t] for t in order]
    legs = np.array([cost_m[a, b] for a, b in zip(order, order[1:] + order[:1], strict=True)], dtype=float)
    best: tuple[float, list[int], int] | None = None
    for r in range(n):
        seq = order[r:] + order[:r]
        arc = np.concatenate([[0.0], np.cumsum(np.roll(legs, -r)[:-1])])
        span = arc[-1]
        cuts = _distinct([0] + [int(np.searchsorted(arc, span * j / groups)) for j in range(1, groups)] + [n])
        if cuts is None:
            continue
        worst = max(closed_length(seq[a:b], cost_m) for a, b in zip(cuts, cuts[1:], strict=False))
        if best is None or worst < best[0] - 1e-9:
            best = (worst, cuts, r)
    if best is None:
        size = -(-n // groups)
        return [order[k:k + size] for k in range(0, n, size)]
    _, cuts, r = best
    seq = order[r:] + order[:r]
    cuts = _polish(seq, cuts, cost_m)
    return [seq[a:b] for a, b in zip(cuts, cuts[1:], strict=False)]


def _distinct(cuts: list[int]) -> list[int] | None:
    """Cut positions made strictly increasing (no empty piece), or None when impossible."""
    fixed = [cuts[0]]
    for c in cuts[1:-1]:
        fixed.append(max(c, fixed[-1] + 1))
    fixed.append(cuts[-1])
    return fixed if all(a < b for a, b in zip(fixed, fixed[1:], strict=False)) else None


def _polish(seq: list[int], cuts: list[int], cost_m: np.ndarray) -> list[int]:
    def pieces_worst(cs: list[int]) -> tuple[float, float]:
        lengths = [closed_length(seq[a:b], cost_m) for a, b in zip(cs, cs[1:], strict=False)]
        return max(lengths), sum(lengths)

    current = pieces_worst(cuts)
    improved = True
    while improved:
        improved = False
        for k in range(1, len(cuts) - 1):
            for delta in (-1, 1):
                trial = list(cuts)
                trial[k] += delta
                if not (trial[k - 1] < trial[k] < trial[k + 1]):
                    continue
                value = pieces_worst(trial)
                if value[0] < current[0] - 1e-9 or (value[0] <= current[0] + 1e-9 and value[1] < current[1] - 1e-9):
                    cuts, current, improved = trial, value, True
    return cuts
