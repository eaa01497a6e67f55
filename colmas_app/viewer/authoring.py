"""Scenario edits the editor performs, as pure functions of a Scenario (no GUI, easy to test).

Each ``add_*`` returns the new scenario and the id it created; picking finds the feature nearest to a
clicked place in local metres. Positions are WGS84 lon/lat in the scenario and local metres in the
frame (:class:`colmas_app.viewer.frame.SceneFrame`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

import numpy as np
from shapely.geometry import Point, Polygon

from colmas_app.scenario.model import (
    PALETTE,
    Constraint,
    ConstraintKind,
    Feature,
    LonLat,
    Scenario,
    Target,
    Uav,
    Zone,
    ZoneKind,
)
from colmas_app.viewer.frame import SceneFrame

__all__ = [
    "KIND_LABELS",
    "PickKind",
    "ZONE_RADIUS_FRACTION",
    "add_constraint",
    "add_polygon_zone",
    "add_target",
    "add_uav",
    "add_zone",
    "anchor_xy",
    "default_zone_radius_m",
    "describe_change",
    "kind_label",
    "move_feature",
    "next_colour",
    "pick_feature",
    "with_radius",
    "with_speed",
]

PickKind = Literal["target", "uav", "zone", "constraint"]
ZONE_RADIUS_FRACTION = 0.03
"""A new circular zone's radius as a fraction of the shorter map side."""


KIND_LABELS: dict[str, str] = {
    "no_flight_zone": "no-flight zone", "danger_zone": "danger zone", "desired_path": "desired path",
    "no_flight_path": "no-flight path", "no_flight_target": "no-flight target",
}
"""What the user reads for each zone and constraint kind."""


def kind_label(feature: Feature) -> str:
    """The feature's kind as the user reads it (``target``, ``UAV``, ``no-flight zone``...)."""
    if isinstance(feature, Target):
        return "target"
    if isinstance(feature, Uav):
        return "UAV"
    return KIND_LABELS[feature.kind]


def describe_change(before: Scenario, after: Scenario) -> str:
    """One line saying what differs between two scenarios (features added, removed, changed; settings)."""
    old = {f.id: f for f in before.features}
    new = {f.id: f for f in after.features}
    parts = []
    for verb, ids in (("added", [i for i in new if i not in old]), ("removed", [i for i in old if i not in new]),
                      ("changed", [i for i in new if i in old and new[i] != old[i]])):
        if ids:
            parts.append(f"{verb} {', '.join(ids[:6])}{' …' if len(ids) > 6 else ''}")
    if before.settings != after.settings:
        parts.append("settings changed")
    return "; ".join(parts) or "no change"


def default_zone_radius_m(frame: SceneFrame) -> float:
    """Radius [m] of a newly drawn zone, rounded to 10 m."""
    r = ZONE_RADIUS_FRACTION * min(frame.terrain.width_m, frame.terrain.height_m)
    return float(max(10.0, round(r, -1)))


def next_colour(scenario: Scenario) -> str:
    """The first palette colour no UAV uses yet (cycling when all are taken)."""
    used = {u.colour.lower() for u in scenario.uavs}
    for c in PALETTE:
        if c not in used:
            return c
    return PALETTE[len(scenario.uavs) % len(PALETTE)]


def add_target(scenario: Scenario, at: LonLat) -> tuple[Scenario, str]:
    fid = scenario.new_id("t")
    return scenario.with_feature(Target(id=fid, position=at)), fid


def add_uav(scenario: Scenario, at: LonLat) -> tuple[Scenario, str]:
    fid = scenario.new_id("u")
    return scenario.with_feature(Uav(id=fid, position=at, colour=next_colour(scenario))), fid


def add_zone(scenario: Scenario, kind: ZoneKind, at: LonLat, radius_m: float) -> tuple[Scenario, str]:
    fid = scenario.new_id("nfz" if kind == "no_flight_zone" else "dz")
    return scenario.with_feature(Zone(id=fid, kind=kind, centre=at, radius_m=radius_m)), fid


def add_polygon_zone(scenario: Scenario, kind: ZoneKind, ring: Sequence[LonLat]) -> tuple[Scenario, str]:
    """A polygon zone from at least three lon/lat vertices (the ring is closed implicitly)."""
    if len(ring) < 3:
        raise ValueError(f"a polygon zone needs at least 3 vertices, got {len(ring)}")
    fid = scenario.new_id("nfz" if kind == "no_flight_zone" else "dz")
    return scenario.with_feature(Zone(id=fid, kind=kind, polygon=tuple(ring))), fid


