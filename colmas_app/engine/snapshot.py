"""Frozen snapshots of a running simulation: what viewers and reports read, never engine internals."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from colmas_app.engine.engine import Engine

__all__ = ["PatternView", "Snapshot", "take_snapshot", "Trails"]


@dataclass(frozen=True)
class PatternView:
    """One UAV's current patrolling pattern (paper Figure 5)."""

    uav: str
    targets: tuple[str, ...]
    """The recurrent cycle of target ids, in visiting order."""
    polyline: np.ndarray
    """(K, 2) closed path in local metres along the legs flown between the cycle's targets."""
    length_m: float
    period_s: float
    stable: bool
    """The pattern stayed the same over the last ``stable_decisions`` decisions."""


@dataclass(frozen=True)
class Snapshot:
    """The state of a run at one instant, in local metres and seconds."""

    time_s: float
    status: str
    """``idle``, ``running``, ``paused`` or ``error``."""
    strategy: str
    decisions: int
    uav_ids: tuple[str, ...]
    uav_xy: np.ndarray
    """(N, 2) positions."""
    uav_heading_rad: np.ndarray
    """(N,) headings, counter-clockwise from +x (east)."""
    uav_colours: tuple[str, ...]
    uav_targets: tuple[str | None, ...]
    trails: dict[str, np.ndarray]
    """Each UAV's recent positions, (K, 2), oldest first."""
    target_ids: tuple[str, ...]
    target_xy: np.ndarray
    target_idleness_s: np.ndarray
    patterns: dict[str, PatternView]
    global_idleness_s: float
    """I(t): the sum over targets of their idleness now."""
    average_global_idleness_s: float
    """Ī_t = (1/t)∫I: the paper's average global idleness so far (sum over targets)."""
    series_t_s: np.ndarray
    series_avg_idleness_s: np.ndarray
    """Average idleness per target, (1/t)∫I / M, over simulated time (for the live plot)."""
    converged: bool
    version: int
    message: str = ""
    visits: int = 0
    danger_crossings: int = 0
    distance_m: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


class Trails:
    """A short history of positions per UAV, sampled on simulated time."""

    def __init__(self, *, length: int = 60, every_s: float = 10.0) -> None:
        self.length = length
        self.every_s = every_s
        self.points: dict[str, deque[tuple[float, float]]] = {}
        self.last_s = -np.inf

    def record(self, t_s: float, positions: dict[str, np.ndarray]) -> None:
        if t_s - self.last_s < self.every_s:
            return
        self.last_s = t_s
        for u, xy in positions.items():
            self.points.setdefault(u, deque(maxlen=self.length)).append((float(xy[0]), float(xy[1])))

    def get(self) -> dict[str, np.ndarray]:
        return {u: np.array(p, dtype=float).reshape(-1, 2) for u, p in self.points.items()}

    def clear(self) -> None:
        self.points.clear()
        self.last_s = -np.inf


def pattern_view(engine: Engine, uav: str) -> PatternView | None:
    cycle = engine.tracker.pattern(uav)
    if cycle is None or len(cycle.targets) < 1:
        return None
    targets = tuple(cycle.targets)
    space = engine.space
    if any(t not in space.target_ids for t in targets):
        return None
    pts: list[np.ndarray] = []
    length = 0.0
    for a, b in zip(targets, (*targets[1:], targets[0]), strict=True):
        if a == b:
            continue
        path = space.plan(uav, space.target_position(a), b, from_target=a)
        pts.append(path.points if not pts else path.points[1:])
        length += path.length_m
    poly = np.vstack(pts) if pts else np.array([space.target_position(targets[0])])
    speed = space.uavs[uav].speed_mps
    return PatternView(uav, targets, poly, length, length / speed, engine.tracker.stable(uav))


def take_snapshot(engine: Engine, *, status: str, strategy: str, trails: Trails,
                  series: tuple[np.ndarray, np.ndarray], patterns: dict[str, PatternView],
                  message: str = "") -> Snapshot:
    space = engine.space
    t = engine.time_s
    uav_ids = tuple(space.uavs)
    xy = np.array([engine.position(u) for u in uav_ids], dtype=float).reshape(-1, 2)
    heading = np.zeros(len(uav_ids))
    for i, u in enumerate(uav_ids):
        leg = engine.legs.get(u)
        if leg is not None:
            ahead = np.asarray(leg.path.point_at(min(leg.path.length_m, leg.flown_m(t) + 5.0)), dtype=float)
            d = ahead - xy[i]
            if np.hypot(*d) > 1e-9:
                heading[i] = float(np.arctan2(d[1], d[0]))
    tids = tuple(space.target_ids)
    txy = np.array([space.target_position(x) for x in tids], dtype=float).reshape(-1, 2)
    idle = np.array([engine.ledger.idleness(x, t) for x in tids], dtype=float)
    integral = engine.ledger.integral(t)
    return Snapshot(
        time_s=t, status=status, strategy=strategy, decisions=engine.decisions, uav_ids=uav_ids, uav_xy=xy,
        uav_heading_rad=heading, uav_colours=tuple(space.uavs[u].colour for u in uav_ids),
        uav_targets=tuple(engine.legs[u].target if u in engine.legs else None for u in uav_ids),
        trails=trails.get(), target_ids=tids, target_xy=txy, target_idleness_s=idle, patterns=patterns,
        global_idleness_s=float(idle.sum()), average_global_idleness_s=float(integral / t) if t > 0 else 0.0,
        series_t_s=series[0], series_avg_idleness_s=series[1], converged=engine.converged(),
        version=space.version, message=message, visits=engine.visit_count,
        danger_crossings=int(sum(engine.danger_crossings.values())), distance_m=float(sum(engine.flown_m().values())))
