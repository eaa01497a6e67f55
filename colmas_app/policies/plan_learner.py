"""The ``planned`` learner: per-UAV tabular Q-learning on top of a team plan (paper §6 prior, §7 decomposition).

The paper's learner must discover territories and tours from scratch, and its §7 names the cure:
"hierarchical problem decomposition and partitioning". Here the decomposition comes from a *plan
source* (by default the team planner of :mod:`colmas_app.policies.team_plans`: groups of targets,
each flown by a team sharing one evenly spaced tour), and learning works below it. Each UAV follows
its group's tour as :class:`~colmas_app.policies.team_policy.TeamPolicy` flies it (slots, holds,
detours for constraints), and at every target it decides among

* the plan's next stop ``p`` (what the plan says), and
* the k nearest targets it may fly to (``learning.actions``),

by Q(s, a) = B·[a = p] + Q̃(s, a), s the target just reached. The prior B·[a = p] is "a biased policy
exploiting prior heuristics knowledge" (§6) of weight B = ``prior_weight`` in reward units; it is never
learned away. Q̃ is tabular (per UAV, keyed by target ids, so it survives world changes) and learns the
value of each action under the environment's reward (``ctx.rewards``, the engine's reward object) by
SARSA: Q̃(s,a) ← Q̃(s,a) + α (r + γ Q̃(s',a') − Q̃(s,a)), a' the action then taken. A UAV leaves the
plan only where what it learned outweighs the prior, Q̃(s,a) − Q̃(s,p) > B — where the plan's model
is wrong (a target the plan sends it to is always found freshly visited: another UAV or a
pass-through got there first). Exploration is the scenario's rule (softmax over Q, decaying).

After a change (UAV lost or added, targets added or removed, a zone appears) the plan source re-plans
from the plan being flown, Q̃ keeps every value whose target pair still exists, and exploration is
reheated to ``reheat`` of its start level (re-converging from what it knew, not from scratch).

``prior_weight=0`` is the learning-only ablation: no plan at all, actions = the k nearest targets and
the next stop on one shared TSP tour (the ``colmas`` learner's action set), Q̃ alone. A huge
``prior_weight`` (or ``learn=False``) is the prior-only ablation: the plan flown as ``teams`` flies it.
What each part adds, measured: ``docs/learning.md`` and ``benchmarks/bench_learning.py --ablation``.

The plan source is pluggable: any callable ``(ctx) -> TeamPlan`` (e.g. a planner weighted by learned
preferences); the default re-plans with the team planner for the scenario's objective.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.exploration import Explorer
from colmas_app.policies.team_plans import TeamPlan
from colmas_app.policies.team_policy import Priority, TeamPolicy
from colmas_app.scenario.model import LearningSettings

__all__ = ["PRIOR_WEIGHT", "PlanLearner", "PlanSource"]

PlanSource = Callable[[PatrolContext], TeamPlan]
"""Returns the team plan to fly for a context (called at the start and after every world change)."""

PRIOR_WEIGHT = 10.0
"""B: the prior's bonus for the plan's next stop, in units of one typical reward (rewards are divided by
their size under a random walk, :func:`colmas_app.policies.scales.reward_scales`)."""


@dataclass(slots=True)
class _Agent:
    """One UAV's learner state: its Q̃ table by (from, to) target ids, its explorer, its last decision."""

    explorer: Explorer
    q: dict[tuple[str, str], float] = field(default_factory=dict)
    prev: tuple[str, str] | None = None


