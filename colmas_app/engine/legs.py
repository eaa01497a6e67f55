"""What the run loop is made of: legs in flight, visits, decision points, per-UAV constraints."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from colmas_app.policies.base import PatrolContext, UavConstraints
from colmas_app.scenario.model import Constraint, Scenario, Target, Uav, Zone

if TYPE_CHECKING:
    from colmas_app.world.geometry import Path as Route

__all__ = ["Decision", "Leg", "Visit", "arrival_s", "constraints_of", "flown_along", "moved"]


def arrival_s(depart_s: float, duration_s: float, min_s: float) -> float:
    """When a leg of ``duration_s`` (at least ``min_s``) that left at ``depart_s`` arrives."""
    return depart_s + (min_s if min_s > duration_s else duration_s)


def flown_along(depart_s: float, speed_mps: float, length_m: float, t_s: float) -> float:
    """How far [m] along a path of ``length_m`` a leg that left at ``depart_s`` has flown at ``t_s``.

    This and :func:`arrival_s` are plain functions over numbers, which the engine's compiled path
    (:mod:`colmas_app.engine.fast_kernel`) compiles as they are."""
    x = (t_s - depart_s) * speed_mps
    y = x if x > 0.0 else 0.0
    return y if y < length_m else length_m


@dataclass
class Leg:
    """One UAV's current flight toward a target."""

    target: str
    path: Route
    depart_s: float
    speed_mps: float
    seq: int
    goal_xy: np.ndarray

    min_s: float = 0.0
    """Shortest duration [s]: a UAV told to stay at the target it is at loiters this long."""

    @property
    def arrive_s(self) -> float:
        return arrival_s(self.depart_s, self.path.length_m / self.speed_mps, self.min_s)

    def flown_m(self, t_s: float) -> float:
        return flown_along(self.depart_s, self.speed_mps, self.path.length_m, t_s)

    def position(self, t_s: float) -> np.ndarray:
        return np.asarray(self.path.point_at(self.flown_m(t_s)), dtype=float)


class Visit(NamedTuple):
    """A UAV reached a target (a tuple: cheap to build by the million, outside the garbage collector's work)."""

    time_s: float
    uav: str
    target: str


class Decision:
    """A decision point: UAV ``uav`` has arrived at target ``at`` (None: it is away from any target, at its
    start or re-routed by an edit) at ``time_s`` and must choose its next target."""

    __slots__ = ("__dict__", "at", "ctx", "reward", "time_s", "uav")

    def __init__(self, uav: str, at: str | None, time_s: float, reward: float | None, ctx: PatrolContext) -> None:
        self.uav = uav
        self.at = at
        self.time_s = time_s
        self.reward = reward
        """The reward of the UAV's transition that just ended (None after a start or a world change)."""
        self.ctx = ctx
        """The context the decision is made in (what a :class:`~colmas_app.policies.base.Policy` reads)."""

    @cached_property
    def mask(self) -> np.ndarray:
        """(M,) bool over ``ctx.target_ids``: the targets the UAV may choose (:meth:`PatrolContext.allowed_next`)."""
        return self.ctx.allowed_next(self.uav, self.at)

    def __repr__(self) -> str:
        return f"Decision(uav={self.uav!r}, at={self.at!r}, time_s={self.time_s}, reward={self.reward})"


def constraints_of(constraints: Sequence[Constraint], uavs: list[str]) -> dict[str, UavConstraints]:
    out = {u: UavConstraints() for u in uavs}
    for c in constraints:
        uc = out.setdefault(c.uav, UavConstraints())
        if c.kind == "no_flight_target" and c.target:
            uc.no_targets.add(c.target)
        elif c.kind == "no_flight_path" and c.from_target and c.to_target:
            uc.no_paths.add((c.from_target, c.to_target))
        elif c.kind == "desired_path" and c.from_target and c.to_target:
            uc.desired.setdefault(c.from_target, []).append(c.to_target)
    return out


def moved(s: Scenario, fid: str, lonlat: tuple[float, float]) -> Scenario:
    f = s.get(fid)
    if isinstance(f, (Target, Uav)):
        return s.with_feature(replace(f, position=lonlat))
    if isinstance(f, Zone) and f.centre is not None:
        return s.with_feature(replace(f, centre=lonlat))
    return s
