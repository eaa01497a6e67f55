"""The baseline strategies the learner is compared with, all behind the :class:`Policy` interface.

=============  ==================================================================================
``cyclic``     Chevaleyre 2004: one TSP tour, UAVs evenly spaced on it in time
               (:class:`~colmas_app.policies.tour_baselines.CyclicPolicy`).
``partition``  one tour per UAV over a balanced piece of the targets
               (:class:`~colmas_app.policies.tour_baselines.PartitionPolicy`).
``nearest``    the paper's nearest-neighbour strategy (§7): fly to the closest target. From a target
               the closest other target is usually the one just left, so UAVs ping-pong between two
               targets and abandon the rest: its idleness grows with the horizon. That is the point
               of the baseline, not a bug.
``reactive``   Machado et al. 2002's *conscientious reactive* agent: among its neighbours, go to
               the one *it* visited longest ago (its own memory, no communication). Neighbours are
               the k nearest targets (k = ``LearningSettings.actions``), repaired until every
               target stays reachable (:func:`~colmas_app.policies.candidates.build_candidates`),
               the learner's own action sets without tour links; on a benchmark graph that is
               the k nearest in the metric closure, close to the graph's adjacency.
``hpcc``       Almeida et al. 2004's *heuristic pathfinder cognitive coordinated* agents, as read
               here: a central coordinator gives a UAV that reached its goal a new goal anywhere,
               the target with the most idleness per unit of travel, ``I / d`` (shared idleness
               over distance from the UAV), among the targets no other UAV is heading for or
               aiming at; the *pathfinder* then routes it through idle targets: each next stop is
               the most idle unclaimed target that brings it closer to the goal while the whole
               route stays within 1.5x the direct distance (else the goal itself). Measured on
               SimPatrol Map A (5 and 10 agents): ``I / d`` 1.4-1.6x cyclic, a normalised
               ``I/I_max - d/d_max`` 2.1x; ``I / d**2`` (``distance_power=2``) 1.25-1.3x but worse
               for a single agent. A route budget of 1.5x beat 1.25x on the geographic scenarios.
``random``     a uniformly drawn allowed target, from the seed given to ``reset``.
=============  ==================================================================================

Every strategy chooses only among ``ctx.allowed_next`` (no-flight targets and paths, desired paths)
and re-derives what depends on the costs in ``world_changed``. All are deterministic under the seed
passed to ``reset``.
"""

from __future__ import annotations

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.candidates import CandidateSets, build_candidates, nearest_actions
from colmas_app.policies.tour_baselines import CyclicPolicy, PartitionPolicy

__all__ = [
    "CyclicPolicy",
    "HpccPolicy",
    "NearestPolicy",
    "PartitionPolicy",
    "RandomPolicy",
    "ReactivePolicy",
]


def _best(candidates: np.ndarray, *keys: np.ndarray) -> int:
    """The candidate minimising ``keys`` (arrays over all targets) lexicographically, first key first;
    remaining ties go to the earlier candidate."""
    left = np.asarray(candidates)
    for key in keys:
        values = key[left]
        left = left[values == values.min()]
        if left.size == 1:
            break
    return int(left[0])


