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
over T), ``colmas`` (the default design's "what the prior predicted, as it turned out":
r = [(1 + b·own)·(g − leg) − κ·leg] / S) and ``weighted`` (``colmas`` priced by the scenario's
``colmas.preferences``, :class:`WeightedReward`; the ``colmas`` learner's default when the preferences
are not the defaults). All are divided by their size under a random walk so temperatures mean the
same on every scenario (:func:`colmas_app.policies.scales.reward_scales`).

A factory is called with the engine's space and settings as keywords when it accepts them (the
``weighted`` reward needs the geometry of the legs and the weights); ``team`` and ``colmas`` take none.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, MutableSequence
from dataclasses import fields
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, TypeVar

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.scales import TERRITORY_WEIGHT, TRAVEL_WEIGHT, reward_scales
from colmas_app.scenario.model import PreferenceSettings

if TYPE_CHECKING:
    from colmas_app.engine.space import EngineSettings, Space

__all__ = ["COMPILED_REWARDS", "REWARDS", "ColmasReward", "Reward", "RewardBook", "TeamReward", "Transition", "WeightedReward", "arrival",
           "colmas_reward", "make_reward", "register_reward", "team_reward"]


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


REWARDS: dict[str, Callable[..., Reward]] = {}
"""Reward designs by name."""

_R = TypeVar("_R")


def register_reward(name: str) -> Callable[[_R], _R]:
    """Class decorator: make a reward design available as ``EngineSettings(reward=name)``."""

    def add(cls: _R) -> _R:
        REWARDS[name] = cls  # type: ignore[assignment]
        return cls

    return add


def make_reward(name: str, *, space: Space | None = None, settings: EngineSettings | None = None) -> Reward:
    """The reward design ``name``; ``space`` and ``settings`` reach factories that take them."""
    try:
        factory = REWARDS[name]
    except KeyError:
        raise ValueError(f"unknown reward {name!r}: expected one of {', '.join(sorted(REWARDS))}") from None
    params = inspect.signature(factory).parameters
    given: dict[str, Any] = {k: v for k, v in (("space", space), ("settings", settings)) if k in params}
    return factory(**given)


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


COMPILED_REWARDS: tuple[type[Reward], ...] = (ColmasReward, TeamReward)
"""The rewards the engine's compiled loop computes (with the reward's own step), indexed by the learner design
(``LearnerArrays.design``); hpcc needs only their book, so any of them. Other rewards keep a run on the plain loop."""


WORST_CAP = 4.0
"""The ``worst_idleness`` emphasis g/S of a visit is capped at this (one neglected target must not swamp Q̃)."""
CLEARANCE_SCALE_M = 100.0
"""Metres of clearance one unit of the ``clearance`` weight stands for (as in the solution features)."""


