"""Exploration rules of the learner: greedy, ε-greedy and softmax (Boltzmann) with a decaying schedule.

One :class:`Explorer` per UAV (decentralised: each keeps its own schedule). The temperature (softmax) or
ε (ε-greedy) is multiplied by ``decay`` after every decision of that UAV, down to its floor
(:class:`~colmas_app.scenario.model.ExplorationSettings`). Action values are divided by
``value_scale`` before the softmax, so that with normalised rewards a temperature of 1 means "one
typical reward" on every scenario. Random numbers come from a numpy ``Generator`` drawn in blocks (one
call per :data:`BLOCK` decisions keeps the hot path in plain Python), so a seed fixes every choice.
Ties in the greedy choice go to the first action (candidates are listed nearest first).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import get_args

import numpy as np

from colmas_app.scenario.model import ExplorationRule, ExplorationSettings

__all__ = ["BLOCK", "Explorer", "softmax_probabilities"]

BLOCK = 4096
"""Uniform random numbers drawn from the generator at a time."""


def softmax_probabilities(values: Sequence[float], temperature: float) -> list[float]:
    """Boltzmann probabilities exp(v/τ) / Σ exp(v/τ), computed stably (τ > 0)."""
    top = max(values)
    w = [math.exp((v - top) / temperature) for v in values]
    total = sum(w)
    return [x / total for x in w]


class Explorer:
    """Picks an action index from a list of action values, then decays its exploration level."""

    __slots__ = ("rule", "level", "start", "floor", "decay", "value_scale", "rng", "block", "used")

    def __init__(self, settings: ExplorationSettings, rng: np.random.Generator, *,
                 value_scale: float = 1.0) -> None:
        # ranges and options are checked when a scenario is read (colmas_app.scenario.validation)
        assert settings.rule in get_args(ExplorationRule) and 0.0 < settings.decay <= 1.0, settings
        self.rule = settings.rule
        if settings.rule == "softmax":
            assert settings.temperature > 0 and settings.min_temperature > 0, settings
            self.start, self.floor = float(settings.temperature), float(settings.min_temperature)
        elif settings.rule == "epsilon_greedy":
            self.start, self.floor = float(settings.epsilon), float(settings.min_epsilon)
        else:
            self.start = self.floor = 0.0
        self.floor = min(self.floor, self.start)
        self.level = self.start
        """Current temperature (softmax) or ε (ε-greedy); 0 for greedy."""
        self.decay = float(settings.decay)
        self.value_scale = float(value_scale)
        """Action values are divided by this before the softmax (the learner's value unit)."""
        self.rng = rng
        """The generator uniforms are drawn from, :data:`BLOCK` at a time."""
        self.block: list[float] = []
        """The current block of uniforms; ``block[used:]`` are the next draws."""
        self.used = 0

    def _uniform(self) -> float:
        if self.used >= len(self.block):
            self.block = self.rng.random(BLOCK).tolist()
            self.used = 0
        u = self.block[self.used]
        self.used += 1
        return u

    def select(self, values: Sequence[float]) -> int:
        """Index of the chosen action; decays the exploration level by one decision."""
        n = len(values)
        if n == 1:
            self._step()
            return 0
        rule = self.rule
        if rule == "softmax":
            tau = self.level * self.value_scale
            top = max(values)
            w = [math.exp((v - top) / tau) for v in values]
            x = self._uniform() * sum(w)
            self._step()
            acc = 0.0
            for k in range(n - 1):
                acc += w[k]
                if x < acc:
                    return k
            return n - 1
        if rule == "epsilon_greedy" and self._uniform() < self.level:
            self._step()
            return min(int(self._uniform() * n), n - 1)
        self._step()
        best = 0
        top = values[0]
        for k in range(1, n):
            if values[k] > top:
                top = values[k]
                best = k
        return best

    def _step(self) -> None:
        level = self.level * self.decay
        self.level = level if level > self.floor else self.floor

    def reheat(self, fraction: float) -> None:
        """Explore again: raise the level to at least ``fraction`` of its start value (never lower it)."""
        self.level = max(self.level, min(self.start, self.start * fraction), self.floor)
