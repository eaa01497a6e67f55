"""Team plans chosen by trial in flight: :class:`PlanTrials`, and the ``teams_learned`` strategy built on it.

The closed form of :mod:`colmas_app.policies.team_plans` is exact only for the plain case: it is an
upper bound for teams flying unpaced at mixed speeds, ignores detours forced by desired and no-flight
paths, knows nothing of what the flight itself adds (joining, holds), and on a graph it ignores the
visits a UAV makes to the nodes it flies over on the way (SimPatrol's rule, ``Space.passes_nodes``),
which favour some plans far more than others (DIAG_labs, 4 agents: the best plan by the closed form
flies 1.17 × the plan of one tour per UAV). So the planner is treated as a *prior*: a
:class:`PlanTrials` flies candidate plans one after the other for ``laps`` laps each, measures the
chosen objective on what was really flown (the exact idleness integral of every target over the
trial's laps since the team boarded but the first, from every visit, fly-overs included, read back from
the context's last-visit times at each decision), and then flies the best measured plan. This is learning by
experiment over a handful of structured options (a bandit with one pull per arm: the world is deterministic while
nothing changes).

``teams_learned`` runs trials over the planner's ``candidates`` best plans (distinct group counts, best
model value first) at the start and after each change. After a change the plan being flown, less what
disappeared and with what is new, seeds the search (warm start,
:func:`~colmas_app.policies.team_plans.candidate_plans` ``start``). What the trials taught is kept: when
the closed form was within :data:`TRUST` of the measured value, the learner flies the new best plan at
once; otherwise it runs the trials again on the new situation. While targets move its candidates give each UAV its own
tour, as the planned learner's plan does (a shared tour goes stale as the targets drift and its members bunch up).
The ``planned`` learner
(:mod:`colmas_app.policies.plan_learner`) runs the same trials where fly-overs count, and while targets move
between its plan and its open policy (a candidate without groups, :attr:`PlanTrials.open_margin`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import TeamPlan, plan_value
from colmas_app.policies.team_policy import Priority, TeamPolicy

if TYPE_CHECKING:  # types only: the engine imports the policies package, never the other way
    from colmas_app.engine.space import EngineSettings, Space

__all__ = ["MEASURED_TIE", "REFERENCE_TIE", "SETTLED", "TRIAL_LAPS", "TRIAL_SHARE", "TRUST", "WORST_SLACK", "PlanTrials", "TeamLearner",
           "best_measured", "distinct_plans", "plan_shape", "trial_choice", "window_objective"]

TRUST = 0.02
"""After a change the learner skips its trials when its last trials found the closed form within this
fraction of what was measured (it re-plans from the current plan and flies the model's best)."""

SETTLED = 0.02
"""A trial ends when the objective over its latest lap is within this fraction of the lap before."""

TRIAL_LAPS = 12.0
"""At most this many laps of a plan (its longest group's lap) are flown in its trial once the team has boarded
(every target visited since the trial began)."""

MEASURED_TIE = 1e-3
"""The ``planned`` learner's trials: candidates whose measured objective is within this fraction of the best are tied,
and the tie-break measured on the same laps decides (the worst gap, or the average under ``worst``), as in the closed
form (``team_plans._TIE``).
Without it a fly-over-polished tour 0.05 % better on average but 0.3–1.6 % worse on the worst was kept (map_a ×4, ×8,
map_islands ×4, example ×2)."""

WORST_SLACK = 0.10
"""The ``planned`` learner's trials under ``average`` or ``weighted``: a candidate is kept only if the worst gap measured
on its trial's laps is within this fraction of that of the best measured *reference*, the planner's plans as planned
(its best, its best shared tour, its best with a tour each: what ``teams``, ``cyclic_paced`` and ``partition_time``
fly). The trials may beat the planned plans on the objective, but not by letting the longest revisit gap grow by more
than 10 % over the best of them (issue 10's bound). On a random map never seen before (``random_maps.py --seed 2027``,
rand_geo40 ×2) a fly-over-polished tour was kept at 0.948 × the planned best's average with a worst gap 1.127 × its
(2 215 against 1 965)."""

REFERENCE_TIE = 0.005
"""References measured within this fraction of the best reference on the objective are tied for :data:`WORST_SLACK`:
the shortest worst gap among them is the one that bounds. A trial measures a plan to about 0.3 %, so which of two such
references flies better is not known, and the baseline best on average may be either. On example ×4 from seeds 3-5 the
tour each measured 31.11 s against the shared tour's 31.19 s and so bounded alone. The trials then kept a plan flying
30.80 s / 90.9 s, while ``cyclic`` flies 31.2 s / 70.2 s (1.295 ×). A loss below this fraction on the objective reads
1.00 at the issue's precision."""

TRIAL_SHARE = 0.25
"""All trials together take at most this fraction of the run's horizon (``PatrolContext.horizon_s``), but each
at least three laps."""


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


def best_measured(measured: Sequence[float], tie_break: Sequence[float], tie: float,
                  margins: Sequence[float] = ()) -> int:
    """The index of the best trial: the lowest ``measured`` value, where those within ``tie`` (a fraction) of it are
    tied and the lowest ``tie_break`` among them wins (then the lower value, then the earlier trial). A trial with a
    margin m (``margins``, in the trials' order; none: 0) is ranked as if it had measured (1 + m) × its value.

    >>> best_measured([5.000, 4.998, 5.200], [10.0, 12.0, 9.0], 0.0)      # no tie: the lowest average
    1
    >>> best_measured([5.000, 4.998, 5.200], [10.0, 12.0, 9.0], 1e-3)     # 5.000 is within 0.1 % of 4.998
    0
    >>> best_measured([251.5, 251.8], [1627.0, 681.0], 1e-3, [0.02, 0.0])  # the first must win by more than 2 %
    1
    """
    if margins:
        measured = [v * (1.0 + m) for v, m in zip(measured, margins, strict=True)]
    low = min(measured)
    tied = [k for k, v in enumerate(measured) if v <= low + tie * abs(low)]
    return min(tied, key=lambda k: (tie_break[k], measured[k], k))


def trial_choice(measured: Sequence[float], tie_break: Sequence[float], planned: Sequence[bool], tie: float,
                 open_margin: float, allowed: Sequence[bool] = ()) -> int:
    """The trial kept: :func:`best_measured`, where a trial without a plan (``planned`` False: the open policy) must
    beat the plans by more than ``open_margin`` (a fraction) on the measured figure and measure no more than that
    fraction above the plans' best on the tie-break figure; else the best plan is kept. With ``allowed`` (one flag per
    trial, at least one set) only the allowed trials are kept.

    >>> trial_choice([258.1, 265.3], [623.0, 614.0], [False, True], 1e-3, 0.02)   # moving_targets, seed 1: open
    0
    >>> trial_choice([251.5, 251.8], [1627.0, 681.0], [False, True], 1e-3, 0.02)  # the moving layout, seed 1
    1
    >>> trial_choice([240.9, 264.9], [857.0, 813.0], [False, True], 1e-3, 0.02)   # seed 5: its worst gap 5 % longer
    1
    >>> trial_choice([240.9, 291.2, 260.2], [857.0, 821.0, 871.0], [False, True, True], 1e-3, 0.02)  # three plans
    2
    >>> trial_choice([871.5, 880.6, 827.5], [1965.0, 2206.0, 2215.0], [True] * 3, 1e-3, 0.0, [True, False, False])
    0
    """
    if allowed and not all(allowed):
        keep = [k for k, a in enumerate(allowed) if a]
        sub = trial_choice([measured[k] for k in keep], [tie_break[k] for k in keep], [planned[k] for k in keep], tie,
                           open_margin)
        return keep[sub]
    best = best_measured(measured, tie_break, tie, [0.0 if p else open_margin for p in planned])
    plans = [k for k, p in enumerate(planned) if p]
    if planned[best] or not plans:
        return best
    plan = plans[best_measured([measured[k] for k in plans], [tie_break[k] for k in plans], tie)]
    # its tie-break against the plans' best on it: with several plans the one best on the measured figure may have the
    # longest worst gap (the moving layout, seed 5, three plans: 857 s against 871 s passed, and the open policy then
    # flew a worst gap of 1 304 s, never converging; the plans' shortest was 821 s)
    return plan if tie_break[best] > (1.0 + open_margin) * min(tie_break[k] for k in plans) else best


def plan_shape(plan: TeamPlan, *, orders: bool = False) -> tuple[tuple[tuple[int, ...], tuple[str, ...]], ...]:
    """What makes two plans the same: each group's targets (``orders``: in their order) with its UAVs."""
    return tuple(sorted((tuple(g.order) if orders else tuple(sorted(g.order)), tuple(sorted(g.uavs)))
                        for g in plan.groups))


def distinct_plans(plans: Sequence[TeamPlan], *, orders: bool = False) -> list[TeamPlan]:
    """``plans`` in order, without the ones that group the same targets with the same UAVs as an earlier one
    (``orders``: and fly each group's targets in the same order)."""
    out: list[TeamPlan] = []
    seen: set[tuple[tuple[tuple[int, ...], tuple[str, ...]], ...]] = set()
    for p in plans:
        shape = plan_shape(p, orders=orders)
        if shape not in seen:
            seen.add(shape)
            out.append(p)
    return out


def _lap_s(plan: TeamPlan) -> float:
    """The longest lap of the plan's groups [s] (0 without any)."""
    return max((g.length_m / g.pace_mps for g in plan.groups if g.pace_mps > 0), default=0.0)


class PlanTrials:
    """Candidate plans flown one after the other and measured on what was flown (the module docstring).

    :meth:`begin` takes the candidates and returns the first to fly; :meth:`observe`, called at every
    decision, returns the plan to fly from now on when a trial ends (the next candidate, or at the end the
    best measured one when it is not the one flying), else None.
    """

    def __init__(self, objective: str, priority: Callable[[], Mapping[str, float]], *,
                 laps: float = TRIAL_LAPS, tie: float = 0.0, open_margin: float = 0.0,
                 worst_slack: float | None = None) -> None:
        self.objective = objective
        self.tie = tie
        """Measured objectives within this fraction of the best are tied (e.g. :data:`MEASURED_TIE`)."""
        self.priority = priority
        self.laps = laps
        self.open_margin = open_margin
        """A candidate without a plan (the planned learner's open policy) must beat the plans by more than this
        fraction of its measured value to be kept, and measure no more than this fraction above the best plan on the
        tie-break figure (the worst gap; the average under ``worst``): it has no plan's structure to fall back on.
        The moving layout, seed 1: it won by 0.1 % and then flew 1.13 × the plan, its worst gap 3 × the plan's;
        seeds 5 and 8: it won by 9 % and 2.2 % with worst gaps 1.05 and 1.56 × the plan's, and then flew worst
        gaps of 1 358 and 2 013 s, never converging."""
        self.worst_slack = worst_slack
        """Under ``average`` or ``weighted``, a candidate is kept only if its measured worst gap is within this fraction
        of the best measured reference's (:meth:`begin`'s ``references``; None: no such bound, :data:`WORST_SLACK`)."""
        self.references: list[int] = []
        """Indices (in the order flown) of the candidates whose best measured one bounds the worst gap."""
        self.candidates: list[TeamPlan] = []
        self.measured: list[float] = []
        """The objective measured in each finished trial [s], in the candidates' order."""
        self.tie_break: list[float] = []
        """The tie-break measured on the same laps (the worst gap; the average under ``worst``) [s]."""
        self.trial = -1
        """Index of the candidate on trial; -1 when none is (before any, or once the best one is chosen)."""
        self.best = -1
        """Index of the best measured candidate once the trials are over (-1 before)."""
        self.start_s = 0.0
        self.end_s = 0.0
        self._visits: dict[str, list[float]] = {}
        self._before: dict[str, float] = {}
        self._seen = np.zeros(0)
        self._lap_s = 0.0
        self._checks: list[float] = []
        """When each lap of the trial was closed [s] (its start first)."""
        self._laps: list[float] = []
        """The objective over each closed lap [s]."""
        self._share_end_s = 0.0
        """The end of this trial's share of the horizon [s]."""
        self._unvisited: set[str] = set()
        """Targets not visited since the trial began (laps are counted once none is left)."""

    @property
    def running(self) -> bool:
        return self.trial >= 0

    def begin(self, plans: Sequence[TeamPlan], ctx: PatrolContext, *, best_last: bool = False,
              orders: bool = False, references: Sequence[TeamPlan] = ()) -> TeamPlan:
        """Start the trials of ``plans`` (best first by the closed form; duplicates dropped, see
        :func:`distinct_plans`), in that order or, ``best_last``, the other way round; a single candidate is
        chosen without one. ``candidates`` are in the order flown. ``references`` (some of ``plans``, or of the
        same shapes): the best measured of them bounds the others' worst gap (``worst_slack``)."""
        self.candidates = distinct_plans(plans, orders=orders) or [TeamPlan(())]
        if best_last:
            self.candidates.reverse()
        shapes = [plan_shape(c, orders=orders) for c in self.candidates]
        wanted = {plan_shape(r, orders=orders) for r in references}
        self.references = [k for k, shape in enumerate(shapes) if shape in wanted]
        self.measured = []
        self.tie_break = []
        self.best = -1
        if len(self.candidates) == 1:
            self.trial = -1
            self.best = 0
            return self.candidates[0]
        return self._start(0, ctx)

    def stop(self) -> None:
        """Forget the trials (a plan flown from now on is not on trial)."""
        self.trial = -1

    def _start(self, k: int, ctx: PatrolContext) -> TeamPlan:
        self.trial = k
        plan = self.candidates[k]
        # a candidate without a plan (the planned learner's open policy) is timed by the longest lap of the others
        self._lap_s = _lap_s(plan) if plan.groups else max(map(_lap_s, self.candidates), default=0.0)
        self.start_s = ctx.time_s
        budget_s = TRIAL_SHARE * float(ctx.horizon_s) / len(self.candidates)
        self._share_end_s = ctx.time_s + max(3.0 * self._lap_s, budget_s)
        self.end_s = self._share_end_s  # until the team has boarded; then at most ``laps`` laps more
        self._checks = [ctx.time_s]
        self._laps = []
        self._visits = {t: [] for t in ctx.target_ids}
        self._unvisited = set(ctx.target_ids)
        self._before = {t: float(v) for t, v in zip(ctx.target_ids, ctx.last_visit_s, strict=True)}
        self._seen = np.array(ctx.last_visit_s, dtype=float)
        return plan

    def _objective(self, a: float, b: float, objective: str | None = None) -> float:
        return window_objective(self._visits, self._before, a, b, objective or self.objective, self.priority())

    def observe(self, ctx: PatrolContext) -> TeamPlan | None:
        if self.trial < 0:
            return None
        last = np.asarray(ctx.last_visit_s, dtype=float)
        if last.shape == self._seen.shape:
            # every visit since the last decision, fly-overs included (two of one target between two
            # decisions of the team count as its last: a gap longer than flown, never shorter)
            for j in np.flatnonzero(last > self._seen):
                self._visits[ctx.target_ids[j]].append(float(last[j]))
        self._seen = last.copy()
        now = ctx.time_s
        if self._unvisited:
            self._unvisited = {t for t in self._unvisited if not self._visits.get(t)}
            if self._unvisited and now < self.end_s:
                return None
            # every target visited since the trial began: the team has boarded, laps count from here (a team
            # still boarding can fly two laps that agree: on map_corridor ×8, flown second, a plan measured
            # 31.2 s there that flies at 15.5 s)
            self._checks = [now]
            self._laps = []
            self.end_s = max(now + 3.0 * self._lap_s, min(self._share_end_s, now + self.laps * self._lap_s))
        if now < self._checks[-1] + self._lap_s and now < self.end_s:
            return None
        self._laps.append(self._objective(self._checks[-1], now))
        self._checks.append(now)
        settled = len(self._laps) >= 3 and abs(self._laps[-1] - self._laps[-2]) <= SETTLED * max(self._laps[-1], 1e-9)
        if not settled and now < self.end_s:
            return None
        # every lap since the team boarded but the first: the two that agreed alone measured a plan 0.2 % off what it
        # flies (1r5 ×8, seed 2: the trials kept a plan flying 3.130 s for the 3.123 s one); with targets moving, one
        # lap differs from the next
        since = self._checks[1] if len(self._checks) >= 3 else self.start_s
        self.measured.append(self._objective(since, now))
        self.tie_break.append(self._objective(since, now, "average" if self.objective == "worst" else "worst"))
        if self.trial + 1 < len(self.candidates):
            return self._start(self.trial + 1, ctx)
        self.best = trial_choice(self.measured, self.tie_break, [bool(c.groups) for c in self.candidates], self.tie,
                                 self.open_margin, self._allowed())
        last_flown = self.trial
        self.trial = -1
        return self.candidates[self.best] if self.best != last_flown else None

    @property
    def reference(self) -> int:
        """The best measured reference (by :func:`best_measured`), once every trial is measured; -1: none."""
        refs = self.references
        if not refs or len(self.measured) < len(self.candidates):
            return -1
        return refs[best_measured([self.measured[k] for k in refs], [self.tie_break[k] for k in refs], self.tie)]

    def _allowed(self) -> list[bool]:
        """Per trial, whether its measured worst gap is within ``worst_slack`` of the shortest among the references
        tied with the best measured one (within :data:`REFERENCE_TIE` of it on the objective; under ``average`` or
        ``weighted``; empty: no bound). That shortest one is always allowed."""
        ref = self.reference
        if self.worst_slack is None or ref < 0 or self.objective == "worst":
            return []
        tied = [k for k in self.references if self.measured[k] <= (1.0 + REFERENCE_TIE) * self.measured[ref]]
        base = min(tied, key=lambda k: self.tie_break[k])
        bound = (1.0 + self.worst_slack) * self.tie_break[base]
        return [k == base or w <= bound for k, w in enumerate(self.tie_break)]


class TeamLearner(TeamPolicy):
    """Team plans chosen by trial (see the module docstring)."""

    def __init__(self, objective: str = "average", priority: Priority | None = None, *,
                 candidates: int = 3, trial_laps: float = TRIAL_LAPS, polish: bool = True) -> None:
        super().__init__(objective, priority, polish=polish)
        self.name = "teams_learned"
        self.count = candidates
        self.trials = PlanTrials(objective, lambda: self.priority, laps=trial_laps)
        self.model_error: float | None = None
        """Measured ÷ closed-form value of the plan chosen by the last trials (None before any)."""
        self._targets_move: Callable[[], bool] | None = None
        """The bound space's ``moving``: while targets move, every candidate gives each UAV its own tour."""

    def bind(self, space: Space, settings: EngineSettings) -> None:
        """Before a run: note whether the space's targets move. On ``moving_targets`` (seed 2) a shared tour measured
        259.0 s in its trial, was kept, and then bunched up as the targets drifted (496.7 s)."""
        self._targets_move = space.moving

    @property
    def candidates(self) -> list[TeamPlan]:
        return self.trials.candidates

    @property
    def measured(self) -> list[float]:
        return self.trials.measured

    @property
    def trial(self) -> int:
        return self.trials.trial

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        own = self._targets_move is not None and self._targets_move()
        counts = [max(1, min(len(ctx.uav_ids), len(ctx.target_ids)))] if own else None
        plans = distinct_plans(self._candidates(ctx, keep=keep, refined=self.count, group_counts=counts))[:self.count]
        if keep and self.model_error is not None and abs(self.model_error - 1.0) <= TRUST:
            # what it learned: the closed form was right here, so after a change fly its best without trials
            plans = plans[:1]
        self.plan = self.trials.begin(plans, ctx)
        self._boarding(ctx)

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        running = self.trials.running
        plan = self.trials.observe(ctx)
        if plan is not None:
            self.plan = plan
            self._boarding(ctx)
            ctx.regime += 1
        if running and not self.trials.running:
            best = self.trials.candidates[self.trials.best]
            model = plan_value(best, self.weights(ctx), self.objective)[0]
            self.model_error = self.trials.measured[self.trials.best] / model if model > 0 else None
        return super().choose(uav, at, ctx)
