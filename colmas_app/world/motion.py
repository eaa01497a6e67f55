"""Target motion models in local metres: static, random waypoint inside an area, scripted loop.

Each moving target owns its numpy Generator (spawned from the scenario seed), so adding one target
does not change how the others move.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely

__all__ = ["TargetMotion", "StaticMotion", "RandomWaypointMotion", "LoopMotion"]

XY = np.ndarray

DRAWS = 200
"""Uniform points drawn per waypoint choice (those outside the area or with a forbidden drive are skipped)."""


class TargetMotion:
    """Moves one target; ``advance`` returns the new position after ``dt_s`` seconds."""

    moving: bool = False

    def advance(self, xy: XY, dt_s: float) -> XY:
        return xy


class StaticMotion(TargetMotion):
    pass


class RandomWaypointMotion(TargetMotion):
    """Drive at ``speed_mps`` to a uniform random point of ``area``, then pick the next one.

    ``forbidden(a, b)`` tells whether the straight drive from a to b is not allowed (it would end
    inside or cross a no-flight zone, where no UAV could reach the target); such waypoints are redrawn.
    """

    moving = True

    def __init__(self, area: shapely.Geometry, speed_mps: float, rng: np.random.Generator,
                 forbidden: Callable[[XY, XY], bool] | None = None) -> None:
        self.area = area
        shapely.prepare(area)
        self.speed_mps = speed_mps
        self.rng = rng
        self.forbidden = forbidden
        self.waypoint: XY | None = None

    def _draw(self, start: XY) -> XY:
        """A uniform point of the area the drive to which is allowed; ``start`` when 200 draws find none
        (the target then waits a step and tries again, so a sliver of an area cannot stall the run)."""
        if self.area.is_empty:
            return start.copy()
        minx, miny, maxx, maxy = self.area.bounds
        pts = np.column_stack([self.rng.uniform(minx, maxx, DRAWS), self.rng.uniform(miny, maxy, DRAWS)])
        for p in pts[shapely.contains_xy(self.area, pts[:, 0], pts[:, 1])]:
            if self.forbidden is None or not self.forbidden(start, p):
                return np.asarray(p, dtype=float)
        return start.copy()

    def advance(self, xy: XY, dt_s: float) -> XY:
        remaining = self.speed_mps * dt_s
        pos = xy.astype(float)
        for _ in range(8):
            if self.waypoint is None:
                self.waypoint = self._draw(pos)
            d = self.waypoint - pos
            dist = float(np.hypot(*d))
            if dist == 0.0:  # no waypoint found this time: wait
                self.waypoint = None
                return pos
            if dist > remaining:
                return pos + d * (remaining / dist)
            pos = self.waypoint
            remaining -= dist
            self.waypoint = None
            if remaining <= 0:
                break
        return pos


class LoopMotion(TargetMotion):
    """Drive along a closed polyline at ``speed_mps`` (from the target's start to the first vertex first)."""

    moving = True

    def __init__(self, path_xy: XY, speed_mps: float) -> None:
        pts = np.asarray(path_xy, dtype=float)
        self.points = np.vstack([pts, pts[:1]])
        seg = np.hypot(*np.diff(self.points, axis=0).T)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.length_m = float(self.cum[-1])
        self.speed_mps = speed_mps
        self.s: float | None = None

    def _at(self, s: float) -> XY:
        s = s % self.length_m
        i = int(np.searchsorted(self.cum, s, side="right") - 1)
        i = min(i, len(self.points) - 2)
        seg = self.cum[i + 1] - self.cum[i]
        f = 0.0 if seg == 0 else (s - self.cum[i]) / seg
        return self.points[i] + f * (self.points[i + 1] - self.points[i])

    def advance(self, xy: XY, dt_s: float) -> XY:
        step = self.speed_mps * dt_s
        if self.s is None:
            d = self.points[0] - xy
            dist = float(np.hypot(*d))
            if dist > step:
                return xy + d * (step / dist)
            self.s = step - dist
        else:
            self.s += step
        if self.length_m == 0:
            return self.points[0].copy()
        return self._at(self.s)
