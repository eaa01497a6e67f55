"""The ``teams`` strategy: fly the best :class:`~colmas_app.policies.team_plans.TeamPlan` for the chosen objective.

Planning (:func:`~colmas_app.policies.team_plans.plan_teams`) groups the targets and gives each group
a team; this module flies it. Every UAV follows its group's tour
(:class:`~colmas_app.policies.tours.TourFollower`: no-flight targets and paths skipped, desired paths
flown as detours). A team of k keeps an even spacing in time, the *cyclic spacing for mixed speeds*:
member j is due at stop q at τ₀ + arc_q / v_min + j·P + i·k·P (P = L / (k·v_min)), and before each leg
a UAV loiters (``PatrolContext.hold_s``) just long enough to arrive on its slot, so a faster member
flies at the team's pace instead of catching up (unless the fastest alone would do better than the
paced team: then every member flies at full speed, see :attr:`~colmas_app.policies.team_plans.Group.paced`).
The first member to decide fixes τ₀. After a re-plan
(a change) the policy knows where and when every member flying a leg will next decide (the target it flies
to and its arrival, noted at its last decision), so the first member boards the whole team at once
(:func:`joint_boarding`: anchors at which some member reaches one of its entry stops exactly on a slot,
slots by the least total wait, the boarding with the least idleness meanwhile kept); each member then
takes its assigned slot when it decides, entering where that slot is due soonest. A group the change left
as it was (same stops in the same order, legs, team and pace) does not board again: it keeps its schedule. Without that knowledge (the start) the first member arrives on time at the stop after the one
it stands on, when that is on the tour, else at its nearest stop, and each later one takes the free slot
and entry stop it can reach soonest.

After a change (a target or UAV added or removed, a zone appears, a priority changes) the plan is
re-derived *from the one being flown*: the previous groups, less what disappeared, seed the search
next to fresh plans, and the better one is kept (the previous one on a tie, so the team does not
reshuffle for nothing).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import TeamPlan, candidate_plans, plan_value
from colmas_app.policies.tours import Tour, TourFollower, planning_targets

__all__ = ["Boarder", "Priority", "Shape", "TeamPolicy", "entries", "joint_boarding", "tour_rotation"]

Priority = Mapping[str, float] | Callable[[], Mapping[str, float]]
"""Target id → priority, or a function returning the current ones."""

Shape = Literal["any", "shared", "own"]
"""Which plans are allowed: ``any`` group count (``teams``), one tour ``shared`` by all (``cyclic_paced``),
or each UAV its ``own`` tour (``partition_time``: the min-max / min-sum partition on time)."""

LATE_FRACTION = 0.25
"""A member later than its slot by less than this fraction of the team's spacing P leaves at once."""

ENTRY_STOPS = 8
"""In a joint boarding a member may enter at one of this many nearest stops or next stops along the tour
(see :func:`entries`)."""


