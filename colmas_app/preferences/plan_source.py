"""The weighted planner as a plan source: its solution in the shape of the team planner's plan.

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

import numpy as np

from colmas_app.evaluation.features import weight_vector
from colmas_app.policies.base import PatrolContext
from colmas_app.policies.team_plans import Group, TeamPlan
from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.world import World

__all__ = ["weighted_plan_source", "weighted_team_plan"]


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


def weighted_plan_source(world: World, weights: PreferenceSettings | np.ndarray, *,
                         seed: int = 0) -> Callable[[PatrolContext], TeamPlan]:
    """A plan source ``(ctx) -> TeamPlan`` over ``world`` (re-planned when the world's version changes)."""
    cache: dict[str, object] = {}

    def source(ctx: PatrolContext) -> TeamPlan:
        if cache.get("version") != world.version:
            cache["version"] = world.version
            cache["context"] = PreferenceContext(world)
        pref = cache["context"]
        assert isinstance(pref, PreferenceContext)
        return weighted_team_plan(pref, weights, target_ids=ctx.target_ids, seed=seed)

    return source
