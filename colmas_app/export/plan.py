"""QGroundControl ``.plan`` missions: each UAV's learnt patrol pattern as a mission a flight controller flies.

The file follows QGroundControl's documented Plan format (``fileType`` "Plan", ``version`` 1, a
``mission`` of version 2 with ``SimpleItem`` items, ``geoFence`` and ``rallyPoints`` of version 2).
Per UAV: a takeoff (MAV_CMD_NAV_TAKEOFF, 22) at its start, the way to the first target, then one
waypoint (MAV_CMD_NAV_WAYPOINT, 16) per target of the cycle with the turn points the planner uses
to fly around no-flight zones and high ground in between, and a MAV_CMD_DO_JUMP (177) back to the
cycle's first target. Altitudes are the UAV's flight altitude above mean sea level: MAV_FRAME_GLOBAL
(0) and QGroundControl's AltitudeMode "Absolute" (2). Waypoints accept the visit radius. No-flight
zones become exclusion geofences. :func:`mission_waypoints` is shared with the KML export.

The DO_JUMP repeat count ``repeats`` (param 2) defaults to -1, which ArduPilot reads as "for
ever"; PX4 needs a positive count.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from colmas_app.engine.engine import Engine
from colmas_app.engine.snapshot import pattern_view
from colmas_app.scenario.geojson_io import write_json_atomic
from colmas_app.terrain import Terrain
from colmas_app.world.world import World

__all__ = ["MAV_CMD_DO_JUMP", "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_WAYPOINT", "Waypoint", "mission_plan",
           "mission_plans", "mission_waypoints", "write_plans"]

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_JUMP = 177
MAV_FRAME_GLOBAL = 0
"""Altitude above mean sea level."""
MAV_FRAME_MISSION = 2
"""Frame of commands without a position (DO_JUMP)."""
QGC_ALTITUDE_ABSOLUTE = 2
"""QGroundControl's AltitudeMode for MAV_FRAME_GLOBAL (0 mixed, 1 relative, 2 absolute, 3 above terrain)."""
MAV_AUTOPILOT_GENERIC = 0
MAV_TYPE_FIXED_WING = 1


@dataclass(frozen=True)
class Waypoint:
    """One point of a UAV's mission, in WGS84 and metres AMSL."""

    lon: float
    lat: float
    altitude_m: float
    target: str | None
    """The target visited here; None for the takeoff and for turn points around obstacles."""


def _lonlat(terrain: Terrain, xy: np.ndarray) -> tuple[float, float]:
    lon, lat = terrain.to_lonlat(float(xy[0]), float(xy[1]))
    return round(float(lon), 7), round(float(lat), 7)


def mission_waypoints(engine: Engine, terrain: Terrain, uav: str) -> tuple[list[Waypoint], int] | None:
    """(waypoints, index of the cycle's first target) of a UAV's pattern; None without a pattern.

    Waypoint 0 is the takeoff at the UAV's start; the approach to the first target follows; from the
    returned index on, the cycle (targets and turn points), which the mission repeats.
    """
    space = engine.space
    if not isinstance(space, World):
        return None
    view = pattern_view(engine, uav)
    if view is None:
        return None
    spec = space.uavs[uav]
    alt = float(spec.altitude_m)
    start = np.asarray(spec.start_xy, dtype=float)
    out = [Waypoint(*_lonlat(terrain, start), alt, None)]
    targets = view.targets
    approach = space.plan(uav, start, targets[0]).points
    out += [Waypoint(*_lonlat(terrain, p), alt, None) for p in approach[1:-1]]
    first = len(out)
    for a, b in zip(targets, (*targets[1:], targets[0]), strict=True):
        out.append(Waypoint(*_lonlat(terrain, space.target_position(a)), alt, a))
        if a != b:
            leg = space.plan(uav, space.target_position(a), b, from_target=a).points
            out += [Waypoint(*_lonlat(terrain, p), alt, None) for p in leg[1:-1]]
    return out, first