class TeamPolicy:
    """Flies the best team plan under ``objective`` (see the module docstring)."""

    name: str = "teams"

    def __init__(self, objective: str = "average", priority: Priority | None = None,
                 *, shape: Shape = "any", polish: bool = True) -> None:
        self.objective = objective
        self.polish = polish
        self.priority_source = priority
        """Target priorities: a mapping, or a function giving the current ones; None: the context's
        (``PatrolContext.priority``, read at every re-plan, so a timed event or live edit that changes a
        target's ``priority`` re-plans for it)."""
        self._ctx_priority: Mapping[str, float] = {}
        self.shape = shape
        if shape != "any":
            self.name = {"shared": "cyclic_paced", "own": "partition_time"}[shape]
        self.plan = TeamPlan(())
        self.seed = 0
        self.followers: dict[str, TourFollower] = {}
        self.group_of: dict[str, int] = {}
        self.slot: dict[str, int] = {}
        self.anchor_s: dict[int, float] = {}
        self.target_ids: list[str] = []
        self._planned_cost: np.ndarray | None = None
        """The cost matrix the plan was made on: when targets move the engine refreshes ``ctx.cost_m`` at
        every decision, the slot schedule is stale, and the team flies unpaced (as ``cyclic`` does)."""
        self.eta: dict[str, tuple[str, float]] = {}
        """UAV → (the target it flies to, when it gets there [s]), noted at each decision (kept across re-plans:
        where and when each member decides next is what a joint boarding plans with)."""
        self.reserved: dict[str, int] = {}
        """UAV → the slot a joint boarding gave it, until it decides and takes it."""
        self._tours: list[Tour] = []
        """Each group's tour as boarded (in the indices of ``target_ids``)."""
        self._flown: list[tuple[tuple[str, ...], float]] = []
        """Each group's team and pace as boarded (a group the change left as it was keeps its schedule)."""

    # ---------------------------------------------------------------- planning
    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.seed = int(seed.generate_state(1)[0])
        self._plan(ctx, keep=False)

    def world_changed(self, ctx: PatrolContext) -> None:
        self._plan(ctx, keep=True)

    @property
    def priority(self) -> Mapping[str, float]:
        source = self.priority_source
        if source is None:
            return self._ctx_priority
        return (source() if callable(source) else source) or {}

    def weights(self, ctx: PatrolContext) -> np.ndarray:
        return np.array([float(self.priority.get(t, 1.0)) for t in ctx.target_ids], dtype=float)

    def _candidates(self, ctx: PatrolContext, *, keep: bool, objective: str | None = None,
                    **options: Any) -> list[TeamPlan]:
        """The planner's plans for the context (seeded from the plan being flown when ``keep``), for the
        policy's objective unless ``objective`` is given."""
        self._ctx_priority = ctx.priority
        nodes, banned = planning_targets(ctx)
        start = self._previous(ctx, nodes) if keep else None
        return candidate_plans(ctx.cost_m, nodes, list(ctx.uav_ids), ctx.speed_mps, weights=self.weights(ctx),
                               objective=objective or self.objective, banned=banned, seed=self.seed, start=start,
                               polish=self.polish, **options)

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        counts = {"any": None, "shared": [1], "own": [len(ctx.uav_ids)]}[self.shape]
        self.plan = self._candidates(ctx, keep=keep, group_counts=counts)[0]
        self._boarding(ctx)

    def _boarding(self, ctx: PatrolContext) -> None:
        """Every UAV (re)boards its group's tour of ``self.plan`` at its next decision, except in a group the
        change left as it was (the same stops in the same order, legs, team and pace): that one keeps
        flying its schedule."""
        old_ids, old_tours, old_followers = self.target_ids, self._tours, self.followers
        old_slot, old_anchor, old_reserved = self.slot, self.anchor_s, self.reserved
        self.target_ids = list(ctx.target_ids)
        self._planned_cost = ctx.cost_m
        self.group_of = self.plan.owner()
        self.followers = {}
        self.slot = {}
        self.anchor_s = {}
        self.reserved = {}
        self._tours = []
        for g, grp in enumerate(self.plan.groups):
            tour = Tour.of(grp.order, ctx.cost_m)
            self._tours.append(tour)
            for u in grp.uavs:
                self.followers[u] = TourFollower(tour)
            for h, old in enumerate(old_tours):
                shift = tour_rotation(old, old_ids, tour, ctx.target_ids)
                if shift is None or self._flown[h] != (grp.uavs, grp.pace_mps):
                    continue
                for u in grp.uavs:
                    was = old_followers.get(u)
                    if was is not None:
                        self.followers[u].place = (None if was.place is None else
                                                   (was.place - shift) % len(tour.order))
                        self.followers[u].expected = (None if was.expected is None else
                                                      ctx.index.get(old_ids[was.expected]))
                    if u in old_slot:
                        self.slot[u] = old_slot[u]
                    elif u in old_reserved:  # a joint boarding still under way goes on
                        self.reserved[u] = old_reserved[u]
                if h in old_anchor:
                    self.anchor_s[g] = old_anchor[h] + old.arc_m[shift] / grp.pace_mps
                break
        self._flown = [(grp.uavs, grp.pace_mps) for grp in self.plan.groups]

    def _previous(self, ctx: PatrolContext, nodes: list[int]) -> list[tuple[list[int], list[str]]] | None:
        """The groups being flown, in the new context's indices, less what disappeared, plus what is new."""
        if not self.plan.groups:
            return None
        keep = set(nodes)
        groups: list[tuple[list[int], list[str]]] = []
        for g in self.plan.groups:
            targets = [ctx.index[self.target_ids[t]] for t in g.order
                       if t < len(self.target_ids) and self.target_ids[t] in ctx.index]
            targets = [t for t in targets if t in keep]
            team = [u for u in g.uavs if u in ctx.speed_mps]
            if targets and team:
                groups.append((targets, team))
        if not groups:
            return None
        placed = {t for p, _ in groups for t in p}
        cost = np.asarray(ctx.cost_m, dtype=float)
        for t in nodes:
            if t not in placed:
                near = min(range(len(groups)), key=lambda h: min(float(cost[s, t]) for s in groups[h][0]))
                groups[near][0].append(t)
        seated = {u for _, team in groups for u in team}
        for u in ctx.uav_ids:
            if u not in seated:
                groups[0][1].append(u)
        return groups

    def value(self, ctx: PatrolContext) -> float:
        """The plan's objective in closed form [s]."""
        return plan_value(self.plan, self.weights(ctx), self.objective)[0]

    # ---------------------------------------------------------------- flying
    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        target = ctx.target_ids[self._step(uav, at, ctx)]
        self.note(uav, at, target, ctx)
        return target

    def note(self, uav: str, at: str | None, target: str, ctx: PatrolContext) -> None:
        """Remember when ``uav``, leaving ``at`` for ``target`` now (after its hold), will get there."""
        leg_s = float(ctx.costs_from(uav, at)[ctx.index[target]]) / max(ctx.speed_mps.get(uav, 1.0), 1e-9)
        self.eta[uav] = (target, ctx.time_s + ctx.hold_s.get(uav, 0.0) + leg_s)

    def _step(self, uav: str, at: str | None, ctx: PatrolContext) -> int:
        follower = self.followers.get(uav)
        if follower is None:
            follower = self.followers[uav] = TourFollower(Tour.of([], ctx.cost_m))
        follower.arrived(ctx.index.get(at) if at is not None else None)
        g = self.group_of.get(uav)
        if g is None:
            return follower.next_stop(ctx, uav, at)
        group = self.plan.groups[g]
        if follower.place is None:
            step = self._join(uav, at, ctx, g, follower)
            if step is not None:
                return step
        order = follower.tour.order
        succ = order[(follower.place + 1) % len(order)] if follower.place is not None else None
        costs = ctx.costs_from(uav, at)
        here = ctx.index.get(at) if at is not None else None
        if succ is not None and _unconstrained(ctx, uav) and succ != here and np.isfinite(costs[succ]):
            step = follower.expected = succ  # the tour rule's answer, without scanning the tour
        else:
            step = follower.next_stop(ctx, uav, at)
        if (len(group.uavs) > 1 and group.paced and ctx.cost_m is self._planned_cost and step == succ
                and uav in self.slot):
            flight_s = float(costs[step]) / ctx.speed_mps[uav]
            due = self._next_slot(g, self.slot[uav], follower.tour, step, ctx.time_s + flight_s)
            ctx.hold_s[uav] = max(0.0, due - ctx.time_s - flight_s)
        return step

    def _period(self, g: int) -> float:
        grp = self.plan.groups[g]
        return grp.period_s

    def _next_slot(self, g: int, slot: int, tour: Tour, stop: int, earliest_s: float) -> float:
        """The first time ≥ ``earliest_s`` (less the lateness allowance) member ``slot`` is due at ``stop``."""
        grp = self.plan.groups[g]
        period = self._period(g)
        lap = period * len(grp.uavs)
        base = self.anchor_s[g] + tour.arc_m[tour.position[stop]] / grp.pace_mps + slot * period
        if lap <= 0 or not math.isfinite(lap):
            return earliest_s
        laps = math.ceil((earliest_s - LATE_FRACTION * period - base) / lap)
        return base + laps * lap

    def _board_team(self, uav: str, at: str | None, ctx: PatrolContext, g: int, stops: list[int]) -> int | None:
        """The first member to decide after a re-plan boards every member whose next decision is known
        (:func:`joint_boarding`) and returns its own entry stop; None when it is the only one known."""
        grp = self.plan.groups[g]
        only = np.zeros(len(ctx.target_ids), dtype=bool)
        only[stops] = True
        members = [uav]
        here = ctx.index.get(at) if at is not None else None
        team = [Boarder(ctx.costs_from(uav, at), ctx.time_s, ctx.speed_mps[uav], only, here)]
        for u in grp.uavs:
            eta = self.eta.get(u)
            if u == uav or u in self.slot or eta is None or eta[0] not in ctx.index or ctx.heading.get(u) != eta[0]:
                continue
            j = ctx.index[eta[0]]
            members.append(u)
            team.append(Boarder(ctx.cost_m[j], max(eta[1], ctx.time_s), ctx.speed_mps[u], ctx.allowed_next(u, eta[0]), j))
        if len(members) < 2:
            return None
        board = joint_boarding(self.followers[uav].tour, grp.pace_mps, self._period(g), len(grp.uavs), team,
                               ctx.last_visit_s, ctx.time_s, self.weights(ctx))
        if board is None:
            return None
        anchor_s, slots, step, due_s = board
        self.anchor_s[g] = anchor_s
        self.slot[uav] = slots[0]
        self.reserved.update(zip(members[1:], slots[1:], strict=True))
        ctx.hold_s[uav] = max(0.0, due_s - ctx.time_s - float(team[0].costs_m[step]) / team[0].speed_mps)
        return step

    def _join(self, uav: str, at: str | None, ctx: PatrolContext, g: int, follower: TourFollower) -> int | None:
        """Board the group's tour: the first member fixes the schedule, later ones take a free slot."""
        grp = self.plan.groups[g]
        tour = follower.tour
        allowed = ctx.allowed_next(uav, at)
        costs = ctx.costs_from(uav, at)
        stops = [t for t in tour.order if allowed[t] and np.isfinite(costs[t])]
        if not stops:
            return None
        v = ctx.speed_mps[uav]
        if len(grp.uavs) == 1 or not grp.paced or ctx.cost_m is not self._planned_cost:
            step = min(stops, key=lambda t: (costs[t], t))
            follower.expected = step
            return step
        if g not in self.anchor_s:
            board = self._board_team(uav, at, ctx, g, stops)
            if board is not None:
                follower.expected = board
                return board
            here = ctx.index.get(at) if at is not None else None
            ahead = tour.order[(tour.position[here] + 1) % len(tour.order)] if here in tour.position else None
            step = ahead if ahead in stops else min(stops, key=lambda t: (costs[t], t))
            arrive = ctx.time_s + float(costs[step]) / v
            self.anchor_s[g] = arrive - tour.arc_m[tour.position[step]] / grp.pace_mps
            self.slot[uav] = 0
            follower.expected = step
            return step
        taken = {self.slot[u] for u in grp.uavs if u in self.slot}
        held = {j for u, j in self.reserved.items() if u != uav and u in grp.uavs}
        mine = self.reserved.pop(uav, None)
        free = ([mine] if mine is not None and mine not in taken else
                [j for j in range(len(grp.uavs)) if j not in taken | held] or
                [j for j in range(len(grp.uavs)) if j not in taken] or [0])
        best: tuple[float, int, int] | None = None
        for t in stops:
            arrive = ctx.time_s + float(costs[t]) / v
            for j in free:
                due = self._next_slot(g, j, tour, t, arrive + LATE_FRACTION * self._period(g))
                if best is None or due < best[0]:
                    best = (due, t, j)
        assert best is not None
        due, step, j = best
        self.slot[uav] = j
        ctx.hold_s[uav] = max(0.0, due - ctx.time_s - float(costs[step]) / v)
        follower.expected = step
        return step


