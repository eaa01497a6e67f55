"""Geometric checks of a scenario placed on a terrain: what validation can only judge in metres.

Off the terrain, inside a no-flight zone or high ground, walled in (by faces of the free space: two
points outside every obstacle are connected exactly when the same hole of the obstacles' union holds
them, so memory is linear in the number of points), targets closer than the visit radius, loop paths
off the terrain or through a zone, random-waypoint areas with no room, and timed events that move things
off the map or leave a UAV nothing to visit. Range and option checks live in
:mod:`colmas_app.scenario.validation`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from colmas_app.errors import Problem
from colmas_app.scenario.model import Feature, LonLat, Scenario, Target, Uav, Zone
from colmas_app.scenario.validation import team_problems
from colmas_app.terrain import Terrain
from colmas_app.world.geometry import ZoneSet, inside_any
from colmas_app.world.world import World, obstacle_polygon, terrain_bounds_lonlat

__all__ = ["geometry_problems", "placement_problems", "free_space_faces", "PLANNER_CLEARANCE_M", "MIN_WAYPOINT_AREA_M2"]

PLANNER_CLEARANCE_M = 1.0
"""Clearance [m] the planner keeps from every zone (its default): gaps narrower than twice this are walls."""
MIN_WAYPOINT_AREA_M2 = 100.0
"""Smallest usable random-waypoint area [m²] (within the terrain, outside no-flight zones)."""


def geometry_problems(world: World) -> list[Problem]:
    """Places outside the terrain, starts inside no-flight zones, targets no UAV can reach."""
    problems, off = placement_problems(world.scenario, world.terrain)
    points: list[Target | Uav] = [*world.scenario.targets, *world.scenario.uavs]
    placed = [(f.id, "target" if isinstance(f, Target) else "UAV", _xy_of(world, f)) for f in points if f.id not in off]
    blocked: set[str] = set()
    for fid, what, xy in placed:
        alt = world.uavs[fid].altitude_m if what == "UAV" else world.altitude_m
        for ob, z in zip(world.no_flight, [z for z in world.scenario.zones if z.kind == "no_flight_zone"], strict=True):
            if bool(inside_any([ob], xy)[()]):
                blocked.add(fid)
                problems.append(Problem(f"feature '{fid}'", "geometry.coordinates",
                                        f"this {what} lies inside no-flight zone '{z.id}': move it out or shrink the zone"))
        if bool(np.any(inside_any(list(world.high_ground(round(alt, 1))), xy))):
            problems.append(Problem(f"feature '{fid}'", "geometry.coordinates",
                                    f"this {what} lies where the terrain rises above the flight altitude "
                                    f"({alt:.0f} m AMSL): move it or raise altitude_m"))
            blocked.add(fid)
    problems += _reachability_problems(world, [p for p in placed if p[0] not in blocked])
    on_map = {fid for fid, _, _ in placed}
    problems += _colocated_problems(world, on_map)
    problems += _motion_problems(world, on_map)
    if not problems:  # events are judged on a sound starting state
        problems += _event_problems(world)
    return problems

def _xy_of(world: World, f: Target | Uav) -> np.ndarray:
    if isinstance(f, Target):
        return world.target_xy[f.id]
    return np.array(world.uavs[f.id].start_xy)

def free_space_faces(world: World, altitude_m: float, xy: np.ndarray) -> np.ndarray:
    """(N,) which face of the free space each point lies in: -1 for the unbounded outside, else the index
    of the smallest hole of the obstacles' union around it. Two points outside every obstacle are
    connected by a flight path exactly when they share a face; linear in the number of points."""
    obstacles = world.obstacles(altitude_m)
    faces = np.full(len(xy), -1, dtype=np.intp)
    if not obstacles or len(xy) == 0:
        return faces
    union = shapely.unary_union([obstacle_polygon(ob).buffer(PLANNER_CLEARANCE_M) for ob in obstacles])
    holes = [Polygon(ring) for part in shapely.get_parts(union) if part.geom_type == "Polygon"
             for ring in part.interiors]
    if not holes:
        return faces
    area = np.array([h.area for h in holes])
    pts, inside = shapely.STRtree(holes).query(shapely.points(xy), predicate="within")
    order = np.argsort(-area[inside], kind="stable")  # the smallest hole around a point is written last
    faces[pts[order]] = inside[order]
    return faces

def _reachability_problems(world: World, placed: list[tuple[str, str, np.ndarray]]) -> list[Problem]:
    """Targets no UAV can reach, and UAVs that can reach none of the targets they may visit."""
    problems: list[Problem] = []
    targets = [(fid, xy) for fid, what, xy in placed if what == "target"]
    uavs = [(fid, xy) for fid, what, xy in placed if what == "UAV"]
    if not targets or not uavs:
        return problems
    forbidden: dict[str, set[str]] = {}
    for c in world.scenario.constraints:
        if c.kind == "no_flight_target" and c.target is not None:
            forbidden.setdefault(c.uav, set()).add(c.target)
    by_alt: dict[float, list[tuple[str, np.ndarray]]] = {}
    for fid, xy in uavs:
        by_alt.setdefault(round(world.uavs[fid].altitude_m, 1), []).append((fid, xy))
    txy = np.array([xy for _, xy in targets])
    reach = np.zeros(len(targets), dtype=bool)
    for alt, group in by_alt.items():
        t_face = free_space_faces(world, alt, txy)
        u_face = free_space_faces(world, alt, np.array([xy for _, xy in group]))
        t_inside = inside_any(world.obstacles(alt), txy) if world.obstacles(alt) else np.zeros(len(txy), bool)
        for (fid, _), face in zip(group, u_face, strict=True):
            mine = (t_face == face) & ~t_inside
            reach |= mine
            banned = forbidden.get(fid, set())
            if mine.any() and all(targets[j][0] in banned for j in np.flatnonzero(mine)):
                problems.append(Problem(f"feature '{fid}'", "", "this UAV can reach only targets its "
                                        "no_flight_target constraints forbid: remove one of them or move it"))
            elif not mine.any():
                problems.append(Problem(f"feature '{fid}'", "geometry.coordinates",
                                        "this UAV can reach no target: no-flight zones (or high ground) wall it "
                                        "in; open a gap, move it, or raise its altitude"))
    for j in np.flatnonzero(~reach):
        problems.append(Problem(f"feature '{targets[j][0]}'", "geometry.coordinates",
                                "no UAV can reach this target: no-flight zones (or high ground) wall it in; "
                                "open a gap, move the target, or raise the flight altitude"))
    return problems

def _colocated_problems(world: World, on_map: set[str] | None = None) -> list[Problem]:
    """Targets closer together than the visit radius: refused (a UAV at one visits both, and flying
    between them takes no time), with the nearest neighbour named."""
    ids = [t for t in world.target_ids if on_map is None or t in on_map]
    if len(ids) < 2:
        return []
    xy = np.array([world.target_xy[t] for t in ids])
    pts = shapely.points(xy)
    a, b = shapely.STRtree(pts).query(pts, predicate="dwithin", distance=world.visit_radius_m)
    d = np.hypot(*(xy[a] - xy[b]).T)
    close = (a != b) & (d < world.visit_radius_m)
    a, b, d = a[close], b[close], d[close]
    order = np.lexsort((b, d, a))  # per point, its nearest close neighbour first (lowest index on ties)
    a, b, d = a[order], b[order], d[order]
    first = np.concatenate([[True], a[1:] != a[:-1]]) if len(a) else np.zeros(0, dtype=bool)
    nearest = {int(i): (int(j), float(dij)) for i, j, dij in zip(a[first], b[first], d[first], strict=True)}
    problems: list[Problem] = []
    for i, (j, dij) in nearest.items():  # each close pair once: a mutual pair at its first point
        if j > i or nearest[j][0] != i:
            problems.append(Problem(f"feature '{ids[i]}'", "geometry.coordinates",
                                    f"{dij:.1f} m from target '{ids[j]}', closer than visit_radius_m "
                                    f"({world.visit_radius_m:g} m): a UAV at one visits both; merge them into "
                                    "one target or move one away"))
    return problems

def _motion_problems(world: World, on_map: set[str]) -> list[Problem]:
    """Loop paths off the terrain or through a no-flight zone; random-waypoint areas with no room."""
    problems: list[Problem] = []
    zones = ZoneSet(world.no_flight) if world.no_flight else None
    names = [z.id for z in world.scenario.zones if z.kind == "no_flight_zone"]
    for t in world.scenario.targets:
        m, place = t.motion, f"feature '{t.id}'"
        if t.id not in on_map:
            continue
        if m.model == "loop" and m.path:
            xy = np.column_stack(world.terrain.to_xy(np.array([p[0] for p in m.path]),
                                                    np.array([p[1] for p in m.path])))
            off = np.flatnonzero(~np.asarray(world.terrain.contains_xy(xy[:, 0], xy[:, 1]), dtype=bool))
            if off.size:
                problems.append(Problem(place, f"properties.motion.path[{int(off[0])}]",
                                        f"{off.size} position(s) of the loop lie outside the terrain: "
                                        "move them inside or load a DEM that covers them"))
                continue
            if zones is not None:
                route = np.vstack([world.target_xy[t.id][None, :], xy, xy[:1]])
                hit = zones.blocking(route[:-1], route[1:]).any(axis=0)
                for k in np.flatnonzero(hit):
                    problems.append(Problem(place, "properties.motion.path",
                                            f"the loop drives through no-flight zone '{names[k]}', where no UAV "
                                            "can reach the target: route it around the zone"))
        elif m.model == "random_waypoint" and world.waypoint_area(t).area < MIN_WAYPOINT_AREA_M2:
            problems.append(Problem(place, "properties.motion.area" if m.area else "properties.motion.area_radius_m",
                                    f"the random-waypoint area has less than {MIN_WAYPOINT_AREA_M2:g} m² within "
                                    "the terrain and outside no-flight zones: enlarge it or move it"))
    return problems

def _event_problems(world: World) -> list[Problem]:
    """Each timed event applied in turn: what it adds or moves must lie on the terrain, and after it
    every UAV must still have a target it may visit outside the no-flight zones."""
    problems: list[Problem] = []
    state = world.scenario
    for i, ev in enumerate(world.scenario.settings.events):
        place = f"colmas.events[{i}]"
        state = state.with_event(ev)
        where = ev.move[1] if ev.move is not None else _anchor(ev.add) if ev.add is not None else None
        if where is not None and not bool(world.terrain.contains_xy(*world.terrain.to_xy(*where))):
            problems.append(Problem(place, "move.coordinates" if ev.move else "add.geometry",
                                    f"[{where[0]:.5f}, {where[1]:.5f}] lies outside the terrain: "
                                    "move it inside or load a DEM that covers it"))
            continue
        after = World(state, world.terrain, seed=world.seed)
        for p in _colocated_problems(after):
            problems.append(Problem(place, "", f"after this event at {ev.at_s:g} s, {p.place}: {p.message}"))
        live = {alt: ~inside_any(after.obstacles(alt), after.targets_array())
                if after.obstacles(alt) and after.target_xy else np.ones(len(after.target_xy), bool)
                for alt in {round(u.altitude_m, 1) for u in after.uavs.values()}}
        for p in team_problems(state):
            problems.append(Problem(place, "", f"after this event at {ev.at_s:g} s, {p.place}: {p.message}"))
        banned: dict[str, set[str]] = {}
        for c in state.constraints:
            if c.kind == "no_flight_target" and c.target is not None:
                banned.setdefault(c.uav, set()).add(c.target)
        for u, spec in after.uavs.items():
            ok = [tid for tid, free in zip(after.target_ids, live[round(spec.altitude_m, 1)], strict=True)
                  if free and tid not in banned.get(u, set())]
            if after.target_xy and not ok:
                problems.append(Problem(place, "", f"after this event at {ev.at_s:g} s, UAV '{u}' has no target "
                                                   "it may visit outside the no-flight zones: shrink or move "
                                                   "the zone, or keep a target free"))
    return problems


def placement_problems(scenario: Scenario, terrain: Terrain) -> tuple[list[Problem], set[str]]:
    """Features placed off the terrain (points, circle centres, a polygon's first corner) or with positions
    the terrain's frame cannot hold (any corner of a ring or path), and the ids of those features.

    Checked before a World is built: its zones and motions need finite local coordinates."""
    problems: list[Problem] = []
    off: set[str] = set()
    lon0, lat0, lon1, lat1 = terrain_bounds_lonlat(terrain)

    def check(fid: str, positions: Sequence[LonLat], field: str, *, first_inside: bool = True) -> None:
        lon = np.array([p[0] for p in positions], dtype=float)
        lat = np.array([p[1] for p in positions], dtype=float)
        x, y = terrain.to_xy(lon, lat)
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        bad = ~(np.isfinite(x) & np.isfinite(y))
        if first_inside:
            bad[0] |= not bool(np.asarray(terrain.contains_xy(x[:1], y[:1]))[0])
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            off.add(fid)
            problems.append(Problem(f"feature '{fid}'", field if len(positions) == 1 else f"{field}[{k}]",
                                    f"[{lon[k]:.5f}, {lat[k]:.5f}] lies outside the terrain (lon {lon0:.4f}..{lon1:.4f}, "
                                    f"lat {lat0:.4f}..{lat1:.4f}): move it inside or load a DEM that covers it"))

    for f in scenario.features:
        if isinstance(f, Target | Uav):
            check(f.id, [f.position], "geometry.coordinates")
            if isinstance(f, Target) and f.id not in off:
                for ring, field in ((f.motion.area, "properties.motion.area"), (f.motion.path, "properties.motion.path")):
                    if ring:
                        check(f.id, ring, field, first_inside=False)
        elif isinstance(f, Zone):
            corners = [f.centre] if f.centre is not None else list(f.polygon or ())
            if corners:
                check(f.id, corners, "geometry.coordinates" if f.centre is not None else "geometry.coordinates[0]")
    return problems, off


def _anchor(f: Feature) -> LonLat | None:
    """A feature's reference position (point, circle centre, first corner), or None."""
    if isinstance(f, Target | Uav):
        return f.position
    if isinstance(f, Zone):
        return f.centre if f.centre is not None else (f.polygon[0] if f.polygon else None)
    return None
