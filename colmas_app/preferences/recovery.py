"""Measuring preference learning: known profiles as experts, recovered weights judged on several scenarios.

A *profile* is a weight vector a user might hold (:data:`PROFILES`). Its expert solution on a
scenario is the weighted planner's solution under it; :func:`learn_preferences` then sees only that
solution. The recovered weights are applied (planned) on the same scenario and on others, and each
result is compared with the profile's own optimum there (:func:`judge`):

* ``objective_gap``: J(recovered plan) ÷ J(profile's plan) − 1, J the profile's own objective;
* ``feature_error``: the largest error on the features the profile weighs, each relative to the
  optimum's value with a floor of :data:`FEATURE_FLOOR` (so a feature at 0, like the danger time of
  a danger-averse plan, must stay within that floor);
* ``expert_first``: the profile's optimum (on the training scenario: the expert) scores at least as
  well as the default-weights plan under the recovered weights (ties count: for the idleness-only
  profile they are the same plan).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from colmas_app.evaluation.features import FEATURE_NAMES, weight_vector
from colmas_app.preferences.candidates import Candidate, PreferenceContext
from colmas_app.preferences.expert import drawn_expert
from colmas_app.preferences.irl import FitMethod, LearnResult, learn_preferences
from colmas_app.scenario.model import PreferenceSettings

__all__ = ["FEATURE_FLOOR", "PROFILES", "Judgement", "judge", "profile_weights", "recover"]

FEATURE_FLOOR = 0.05
"""Floor of the relative feature error's denominator (normalised units: 5 % of the reference idleness,
5 % of the flight time in danger)."""

PROFILES: dict[str, dict[str, float]] = {
    "idleness-only": {"average_idleness": 1.0},
    "danger-averse": {"average_idleness": 1.0, "danger_time": 4.0},
    "priority-heavy": {"weighted_idleness": 1.0},
}
"""Preference profiles of the recovery test and benchmark (weights by feature name)."""


def profile_weights(profile: dict[str, float]) -> np.ndarray:
    unknown = sorted(set(profile) - set(FEATURE_NAMES))
    if unknown:
        raise ValueError(f"unknown features {unknown}; known: {', '.join(FEATURE_NAMES)}")
    return np.array([profile.get(n, 0.0) for n in FEATURE_NAMES])


@dataclass(frozen=True)
class Judgement:
    scenario: str
    objective_gap: float
    feature_error: float
    expert_first: bool
    optimum: Candidate
    recovered: Candidate


def judge(ctx: PreferenceContext, true_w: np.ndarray, learned_w: np.ndarray, *, seed: int = 0) -> Judgement:
    """The recovered weights' plan on ``ctx`` against the profile's own optimum (see the module docstring)."""
    optimum = ctx.plan(true_w, name="profile optimum", seed=seed)
    # planned exactly as the optimum is (same starts, same seed): the optimum is not shown to it
    recovered = ctx.plan(learned_w, name="recovered weights", seed=seed)
    default = ctx.plan(weight_vector(PreferenceSettings()), name="default weights",
                       seeds=[optimum.cycles, recovered.cycles], seed=seed)
    j_opt, j_rec = float(true_w @ optimum.phi), float(true_w @ recovered.phi)
    gap = j_rec / j_opt - 1.0 if j_opt > 0 else j_rec - j_opt
    weighed = np.flatnonzero(true_w)
    errors = np.abs(recovered.phi[weighed] - optimum.phi[weighed]) / np.maximum(np.abs(optimum.phi[weighed]),
                                                                                 FEATURE_FLOOR)
    first = float(learned_w @ optimum.phi) <= float(learned_w @ default.phi) + 1e-9
    return Judgement(ctx.world.scenario.settings.name, gap, float(errors.max()), first, optimum, recovered)


def recover(train: PreferenceContext, others: Sequence[PreferenceContext], true_w: np.ndarray, *,
            method: FitMethod = "mmp", seed: int = 0) -> tuple[LearnResult, list[Judgement]]:
    """Learn from the profile's optimum on ``train``; judge on ``train`` and on every other context."""
    expert = train.plan(true_w, name="expert", seed=seed)
    result = learn_preferences(train, drawn_expert(expert.cycles), method=method, seed=seed)
    return result, [judge(c, true_w, result.weights, seed=seed) for c in (train, *others)]
