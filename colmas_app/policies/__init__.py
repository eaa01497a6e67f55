"""Patrolling strategies behind one interface: the Q-learner and the classic baselines.

The interface (:mod:`~colmas_app.policies.base`) comes with the package; the registry, and with it
the baselines and their solvers, on first use of :func:`make_policy` and friends.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from colmas_app.policies.base import PatrolContext, Policy, UavConstraints

if TYPE_CHECKING:
    from colmas_app.policies.registry import BASELINES, STRATEGIES, check_strategy, make_policy

__all__ = ["BASELINES", "STRATEGIES", "PatrolContext", "Policy", "UavConstraints", "check_strategy", "make_policy"]


def __getattr__(name: str) -> Any:
    if name not in ("BASELINES", "STRATEGIES", "check_strategy", "make_policy"):
        raise AttributeError(f"module 'colmas_app.policies' has no attribute {name!r}")
    value = getattr(importlib.import_module("colmas_app.policies.registry"), name)
    globals()[name] = value
    return value
