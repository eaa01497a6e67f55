"""Reward objects: what a UAV's last transition was worth, computed by the environment at each decision.

When UAV u reaches target ``at`` and must choose again, the engine describes the transition it has
just completed (:class:`Transition`: where it came from, the idleness it found, whether it was the
target's last visitor, the planned leg time, the team's idleness integral over the leg) and asks the
run's reward object for its value. The value reaches the policy in ``ctx.rewards[u]`` and an
environment's agent as its reward; learners never compute rewards themselves.

Rewards are chosen by name (``EngineSettings.reward``) from :data:`REWARDS`. To add one (a weighted
objective, a learned preference), write a class with ``reset`` and ``__call__`` and register it::

    @register_reward("worst")
    class WorstReward:
        def reset(self, ctx): ...
        def __call__(self, t, ctx): return ...

Shipped: ``team`` (the paper's r = −I(t_k)·Δt_k/T, exactly the growth of ∫I dt over the UAV's leg,
over T) and ``colmas`` (the default design's "what the prior predicted, as it turned out":
r = [(1 + b·own)·(g − leg) − κ·leg] / S). Both are divided by their size under a random walk so
temperatures mean the same on every scenario (:func:`colmas_app.policies.scales.reward_scales`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, MutableSequence
from typing import NamedTuple, Protocol, TypeVar

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.scales import TERRITORY_WEIGHT, TRAVEL_WEIGHT, reward_scales

__all__ = ["REWARDS", "ColmasReward", "Reward", "RewardBook", "TeamReward", "Transition", "arrival", "colmas_reward",
           "make_reward", "register_reward", "team_reward"]


def team_reward(integral_delta: float, horizon_s: float, scale: float) -> float:
    """The ``team`` reward of a leg over which ∫I dt grew by ``integral_delta`` (a plain function: the
    engine's compiled path compiles it as it is)."""
    return -(integral_delta / horizon_s) / scale


def arrival(seen: MutableSequence[float], mine: MutableSequence[float], i: int, t_s: float) -> tuple[float, bool]:
    """A UAV reaches target i at ``t_s``: (idleness it found, whether it was the last visitor), after which
    ``seen[i]`` (the last visit by anyone) and ``mine[i]`` (by this UAV) are ``t_s``. A plain function, like
    :func:`team_reward`."""
    found = t_s - seen[i]
    own = mine[i] == seen[i]
    seen[i] = t_s
    mine[i] = t_s
    return found, own


def colmas_reward(found_s: float, leg_s: float, own: bool, travel: float, inv_scale: float) -> float:
    """The ``colmas`` reward of a leg of ``leg_s`` that found idleness ``found_s`` (``own``: this UAV was the
    target's last visitor; ``travel``: κ), a plain function like :func:`team_reward`."""
    gain = found_s - leg_s
    return ((gain + TERRITORY_WEIGHT * gain if own else gain) - travel * leg_s) * inv_scale


class Transition(NamedTuple):
    """UAV ``uav``'s leg from target ``came_from`` to target ``at`` (indices in ``ctx.target_ids``; a tuple:
    one is built at every decision)."""

    uav: str
    came_from: int
    at: int
    time_s: float
    """Arrival time [s]."""
    found_s: float
    """Idleness of ``at`` just before this visit [s] (less than the leg when another UAV got there first)."""
    own: bool
    """This UAV was the last to visit ``at`` before."""
    leg_s: float
    """The leg's planned duration [s] (cost at the last world change ÷ speed)."""
    integral_delta: float
    """Growth of the team's ∫I dt since this UAV's previous decision [target·s²]."""


class Reward(Protocol):
    """A reward design (see the module docstring)."""

    def reset(self, ctx: PatrolContext) -> None:
        """Derive scales from the context; called at the start and whenever the world changes."""

    def __call__(self, t: Transition, ctx: PatrolContext) -> float:
        """The value of transition ``t``."""
        ...


REWARDS: dict[str, Callable[[], Reward]] = {}
"""Reward designs by name."""

_R = TypeVar("_R")


def register_reward(name: str) -> Callable[[_R], _R]:
    """Class decorator: make a reward design available as ``EngineSettings(reward=name)``."""

    def add(cls: _R) -> _R:
        REWARDS[name] = cls  # type: ignore[assignment]
        return cls

    return add


def make_reward(name: str) -> Reward:
    try:
        factory = REWARDS[name]
    except KeyError:
        raise ValueError(f"unknown reward {name!r}: expected one of {', '.join(sorted(REWARDS))}") from None
    return factory()


@register_reward("team")
class TeamReward:
    """The paper's team reward r = −(∫ I dt over the leg) / T, ÷ its size under a random walk."""

    def __init__(self) -> None:
        self.scale = 1.0

    def reset(self, ctx: PatrolContext) -> None:
        idle_s, leg_s = reward_scales(ctx)
        # ∫I dt over one leg under a random walk: M targets at mean idleness S/2 during one leg, over T.
        self.scale = len(ctx.target_ids) * 0.5 * idle_s * leg_s / max(ctx.horizon_s, 1e-9)

    def __call__(self, t: Transition, ctx: PatrolContext) -> float:
        return team_reward(t.integral_delta, ctx.horizon_s, self.scale)


@register_reward("colmas")
class ColmasReward:
    """r = [(1 + b·own)·(g − leg) − κ·leg] / S: the idleness found net of the leg, double-counted on the
    UAV's own targets, minus the price of its flight time (b = ``TERRITORY_WEIGHT``, κ = ``TRAVEL_WEIGHT``·M/n)."""

    def __init__(self) -> None:
        self.inv_scale = 1.0
        self.travel = 0.0

    def reset(self, ctx: PatrolContext) -> None:
        self.inv_scale = 1.0 / reward_scales(ctx)[0]
        self.travel = TRAVEL_WEIGHT * len(ctx.target_ids) / max(1, len(ctx.uav_ids))

    def __call__(self, t: Transition, ctx: PatrolContext) -> float:
        return colmas_reward(t.found_s, t.leg_s, t.own, self.travel, self.inv_scale)


class RewardBook:
    """What the reward of a transition depends on, kept by the engine (one per run): per target the time of the last
    visit that ended a leg, per UAV when it last ended a leg at each target, where its previous decision
    was made and the idleness integral then; plus the leg costs as of the last world change."""

    def __init__(self, ctx: PatrolContext) -> None:
        self.seen = [float(v) for v in ctx.last_visit_s]
        self.mine: dict[str, list[float]] = {u: [-math.inf] * len(self.seen) for u in ctx.uav_ids}
        self.came_from: dict[str, int] = {}
        """Target index of each UAV's previous decision (absent: away from a target, or the world changed since)."""
        self.integral_at: dict[str, float] = {}
        self._legs(ctx)

    def _legs(self, ctx: PatrolContext) -> None:
        """Leg costs [m] as of this world change (nested lists: indexed at every decision) and speeds."""
        self.cost_m: list[list[float]] = np.asarray(ctx.cost_m, dtype=float).tolist()
        self.speed_mps = {u: max(ctx.speed_mps.get(u, 1.0), 1e-9) for u in ctx.uav_ids}

    def decide(self, uav: str, at: int | None, reward: Reward, ctx: PatrolContext) -> float | None:
        """Book-keep a decision of ``uav`` at target index ``at`` and return the reward of the leg it ends."""
        value = None
        integral = ctx.idleness_integral
        if at is None:
            self.came_from.pop(uav, None)
        else:
            t = ctx.time_s
            mine = self.mine.get(uav)
            if mine is None:
                mine = self.mine[uav] = [-math.inf] * len(self.seen)
            found, own = arrival(self.seen, mine, at, t)
            prev = self.came_from.get(uav)
            if prev is not None:
                leg_s = self.cost_m[prev][at] / self.speed_mps.get(uav, 1.0)
                value = reward(Transition(uav, prev, at, t, found, own, leg_s, integral - self.integral_at[uav]), ctx)
            self.came_from[uav] = at
        self.integral_at[uav] = integral
        return value

    def world_changed(self, ctx: PatrolContext, old_ids: list[str]) -> None:
        """Targets or costs changed: re-index by id, forget the legs in flight (their rewards are not given)."""
        self.mine = {u: [dict(zip(old_ids, row, strict=True)).get(t, -math.inf) for t in ctx.target_ids]
                     for u, row in self.mine.items()}
        self.seen = [float(v) for v in ctx.last_visit_s]
        self.came_from.clear()
        self._legs(ctx)
