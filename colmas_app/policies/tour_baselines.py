"""The tour-based baselines: one tour shared by the whole team (``cyclic``) or one tour per UAV (``partition``).

``cyclic`` (Chevaleyre 2004, "single cycle"): one TSP tour over every target, all UAVs following it
in the same direction, evenly spaced in *time*: with n UAVs at speed v on a tour of length L, each
target is then visited every L/(n·v) — the worst idleness — and the time-averaged idleness is half
that. The UAVs start anywhere: the first UAV to decide joins the tour at its nearest stop and fixes
the phase; every later one takes, among "fly to tour stop m" and "fly to target x, then to tour stop
m", the entry and free slot of the schedule it can fill soonest, and loiters where it is
(``PatrolContext.hold_s``) until that slot comes by, so the spacing is exact from any start. Mixed
speeds cannot keep an even spacing; each UAV is then planned at its own speed and the faster ones
catch up.

``partition`` (Chevaleyre's "partition" strategy): the tour is cut into n contiguous pieces of
balanced closed length (:func:`~colmas_app.policies.tours.split_tour`), each piece gets its own
TSP tour, and the pieces are assigned to the UAVs by the Hungarian method
(:func:`scipy.optimize.linear_sum_assignment`) on the distance from each UAV to each piece. A target
a UAV may not visit is handed to the nearest piece whose UAV may. The worst idleness is the longest
piece's period; it beats ``cyclic`` on clustered layouts, where the single tour wastes its time on
the long legs between clusters.

Both re-derive their tours when the world changes (a zone appears, a target is added): the UAVs
finish their current leg and join the new plan from there.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import Group, TeamPlan, group_length_m
from colmas_app.policies.tours import Tour, TourFollower, build_tour, patrol_set, split_tour

__all__ = ["CyclicPolicy", "PartitionPolicy", "partition_plan", "partition_tours", "uav_costs"]

def uav_costs(ctx: PatrolContext, uav: str) -> np.ndarray:
    """(M,) distances [m] from where ``uav`` is best known: its position, else the target it heads to."""
    if uav in ctx.start_cost_m and len(ctx.start_cost_m[uav]) == len(ctx.target_ids):
        return np.asarray(ctx.start_cost_m[uav], dtype=float)
    heading = ctx.heading.get(uav)
    if heading is not None and heading in ctx.index:
        return np.asarray(ctx.cost_m[ctx.index[heading]], dtype=float)
    return np.zeros(len(ctx.target_ids))


class CyclicPolicy:
    """All UAVs on one TSP tour, evenly spaced in time (see the module docstring)."""

    name = "cyclic"

    def __init__(self) -> None:
        self.tour = Tour((), (), 0.0)
        self.followers: dict[str, TourFollower] = {}
        self.prefix: dict[str, list[int]] = {}
        """Per UAV, the targets left of its entry onto the tour ([] once it is on it or joined the nearest stop)."""
        self.anchor_m: float | None = None
        self.slots = 1
        self.free_slots: list[int] = []
        self.seed = 0

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.seed = int(seed.generate_state(1)[0])
        self._plan(ctx)

    def world_changed(self, ctx: PatrolContext) -> None:
        self._plan(ctx)

    def _plan(self, ctx: PatrolContext) -> None:
        nodes = np.flatnonzero(patrol_set(ctx, ctx.uav_ids))
        self.tour = build_tour(ctx, nodes.tolist(), ctx.uav_ids, seed=self.seed)
        self.followers = {u: TourFollower(self.tour) for u in ctx.uav_ids}
        self.prefix = {}
        self.anchor_m = None
        self.slots = max(1, len(ctx.uav_ids))
        self.free_slots = list(range(self.slots))

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        follower = self.followers.setdefault(uav, TourFollower(self.tour))
        follower.arrived(ctx.index.get(at) if at is not None else None)
        allowed = ctx.allowed_next(uav, at)
        queued = self.prefix.get(uav)
        if queued is None and follower.place is None and self.tour.length_m > 0:
            queued = self.prefix[uav] = self._join(uav, at, ctx, allowed)
        if queued:
            step = queued.pop(0)
            if allowed[step]:
                if not queued:
                    follower.expected = step
                return ctx.target_ids[step]
            queued.clear()
        return ctx.target_ids[follower.next_stop(ctx, uav, at)]

    def _join(self, uav: str, at: str | None, ctx: PatrolContext, allowed: np.ndarray) -> list[int]:
        """The entry (one or two targets, the last a tour stop) that reaches a free time slot soonest."""
        tour = self.tour
        costs = ctx.costs_from(uav, at)
        c = ctx.constraints.get(uav)
        banned = c.no_targets if c is not None else set()
        visitable = np.isfinite(costs) & np.array([t not in banned for t in ctx.target_ids], dtype=bool)
        stops = np.array([t for t in tour.order if visitable[t]], dtype=int)
        first = np.flatnonzero(allowed & visitable)
        if stops.size == 0 or first.size == 0:
            return []
        arc = np.full(len(ctx.target_ids), np.nan)
        arc[list(tour.order)] = tour.arc_m
        # where on the tour a UAV entering along a route of ``dist`` metres would be at time 0
        clock = ctx.speed_mps.get(uav, 1.0) * ctx.time_s
        routes, dist = _routes(ctx.cost_m, costs, first, stops)
        phase = np.mod(arc[routes[:, -1]] - clock - dist, tour.length_m)
        if self.anchor_m is None:
            pick = int(np.lexsort((dist, routes[:, 0] != routes[:, -1]))[0])
            self.anchor_m = float(phase[pick])
            self.free_slots.remove(0)
            return _route_list(routes[pick])
        # a later UAV takes the entry and free slot that it reaches soonest, then loiters until its slot
        # comes by: its phase drops by v·w while it waits w seconds, so the spacing is exact from any start
        spacing = tour.length_m / self.slots
        slots = np.array(self.free_slots, dtype=float)
        ahead = np.mod(phase[:, None] - self.anchor_m - slots[None, :] * spacing, tour.length_m)
        ahead[np.isclose(ahead, tour.length_m, rtol=0.0, atol=1e-6 * spacing)] = 0.0
        total = dist[:, None] + ahead
        pick, slot = (int(i) for i in np.unravel_index(int(np.argmin(total)), total.shape))
        self.free_slots.pop(slot)
        ctx.hold_s[uav] = float(ahead[pick, slot]) / ctx.speed_mps.get(uav, 1.0)
        return _route_list(routes[pick])


def _routes(cost: np.ndarray, costs: np.ndarray, first: np.ndarray, stops: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Entry routes as rows of three target indices ("fly to a stop", padded by repeating it, and "fly to a
    first target, then to a stop"), and their lengths."""
    direct = first[np.isin(first, stops)]
    leg = cost[np.ix_(first, stops)]
    x, k = np.nonzero(np.isfinite(leg) & (first[:, None] != stops[None, :]))
    routes = np.vstack([np.column_stack([direct, direct, direct]), np.column_stack([first[x], first[x], stops[k]])])
    return routes, np.concatenate([costs[direct], costs[first[x]] + leg[x, k]])