def _item(command: int, frame: int, params: list[Any], jump_id: int, altitude_m: float | None) -> dict[str, Any]:
    item: dict[str, Any] = {"autoContinue": True, "command": command, "doJumpId": jump_id, "frame": frame,
                            "params": params, "type": "SimpleItem"}
    if altitude_m is not None:
        item.update(AMSLAltAboveTerrain=None, Altitude=altitude_m, AltitudeMode=QGC_ALTITUDE_ABSOLUTE)
    return item


def _geofence(engine: Engine, terrain: Terrain) -> dict[str, Any]:
    from colmas_app.world.world import zone_geometry

    circles, polygons = [], []
    scenario = engine.space.scenario
    for z in scenario.zones if scenario is not None else ():
        if z.kind != "no_flight_zone":
            continue
        if z.centre is not None and z.radius_m is not None:
            circles.append({"circle": {"center": [z.centre[1], z.centre[0]], "radius": z.radius_m},
                            "inclusion": False, "version": 1})
        else:
            ob = zone_geometry(z, terrain)
            ring = np.asarray(ob.exterior.coords)[:-1]  # type: ignore[union-attr]
            lon, lat = terrain.to_lonlat(ring[:, 0], ring[:, 1])
            polygons.append({"inclusion": False, "polygon": [[round(float(b), 7), round(float(a), 7)]
                                                             for a, b in zip(lon, lat, strict=True)], "version": 1})
    return {"circles": circles, "polygons": polygons, "version": 2}


def mission_plan(engine: Engine, terrain: Terrain, uav: str, *, repeats: int = -1) -> dict[str, Any] | None:
    """The UAV's pattern as a QGroundControl Plan document (a dict for ``json.dumps``); None without a pattern."""
    found = mission_waypoints(engine, terrain, uav)
    if found is None:
        return None
    points, first = found
    space = engine.space
    assert isinstance(space, World)
    radius = float(space.visit_radius_m)
    items = []
    for i, w in enumerate(points):
        if i == 0:
            items.append(_item(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL, [0, 0, 0, None, w.lat, w.lon, w.altitude_m],
                               1, w.altitude_m))
        else:
            accept = radius if w.target is not None else 0
            items.append(_item(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, [0, accept, 0, None, w.lat, w.lon, w.altitude_m],
                               i + 1, w.altitude_m))
    items.append(_item(MAV_CMD_DO_JUMP, MAV_FRAME_MISSION, [first + 1, repeats, 0, 0, 0, 0, 0], len(points) + 1, None))
    home = points[0]
    ground = float(terrain.elevation_at(*space.uavs[uav].start_xy))
    speed = float(space.uavs[uav].speed_mps)
    return {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "mission": {"version": 2, "firmwareType": MAV_AUTOPILOT_GENERIC, "vehicleType": MAV_TYPE_FIXED_WING,
                    "cruiseSpeed": speed, "hoverSpeed": speed, "globalPlanAltitudeMode": QGC_ALTITUDE_ABSOLUTE,
                    "plannedHomePosition": [home.lat, home.lon, round(ground, 1) if math.isfinite(ground) else 0.0],
                    "items": items},
        "geoFence": _geofence(engine, terrain),
        "rallyPoints": {"points": [], "version": 2},
    }


def mission_plans(engine: Engine, terrain: Terrain, *, repeats: int = -1) -> dict[str, dict[str, Any]]:
    """Every UAV that has a pattern: its id -> its Plan document."""
    out = {}
    for uav in engine.space.uavs:
        doc = mission_plan(engine, terrain, uav, repeats=repeats)
        if doc is not None:
            out[uav] = doc
    return out


def plan_bytes(doc: dict[str, Any]) -> bytes:
    return json.dumps(doc, indent=2).encode("utf-8")


def write_plans(directory: str | Path, plans: dict[str, dict[str, Any]]) -> list[Path]:
    """One ``<uav>.plan`` per UAV in ``directory`` (created if needed); the paths written."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    for uav, doc in plans.items():
        p = d / f"{re.sub(r'[^A-Za-z0-9._-]+', '_', uav).strip('.') or 'uav'}.plan"
        write_json_atomic(str(p), doc)
        paths.append(p)
    return paths