def _allowed(ctx: PatrolContext, uav: str, at: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the allowed targets, costs from here); raises when nothing is allowed."""
    allowed = ctx.allowed_next(uav, at)
    idx = np.flatnonzero(allowed)
    if idx.size == 0:
        raise ValueError(f"{uav} may not fly to any target from {at or 'its position'}")
    return idx, ctx.costs_from(uav, at)


class NearestPolicy:
    """The closest allowed target (ties by target order)."""

    name = "nearest"

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        """Nothing to prepare."""

    def world_changed(self, ctx: PatrolContext) -> None:
        """Nothing depends on the costs between decisions."""

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        idx, costs = _allowed(ctx, uav, at)
        return ctx.target_ids[_best(idx, costs)]


class RandomPolicy:
    """A uniformly drawn allowed target."""

    name = "random"

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.rng = np.random.default_rng(seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        """Nothing depends on the costs."""

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        idx, _ = _allowed(ctx, uav, at)
        return ctx.target_ids[int(idx[self.rng.integers(idx.size)])]


class ReactivePolicy:
    """Conscientious reactive: the neighbour this UAV itself visited longest ago."""

    name = "reactive"

    def __init__(self, k: int = 3) -> None:
        if k < 1:
            raise ValueError(f"the reactive agent needs at least one neighbour per target, got k = {k}")
        self.k = k
        self.sets: dict[str, CandidateSets] = {}
        self.own_visit_s: dict[str, dict[str, float]] = {}
        """Per UAV: target id → when this UAV last visited it."""
        self.appeared_s: dict[str, float] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.own_visit_s = {u: {} for u in ctx.uav_ids}
        self.appeared_s = {t: ctx.time_s for t in ctx.target_ids}
        self._build(ctx)

    def world_changed(self, ctx: PatrolContext) -> None:
        for t in ctx.target_ids:
            self.appeared_s.setdefault(t, ctx.time_s)
        self._build(ctx)

    def _build(self, ctx: PatrolContext) -> None:
        self.sets = {u: build_candidates(ctx, u, self.k, mode="nearest") for u in ctx.uav_ids}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        own = self.own_visit_s.setdefault(uav, {})
        if at is not None:
            own[at] = ctx.time_s
        allowed = ctx.allowed_next(uav, at)
        costs = ctx.costs_from(uav, at)
        sets = self.sets.get(uav)
        if at is not None and at in ctx.index and sets is not None:
            neighbours = list(sets.actions[ctx.index[at]])
        else:
            neighbours = nearest_actions(costs[None, :], allowed[None, :], self.k)[0]
        cand = np.array([j for j in neighbours if allowed[j]], dtype=int)
        if cand.size == 0:
            cand, _ = _allowed(ctx, uav, at)
        last = np.array([own.get(t, self.appeared_s.get(t, 0.0)) for t in ctx.target_ids])
        return ctx.target_ids[_best(cand, last, costs)]


class HpccPolicy:
    """Heuristic pathfinder cognitive coordinated: coordinated goals, routed through idle targets.

    Per decision it computes the claimed targets once (goals and headings of the others, an array) and
    keeps each UAV's no-flight mask per world version, so a decision costs a few vector operations over
    the targets (measured: ``benchmarks/bench_hpcc.py``).
    """

    name = "hpcc"

    def __init__(self, *, distance_power: float = 1.0, slack: float = 0.5) -> None:
        self.distance_power = distance_power
        self.slack = slack
        self.goals: dict[str, str] = {}
        self.budget_m: dict[str, float] = {}
        """Per UAV, how much further it may fly on its way to its goal (``(1 + slack)`` x the direct distance)."""
        self._banned: dict[tuple[str, int], np.ndarray] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.goals, self.budget_m, self._banned = {}, {}, {}

    def world_changed(self, ctx: PatrolContext) -> None:
        self.goals = {u: g for u, g in self.goals.items() if g in ctx.index and u in ctx.uav_ids}
        self._banned = {}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        costs = ctx.costs_from(uav, at)
        claimed = self._claimed(uav, ctx)
        idle = ctx.idleness()
        goal = self.goals.get(uav)
        if goal is None or goal == at or goal not in ctx.index or not np.isfinite(costs[ctx.index[goal]]):
            goal = self.goals[uav] = self._new_goal(uav, at, ctx, costs, claimed, idle)
            self.budget_m[uav] = (1.0 + self.slack) * float(costs[ctx.index[goal]])
        step = self._step(uav, at, ctx, costs, ctx.index[goal], claimed, idle)
        self.budget_m[uav] = self.budget_m.get(uav, 0.0) - float(costs[step])
        return ctx.target_ids[step]

    def _claimed(self, uav: str, ctx: PatrolContext) -> np.ndarray:
        claimed = np.zeros(len(ctx.target_ids), dtype=bool)
        index = ctx.index
        marks = [index[t] for u in ctx.uav_ids if u != uav
                 for t in (self.goals.get(u), ctx.heading.get(u)) if t is not None and t in index]
        claimed[marks] = True
        return claimed

    def _banned_mask(self, uav: str, ctx: PatrolContext) -> np.ndarray:
        key = (uav, ctx.version)
        mask = self._banned.get(key)
        if mask is None or mask.size != len(ctx.target_ids):
            c = ctx.constraints.get(uav)
            mask = np.zeros(len(ctx.target_ids), dtype=bool)
            if c is not None:
                mask[[ctx.index[t] for t in c.no_targets if t in ctx.index]] = True
            self._banned[key] = mask
        return mask

    def _new_goal(self, uav: str, at: str | None, ctx: PatrolContext, costs: np.ndarray, claimed: np.ndarray,
                  idle: np.ndarray) -> str:
        ok = np.isfinite(costs) & ~self._banned_mask(uav, ctx)
        if at is not None and at in ctx.index:
            ok[ctx.index[at]] = False
        if not ok.any():
            idx, _ = _allowed(ctx, uav, at)
            return ctx.target_ids[int(idx[0])]
        free = ok & ~claimed
        cand = np.flatnonzero(free if free.any() else ok)
        distance = np.maximum(costs, 1e-9)
        utility = idle / (distance if self.distance_power == 1.0 else distance ** self.distance_power)
        return ctx.target_ids[_best(cand, -utility, costs)]

    def _step(self, uav: str, at: str | None, ctx: PatrolContext, costs: np.ndarray, goal: int,
              claimed: np.ndarray, idle: np.ndarray) -> int:
        """The pathfinder: the most idle unclaimed allowed stop that gets closer to ``goal`` within the budget."""
        idx, _ = _allowed(ctx, uav, at)
        to_goal = ctx.cost_m[:, goal]
        budget = self.budget_m.get(uav, 0.0)
        c, g = costs[idx], to_goal[idx]
        on_way = idx[(c + g <= budget + 1e-9) & (g < costs[goal]) & (idx != goal) & ~claimed[idx]]
        if on_way.size:
            return _best(on_way, -idle, costs)
        if goal in idx:
            return goal
        return _best(idx, costs + to_goal, costs)