def _route_list(route: np.ndarray) -> list[int]:
    """A route row as the list of targets to fly to (the left padding dropped)."""
    out: list[int] = []
    for t in route.tolist():
        if not out or out[-1] != t:
            out.append(int(t))
    return out


class PartitionPolicy:
    """One tour per UAV over a balanced piece of the targets (see the module docstring)."""

    name = "partition"

    def __init__(self) -> None:
        self.followers: dict[str, TourFollower] = {}
        self.pieces: dict[str, list[int]] = {}
        """Per UAV, the targets (indices) of its piece."""
        self.seed = 0

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.seed = int(seed.generate_state(1)[0])
        self._plan(ctx)

    def world_changed(self, ctx: PatrolContext) -> None:
        self._plan(ctx)

    def _plan(self, ctx: PatrolContext) -> None:
        self.pieces, tours = partition_tours(ctx, self.seed)
        self.followers = {u: TourFollower(tour) for u, tour in tours.items()}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        follower = self.followers.get(uav)
        if follower is None:
            follower = self.followers[uav] = TourFollower(Tour.of([], ctx.cost_m))
        follower.arrived(ctx.index.get(at) if at is not None else None, board=True)
        return ctx.target_ids[follower.next_stop(ctx, uav, at)]


def partition_tours(ctx: PatrolContext, seed: int) -> tuple[dict[str, list[int]], dict[str, Tour]]:
    """``partition``'s plan: per UAV its piece of the targets (indices) and that piece's tour (the module docstring)."""
    uavs = list(ctx.uav_ids)
    if not uavs:
        return {}, {}
    nodes = np.flatnonzero(patrol_set(ctx, uavs))
    cost = np.asarray(ctx.cost_m, dtype=float)
    pieces = _assign(ctx, uavs, split_tour(build_tour(ctx, nodes.tolist(), uavs, seed=seed), cost, len(uavs)))
    return pieces, {u: build_tour(ctx, piece, [u], seed=seed) for u, piece in pieces.items()}


