"""The plan a plan-prior learner flies under the user's preferences, in the shape of the team planner's plan.

:func:`preference_plan_source` (what the ``planned`` learner binds to when ``colmas.preferences`` weight
more than average idleness) gives the better, by the true objective Σ wᵢ·φᵢ of the weights, of two plans:

* the team planner's (:func:`~colmas_app.policies.team_plans.candidate_plans`: teams sharing evenly spaced
  tours) on legs priced by the weights, :func:`priced_team_plan`: a metre inside a danger zone costs
  1 + (w_danger_time + w_danger_length) / W metres, W the sum of the idleness weights (the exchange rate
  of the ``weighted`` reward: a second in danger is worth w_danger_time / W seconds of flight), for the
  idleness objective the weights stress most;
* the weighted planner's per-UAV walks (:func:`weighted_team_plan`), which price every feature (also
  distance, desired paths, overlap and clearance) but never share a tour.

Measured (``python benchmarks/bench_weighted_reward.py --runs 3 --danger-weight 20``, 18 runs): the
priced team plan avoids the danger zones as the weighted planner's walks do, at a lower idleness; see
``docs/preferences.md``.

A learner whose prior is a team plan (:class:`colmas_app.policies.team_plans.TeamPlan`, e.g. a plan
learner seeded by :func:`~colmas_app.policies.team_plans.plan_teams`) can take its prior from the
user's preferences instead: :func:`weighted_team_plan` plans under the weights of
``colmas.preferences`` (:class:`~colmas_app.preferences.planner.WeightedPlanner`, which prices danger
zones, priorities, territories and clearance) and returns one :class:`~colmas_app.policies.team_plans.Group`
per UAV with a walk (a group of one UAV each: the weighted planner gives every UAV its own walk), its
targets as indices of the caller's target order (``PatrolContext.target_ids``).

To plug it in, give the learner a plan source ``(ctx: PatrolContext) -> TeamPlan`` and build it
from the space the engine runs on::

    source = weighted_plan_source(world, scenario.settings.preferences)
    plan = source(ctx)           # at reset and after each world change

:func:`weighted_plan_source` keeps the planner's leg table until the world's ``version`` changes.
Under the default weights the plan minimises average idleness, like the team planner's ``average``
objective, but over per-UAV walks only (no shared tours).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from colmas_app.evaluation.features import weight_vector
from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import Group, TeamPlan, candidate_plans, group_length_m
from colmas_app.policies.tours import planning_targets
from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.world import World

__all__ = ["preference_plan_source", "priced_team_plan", "weighted_plan_source", "weighted_team_plan"]


def weighted_team_plan(ctx: PreferenceContext, weights: PreferenceSettings | np.ndarray, *,
                       target_ids: Sequence[str] | None = None, seed: int = 0) -> TeamPlan:
    """The weighted planner's solution under ``weights`` as a :class:`TeamPlan` (module docstring).

    ``target_ids`` is the order the groups' indices refer to (default: the world's); a target missing
    from it raises a ValueError naming it. UAVs the planner leaves without targets get no group.
    """
    w = weight_vector(weights) if isinstance(weights, PreferenceSettings) else np.asarray(weights, dtype=float)
    if not np.any(w > 0):
        raise ValueError("every weight is 0: give at least one weight a value above 0 (the default is "
                         "average_idleness: 1)")
    order = list(target_ids) if target_ids is not None else list(ctx.table.target_ids)
    index = {t: i for i, t in enumerate(order)}
    missing = sorted(set(ctx.table.target_ids) - set(index))
    if missing:
        raise ValueError(f"target_ids lacks the world's targets {missing}")
    groups = []
    for uav, walk in ctx.planner.plan(w, seed=seed).items():
        if not walk:
            continue
        stats = ctx.table.cycle(uav, [ctx.table.index[t] for t in walk])
        speed = ctx.world.uavs[uav].speed_mps
        groups.append(Group(tuple(index[t] for t in walk), (uav,), stats.length_m, speed, speed))
    return TeamPlan(tuple(groups))


class _Contexts:
    """The world's :class:`PreferenceContext` (its leg table), built again when the world's ``version`` changes."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.version: int | None = None
        self.context: PreferenceContext | None = None

    def __call__(self) -> PreferenceContext:
        if self.context is None or self.version != self.world.version:
            self.version, self.context = self.world.version, PreferenceContext(self.world)
        return self.context


