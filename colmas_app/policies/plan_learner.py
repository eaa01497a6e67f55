"""The ``planned`` learner: per-UAV tabular Q-learning on top of a team plan (paper §6 prior, §7 decomposition).

The paper's learner must find territories and tours from scratch, and its §7 names the cure:
"hierarchical problem decomposition and partitioning". Here a *plan source* makes the decomposition
(by default the team planner of :mod:`colmas_app.policies.team_plans`: groups of targets, each flown
by a team sharing one evenly spaced tour) and learning works below it. Each UAV flies its group's tour
as :class:`~colmas_app.policies.team_policy.TeamPolicy` does (slots, holds, detours for constraints);
at every target it chooses between the plan's next stop ``p`` and the stop after it ``p⁺`` (skipping
``p``) by

    Q(s, a) = B · v · [a = p] + Q̃(s, a),    s = the target just reached,

where B = ``prior_weight`` (in reward units) and v ∈ [0, 1] is how far the plan's model still holds at
``p``: the idleness the UAV will find there on arrival ÷ what the plan expects there, the group's period
or, where fly-overs count, the gap the group's own walk leaves at ``p`` (passes included,
:func:`~colmas_app.policies.flyover.stop_gaps`): ≈ 1 while the plan is flown as planned, ≈ 0 when ``p``
was just visited by a UAV outside the plan's walk; 1 for a target nobody has visited yet. (Judged against
the period, a stop the walk itself passes over on the way to it looked fresh every lap, and exploration then
chose between it and skipping it: one UAV on random_maps' clusters converged in 1 of 3 seeds.) This
prior is "a biased policy exploiting prior heuristics knowledge" (§6) and is never learned away: where
the plan holds, the plan rules; where it does not, what was learned decides. Q̃ is tabular per UAV,
keyed by target ids (so it survives world changes), learned by SARSA on the environment's reward
(``ctx.rewards``, the engine's reward object): Q̃(s,a) ← Q̃(s,a) + α (r + γ Q̃(s',a') − Q̃(s,a)).
Exploration is the scenario's rule (softmax over Q, decaying).

A team flying *unpaced* (moving targets refresh the costs, so the slot schedule is stale; or the
fastest alone beats the paced team) is where the plan's model (even spacing on one tour) fails: members
bunch up. Skipping ``p`` would make a member catch up further, so such a team gets the *open set*
instead: ``p`` and the k nearest targets (``learning.actions``), valued as the ``colmas`` learner values
its candidates,

    Q(s, a) = B' · v · [a = p] + h(s, a) + Q̃(s, a),   h = [(1 + b·own)·idle − κ·leg] / S,

B' = ``open_weight``, v = 0 when another member heads to ``p`` already (it will be found fresh), other
targets some UAV heads to are avoided, and the TD error is taken on h + Q̃ (the ``colmas`` reward is
what h predicts, as it turned out). Here the learned part decides which next target pays.

Where the space counts fly-overs as visits (the classic maps, ``Space.passes_nodes``) the closed form
misjudges plans: it knows nothing of the nodes a leg passes over. There the plan itself is learned by
experiment at the start (:class:`~colmas_app.policies.team_learner.PlanTrials`): the planner's three best
plans, both extreme shapes (one shared tour, a tour each) and the other objective's best plan, overall and with
a tour each (the worst gap's under the average: with fly-overs it can win on both; cumberland, 8 agents: 16.41 s
average and 46.1 s worst against 16.63 s and 60.3 s) are flown one after the other, the closed form's
best last, each measured on what was flown (once the team has boarded) until it has settled, and the best
measured is kept (DIAG_labs, 4 agents: 12.8 s against the closed form's choice, 13.3 s). Before they fly, each candidate's
tours are reordered for their fly-overs (:func:`~colmas_app.policies.flyover.polish_plan`: the exact value
of a paced group's walk, stops and passes alike; cumberland, one agent: 167.6 s against the shortest tour's
172.8 s), and the closed form's best as it was is flown too, since that model does not see the visits to
other groups' nodes. On geographic spaces no trials run: the closed form is exact for paced teams, and trials
there kept its best every time.

While targets move, the plan's tours go stale, and the plan (one tour per UAV) is tried against the *open policy*:
no plan, h + Q̃ over the k nearest targets (the learning-only arm), flown first so that its Q̃ starts learning at
once; it is kept only if it beats the plan by more than a trial's precision
(:data:`~colmas_app.policies.team_learner.SETTLED`, 2 %) and its worst gap (the average under ``worst``) is within
that precision of the plan's (:func:`~colmas_app.policies.team_learner.trial_choice`; on the moving layout it won
by 0.1 % in seed 1, by 9 % and 2.2 % with longer worst gaps in seeds 5 and 8, and then flew worst gaps of 2 069,
1 358 and 2 013 s). Measured (``benchmarks/bench_report.py --only moving --seeds 9``): on moving_targets it is
kept in 2 of 9 seeds (252.2 and 252.9 s against the plan's 268 s; 0.991 × the best baseline over the 9), on the
moving layout the plan is kept in 9 of 9; with Q̃ frozen the same trial is won (seed 2) and then flown at 1.08 ×,
a worst gap 1.6 × longer: there the learned part is what makes the open policy fly well. After a change the plan
is flown, re-planned: the open policy tried again after a target was added at 30 000 s (seed 2) won its trial at
260.6 s and then flew 309 s with a worst gap of 1 727 s, where the plan flies 275 s and 750 s.
Under ``worst`` the open policy is not tried (it measured at best 1.17 × the plans' shortest worst gap on the moving
layout, seeds 0-30); ``partition``'s plan is tried in its place where it groups the targets otherwise
(:data:`MOVING_PLANS`).

After a change (a UAV lost or added, targets added or removed, a zone appearing) the plan source
re-plans from the plan being flown, Q̃ keeps every value whose targets still exist, and exploration is
reheated to ``reheat`` of its start level: re-converging from what it knew, not from scratch. A group
the change left as it was keeps flying its schedule; every other paced team is boarded at once by its
first member to decide (:func:`~colmas_app.policies.team_policy.joint_boarding`: slots and entries for
every member whose next decision is known, for the least idleness meanwhile). Measured
(``benchmarks/bench_dynamics.py``): ``docs/learning.md``.

Ablations (``benchmarks/learning_ablation.py``): ``learn=False`` is the prior only (the plan flown as
``teams`` flies it, no trials); ``prior_weight=0`` is learning only: no plan at all, h + Q̃ over the k nearest
targets (``learning.actions``) and the next stop on one shared TSP tour; ``update=False`` keeps Q̃ at 0
(what the learning adds beyond h). What each part adds, measured: ``docs/learning.md``.

The plan source is pluggable: any callable ``(ctx) -> TeamPlan``; None re-plans with the team planner
for the scenario's objective, unless the scenario weights more than average idleness
(``colmas.preferences``): then the engine's :meth:`PlanLearner.bind` takes the plan for those weights
(:func:`colmas_app.preferences.plan_source.preference_plan_source`, on the run's own world), as the
``weighted`` reward prices the learned part by them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.exploration import Explorer
from colmas_app.policies.flyover import FlyoverModel, polish_plan, stop_gaps
from colmas_app.policies.qlearning import BUSY_PENALTY, COLMAS_TEMPERATURE_UNIT, shared_tour
from colmas_app.policies.scales import TERRITORY_WEIGHT, TRAVEL_WEIGHT, reward_scales
from colmas_app.policies.team_learner import (
    MEASURED_TIE,
    SETTLED,
    TRIAL_LAPS,
    WORST_SLACK,
    PlanTrials,
    distinct_plans,
)
from colmas_app.policies.team_plans import TeamPlan
from colmas_app.policies.team_policy import Priority, TeamPolicy
from colmas_app.scenario.model import LearningSettings

if TYPE_CHECKING:  # types only: the engine imports the policies package, never the other way
    from colmas_app.engine.space import EngineSettings, Space
    from colmas_app.world.world import World

__all__ = ["OPEN_WEIGHT", "PRIOR_WEIGHT", "PlanLearner", "PlanSource"]

PlanSource = Callable[[PatrolContext], TeamPlan]
"""Returns the team plan to fly in a context (called at the start and after every world change)."""

PRIOR_WEIGHT = 10.0
"""B, in units of one typical reward (rewards are divided by their size under a random walk,
:func:`colmas_app.policies.scales.reward_scales`): at 1 the start temperature's exploration and the
rewards' spread pulled UAVs off valid plans (25 targets / 5 UAVs: 1.33 × the plan with B = 3)."""

