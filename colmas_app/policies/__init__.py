"""Patrolling strategies behind one interface: the Q-learner and the classic baselines.

The interface (:mod:`~colmas_app.policies.base`) comes with the package; the registry, and with it
the baselines and their solvers, on first use of :func:`make_policy` and friends.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.lazy import lazy_attributes
from colmas_app.policies.base import PatrolContext, Policy, UavConstraints

if TYPE_CHECKING:
    from colmas_app.policies.registry import BASELINES, STRATEGIES, check_strategy, make_policy

__all__ = ["BASELINES", "STRATEGIES", "PatrolContext", "Policy", "UavConstraints", "check_strategy", "make_policy"]


__getattr__ = lazy_attributes(__name__, dict.fromkeys(("BASELINES", "STRATEGIES", "check_strategy", "make_policy"),
                                                         "colmas_app.policies.registry"))