def partition_plan(ctx: PatrolContext, seed: int) -> TeamPlan:
    """``partition``'s plan as a :class:`~colmas_app.policies.team_plans.TeamPlan`: a group of one per UAV, its piece's
    tour flown at the UAV's speed (a UAV with an empty piece gets no group)."""
    cost = np.asarray(ctx.cost_m, dtype=float)
    groups = []
    for u, tour in partition_tours(ctx, seed)[1].items():
        if tour.order:
            v = float(ctx.speed_mps[u])
            groups.append(Group(tuple(tour.order), (u,), group_length_m(cost, tour.order), v, v))
    return TeamPlan(tuple(groups))


def _assign(ctx: PatrolContext, uavs: list[str], pieces: list[list[int]]) -> dict[str, list[int]]:
    """Pieces to UAVs (Hungarian on the distance to each piece), then targets a UAV may not visit moved on."""
    banned = [_banned(ctx, u) for u in uavs]
    where = np.array([uav_costs(ctx, u) for u in uavs]).reshape(len(uavs), len(ctx.target_ids))
    finite = np.isfinite(ctx.cost_m)
    penalty = 10.0 * (float(ctx.cost_m[finite].max()) if finite.any() else 1.0) + 1.0
    score = np.zeros((len(uavs), len(pieces)))
    for g, piece in enumerate(pieces):
        reach = where[:, piece]
        score[:, g] = np.where(np.isfinite(reach), reach, penalty).min(axis=1) if piece else 0.0
        score[:, g] += penalty * np.array([sum(t in b for t in piece) for b in banned])
    rows, cols = linear_sum_assignment(score)
    owned: dict[str, list[int]] = {uavs[r]: list(pieces[g]) for r, g in zip(rows, cols, strict=True)}
    for r, u in enumerate(uavs):
        if u not in owned:
            # more UAVs than pieces: the extra ones share the piece closest to them
            owned[u] = list(pieces[int(np.argmin(score[r]))])
    for u in uavs:
        for t in [t for t in owned[u] if t in banned[uavs.index(u)]]:
            owned[u].remove(t)
            others = [v for v in uavs if v != u and t not in banned[uavs.index(v)]]
            if others:
                best = min(others, key=lambda v: (min((ctx.cost_m[t, s] for s in owned[v]), default=np.inf),
                                                   uavs.index(v)))
                owned[best].append(t)
    return owned


def _banned(ctx: PatrolContext, uav: str) -> set[int]:
    c = ctx.constraints.get(uav)
    return {ctx.index[t] for t in c.no_targets if t in ctx.index} if c is not None else set()