MOVING_PLANS = 3
"""While targets move, the planner's best this many plans of one tour per UAV are tried against the open policy (the
``teams_learned`` baseline's count): the closed form is taken where the targets were, and which plan drifts best is
measured. The moving layout under ``worst``, seeds 3-5: the planner's best alone flew 634.7 s, the best measured of
three (``teams_learned``) 602.7 s. Under ``worst`` the open policy is not tried (on the moving layout, seeds 0-30, it
measured at best 1.17 × the plans' shortest worst gap) and ``partition``'s plan is, where it groups the targets otherwise
than these plans (:func:`~colmas_app.policies.tour_baselines.partition_plan`): seeds 0-30, 604.3 → 599.4 s against
``teams_learned``'s 605.2 s, ``partition_time``'s 606.2 s and ``partition``'s 615.2 s."""

OPEN_WEIGHT = 3.0
"""B over the open set, in the same units; h and Q̃ there are the ``colmas`` learner's values (rewards
÷ S), so at B = 10 the plan's stop was still taken where the stale tour had made it a poor choice
(moving_targets: 0.89 × the plan at B = 10, 0.81 at B = 3, 0.80 at B = 1 with a worse worst idleness)."""


@dataclass(slots=True)
class _Agent:
    """One UAV's learner state: Q̃ by (target reached, next target), its explorer, its last decision."""

    explorer: Explorer
    q: dict[tuple[str, str], float] = field(default_factory=dict)
    prev: tuple[str, str] | None = None
    prev_h: float = 0.0
    """The idleness prior h of the last decision's action (the TD error is taken on h + Q̃)."""
    mine: dict[str, float] = field(default_factory=dict)
    """When this UAV last visited each target [s] (its territory, for h)."""


