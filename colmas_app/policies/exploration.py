"""Exploration rules of the learner: greedy, ε-greedy and softmax (Boltzmann) with a decaying schedule.

One :class:`Explorer` per UAV (decentralised: each keeps its own schedule). The temperature (softmax) or
ε (ε-greedy) is multiplied by ``decay`` after every decision of that UAV, down to its floor
(:class:`~colmas_app.scenario.model.ExplorationSettings`). Action values are divided by
``value_scale`` before the softmax, so that with normalised rewards a temperature of 1 means "one
typical reward" on every scenario. Random numbers come from a numpy ``Generator`` drawn in blocks (one
call per :data:`BLOCK` decisions keeps the hot path in plain Python), so a seed fixes every choice.
The choice itself is :func:`select_action` and the decay :func:`decayed`, plain functions over numbers
and sequences that the compiled path compiles as they are.
Ties in the greedy choice go to the first action (candidates are listed nearest first).
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence, Sequence
from typing import get_args

import numpy as np

from colmas_app.scenario.model import ExplorationRule, ExplorationSettings

__all__ = ["BLOCK", "EPSILON_GREEDY", "GREEDY", "RULES", "SOFTMAX", "Explorer", "decayed", "select_action",
           "softmax_probabilities"]

BLOCK = 4096
"""Uniform random numbers drawn from the generator at a time."""
RULES: tuple[ExplorationRule, ...] = ("greedy", "epsilon_greedy", "softmax")
"""Each rule's number in :func:`select_action` (its index here)."""
GREEDY, EPSILON_GREEDY, SOFTMAX = range(3)


def decayed(level: float, decay: float, floor: float) -> float:
    """The exploration level after one more decision."""
    level = level * decay
    return level if level > floor else floor


def select_action(rule: int, values: Sequence[float], n: int, level: float, value_scale: float,
                  draws: Sequence[float], pos: int, weights: MutableSequence[float]) -> tuple[int, int]:
    """The step of every exploration rule: (index chosen among ``values[:n]``, position of the next unused draw).

    ``draws[pos:]`` holds at least two uniforms in [0, 1) when ``n > 1`` and the rule is not greedy;
    ``weights`` is scratch space for ``n`` numbers. Plain Python over lists or arrays, so the engine's loop
    and its compiled path (:mod:`colmas_app.engine.fast_kernel`, ``numba.njit`` of this very function)
    make the same choice from the same draws.
    """
    if n == 1:
        return 0, pos
    if rule == SOFTMAX:
        tau = level * value_scale
        top = values[0]
        for k in range(1, n):
            if values[k] > top:
                top = values[k]
        total = 0.0
        for k in range(n):
            w = math.exp((values[k] - top) / tau)
            weights[k] = w
            total += w
        x = draws[pos] * total
        acc = 0.0
        for k in range(n - 1):
            acc += weights[k]
            if x < acc:
                return k, pos + 1
        return n - 1, pos + 1
    if rule == EPSILON_GREEDY:
        x = draws[pos]
        pos += 1
        if x < level:
            k = int(draws[pos] * n)
            return (k if k < n - 1 else n - 1), pos + 1
    best = 0
    top = values[0]
    for k in range(1, n):
        if values[k] > top:
            top = values[k]
            best = k
    return best, pos


def softmax_probabilities(values: Sequence[float], temperature: float) -> list[float]:
    """Boltzmann probabilities exp(v/τ) / Σ exp(v/τ), computed stably (τ > 0)."""
    top = max(values)
    w = [math.exp((v - top) / temperature) for v in values]
    total = sum(w)
    return [x / total for x in w]


class Explorer:
    """Picks an action index from a list of action values, then decays its exploration level."""

    __slots__ = ("rule", "code", "level", "start", "floor", "decay", "value_scale", "rng", "block", "used")

    def __init__(self, settings: ExplorationSettings, rng: np.random.Generator, *,
                 value_scale: float = 1.0) -> None:
        # ranges and options are checked when a scenario is read (colmas_app.scenario.validation)
        assert settings.rule in get_args(ExplorationRule) and 0.0 < settings.decay <= 1.0, settings
        self.rule = settings.rule
        self.code = RULES.index(settings.rule)
        """The rule's number in :func:`select_action`."""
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

    def refill(self) -> None:
        """Make sure at least two draws are left (a choice takes at most two): the unused rest of the block
        followed by a new block from the generator, so the stream of draws is the generator's."""
        self.block = self.block[self.used:] + self.rng.random(BLOCK).tolist()
        self.used = 0

    def select(self, values: Sequence[float]) -> int:
        """Index of the chosen action; decays the exploration level by one decision."""
        n = len(values)
        if n > 1 and self.code != GREEDY and self.used + 2 > len(self.block):
            self.refill()
        k, self.used = select_action(self.code, values, n, self.level, self.value_scale, self.block, self.used,
                                     [0.0] * n)
        self.level = decayed(self.level, self.decay, self.floor)
        return k

    def reheat(self, fraction: float) -> None:
        """Explore again: raise the level to at least ``fraction`` of its start value (never lower it)."""
        self.level = max(self.level, min(self.start, self.start * fraction), self.floor)
