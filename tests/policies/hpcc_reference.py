"""The plain reading of the ``hpcc`` strategy, kept as the reference the compiled one must match decision for
decision (``tests/policies/test_hpcc.py``) and as the "before" of ``benchmarks/bench_hpcc.py``.

This is :class:`colmas_app.policies.baselines.HpccPolicy` as it was before its scoring moved into one
compiled call (``colmas_app/policies/hpcc_kernel.py``): boolean masks over all targets, rebuilt at every
decision, and ``_best``'s lexicographic filter.
"""

from __future__ import annotations

import numpy as np

from colmas_app.policies.base import PatrolContext


def _best(candidates: np.ndarray, *keys: np.ndarray) -> int:
    left = np.asarray(candidates)
    for key in keys:
        values = key[left]
        left = left[values == values.min()]
        if left.size == 1:
            break
    return int(left[0])


def _allowed(ctx: PatrolContext, uav: str, at: str | None) -> np.ndarray:
    idx = np.flatnonzero(ctx.allowed_next(uav, at))
    if idx.size == 0:
        raise ValueError(f"{uav} may not fly to any target from {at or 'its position'}")
    return idx


class ReferenceHpccPolicy:
    """Coordinated goals (most ``I / d**p``, unclaimed) and a pathfinder through idle targets within a budget."""

    name = "hpcc"

    def __init__(self, *, distance_power: float = 1.0, slack: float = 0.5) -> None:
        self.distance_power = distance_power
        self.slack = slack
        self.goals: dict[str, str] = {}
        self.budget_m: dict[str, float] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.goals, self.budget_m = {}, {}

    def world_changed(self, ctx: PatrolContext) -> None:
        self.goals = {u: g for u, g in self.goals.items() if g in ctx.index and u in ctx.uav_ids}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        costs = ctx.costs_from(uav, at)
        claimed = np.zeros(len(ctx.target_ids), dtype=bool)
        for u in ctx.uav_ids:
            if u != uav:
                for t in (self.goals.get(u), ctx.heading.get(u)):
                    if t is not None and t in ctx.index:
                        claimed[ctx.index[t]] = True
        idle = ctx.idleness()
        goal = self.goals.get(uav)
        if goal is None or goal == at or goal not in ctx.index or not np.isfinite(costs[ctx.index[goal]]):
            goal = self.goals[uav] = self._new_goal(uav, at, ctx, costs, claimed, idle)
            self.budget_m[uav] = (1.0 + self.slack) * float(costs[ctx.index[goal]])
        step = self._step(uav, at, ctx, costs, ctx.index[goal], claimed, idle)
        self.budget_m[uav] = self.budget_m.get(uav, 0.0) - float(costs[step])
        return ctx.target_ids[step]

    def _new_goal(self, uav: str, at: str | None, ctx: PatrolContext, costs: np.ndarray, claimed: np.ndarray,
                  idle: np.ndarray) -> str:
        ok = np.isfinite(costs)
        c = ctx.constraints.get(uav)
        if c is not None:
            ok[[ctx.index[t] for t in c.no_targets if t in ctx.index]] = False
        if at is not None and at in ctx.index:
            ok[ctx.index[at]] = False
        if not ok.any():
            return ctx.target_ids[int(_allowed(ctx, uav, at)[0])]
        free = ok & ~claimed
        cand = np.flatnonzero(free if free.any() else ok)
        distance = np.maximum(costs, 1e-9)
        utility = idle / (distance if self.distance_power == 1.0 else distance ** self.distance_power)
        return ctx.target_ids[_best(cand, -utility, costs)]

    def _step(self, uav: str, at: str | None, ctx: PatrolContext, costs: np.ndarray, goal: int,
              claimed: np.ndarray, idle: np.ndarray) -> int:
        idx = _allowed(ctx, uav, at)
        to_goal = ctx.cost_m[:, goal]
        budget = self.budget_m.get(uav, 0.0)
        c, g = costs[idx], to_goal[idx]
        on_way = idx[(c + g <= budget + 1e-9) & (g < costs[goal]) & (idx != goal) & ~claimed[idx]]
        if on_way.size:
            return _best(on_way, -idle, costs)
        if goal in idx:
            return goal
        return _best(idx, costs + to_goal, costs)
