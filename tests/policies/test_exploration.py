"""Exploration rules: greedy, ε-greedy and softmax choices, the decay schedule, reheating, determinism."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.policies import exploration
from colmas_app.policies.exploration import Explorer, softmax_probabilities
from colmas_app.scenario.model import ExplorationSettings


def explorer(seed: int = 0, **kw: Any) -> Explorer:
    return Explorer(ExplorationSettings(**kw), np.random.default_rng(seed))


def frequencies(ex: Explorer, values: list[float], n: int) -> np.ndarray:
    counts = np.bincount([ex.select(values) for _ in range(n)], minlength=len(values))
    return counts / n


def test_greedy_takes_the_best_and_the_first_on_ties() -> None:
    ex = explorer(rule="greedy")
    assert ex.select([0.1, 0.7, 0.3]) == 1
    assert ex.select([0.5, 0.2, 0.5]) == 0
    assert ex.select([2.0]) == 0
    assert ex.level == 0.0


def test_softmax_draws_follow_the_boltzmann_probabilities() -> None:
    values = [0.0, 0.5, 1.0, 0.2]
    ex = explorer(rule="softmax", temperature=0.5, decay=1.0)
    freq = frequencies(ex, values, 20_000)
    expected = softmax_probabilities(values, 0.5)
    assert sum(expected) == pytest.approx(1.0)
    assert expected[2] > expected[1] > expected[3] > expected[0]
    np.testing.assert_allclose(freq, expected, atol=0.015)


def test_softmax_temperature_is_measured_in_value_units() -> None:
    values = [0.0, 1.0]
    plain = explorer(rule="softmax", temperature=1.0, decay=1.0)
    scaled = Explorer(ExplorationSettings(temperature=1.0, decay=1.0), np.random.default_rng(0), value_scale=0.1)
    assert frequencies(plain, values, 5000)[1] == pytest.approx(math.e / (1 + math.e), abs=0.03)
    assert frequencies(scaled, values, 5000)[1] > 0.999


def test_cold_softmax_is_greedy() -> None:
    ex = explorer(rule="softmax", temperature=1e-4, min_temperature=1e-4, decay=1.0)
    assert all(ex.select([0.3, 0.31, 0.1]) == 1 for _ in range(200))


def test_decay_is_multiplicative_per_decision_down_to_the_floor() -> None:
    ex = explorer(rule="softmax", temperature=1.0, min_temperature=0.5, decay=0.9)
    levels = []
    for _ in range(10):
        ex.select([0.0, 1.0])
        levels.append(ex.level)
    expected = [max(0.5, 0.9 ** (k + 1)) for k in range(10)]
    np.testing.assert_allclose(levels, expected)
    assert levels[-1] == 0.5


def test_epsilon_greedy_explores_uniformly_with_probability_epsilon() -> None:
    always = explorer(rule="epsilon_greedy", epsilon=1.0, decay=1.0)
    np.testing.assert_allclose(frequencies(always, [0.0, 1.0, 0.0, 0.0], 20_000), 0.25, atol=0.015)
    never = explorer(rule="epsilon_greedy", epsilon=0.0, decay=1.0)
    assert all(never.select([0.0, 1.0, 0.0]) == 1 for _ in range(100))
    some = explorer(rule="epsilon_greedy", epsilon=0.3, decay=1.0)
    freq = frequencies(some, [0.0, 1.0, 0.0], 20_000)
    assert freq[1] == pytest.approx(0.7 + 0.3 / 3, abs=0.015)


def test_reheat_raises_but_never_lowers() -> None:
    ex = explorer(rule="softmax", temperature=1.0, min_temperature=0.01, decay=0.5)
    for _ in range(20):
        ex.select([0.0, 1.0])
    assert ex.level == 0.01
    ex.reheat(0.3)
    assert ex.level == pytest.approx(0.3)
    ex.reheat(0.1)
    assert ex.level == pytest.approx(0.3)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rule=st.sampled_from(["greedy", "epsilon_greedy", "softmax"]),
       values=st.lists(st.floats(-5, 5), min_size=1, max_size=6))
def test_same_seed_same_choices(seed: int, rule: str, values: list[float]) -> None:
    a, b = explorer(seed, rule=rule), explorer(seed, rule=rule)
    picks_a = [a.select(values) for _ in range(50)]
    assert picks_a == [b.select(values) for _ in range(50)]
    assert all(0 <= p < len(values) for p in picks_a)




@pytest.mark.parametrize("rule", ["softmax", "epsilon_greedy"])
def test_refilling_small_blocks_keeps_the_generators_stream(rule: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A choice takes up to two draws; refills append a block to what is left, so the choices are those
    made with one long block from the same generator."""
    values = [0.3, 0.1, 0.25, 0.0, 0.2]
    reference = explorer(5, rule=rule, epsilon=0.5, temperature=0.3, decay=1.0)
    expected = [reference.select(values) for _ in range(300)]
    monkeypatch.setattr(exploration, "BLOCK", 3)
    small = explorer(5, rule=rule, epsilon=0.5, temperature=0.3, decay=1.0)
    assert [small.select(values) for _ in range(300)] == expected
    assert len(set(expected)) > 1