def add_constraint(scenario: Scenario, kind: ConstraintKind, uav: str, first: str,
                   second: str | None = None) -> tuple[Scenario, str | None]:
    """Add a Figure-4 constraint; (scenario unchanged, None) when the same one exists already.

    ``no_flight_target`` takes the target as ``first``; the path kinds go from ``first`` to ``second``.
    """
    for c in scenario.constraints:
        same_path = c.from_target == first and c.to_target == second
        if c.kind == kind and c.uav == uav and (c.target == first if kind == "no_flight_target" else same_path):
            return scenario, None
    fid = scenario.new_id("c")
    if kind == "no_flight_target":
        feature = Constraint(id=fid, kind=kind, uav=uav, target=first)
    else:
        assert second is not None and second != first
        line = (scenario.target(first).position, scenario.target(second).position)
        feature = Constraint(id=fid, kind=kind, uav=uav, from_target=first, to_target=second, line=line)
    return scenario.with_feature(feature), fid


def move_feature(scenario: Scenario, feature_id: str, at: LonLat) -> Scenario:
    """The feature (target, UAV start or circular zone) moved to ``at``; constraint lines follow their targets."""
    f = scenario.get(feature_id)
    if isinstance(f, (Target, Uav)):
        moved: Scenario = scenario.with_feature(replace(f, position=at))
    elif isinstance(f, Zone) and f.is_circle:
        moved = scenario.with_feature(replace(f, centre=at))
    else:
        return scenario
    if isinstance(f, Target):
        for c in moved.constraints:
            if c.line is not None and feature_id in (c.from_target, c.to_target):
                assert c.from_target is not None and c.to_target is not None
                line = (moved.target(c.from_target).position, moved.target(c.to_target).position)
                moved = moved.with_feature(replace(c, line=line))
    return moved


def with_speed(feature: Feature, speed_mps: float) -> Feature:
    """A UAV's flight speed, or a target's motion speed, set to ``speed_mps`` (other kinds unchanged)."""
    if isinstance(feature, Uav):
        return replace(feature, speed_mps=float(speed_mps))
    if isinstance(feature, Target):
        return replace(feature, motion=replace(feature.motion, speed_mps=float(speed_mps)))
    return feature


def with_radius(feature: Feature, radius_m: float) -> Feature:
    """A circular zone's radius set to ``radius_m`` (other features unchanged)."""
    if isinstance(feature, Zone) and feature.is_circle:
        return replace(feature, radius_m=float(radius_m))
    return feature


def anchor_xy(feature: Feature, scenario: Scenario, frame: SceneFrame) -> tuple[float, float] | None:
    """Local (x, y) [m] where a feature is drawn and picked (a constraint: its arrow's middle)."""
    if isinstance(feature, (Target, Uav)):
        return _xy(frame, feature.position)
    if isinstance(feature, Zone):
        if feature.centre is not None:
            return _xy(frame, feature.centre)
        assert feature.polygon is not None
        pts = np.array([_xy(frame, p) for p in feature.polygon])
        return float(pts[:, 0].mean()), float(pts[:, 1].mean())
    ends = [feature.target] if feature.kind == "no_flight_target" else [feature.from_target, feature.to_target]
    ends_xy = []
    for tid in ends:
        t = next((t for t in scenario.targets if t.id == tid), None)
        if t is None:
            return None
        ends_xy.append(_xy(frame, t.position))
    return float(np.mean([p[0] for p in ends_xy])), float(np.mean([p[1] for p in ends_xy]))


def pick_feature(scenario: Scenario, frame: SceneFrame, xy: tuple[float, float], tolerance_m: float,
                 kinds: tuple[PickKind, ...] = ("target", "uav", "constraint", "zone")) -> str | None:
    """The feature nearest to a clicked place: markers within ``tolerance_m`` first, then the zone under it."""
    best: tuple[float, str] | None = None
    candidates: list[Feature] = []
    if "target" in kinds:
        candidates += scenario.targets
    if "uav" in kinds:
        candidates += scenario.uavs
    if "constraint" in kinds:
        candidates += scenario.constraints
    for f in candidates:
        a = anchor_xy(f, scenario, frame)
        if a is None:
            continue
        d = math.hypot(a[0] - xy[0], a[1] - xy[1])
        if d <= tolerance_m and (best is None or d < best[0]):
            best = (d, f.id)
    if best is not None:
        return best[1]
    if "zone" not in kinds:
        return None
    inside = [(z.radius_m or 0.0, z.id) for z in scenario.zones if _zone_contains(z, frame, xy, tolerance_m)]
    return min(inside)[1] if inside else None


def _zone_contains(zone: Zone, frame: SceneFrame, xy: tuple[float, float], tolerance_m: float) -> bool:
    if zone.centre is not None and zone.radius_m is not None:
        cx, cy = _xy(frame, zone.centre)
        return math.hypot(cx - xy[0], cy - xy[1]) <= zone.radius_m + tolerance_m
    assert zone.polygon is not None
    ring = [_xy(frame, p) for p in zone.polygon]
    return bool(Polygon(ring).buffer(tolerance_m).contains(Point(xy)))


def _xy(frame: SceneFrame, lonlat: LonLat) -> tuple[float, float]:
    x, y = frame.terrain.to_xy(lonlat[0], lonlat[1])
    return float(x), float(y)

