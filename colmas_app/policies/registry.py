"""Strategy names → policies: what ``LearningSettings.strategy``, ``colmas run --strategy`` and
``colmas compare --strategies`` accept.

``qlearning`` (the default strategy) is the learner named by ``learning.learner``: ``planned`` (the
default: a team plan as the prior, per-UAV tabular Q-learning on top,
:class:`colmas_app.policies.plan_learner.PlanLearner`), or ``colmas`` / ``paper``
(:class:`colmas_app.policies.qlearning.QLearningPolicy`, no plan). ``teams`` flies the best team plan
for the chosen objective (:class:`colmas_app.policies.team_policy.TeamPolicy`); ``cyclic_paced`` and
``partition_time`` are its two extreme shapes (one shared tour with even spacing at the slowest pace;
one tour per UAV, the partition on time); ``teams_learned`` tries the planner's best three plans in
flight and keeps the best measured (:class:`colmas_app.policies.team_learner.TeamLearner`); the others
are the baselines of :mod:`colmas_app.policies.baselines`.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from typing import get_args

from colmas_app.errors import ColmasError
from colmas_app.policies.base import Policy
from colmas_app.scenario.model import LearningSettings, Strategy

__all__ = ["BASELINES", "STRATEGIES", "check_strategy", "make_policy"]

Priority = Mapping[str, float] | Callable[[], Mapping[str, float]]


def _qlearning(settings: LearningSettings, priority: Priority | None = None) -> Policy:
    """The learner named by ``settings.learner``: ``planned`` (a team plan as prior, Q-learning on top) or
    the Q-learner of :mod:`colmas_app.policies.qlearning` (``colmas``, ``paper``)."""
    if settings.learner == "planned":
        from colmas_app.policies.plan_learner import PlanLearner

        return PlanLearner(settings, priority)
    from colmas_app.policies.qlearning import QLearningPolicy

    return QLearningPolicy(settings)


def _baseline(name: str) -> Callable[[LearningSettings], Policy]:
    """A maker that imports the baselines (and their solvers) only when one is asked for."""

    def make(settings: LearningSettings) -> Policy:
        from colmas_app.policies import baselines as b

        makers: dict[str, Callable[[], Policy]] = {
            "cyclic": b.CyclicPolicy, "partition": b.PartitionPolicy, "nearest": b.NearestPolicy,
            "reactive": lambda: b.ReactivePolicy(settings.actions), "hpcc": b.HpccPolicy, "random": b.RandomPolicy,
        }
        return makers[name]()

    return make


def _teams(settings: LearningSettings, priority: Priority | None = None, *, shape: str = "any") -> Policy:
    from colmas_app.policies.team_policy import TeamPolicy

    return TeamPolicy(settings.objective, priority, shape=shape)  # type: ignore[arg-type]


def _learned(settings: LearningSettings, priority: Priority | None = None) -> Policy:
    from colmas_app.policies.team_learner import TeamLearner

    return TeamLearner(settings.objective, priority)


_PLANNED = {"teams": "any", "cyclic_paced": "shared", "partition_time": "own"}
"""The strategies that plan for the objective (and need the targets' priorities)."""


_MAKERS: dict[str, Callable[[LearningSettings], Policy]] = {
    "qlearning": _qlearning,
    "teams": _teams,
    "teams_learned": _learned,
    "cyclic_paced": lambda s: _teams(s, shape="shared"),
    "partition_time": lambda s: _teams(s, shape="own"),
    **{name: _baseline(name) for name in ("cyclic", "partition", "nearest", "reactive", "hpcc", "random")},
}

STRATEGIES: tuple[str, ...] = get_args(Strategy)
"""Every strategy name, the learner first (the ``Strategy`` type of the scenario model)."""
assert set(STRATEGIES) == set(_MAKERS), "add a new strategy to scenario.model.Strategy too"
BASELINES: tuple[str, ...] = tuple(n for n in STRATEGIES if n not in ("qlearning", "teams", "teams_learned"))
"""The strategies the Q-learner and the team planner are compared with."""


def check_strategy(name: str) -> str:
    """``name`` if it is a strategy; else a ColmasError listing the valid names (with a suggestion)."""
    if name in _MAKERS:
        return name
    close = difflib.get_close_matches(name.strip().lower(), STRATEGIES, n=1, cutoff=0.5)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise ColmasError(f"unknown strategy {name!r}: choose one of {', '.join(STRATEGIES)}.{hint}")


def make_policy(name: str, settings: LearningSettings | None = None, priority: Priority | None = None) -> Policy:
    """A fresh policy for strategy ``name``, configured by ``settings`` (defaults when None); ``priority``
    (target id → weight, the targets' ``priority``, or a function returning the current ones) reaches the
    strategies that plan for the objective."""
    settings = settings if settings is not None else LearningSettings()
    if name == "teams_learned":
        return _learned(settings, priority)
    if name == "qlearning":
        return _qlearning(settings, priority)
    if name in _PLANNED:
        return _teams(settings, priority, shape=_PLANNED[name])
    return _MAKERS[check_strategy(name)](settings)
