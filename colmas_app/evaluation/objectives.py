"""The three objectives a user may choose (``learning.objective``) and their values, for runs and for plans.

=============  ==================================================================================
``average``    per-target time-averaged idleness, ∫ I_m dt summed over targets ÷ ∫ N dt (the paper's
               Ī_T / M): **P/2** for a target visited every P seconds.
``worst``      the largest instantaneous idleness of any target (the longest revisit gap): what a
               surveillance requirement ("every site at least every 20 min") states.
``weighted``   the time-averaged idleness weighted by each target's ``priority`` (default 1):
               Σ_m w_m ∫ I_m dt ÷ Σ_m w_m · (time m existed). With every priority 1 it equals ``average``.
=============  ==================================================================================

:func:`run_objective` reads a run's :class:`~colmas_app.evaluation.idleness.IdlenessSummary`;
:func:`gap_objective` scores a *plan* from the revisit gaps it gives each target (a target visited
with gaps g₁…g_k in a periodic schedule has time-averaged idleness Σg²/(2Σg) and worst idleness max g).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import get_args

from colmas_app.evaluation.idleness import IdlenessSummary
from colmas_app.scenario.model import Objective

__all__ = ["OBJECTIVES", "gap_objective", "objective_figures", "run_objective", "weighted_idleness_s"]

OBJECTIVES: tuple[str, ...] = get_args(Objective)
"""The objective names, in the order of :data:`colmas_app.scenario.model.Objective`."""


def weighted_idleness_s(summary: IdlenessSummary, priority: Mapping[str, float]) -> float:
    """Priority-weighted time-averaged idleness over the summary's window [s] (priority 1 when unlisted).

    >>> from colmas_app.evaluation.idleness import IdlenessLedger
    >>> led = IdlenessLedger(["a", "b"])
    >>> led.visit("a", 10.0); led.visit("a", 20.0)
    >>> s = led.summary(20.0)      # a: idleness 0..10 twice (avg 5), b: 0..20 (avg 10)
    >>> round(weighted_idleness_s(s, {"a": 3.0}), 6)    # (3·5·20 + 1·10·20) / (3·20 + 20)
    6.25
    """
    num = den = 0.0
    for t, st in summary.per_target.items():
        w = float(priority.get(t, 1.0))
        num += w * st.average_idleness_s * st.exists_s
        den += w * st.exists_s
    return num / den if den > 0 else 0.0


def run_objective(summary: IdlenessSummary, objective: str, priority: Mapping[str, float] | None = None) -> float:
    """The value of ``objective`` over the summary's window [s] (lower is better)."""
    if objective == "average":
        return summary.average_idleness_s
    if objective == "worst":
        return summary.worst_idleness_s
    if objective == "weighted":
        return weighted_idleness_s(summary, priority or {})
    raise ValueError(f"unknown objective {objective!r}: choose one of {', '.join(OBJECTIVES)}")


def objective_figures(summary: IdlenessSummary, priority: Mapping[str, float] | None = None) -> dict[str, float]:
    """All three objectives of one window, by name."""
    return {o: run_objective(summary, o, priority) for o in OBJECTIVES}


def gap_objective(gaps_s: Mapping[str, Sequence[float]], objective: str,
                  priority: Mapping[str, float] | None = None) -> float:
    """The objective of a periodic plan that revisits each target with the listed gaps [s].

    A target with no gaps (no plan visits it) makes every objective infinite.

    >>> gap_objective({"a": [10.0], "b": [20.0]}, "average")     # (10/2 + 20/2) / 2
    7.5
    >>> gap_objective({"a": [10.0, 30.0], "b": [20.0]}, "worst")
    30.0
    >>> gap_objective({"a": [10.0], "b": [20.0]}, "weighted", {"b": 3.0})   # (5 + 3·10) / 4
    8.75
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}: choose one of {', '.join(OBJECTIVES)}")
    priority = priority or {}
    worst = 0.0
    num = den = 0.0
    for t, gaps in gaps_s.items():
        g = [float(x) for x in gaps]
        if not g or sum(g) <= 0:
            if not g:
                return math.inf
            continue
        avg = sum(x * x for x in g) / (2.0 * sum(g))
        w = float(priority.get(t, 1.0)) if objective == "weighted" else 1.0
        num += w * avg
        den += w
        worst = max(worst, max(g))
    if objective == "worst":
        return worst
    return num / den if den > 0 else 0.0
