"""The geosimulator's world: a scenario placed on a terrain, in local metres and seconds.

It owns the zones (no-flight zones plus terrain above the flight altitude, as obstacles of the
planner), the targets and their motion, the UAVs' fixed properties, perception over the DEM and
travel paths. It does not choose targets (policies do) and does not keep time (the engine does).
Edits (a zone that appears, a target that moves) go through :meth:`World.update`, which re-plans.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import Point, Polygon, box

from colmas_app.engine.space import UavSpec, run_seeds
from colmas_app.errors import Problem
from colmas_app.scenario.model import Constraint, Scenario, Target, Zone
from colmas_app.terrain import Terrain
from colmas_app.world.geometry import Circle, Obstacle, Path, crossings, inside_any
from colmas_app.world.motion import LoopMotion, RandomWaypointMotion, StaticMotion, TargetMotion
from colmas_app.world.planner import Planner
from colmas_app.world.reactive import navigate

__all__ = ["World", "UavSpec", "CLEARANCE_M", "PERCEPTION_EYE_M"]

CLEARANCE_M = 150.0
"""Default flight altitude above the highest terrain cell [m] when the scenario gives none."""
PERCEPTION_EYE_M = 2.0
"""Height [m] above ground of the point a UAV must see for a target to count as visible."""
ESCAPE_MARGIN_M = 5.0
"""How far [m] beyond a zone's edge a UAV caught inside a new zone flies before re-planning."""


def zone_geometry(zone: Zone, terrain: Terrain) -> Obstacle:
    """A zone as a planner obstacle in local metres."""
    if zone.polygon is None:
        assert zone.centre is not None and zone.radius_m is not None
        x, y = terrain.to_xy(zone.centre[0], zone.centre[1])
        return Circle(float(x), float(y), float(zone.radius_m))
    lon = np.array([p[0] for p in zone.polygon])
    lat = np.array([p[1] for p in zone.polygon])
    xs, ys = terrain.to_xy(lon, lat)
    poly = Polygon(np.column_stack([xs, ys]))
    if not poly.is_valid:
        # a spike or repeated corner, repaired (the reader refuses rings that split into several pieces)
        parts = [g for g in shapely.get_parts(shapely.make_valid(poly)) if g.geom_type == "Polygon"]
        poly = max(parts, key=lambda g: g.area) if parts else poly.convex_hull
    return poly


def obstacle_polygon(ob: Obstacle) -> Polygon:
    if isinstance(ob, Circle):
        return Point(ob.x, ob.y).buffer(ob.radius_m, quad_segs=16)
    return ob


