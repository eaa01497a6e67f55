"""The recovery test: experts planned under known weights, weights learned from them, judged on 3 scenarios.

For each profile the expert is the weighted planner's solution on layout A; only that solution is given
to the learner. The recovered weights, planned on A and on two other layouts (B, C, never seen while
learning), must come within 10 % of the profile's own optimum there — on the profile's objective and on
every feature it weighs — and must rank the expert at least as high as the default-weights plan on A
(strictly higher, unless the expert is that plan: the idleness-only profile).
"""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.evaluation.features import FEATURE_NAMES
from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.recovery import PROFILES, profile_weights, recover
from colmas_app.world.load import build_world

TOLERANCE = 0.10


@pytest.fixture(scope="module")
def layouts() -> list[PreferenceContext]:
    return [PreferenceContext(build_world(random_layout(seed, targets=12, uavs=3))) for seed in (22, 23, 21)]


@pytest.mark.parametrize("profile", list(PROFILES))
def test_recovered_weights_reproduce_the_profile_on_three_scenarios(profile: str, layouts) -> None:
    true_w = profile_weights(PROFILES[profile])
    result, judgements = recover(layouts[0], layouts[1:], true_w)
    default_plan = layouts[0].plan(profile_weights(PROFILES["idleness-only"]))
    if profile != "idleness-only":
        assert result.expert.cycles != default_plan.cycles, "layout A must make this profile differ from the default"
        assert float(result.weights @ result.expert.phi) < float(result.weights @ default_plan.phi)
    assert result.margin >= -1e-9, "the expert must be optimal among the candidates under the learned weights"
    assert np.isclose(result.weights.sum(), 1.0)
    for j in judgements:
        assert j.objective_gap <= TOLERANCE, (profile, j.scenario, j.objective_gap)
        assert j.feature_error <= TOLERANCE, (profile, j.scenario, j.feature_error)
    assert judgements[0].expert_first, "the learned weights rank the expert at least as high as the default plan"


def test_danger_averse_expert_is_read_as_danger_averse(layouts) -> None:
    result, judgements = recover(layouts[0], layouts[1:], profile_weights(PROFILES["danger-averse"]))
    danger = result.weights[FEATURE_NAMES.index("danger_time")] + result.weights[FEATURE_NAMES.index("danger_length")]
    assert danger > 0.2
    idle = profile_weights(PROFILES["idleness-only"])
    for j, ctx in zip(judgements, layouts, strict=True):
        default_plan = ctx.plan(idle)
        # the character transfers: where the default plan crosses danger, the learned one avoids it
        assert j.recovered.features.danger_time_s_per_h <= default_plan.features.danger_time_s_per_h
