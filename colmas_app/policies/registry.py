"""Strategy names → policies: what ``LearningSettings.strategy``, ``colmas run --strategy`` and
``colmas compare --strategies`` accept.

``qlearning`` is the learner (:class:`colmas_app.policies.qlearning.QLearningPolicy`, imported only
when asked for); the others are the baselines of :mod:`colmas_app.policies.baselines` (imported when one is asked for).
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from typing import get_args

from colmas_app.errors import ColmasError
from colmas_app.policies.base import Policy
from colmas_app.scenario.model import LearningSettings, Strategy

__all__ = ["BASELINES", "STRATEGIES", "check_strategy", "make_policy"]


def _qlearning(settings: LearningSettings) -> Policy:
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


_MAKERS: dict[str, Callable[[LearningSettings], Policy]] = {
    "qlearning": _qlearning,
    **{name: _baseline(name) for name in ("cyclic", "partition", "nearest", "reactive", "hpcc", "random")},
}

STRATEGIES: tuple[str, ...] = get_args(Strategy)
"""Every strategy name, the learner first (the ``Strategy`` type of the scenario model)."""
assert set(STRATEGIES) == set(_MAKERS), "add a new strategy to scenario.model.Strategy too"
BASELINES: tuple[str, ...] = tuple(n for n in STRATEGIES if n != "qlearning")
"""The strategies the learner is compared with."""


def check_strategy(name: str) -> str:
    """``name`` if it is a strategy; else a ColmasError listing the valid names (with a suggestion)."""
    if name in _MAKERS:
        return name
    close = difflib.get_close_matches(name.strip().lower(), STRATEGIES, n=1, cutoff=0.5)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise ColmasError(f"unknown strategy {name!r}: choose one of {', '.join(STRATEGIES)}.{hint}")


def make_policy(name: str, settings: LearningSettings | None = None) -> Policy:
    """A fresh policy for strategy ``name``, configured by ``settings`` (defaults when None)."""
    return _MAKERS[check_strategy(name)](settings if settings is not None else LearningSettings())
