"""The ``teams_learned`` strategy: try the planner's best few team plans in flight, keep the one that measures best.

The closed form of :mod:`colmas_app.policies.team_plans` is exact only for the plain case; it is an
upper bound for teams flying unpaced at mixed speeds, ignores detours forced by desired and no-flight
paths, and knows nothing of what the flight itself adds (joining, holds). So the learner treats the
planner as a *prior*: it flies its ``candidates`` best plans (distinct group counts, best model value
first) for a trial of ``trial_laps`` laps each, measures the chosen objective on what was really
flown (the exact idleness integral of every target over the trial's second half, from the visits it
observed at its own decisions), and then flies the best measured plan. This is learning by
experiment over a handful of structured options (a bandit with one pull per arm: the world is
deterministic while nothing changes), not Q-learning.

After a change the plan being flown, less what disappeared and with what is new, seeds the search
(warm start, :func:`~colmas_app.policies.team_plans.candidate_plans` ``start``). What the trials
taught is kept: when the closed form was within :data:`TRUST` of the measured value, the learner flies
the new best plan at once; otherwise it runs the trials again on the new situation.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import TeamPlan, plan_value
from colmas_app.policies.team_policy import Priority, TeamPolicy

__all__ = ["TRUST", "TeamLearner", "window_objective"]

TRUST = 0.02
"""After a change the learner skips its trials when its last trials found the closed form within this
fraction of what was measured (it re-plans from the current plan and flies the model's best)."""


def window_objective(visits: Mapping[str, list[float]], before: Mapping[str, float], a: float, b: float,
                     objective: str, priority: Mapping[str, float]) -> float:
    """The objective over [a, b] from each target's visit times and its last visit before they were logged.

    >>> window_objective({"x": [10.0, 20.0, 30.0]}, {"x": 0.0}, 10.0, 30.0, "average", {})   # period 10
    5.0
    >>> window_objective({"x": [10.0, 20.0, 30.0]}, {"x": 0.0}, 10.0, 30.0, "worst", {})
    10.0
    """
    num = den = worst = 0.0
    for t, last0 in before.items():
        times = sorted([last0, *visits.get(t, [])])
        area, peak = 0.0, 0.0
        for k, v in enumerate(times):
            if v > b:
                break
            nxt = times[k + 1] if k + 1 < len(times) and times[k + 1] <= b else b
            lo, hi = max(v, a), max(nxt, a)
            if hi > lo:
                area += 0.5 * ((hi - v) ** 2 - (lo - v) ** 2)
                peak = max(peak, hi - v)
        w = float(priority.get(t, 1.0)) if objective == "weighted" else 1.0
        num += w * area
        den += w * (b - a)
        worst = max(worst, peak)
    if objective == "worst":
        return worst
    return num / den if den > 0 else 0.0


class TeamLearner(TeamPolicy):
    """Team plans chosen by trial (see the module docstring)."""

    def __init__(self, objective: str = "average", priority: Priority | None = None, *,
                 candidates: int = 3, trial_laps: float = 4.0, polish: bool = True) -> None:
        super().__init__(objective, priority, polish=polish)
        self.name = "teams_learned"
        self.count = candidates
        self.trial_laps = trial_laps
        self.candidates: list[TeamPlan] = []
        self.measured: list[float] = []
        self.trial = -1
        """Index of the candidate on trial; -1 once the best one is chosen."""
        self.trial_start_s = 0.0
        self.trial_end_s = 0.0
        self.visits: dict[str, list[float]] = {}
        self.before: dict[str, float] = {}
        self.model_error: float | None = None
        """Measured ÷ closed-form value of the plan chosen by the last trials (None before any)."""

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        plans = self._candidates(ctx, keep=keep, refined=self.count)
        unique: list[TeamPlan] = []
        for p in plans:
            if all(_shape(p) != _shape(q) for q in unique):
                unique.append(p)
        self.candidates = unique[:self.count]
        if keep and self.model_error is not None and abs(self.model_error - 1.0) <= TRUST:
            # what it learned: the closed form was right here, so after a change fly its best without trials
            self.candidates = self.candidates[:1]
        self.measured = []
        self._start_trial(0, ctx)

    def _start_trial(self, k: int, ctx: PatrolContext) -> None:
        self.trial = k
        self._fly(self.candidates[k], ctx)
        lap = max((g.length_m / g.pace_mps for g in self.candidates[k].groups), default=0.0)
        self.trial_start_s = ctx.time_s
        self.trial_end_s = ctx.time_s + (self.trial_laps + 1.0) * lap
        self.visits = {t: [] for t in ctx.target_ids}
        self.before = {t: float(v) for t, v in zip(ctx.target_ids, ctx.last_visit_s, strict=True)}
        if len(self.candidates) == 1:
            self.trial = -1

    def _fly(self, plan: TeamPlan, ctx: PatrolContext) -> None:
        """Fly ``plan`` from here: every UAV boards its group's tour afresh."""
        self.plan = plan
        self._boarding(ctx)

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        if at is not None and at in self.visits:
            self.visits[at].append(ctx.time_s)
        if self.trial >= 0 and ctx.time_s >= self.trial_end_s:
            a = 0.5 * (self.trial_start_s + self.trial_end_s)
            self.measured.append(window_objective(self.visits, self.before, a, ctx.time_s, self.objective,
                                                  self.priority))
            if self.trial + 1 < len(self.candidates):
                self._start_trial(self.trial + 1, ctx)
            else:
                best = int(np.argmin(self.measured))
                model = plan_value(self.candidates[best], self.weights(ctx), self.objective)[0]
                self.model_error = self.measured[best] / model if model > 0 else None
                self.trial = -1
                if best != len(self.candidates) - 1:
                    self._fly(self.candidates[best], ctx)
        return super().choose(uav, at, ctx)


def _shape(plan: TeamPlan) -> tuple[tuple[tuple[int, ...], tuple[str, ...]], ...]:
    return tuple(sorted((tuple(sorted(g.order)), tuple(sorted(g.uavs))) for g in plan.groups))