@dataclass(frozen=True)
class Boarder:
    """A member about to board: where it decides next and when."""

    costs_m: np.ndarray
    """(M,) distances [m] from there to every target."""
    time_s: float
    speed_mps: float
    allowed: np.ndarray
    """(M,) bool: the targets it may fly to from there."""
    at: int | None = None
    """The target it decides at (None: away from any target)."""


def entries(tour: Tour, b: Boarder) -> np.ndarray:
    """Positions on ``tour`` where ``b`` may enter: its ``ENTRY_STOPS`` nearest allowed stops and, when it
    stands on the tour, the next ``ENTRY_STOPS`` stops along it."""
    n = len(tour.order)
    c = np.asarray(b.costs_m, dtype=float)[list(tour.order)]
    ok = np.isfinite(c) & np.asarray(b.allowed, dtype=bool)[list(tour.order)]
    pos = np.flatnonzero(ok)
    near = pos[np.argsort(c[pos], kind="stable")[:ENTRY_STOPS]]
    if b.at not in tour.position:
        return near
    ahead = (tour.position[b.at] + 1 + np.arange(min(ENTRY_STOPS, n - 1))) % n
    return np.unique(np.concatenate([near, ahead[ok[ahead]]]))


def joint_boarding(tour: Tour, pace_mps: float, period_s: float, slots: int, team: Sequence[Boarder],
                   last_visit_s: np.ndarray, now_s: float, weights: np.ndarray | None = None
                   ) -> tuple[float, list[int], int, float] | None:
    """Board members of a paced team of ``slots`` onto ``tour`` at once, for the least idleness meanwhile.

    Slot j is due at stop q at τ + arc_q / pace + j·P + m·k·P (any whole m). A member's due time for a slot
    is the first due time at one of its :func:`entries` at or after it can get there; once on its slot it
    visits every stop on the slot's schedule. Candidate anchors are those at which some member reaches
    an entry exactly on a slot; for each, members get distinct slots by the least total wait (Hungarian).
    The boarding kept is the one with the least idleness of the tour's targets (weighted by ``weights``:
    ∫ Σ w·idleness dt from ``now_s`` until a lap after the latest member is on its slot, from
    ``last_visit_s`` and each member's visit where it decides next), then the earliest last member.
    Returns (τ, each member's slot, member 0's entry stop, its due time), or None when a member has no entry.
    """
    order = np.asarray(tour.order, dtype=int)
    offset = np.asarray(tour.arc_m, dtype=float) / pace_mps
    lap = period_s * slots
    if not (order.size and lap > 0 and math.isfinite(lap)) or len(team) > slots:
        return None
    options = []
    for b in team:
        pos = entries(tour, b)
        if pos.size == 0:
            return None
        options.append((pos, b.time_s + np.asarray(b.costs_m, dtype=float)[order[pos]] / b.speed_mps))
    from scipy.optimize import linear_sum_assignment  # here: a run that never re-boards a team loads no scipy

    starts = np.array([b.time_s for b in team])[:, None]
    spacing = np.arange(slots) * period_s
    boardings = []
    for tau in np.unique(np.concatenate([np.mod(arrive - offset[pos], period_s) for pos, arrive in options])):
        due = np.empty((len(team), slots))
        stop = np.empty((len(team), slots), dtype=int)
        for i, (pos, arrive) in enumerate(options):
            base = tau + offset[pos][:, None] + spacing[None, :]
            when = base + np.ceil((arrive[:, None] - base) / lap - 1e-9) * lap
            k = np.argmin(when, axis=0)
            due[i], stop[i] = when[k, np.arange(slots)], pos[k]
        rows, cols = linear_sum_assignment(due - starts)
        assigned = cols[np.argsort(rows)]
        boardings.append((float(tau), assigned, due[np.arange(len(team)), assigned], int(stop[0, assigned[0]])))
    end_s = max(float(b[2].max()) for b in boardings) + lap
    last = np.asarray(last_visit_s, dtype=float)[order]
    w = np.ones(order.size) if weights is None else np.asarray(weights, dtype=float)[order]
    met = [(tour.position[b.at], b.time_s) for b in team if b.at in tour.position and b.time_s > now_s]
    laps = np.arange(int(math.ceil((end_s - now_s) / lap)) + 1) * lap
    best: tuple[tuple[float, float], int] | None = None
    for n, (tau, assigned, dues, _) in enumerate(boardings):
        first = tau + offset[:, None] + assigned[None, :] * period_s  # (stops, members): each one's slot times
        first = first + np.ceil((dues[None, :] - first) / lap - 1e-9) * lap
        visits = (first[:, :, None] + laps[None, None, :]).reshape(order.size, -1)
        extra = np.full((order.size, len(met) + 1), end_s)  # where members decide next: a visit there
        for k, (p, t_s) in enumerate(met):
            extra[p, k] = t_s
        points = np.sort(np.clip(np.concatenate([visits, extra], axis=1), now_s, end_s), axis=1)
        prev = np.concatenate([last[:, None], points[:, :-1]], axis=1)
        area = float((w * (((points - prev) ** 2).sum(axis=1) - (now_s - last) ** 2)).sum() / 2)
        score = (area, float(dues.max()))
        if best is None or score < best[0]:
            best = (score, n)
    assert best is not None
    tau, assigned, dues, entry = boardings[best[1]]
    return tau, [int(j) for j in assigned], int(order[entry]), float(dues[0])