class World:
    """A scenario on a terrain. Positions are numpy (2,) arrays of local metres."""

    def __init__(self, scenario: Scenario, terrain: Terrain, *, seed: int | None = None) -> None:
        self.terrain = terrain
        self.seed = scenario.settings.simulation.seed if seed is None else seed
        self._motion_seed = run_seeds(self.seed)[0]  # as an engine run of this seed forks it
        self.version = 0
        self.passes_nodes = False
        self.target_xy: dict[str, np.ndarray] = {}
        self.motions: dict[str, TargetMotion] = {}
        self._high_ground_cache: dict[float, tuple[Polygon, ...]] = {}
        self.scenario = scenario
        self._load(scenario, first=True)

    # ------------------------------------------------------------------ building
    def _load(self, scenario: Scenario, *, first: bool) -> None:
        sim = scenario.settings.simulation
        self.scenario = scenario
        self.visit_radius_m = sim.visit_radius_m
        self.navigation = sim.navigation
        self.altitude_m = sim.altitude_m if sim.altitude_m is not None else self.terrain.max_elevation_m + CLEARANCE_M
        self.no_flight: list[Obstacle] = [zone_geometry(z, self.terrain) for z in scenario.zones
                                          if z.kind == "no_flight_zone"]
        self.danger: list[Obstacle] = [zone_geometry(z, self.terrain) for z in scenario.zones if z.kind == "danger_zone"]
        self.uavs: dict[str, UavSpec] = {}
        for u in scenario.uavs:
            x, y = self.terrain.to_xy(u.position[0], u.position[1])
            self.uavs[u.id] = UavSpec(u.id, (float(x), float(y)), u.speed_mps,
                                      u.altitude_m if u.altitude_m is not None else self.altitude_m,
                                      u.perception_radius_m, u.colour)
        # the planner depends on the zones and the altitude only: moving a target or a UAV keeps it
        key = (scenario.zones, self.altitude_m, tuple(sorted({u.altitude_m for u in self.uavs.values()})))
        if first or key != getattr(self, "_planner_key", None):
            self._planners: dict[float, Planner] = {}
        self._planner_key = key
        old_xy = self.target_xy
        self.target_xy = {}
        old_motion = self.motions
        self.motions = {}
        for t in scenario.targets:
            xy = np.array(self.terrain.to_xy(t.position[0], t.position[1]), dtype=float)
            keep = not first and t.id in old_xy and t.motion.model != "static" and t.id in old_motion
            self.target_xy[t.id] = old_xy[t.id] if keep else xy
            self.motions[t.id] = old_motion[t.id] if keep else self._motion_for(t, xy)
        self._moving = any(m.moving for m in self.motions.values())
        self._cost: dict[float, np.ndarray] = {}
        self._paths: dict[tuple[float, str, str], Path] = {}
        self._from_cache: dict[tuple[float, float, float], np.ndarray] = {}
        self.version += 1

    def waypoint_area(self, t: Target) -> shapely.Geometry:
        """Where a random-waypoint target may drive: its area within the terrain, outside no-flight zones."""
        m = t.motion
        if m.area is not None:
            area = obstacle_polygon(zone_geometry(Zone(id=t.id, kind="danger_zone", polygon=m.area), self.terrain))
        else:
            xy = np.array(self.terrain.to_xy(t.position[0], t.position[1]), dtype=float)
            area = Point(xy).buffer(m.area_radius_m or 1000.0, quad_segs=16)
        area = area.intersection(box(0.0, 0.0, self.terrain.width_m, self.terrain.height_m))
        if self.no_flight:
            area = area.difference(shapely.unary_union([obstacle_polygon(z) for z in self.no_flight]))
        return area

    def _motion_for(self, t: Target, xy: np.ndarray) -> TargetMotion:
        m = t.motion
        rng = np.random.default_rng(self._motion_seed.spawn(1)[0])
        if m.model == "random_waypoint":
            return RandomWaypointMotion(self.waypoint_area(t), m.speed_mps, rng, forbidden=self._drive_forbidden)
        if m.model == "loop" and m.path:
            lon = np.array([p[0] for p in m.path])
            lat = np.array([p[1] for p in m.path])
            return LoopMotion(np.column_stack(self.terrain.to_xy(lon, lat)), m.speed_mps)
        return StaticMotion()

    def _drive_forbidden(self, a: np.ndarray, b: np.ndarray) -> bool:
        mid = np.linspace(a, b, 16)
        return bool(np.any(inside_any(self.no_flight, mid))) or not bool(np.all(self.terrain.contains_xy(mid[:, 0], mid[:, 1])))

    def update(self, scenario: Scenario) -> None:
        """Apply an edited scenario while time runs: zones re-plan, targets keep moving where they are."""
        self._load(scenario, first=False)

    # ------------------------------------------------------------------ queries
    @property
    def constraints(self) -> tuple[Constraint, ...]:
        return self.scenario.constraints

    @property
    def target_ids(self) -> list[str]:
        return list(self.target_xy)

    def targets_array(self) -> np.ndarray:
        if not self.target_xy:
            return np.zeros((0, 2))
        return np.array(list(self.target_xy.values()), dtype=float)

    def moving(self) -> bool:
        """Whether any target moves (then the engine steps in ``dt_s`` instead of jumping)."""
        return self._moving

    def obstacles(self, altitude_m: float) -> list[Obstacle]:
        """No-flight zones plus terrain that rises above ``altitude_m`` [m AMSL]."""
        return [*self.no_flight, *self.high_ground(round(altitude_m, 1))]

    def high_ground(self, altitude_m: float) -> tuple[Polygon, ...]:
        """Terrain rising above ``altitude_m`` [m AMSL], as polygons (cached per altitude)."""
        if altitude_m >= self.terrain.max_elevation_m:
            return ()
        if altitude_m not in self._high_ground_cache:
            self._high_ground_cache[altitude_m] = tuple(self.terrain.high_ground(altitude_m))
        return self._high_ground_cache[altitude_m]

    def planner(self, altitude_m: float | None = None) -> Planner:
        alt = round(self.altitude_m if altitude_m is None else altitude_m, 1)
        if alt not in self._planners:
            obstacles = self.obstacles(alt)
            names = [z.id for z in self.scenario.zones if z.kind == "no_flight_zone"]
            names += [f"high ground above {alt:.0f} m"] * (len(obstacles) - len(names))
            self._planners[alt] = Planner(obstacles, names=names,
                                          bounds_m=(0.0, 0.0, self.terrain.width_m, self.terrain.height_m))
        return self._planners[alt]

    def path(self, a: np.ndarray, b: np.ndarray, *, altitude_m: float | None = None) -> Path:
        """The flight path from a to b around every obstacle (the scenario's navigation algorithm)."""
        alt = self.altitude_m if altitude_m is None else altitude_m
        planner = self.planner(alt)
        if self.navigation == "reactive":
            path, _fell_back = navigate(self.obstacles(alt), a, b, planner=planner, mode="reactive")
            return path
        return planner.path(a, b)

    def cost_matrix(self, altitude_m: float | None = None) -> np.ndarray:
        """Shortest flight distances [m] between the targets' current positions (inf = unreachable)."""
        alt = round(self.altitude_m if altitude_m is None else altitude_m, 1)
        if alt not in self._cost:
            self._cost[alt] = self.planner(alt).cost_matrix(self.targets_array())
        return self._cost[alt]

    def target_position(self, target: str) -> np.ndarray:
        return self.target_xy[target]

    def escape(self, xy: np.ndarray, altitude_m: float) -> np.ndarray:
        """The nearest point outside every obstacle (``xy`` itself when it is outside).

        A zone can appear around a UAV in flight (paper's Experiment 3); it then leaves by the shortest way.
        """
        xy = np.asarray(xy, dtype=float)
        obstacles = self.obstacles(altitude_m)
        if not obstacles or not bool(np.any(inside_any(obstacles, xy))):
            return xy
        region = shapely.unary_union([obstacle_polygon(ob) for ob in obstacles]).buffer(ESCAPE_MARGIN_M)
        edge = shapely.ops.nearest_points(region.boundary, Point(xy))[0]
        return np.array([edge.x, edge.y])

    def costs_from(self, uav: str, xy: np.ndarray) -> np.ndarray:
        return self.costs_from_many([(uav, xy)])[0]

    def costs_from_many(self, queries: Sequence[tuple[str, np.ndarray]]) -> list[np.ndarray]:
        """(M,) flight distances [m] to every target from each (uav, position), in one planner pass per altitude.

        Remembered until the world changes or targets move, so asking again for the same place is free.
        """
        out: list[np.ndarray | None] = [None] * len(queries)
        todo: dict[float, list[tuple[int, np.ndarray, tuple[float, float, float]]]] = {}
        for i, (uav, xy) in enumerate(queries):
            alt = round(self.uavs[uav].altitude_m, 1)
            p = np.asarray(xy, dtype=float)
            key = (alt, float(p[0]), float(p[1]))
            if not self.target_xy:
                out[i] = np.zeros(0)
            elif key in self._from_cache:
                out[i] = self._from_cache[key]
            else:
                todo.setdefault(alt, []).append((i, p, key))
        for alt, items in todo.items():
            starts = np.array([self.escape(p, alt) for _, p, _ in items])
            pts = np.vstack([starts, self.targets_array()])
            cost = self.planner(alt).cost_matrix(pts)
            for row, (i, p, key) in enumerate(items):
                costs = cost[row, len(items):] + float(np.hypot(*(starts[row] - p)))
                costs.flags.writeable = False
                out[i] = self._from_cache[key] = costs
        return [c if c is not None else np.zeros(0) for c in out]

    def plan(self, uav: str, xy: np.ndarray, target: str, *, from_target: str | None = None) -> Path:
        alt = self.uavs[uav].altitude_m
        static = from_target is not None and not self.motions[target].moving and from_target in self.motions \
            and not self.motions[from_target].moving
        if not static:
            xy = np.asarray(xy, dtype=float)
            start = self.escape(xy, alt)
            path = self.path(start, self.target_xy[target], altitude_m=alt)
            return path if start is xy else Path(np.vstack([xy[None, :], path.points]))
        assert from_target is not None
        key = (round(alt, 1), from_target, target)
        cached = self._paths.get(key)
        if cached is None:
            cached = self._paths[key] = self.path(self.target_xy[from_target], self.target_xy[target], altitude_m=alt)
        return cached

    def danger_crossings(self, path: Path, flown_m: float | None = None) -> int:
        if not self.danger:
            return 0
        return crossings(self.danger, path if flown_m is None else truncated(path, flown_m))

    def nodes_on(self, path: Path) -> tuple[str, ...]:
        """Flying over a target on the way does not count as a visit here."""
        return ()

    def fork(self, seed: np.random.SeedSequence) -> World:
        """This world as its scenario places it, with target motion drawn from ``seed``; terrain, zones and
        planners are shared, caches copied (see :meth:`colmas_app.engine.space.Space.fork`)."""
        twin = copy.copy(self)
        twin._motion_seed = seed
        twin._cost = dict(self._cost)
        twin._paths = dict(self._paths)
        twin._from_cache = dict(self._from_cache)
        twin.target_xy, twin.motions = {}, {}
        for t in self.scenario.targets:
            xy = np.array(self.terrain.to_xy(t.position[0], t.position[1]), dtype=float)
            twin.target_xy[t.id] = xy
            twin.motions[t.id] = twin._motion_for(t, xy)
        if any(m.moving for m in self.motions.values()):  # the original's targets may have moved: re-plan
            twin._cost, twin._from_cache = {}, {}
        return twin

    def perceive(self, uav_id: str, xy: np.ndarray) -> list[str]:
        """Targets within the UAV's perception radius and in line of sight over the DEM, nearest first."""
        spec = self.uavs[uav_id]
        ids = self.target_ids
        if not ids:
            return []
        pts = self.targets_array()
        d = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
        near = np.nonzero(d <= spec.perception_radius_m)[0]
        if near.size == 0:
            return []
        ground = self.terrain.elevation_at(pts[near, 0], pts[near, 1]) + PERCEPTION_EYE_M
        eye = np.array([xy[0], xy[1], spec.altitude_m])
        p = np.repeat(eye[None, :], near.size, axis=0)
        q = np.column_stack([pts[near], ground])
        seen = np.asarray(self.terrain.line_of_sight(p, q), dtype=bool)
        order = near[seen][np.argsort(d[near[seen]], kind="stable")]
        return [ids[i] for i in order]

    def advance_targets(self, dt_s: float) -> None:
        for tid, m in self.motions.items():
            if m.moving:
                self.target_xy[tid] = m.advance(self.target_xy[tid], dt_s)
        if self.moving():
            self._cost.clear()
            self._from_cache.clear()

    # ------------------------------------------------------------------ checks
    def geometry_problems(self) -> list[Problem]:
        """Every geometric problem of the scenario on this terrain (:func:`colmas_app.world.checks.geometry_problems`)."""
        from colmas_app.world.checks import geometry_problems

        return geometry_problems(self)


def terrain_bounds_lonlat(t: Terrain) -> tuple[float, float, float, float]:
    xs = np.array([0.0, t.width_m, t.width_m, 0.0])
    ys = np.array([0.0, 0.0, t.height_m, t.height_m])
    lon, lat = t.to_lonlat(xs, ys)
    return float(np.min(lon)), float(np.min(lat)), float(np.max(lon)), float(np.max(lat))


def truncated(path: Path, length_m: float) -> Path:
    """The first ``length_m`` metres of a path."""
    if length_m >= path.length_m:
        return path
    pts = path.points
    cum = path.cumulative_m
    k = int(np.searchsorted(cum, length_m, side="right"))
    end = np.asarray(path.point_at(length_m), dtype=float)
    return Path(np.vstack([pts[:k], end[None, :]]))