class PlanLearner(TeamPolicy):
    """Q = prior from a team plan + learned Q̃ (see the module docstring)."""

    def __init__(self, settings: LearningSettings | None = None, priority: Priority | None = None, *,
                 plan_source: PlanSource | None = None, prior_weight: float = PRIOR_WEIGHT,
                 learn: bool = True, reheat: float = 0.3) -> None:
        self.settings = settings if settings is not None else LearningSettings()
        super().__init__(self.settings.objective, priority)
        self.name = "qlearning-planned"
        self.plan_source = plan_source
        """None: the team planner, re-planning from the plan being flown after a change."""
        self.prior_weight = float(prior_weight)
        self.learn = learn
        self.reheat = reheat
        self.agents: dict[str, _Agent] = {}
        self._seed_seq = np.random.SeedSequence(0)
        self._near: dict[tuple[str, int], list[int]] = {}
        """(uav, target index) → the k nearest targets it may fly to next, for this world version."""
        self._tour_next: dict[int, int] = {}
        """The shared tour's successor of each target (the learning-only action set)."""

    @property
    def planned(self) -> bool:
        """Whether a plan is flown at all (False: the learning-only ablation)."""
        return self.prior_weight > 0

    # ---------------------------------------------------------------- planning
    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self._seed_seq = seed
        self.agents = {}
        super().reset(ctx, seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        super().world_changed(ctx)
        for agent in self.agents.values():
            agent.explorer.reheat(self.reheat)
            agent.prev = None

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        self._near = {}
        if not self.planned:
            from colmas_app.policies.qlearning import shared_tour

            tour = shared_tour(np.asarray(ctx.cost_m, dtype=float))
            self._tour_next = {a: b for a, b in zip(tour, tour[1:] + tour[:1], strict=True)}
            self.plan = TeamPlan(())
        elif self.plan_source is not None:
            self.plan = self.plan_source(ctx)
        else:
            self.plan = self._candidates(ctx, keep=keep)[0]
        self._boarding(ctx)

    # ---------------------------------------------------------------- deciding
    def _agent(self, uav: str) -> _Agent:
        agent = self.agents.get(uav)
        if agent is None:
            rng = np.random.default_rng(self._seed_seq.spawn(1)[0])
            agent = self.agents[uav] = _Agent(Explorer(self.settings.exploration, rng))
        return agent

    def _nearest(self, uav: str, i: int, at: str, ctx: PatrolContext) -> list[int]:
        key = (uav, i)
        near = self._near.get(key)
        if near is None:
            costs = ctx.costs_from(uav, at)
            pool = np.flatnonzero(ctx.allowed_next(uav, at) & np.isfinite(costs))
            k = max(1, self.settings.actions)
            near = self._near[key] = [int(j) for j in pool[np.argsort(costs[pool], kind="stable")[:k]]]
        return near

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        agent = self._agent(uav)
        i = ctx.index.get(at) if at is not None else None
        if self.planned:
            plan_id = super().choose(uav, at, ctx)
        elif i is None:
            plan_id = ctx.target_ids[self._join_nearest(uav, ctx)]
        else:
            plan_id = ""
        if i is None or at is None:
            agent.prev = None
            return plan_id
        near = self._nearest(uav, i, at, ctx)
        ids = ctx.target_ids
        if self.planned:
            cands = [plan_id] + [ids[j] for j in near if ids[j] != plan_id]
        else:
            succ = self._tour_next.get(i)
            extra = [succ] if succ is not None and succ not in near and ctx.allowed_next(uav, at)[succ] else []
            cands = [ids[j] for j in near + extra]
        q = agent.q
        learned = [q.get((at, c), 0.0) for c in cands]
        bonus = self._bonus(uav, at, plan_id, ctx) if self.planned else 0.0
        values = [v + bonus if c == plan_id else v for c, v in zip(cands, learned, strict=True)]
        a = agent.explorer.select(values) if self.learn else 0
        choice = cands[a]
        r = ctx.rewards.get(uav)
        if self.learn and agent.prev is not None and r is not None:
            old = q.get(agent.prev, 0.0)
            alpha, gamma = self.settings.alpha, self.settings.gamma
            q[agent.prev] = old + alpha * (r + gamma * learned[a] - old)
        agent.prev = (at, choice)
        if choice != plan_id:
            ctx.hold_s.pop(uav, None)  # off the plan: leave at once, the slot is re-taken on the way back
        return choice

    def _bonus(self, uav: str, at: str, plan_id: str, ctx: PatrolContext) -> float:
        """The prior for the plan's next stop: B × how far the plan's model still holds there, the idleness
        the UAV will find on arrival ÷ the group's period (capped at 1; about 1 while the plan is flown as
        planned, near 0 when the stop was just visited by another UAV or passed through)."""
        g = self.group_of.get(uav)
        period = self.plan.groups[g].period_s if g is not None else 0.0
        if not (period > 0 and np.isfinite(period)):
            return self.prior_weight
        j = ctx.index[plan_id]
        leg_s = float(ctx.costs_from(uav, at)[j]) / max(ctx.speed_mps.get(uav, 1.0), 1e-9) + ctx.hold_s.get(uav, 0.0)
        found_s = ctx.time_s - float(ctx.last_visit_s[j]) + leg_s
        return self.prior_weight * min(1.0, max(0.0, found_s / period))

    def _join_nearest(self, uav: str, ctx: PatrolContext) -> int:
        """Away from any target without a plan: the most idle of the k nearest allowed targets."""
        costs = ctx.costs_from(uav, None)
        pool = np.flatnonzero(ctx.allowed_next(uav, None) & np.isfinite(costs))
        if pool.size == 0:
            raise RuntimeError(f"{uav} has no target it may fly to")
        near = pool[np.argsort(costs[pool], kind="stable")[: max(1, self.settings.actions)]]
        return int(near[int(np.argmin(ctx.last_visit_s[near]))])

    def table(self, uav: str) -> dict[tuple[str, str], float]:
        """The UAV's learned values Q̃ by (target reached, next target)."""
        return self.agents[uav].q