@register_reward("weighted")
class WeightedReward:
    """The ``colmas`` reward priced by ``colmas.preferences``: each transition scored by the weights of the
    solution features (:mod:`colmas_app.evaluation.features`), in the reward's unit (seconds of idleness ÷ S).

    With W = w_avg + w_weighted + w_worst (the idleness weights), g the idleness found [s], leg the
    leg's time [s], p the target's priority (p̄ the mean), b = ``TERRITORY_WEIGHT`` and κ = ``TRAVEL_WEIGHT``·M/n::

        r = [ m·(1 + b'·own)·(g − leg) − κ·leg − κ·(w_dt·d/v + w_dl·d/v̄ + w_cl·c·leg) / W ] / S

    * idleness, m = (w_avg + w_weighted·p/p̄ + w_worst·min(g/S, :data:`WORST_CAP`)) / W  [1]: the
      ``colmas`` gain counted at the target's priority for the weighted idleness, and more for a target
      left long (g/S, a proxy for the worst idleness, which only the longest gap moves);
    * territory overlap, b' = b·(1 + w_overlap / W)  [1]: a UAV's own targets count more, so
      territories stay apart;
    * time inside danger zones, d/v [s]: d the leg's length inside danger zones [m] (flown straight
      through, as the features count it) at the UAV's speed v; length inside danger zones, d/v̄ [s] at the
      team's mean speed v̄ (the feature is a share of the team's distance, so it is priced per metre);
    * clearance, c·leg [s]: c = (best leg clearance − this leg's clearance) ÷ :data:`CLEARANCE_SCALE_M`
      [1], every second flown lower than the best leg costs its deficit (a proxy for the lowest clearance);
    * distance flown per hour: no term; a UAV that never loiters flies at full speed all the time, so
      the feature is the same whatever it chooses. Desired paths: no term; the engine enforces them.

    Why a danger second is priced κ·w_dt/W: in a cycle of period P = 2·ref (the cyclic reference of
    the normalisation), one second more raises the average-idleness term by w_avg/(2·n·ref) and one
    second inside danger raises the danger-time term by w_dt/(n·P), the same amount: a second in danger
    is worth w_dt/w_avg seconds of flight, and the learner prices a second of flight at κ seconds of
    idleness. With the default weights (average idleness alone) r is exactly the ``colmas`` reward.

    Leg figures come from :class:`colmas_app.evaluation.features.LegTable` on a geographic space (a graph
    has no danger zones or terrain: those terms are 0). ``weights`` overrides the settings' preferences.
    """

    def __init__(self, *, space: Space | None = None, settings: EngineSettings | None = None,
                 weights: PreferenceSettings | None = None) -> None:
        prefs = weights or (settings.preferences if settings is not None else PreferenceSettings())
        self.space = space
        self.w = {f.name: float(getattr(prefs, f.name)) for f in fields(prefs)}
        idle = self.w["average_idleness"] + self.w["weighted_idleness"] + self.w["worst_idleness"]
        self.idle_weight = idle if idle > 0 else 1.0
        """W of the class docstring (1 when every idleness weight is 0: the penalties alone then speak)."""
        self.bonus = TERRITORY_WEIGHT * (1.0 + self.w["overlap"] / self.idle_weight)
        self.inv_scale = 1.0
        self.scale_s = 1.0
        self.travel = 0.0
        self.priority: list[float] = []
        self.danger_m: dict[str, list[list[float]]] = {}
        """Per UAV, (M, M) length [m] of each leg inside danger zones, in ``ctx.target_ids`` order."""
        self.deficit: dict[str, list[list[float]]] = {}
        """Per UAV, (M, M) clearance deficit c of each leg [1] (see the class docstring)."""
        self.mean_speed_mps = 1.0
        self.speed_mps: dict[str, float] = {}

    def reset(self, ctx: PatrolContext) -> None:
        self.scale_s = reward_scales(ctx)[0]
        self.inv_scale = 1.0 / self.scale_s
        self.travel = TRAVEL_WEIGHT * len(ctx.target_ids) / max(1, len(ctx.uav_ids))
        p = [float(ctx.priority.get(t, 1.0)) for t in ctx.target_ids]
        mean = sum(p) / len(p) if p else 1.0
        self.priority = [v / mean for v in p] if mean > 0 else [1.0] * len(p)
        speeds = [v for v in ctx.speed_mps.values() if v > 0]
        self.mean_speed_mps = sum(speeds) / len(speeds) if speeds else 1.0
        self.speed_mps = dict(ctx.speed_mps)
        self.danger_m, self.deficit = self._legs(ctx)

    def _legs(self, ctx: PatrolContext) -> tuple[dict[str, list[list[float]]], dict[str, list[list[float]]]]:
        m = len(ctx.target_ids)
        zeros = np.zeros((m, m))
        world = self.space if self.space is not None and self.space.scenario is not None else None
        wants_danger = self.w["danger_time"] > 0 or self.w["danger_length"] > 0
        wants_clearance = self.w["clearance"] > 0
        if world is None or not (wants_danger and getattr(world, "danger", None) or wants_clearance):
            return {u: zeros.tolist() for u in ctx.uav_ids}, {u: zeros.tolist() for u in ctx.uav_ids}
        from colmas_app.evaluation.features import LegTable  # at call time: the engine sits above evaluation/

        table = LegTable(world)  # type: ignore[arg-type]  # a geographic space is a World
        order = [table.index[t] for t in ctx.target_ids]
        danger, deficit = {}, {}
        for u in ctx.uav_ids:
            _length, d, c = table.legs(u)
            d = d[np.ix_(order, order)]
            c = c[np.ix_(order, order)]
            finite = np.isfinite(c)
            best = float(c[finite].max()) if finite.any() else 0.0
            danger[u] = d.tolist()
            deficit[u] = np.where(finite, (best - c) / CLEARANCE_SCALE_M, 0.0).tolist()
        return danger, deficit

    def terms(self, t: Transition) -> dict[str, float]:
        """The transition's terms before the division by S [s of idleness] (what :meth:`__call__` sums)."""
        w, k = self.w, self.travel
        gain = t.found_s - t.leg_s
        m = (w["average_idleness"] + w["weighted_idleness"] * self.priority[t.at]
             + w["worst_idleness"] * min(t.found_s * self.inv_scale, WORST_CAP)) / self.idle_weight
        d = self.danger_m[t.uav][t.came_from][t.at] if t.uav in self.danger_m else 0.0
        v = max(self.speed_mps.get(t.uav, self.mean_speed_mps), 1e-9)
        c = self.deficit[t.uav][t.came_from][t.at] if t.uav in self.deficit else 0.0
        per_w = k / self.idle_weight
        return {
            "idleness": m * (1.0 + self.bonus) * gain if t.own else m * gain,
            "travel": -k * t.leg_s,
            "danger_time": -per_w * w["danger_time"] * d / v,
            "danger_length": -per_w * w["danger_length"] * d / self.mean_speed_mps,
            "clearance": -per_w * w["clearance"] * c * t.leg_s,
        }

    def __call__(self, t: Transition, ctx: PatrolContext) -> float:
        return sum(self.terms(t).values()) * self.inv_scale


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