def weighted_plan_source(world: World, weights: PreferenceSettings | np.ndarray, *,
                         seed: int = 0) -> Callable[[PatrolContext], TeamPlan]:
    """A plan source ``(ctx) -> TeamPlan`` over ``world`` (re-planned when the world's version changes)."""
    context = _Contexts(world)

    def source(ctx: PatrolContext) -> TeamPlan:
        return weighted_team_plan(context(), weights, target_ids=ctx.target_ids, seed=seed)

    return source


def _idleness_objective(prefs: PreferenceSettings) -> str:
    """The team planner's objective for the idleness weight the preferences stress most (ties: average)."""
    stress = {"average": prefs.average_idleness, "weighted": prefs.weighted_idleness, "worst": prefs.worst_idleness}
    return max(stress, key=lambda k: (stress[k], k == "average"))


def priced_team_plan(pref: PreferenceContext, prefs: PreferenceSettings, ctx: PatrolContext, *,
                     seed: int = 0) -> TeamPlan:
    """The team planner's plan for ``ctx`` on legs priced by ``prefs`` (module docstring); each group's
    ``length_m`` is its tour's true length (what the slots are timed by)."""
    cost = np.asarray(ctx.cost_m, dtype=float)
    idle = prefs.average_idleness + prefs.weighted_idleness + prefs.worst_idleness
    rate = (prefs.danger_time + prefs.danger_length) / (idle if idle > 0 else 1.0)
    priced = cost
    if rate > 0 and ctx.uav_ids:
        index = [pref.table.index[t] for t in ctx.target_ids]
        priced = cost + rate * pref.table.legs(ctx.uav_ids[0])[1][np.ix_(index, index)]
    nodes, banned = planning_targets(ctx)
    weights = np.array([float(ctx.priority.get(t, 1.0)) for t in ctx.target_ids])
    plan = candidate_plans(priced, nodes, list(ctx.uav_ids), ctx.speed_mps, weights=weights,
                           objective=_idleness_objective(prefs), banned=banned, seed=seed)[0]
    symmetric = 0.5 * (cost + cost.T)  # what the planner measures its groups on
    return TeamPlan(tuple(replace(g, length_m=group_length_m(symmetric, g.order)) for g in plan.groups))


def plan_cycles(plan: TeamPlan, target_ids: Sequence[str]) -> tuple[dict[str, list[str]], dict[str, float]]:
    """(UAV → its tour as target ids, UAV → its phase [s]) of a team plan: the k members of a group fly
    its tour evenly spaced in time, member j one revisit period (``Group.period_s``, 1/k of a lap) after
    member j − 1."""
    cycles: dict[str, list[str]] = {}
    phases: dict[str, float] = {}
    for g in plan.groups:
        for j, u in enumerate(g.uavs):
            cycles[u] = [target_ids[i] for i in g.order]
            phases[u] = j * g.period_s
    return cycles, phases


def preference_plan_source(world: World, prefs: PreferenceSettings, *,
                           seed: int = 0) -> Callable[[PatrolContext], TeamPlan]:
    """A plan source ``(ctx) -> TeamPlan`` over ``world``: the better of the priced team plan and the
    weighted planner's walks by Σ wᵢ·φᵢ (module docstring); the leg table is rebuilt when the world's
    ``version`` changes."""
    w = weight_vector(prefs)
    context = _Contexts(world)

    def source(ctx: PatrolContext) -> TeamPlan:
        pref = context()
        best: tuple[float, TeamPlan] | None = None
        for plan in (priced_team_plan(pref, prefs, ctx, seed=seed),
                     weighted_team_plan(pref, prefs, target_ids=ctx.target_ids, seed=seed)):
            cycles, phases = plan_cycles(plan, ctx.target_ids)
            value = pref.planner.objective(w, pref.candidate("plan", cycles, phases_s=phases).features)
            if best is None or value < best[0]:
                best = (value, plan)
        assert best is not None
        return best[1]

    return source