def tour_rotation(old: Tour, old_ids: Sequence[str], new: Tour, new_ids: Sequence[str]) -> int | None:
    """The place in ``old`` of ``new``'s first stop when ``new`` is ``old`` rotated (the same targets by id in
    the same order, the same legs); None otherwise."""
    if len(old.order) != len(new.order) or not new.order or not math.isclose(old.length_m, new.length_m,
                                                                              rel_tol=1e-9, abs_tol=1e-6):
        return None
    first = new_ids[new.order[0]]
    shift = next((p for p, t in enumerate(old.order) if old_ids[t] == first), None)
    if shift is None:
        return None
    n = len(old.order)
    for k in range(n):
        a, b = old.order[(shift + k) % n], new.order[k]
        arc = (old.arc_m[(shift + k) % n] - old.arc_m[shift]) % old.length_m if k else 0.0
        if old_ids[a] != new_ids[b] or not math.isclose(arc, new.arc_m[k], rel_tol=1e-9, abs_tol=1e-6):
            return None
    return shift


def _unconstrained(ctx: PatrolContext, uav: str) -> bool:
    """Whether ``uav`` has no no-flight target, no-flight path nor desired path."""
    c = ctx.constraints.get(uav)
    return c is None or not (c.no_targets or c.no_paths or c.desired)