class PlanLearner(TeamPolicy):
    """Q = prior from a team plan + learned Q̃ (see the module docstring)."""

    def __init__(self, settings: LearningSettings | None = None, priority: Priority | None = None, *,
                 plan_source: PlanSource | None = None, prior_weight: float = PRIOR_WEIGHT,
                 open_weight: float = OPEN_WEIGHT,
                 learn: bool = True, update: bool = True, reheat: float = 0.3,
                 trial_laps: float = TRIAL_LAPS) -> None:
        self.settings = settings if settings is not None else LearningSettings()
        super().__init__(self.settings.objective, priority)
        self.name = "qlearning-planned"
        self.plan_source = plan_source
        """The plan source given (None: the team planner, or the preferences' plan that :meth:`bind` finds)."""
        self._bound_source: PlanSource | None = None
        self._targets_move: Callable[[], bool] | None = None
        """The bound space's ``moving``: while targets move, the team planner gives each UAV its own tour."""
        self._flyovers = False
        """The bound space counts fly-overs as visits (graphs): the closed form misjudges plans, trials decide."""
        self._flyover_model: FlyoverModel | None = None
        """The bound graph's shortest paths, to reorder the candidates' tours with their fly-overs counted."""
        self.trials = PlanTrials(self.settings.objective, lambda: self.priority, laps=trial_laps, tie=MEASURED_TIE,
                                 open_margin=SETTLED, worst_slack=WORST_SLACK)
        """The plan-level learning: candidate plans flown and measured (where fly-overs count; while targets move, the
        plan against the open policy)."""
        self.prior_weight = float(prior_weight)
        self.open_weight = float(open_weight) if prior_weight > 0 else 0.0
        """B for the open set (an unpaced team's choice among the plan's next stop and the k nearest)."""
        self.learn = learn
        self.update = update
        """False: Q̃ stays 0 (the ablation's "h, Q̃ frozen" arm: what the learning itself adds)."""
        self._scale_version = -1
        self._inv_scale = 1.0
        self._kappa = 0.0
        self.reheat = reheat
        """On a world change each explorer goes back to at least this fraction of its start level."""
        self.agents: dict[str, _Agent] = {}
        self._seed_seq = np.random.SeedSequence(0)
        self._start_s = 0.0
        """Targets not visited since this time are not "found fresh" (nobody has been there yet)."""
        self.skips_s: list[float] = []
        """When the learned part overrode the plan (skipped its next stop) [s], for the ablation."""
        self._tour_next: dict[int, int] = {}
        """The shared tour's successor of each target (the learning-only action set)."""
        self._expected_s: dict[int, float] = {}
        """Where fly-overs count: the idleness the plan's own walk leaves at each stop on arrival [s] (a stop passed
        over on the way to it is found fresher than the period, as planned; :func:`~colmas_app.policies.flyover.stop_gaps`)."""

    @property
    def planned(self) -> bool:
        """Whether a plan is flown now (False: the learning-only ablation, or while targets move, the open policy
        when its trial beat the plan's)."""
        return self.prior_weight > 0 and bool(self.plan.groups)

    # ---------------------------------------------------------------- planning
    def bind(self, space: Space, settings: EngineSettings) -> None:
        """Before a run: note whether the space's targets move (then the team planner is asked for one tour
        per UAV). With no plan source given and ``colmas.preferences`` weighting more than average
        idleness on a geographic space, the prior is the preferences' plan on the run's world (the better
        of the priced team plan and the weighted planner's walks,
        :func:`~colmas_app.preferences.plan_source.preference_plan_source`)."""
        self._bound_source = None
        self._targets_move = space.moving
        self._flyovers = bool(space.passes_nodes)
        model = getattr(space, "flyover_model", None)  # graph spaces: their legs' shortest paths
        self._flyover_model = model() if self._flyovers and callable(model) else None
        if self.plan_source is None and not settings.preferences.is_default and space.scenario is not None:
            from colmas_app.preferences.plan_source import preference_plan_source

            # a space built from a scenario is a World (graph spaces have none)
            self._bound_source = preference_plan_source(cast("World", space), settings.preferences)

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self._seed_seq = seed
        self._start_s = ctx.time_s
        self.agents = {}
        super().reset(ctx, seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        super().world_changed(ctx)
        for agent in self.agents.values():
            agent.explorer.reheat(self.reheat)
            agent.prev = None

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        self.trials.stop()
        self._tour_next = {}
        if self.prior_weight <= 0:
            self._open_tour(ctx)
            self.plan = TeamPlan(())
        elif (source := self.plan_source or self._bound_source) is not None:
            self.plan = source(ctx)
        else:
            n = max(1, min(len(ctx.uav_ids), len(ctx.target_ids)))
            if self._targets_move is not None and self._targets_move():  # a shared tour goes stale as targets drift and its members bunch up: one tour per UAV
                plans = self._candidates(ctx, keep=keep, group_counts=[n])
                plan = plans[0]
                if self.learn and not keep:
                    # the tours go stale as the targets drift: the planner's best MOVING_PLANS plans are measured
                    # against each other, the best flown last so that where it wins the team goes on without boarding;
                    # under ``average`` or ``weighted`` against the open policy too (h + Q̃ over the k nearest, no plan),
                    # flown first so that its Q̃ learns from the start; under ``worst``, where the open policy never
                    # measured close, against ``partition``'s plan instead (MOVING_PLANS)
                    first, *others = distinct_plans(plans)[:MOVING_PLANS]
                    if self.objective == "worst":
                        # partition's plan only where it groups the targets otherwise (the same groups flown by other
                        # UAVs is a trial lost to boarding: moving_targets, seed 3, then never converged)
                        # imported here: it needs scipy, which a lean start does without
                        from colmas_app.policies.tour_baselines import partition_plan

                        part = partition_plan(ctx, self.seed)
                        new_groups = all(_pieces(part) != _pieces(p) for p in (first, *others))
                        tried = [first, *([part] if new_groups and part.groups else []), *others]
                    else:
                        self._open_tour(ctx)
                        tried = [first, *others, TeamPlan(())]
                    self.plan = self.trials.begin(tried, ctx, best_last=True)
                else:
                    self.plan = plan
            elif self._flyovers and self.learn and not keep:
                # the closed form ignores fly-overs: fly its best plans, both extreme shapes (one shared tour, a
                # tour each) and the other objective's best, overall and with a tour each (worst gap or average:
                # with fly-overs it may win on both: cumberland ×8, the worst gap's tour each flies 16.41 s / 46.1 s
                # against the average's best 16.63 s / 60.3 s), keep the best measured. Its best is flown last:
                # where it wins (most often) the team goes on flying it without boarding again
                other = "average" if self.objective == "worst" else "worst"
                best = self._candidates(ctx, keep=False)
                # the planner's plans as planned (what teams, cyclic_paced and partition_time fly): the best measured of
                # them bounds the worst gap of the plan kept (WORST_SLACK)
                planned = [*best[:1], *self._candidates(ctx, keep=False, group_counts=[1])[:1],
                           *self._candidates(ctx, keep=False, group_counts=[n])[:1]]
                plans = [*best, *planned[1:], *self._candidates(ctx, keep=False, objective=other)[:1],
                         *self._candidates(ctx, keep=False, objective=other, group_counts=[n])[:1]]
                model = self._flyover_model
                if (model is not None and model.dist.shape[0] == len(ctx.target_ids)
                        and not any(_constrained(ctx, u) for u in ctx.uav_ids)):
                    # each tour reordered for its fly-overs (exact for one group, blind to the visits to other
                    # groups' nodes); the planned plans as they were are flown too, in case that blindness misleads
                    # priorities weigh only the weighted objective, as in the closed form (team_plans._score)
                    w = self.weights(ctx) if self.objective == "weighted" else np.ones(len(ctx.target_ids))
                    plans = [*(polish_plan(p, model, w, self.objective) for p in plans), *planned]
                self.plan = self.trials.begin(plans, ctx, best_last=True, orders=True, references=planned)
            else:
                self.plan = self._candidates(ctx, keep=keep)[0]
        self._boarding(ctx)

    def _open_tour(self, ctx: PatrolContext) -> None:
        """The open policy's shared tour (its next stop is among the open policy's actions), only where it flies."""
        tour = shared_tour(np.asarray(ctx.cost_m, dtype=float))
        self._tour_next = {a: b for a, b in zip(tour, tour[1:] + tour[:1], strict=True)}

    def _boarding(self, ctx: PatrolContext) -> None:
        super()._boarding(ctx)
        self._expected_s = {}
        model = self._flyover_model
        if model is None or model.dist.shape[0] != len(ctx.target_ids):
            return
        for g in self.plan.groups:
            if g.uavs and g.pace_mps > 0 and (len(g.uavs) == 1 or g.paced):
                pace = g.pace_mps if g.paced else g.top_mps
                self._expected_s.update({j: gap / pace for j, gap in stop_gaps(model, g.order, len(g.uavs)).items()})

    # ---------------------------------------------------------------- deciding
    def table(self, uav: str) -> dict[tuple[str, str], float]:
        """The UAV's learned values Q̃ by (target reached, next target)."""
        return self.agents[uav].q

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        agent = self.agents.get(uav)
        if agent is None:
            rng = np.random.default_rng(self._seed_seq.spawn(1)[0])
            agent = self.agents[uav] = _Agent(Explorer(self.settings.exploration, rng))
        i = ctx.index.get(at) if at is not None else None
        if (trial_plan := self.trials.observe(ctx)) is not None:
            self.plan = trial_plan
            self._boarding(ctx)
            ctx.regime += 1
        if self.planned:
            plan_id = super().choose(uav, at, ctx)
            if i is None or at is None:
                agent.prev = None
                return plan_id
            cands, bonus, open_set = self._plan_actions(uav, at, plan_id, ctx)
        else:
            if i is None or at is None:
                agent.prev = None
                return ctx.target_ids[self._most_idle_near(uav, None, ctx)]
            plan_id, bonus, open_set = "", 0.0, True
            cands = self._free_actions(uav, at, i, ctx)
        q = agent.q
        learned = [q.get((at, c), 0.0) for c in cands]
        h = self._idleness_prior(uav, agent, cands, at, ctx) if open_set else [0.0] * len(cands)
        agent.mine[at] = ctx.time_s
        totals = [hv + v for hv, v in zip(h, learned, strict=True)]
        heads = {t for u, t in ctx.heading.items() if u != uav and t is not None} if open_set else set()
        values = [v + bonus if c == plan_id else v - BUSY_PENALTY if c in heads else v
                  for c, v in zip(cands, totals, strict=True)]
        if open_set:  # the idleness prior's values count in tenths of a typical reward, as colmas' do
            values = [v / COLMAS_TEMPERATURE_UNIT for v in values]
        a = agent.explorer.select(values) if self.learn else 0
        choice = cands[a]
        r = ctx.rewards.get(uav)
        if self.learn and self.update and agent.prev is not None and r is not None:
            old = q.get(agent.prev, 0.0)
            q[agent.prev] = old + self.settings.alpha * (r + self.settings.gamma * totals[a] - agent.prev_h - old)
        agent.prev = (at, choice)
        agent.prev_h = h[a]
        if self.planned and choice != plan_id:
            self.skips_s.append(ctx.time_s)
            ctx.hold_s.pop(uav, None)  # a skip leaves at once; the slot is taken again at the next stop
            follower = self.followers[uav]
            j = ctx.index[choice]
            if j in follower.tour.position:
                follower.expected = j  # the tour goes on from the stop reached
            else:  # off the group's tour (the open set's nearest may be another group's): board again
                follower.place = follower.expected = None
            self.note(uav, at, choice, ctx)
        return choice

    def _idleness_prior(self, uav: str, agent: _Agent, cands: list[str], at: str, ctx: PatrolContext) -> list[float]:
        """The ``colmas`` learner's prior h = [(1 + b·own)·idle − κ·leg] / S of each candidate: what the
        ``colmas`` reward pays for it if nobody else gets there first (b = ``TERRITORY_WEIGHT``, κ =
        ``TRAVEL_WEIGHT``·M/n, own: this UAV made the target's last visit)."""
        if self._scale_version != ctx.version:
            self._scale_version = ctx.version
            self._inv_scale = 1.0 / reward_scales(ctx)[0]
            self._kappa = TRAVEL_WEIGHT * len(ctx.target_ids) / max(1, len(ctx.uav_ids))
        costs = ctx.costs_from(uav, at)
        speed = max(ctx.speed_mps.get(uav, 1.0), 1e-9)
        out = []
        for c in cands:
            j = ctx.index[c]
            seen = float(ctx.last_visit_s[j])
            idle = ctx.time_s - seen
            gain = (1.0 + TERRITORY_WEIGHT) * idle if agent.mine.get(c) == seen else idle
            out.append((gain - self._kappa * float(costs[j]) / speed) * self._inv_scale)
        return out

    def _plan_actions(self, uav: str, at: str, plan_id: str, ctx: PatrolContext) -> tuple[list[str], float, bool]:
        """The plan's next stop and, where offered, the stop after it; the prior's bonus for the first."""
        g = self.group_of.get(uav)
        follower = self.followers.get(uav)
        if g is None or follower is None:
            return [plan_id], 0.0, False
        group = self.plan.groups[g]
        period = group.period_s
        j = ctx.index[plan_id]
        costs = ctx.costs_from(uav, at)
        v = 1.0
        if period > 0 and math.isfinite(period) and float(ctx.last_visit_s[j]) > self._start_s:
            leg_s = float(costs[j]) / max(ctx.speed_mps.get(uav, 1.0), 1e-9)
            found_s = ctx.time_s - float(ctx.last_visit_s[j]) + leg_s + ctx.hold_s.get(uav, 0.0)
            v = min(1.0, max(0.0, found_s / self._expected_s.get(j, period)))
        order = follower.tour.order
        place = follower.tour.position.get(j)
        unpaced = len(group.uavs) > 1 and (not group.paced or ctx.cost_m is not self._planned_cost)
        if unpaced:  # the plan's model (even spacing) fails: the open set, the k nearest beside the plan
            free = [c for c in self._free_actions(uav, at, ctx.index[at], ctx) if c != plan_id]
            if any(t == plan_id for u, t in ctx.heading.items() if u != uav):
                v = 0.0  # a member heads there first: it will be found (nearly) fresh
            return [plan_id, *free], self.open_weight * v, True
        if place is None or len(order) < 3:
            return [plan_id], self.prior_weight * v, False
        skip = order[(place + 1) % len(order)]
        unconstrained = not _constrained(ctx, uav)
        ok = skip != ctx.index[at] and (math.isfinite(float(costs[skip])) if unconstrained
                                        else bool(ctx.allowed_next(uav, at)[skip]))
        # a skip whose shortest path flies over p anyway (graphs: p is passed through, a visit) is the same
        # flight: not a choice, only noise in the decisions the patterns are read from
        ok = ok and not math.isclose(float(costs[skip]), float(costs[j]) + float(ctx.cost_m[j][skip]),
                                     rel_tol=1e-9, abs_tol=1e-6)
        return ([plan_id, ctx.target_ids[skip]] if ok else [plan_id]), self.prior_weight * v, False

    def _free_actions(self, uav: str, at: str, i: int, ctx: PatrolContext) -> list[str]:
        """Learning only: the k nearest allowed targets and the shared tour's next stop."""
        costs = ctx.costs_from(uav, at)
        allowed = ctx.allowed_next(uav, at) & np.isfinite(costs)
        pool = np.flatnonzero(allowed)
        near = [int(j) for j in pool[np.argsort(costs[pool], kind="stable")[: max(1, self.settings.actions)]]]
        succ = self._tour_next.get(i)
        if succ is not None and succ not in near and allowed[succ]:
            near.append(succ)
        return [ctx.target_ids[j] for j in near]

    def _most_idle_near(self, uav: str, at: str | None, ctx: PatrolContext) -> int:
        """Away from any target without a plan: the most idle of the k nearest allowed targets."""
        costs = ctx.costs_from(uav, at)
        pool = np.flatnonzero(ctx.allowed_next(uav, at) & np.isfinite(costs))
        if pool.size == 0:
            raise RuntimeError(f"{uav} has no target it may fly to")
        near = pool[np.argsort(costs[pool], kind="stable")[: max(1, self.settings.actions)]]
        return int(near[int(np.argmin(ctx.last_visit_s[near]))])


def _pieces(plan: TeamPlan) -> list[tuple[int, ...]]:
    """How a plan groups the targets (each group's targets, sorted), whichever UAVs fly them in whichever order."""
    return sorted(tuple(sorted(g.order)) for g in plan.groups)


def _constrained(ctx: PatrolContext, uav: str) -> bool:
    """Whether ``uav`` has a no-flight target, no-flight path or desired path (then ask ``allowed_next``)."""
    c = ctx.constraints.get(uav)
    return c is not None and bool(c.no_targets or c.no_paths or c.desired)
