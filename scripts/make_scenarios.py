"""Write the paper's experiments (and the embedded default scenario) as scenario GeoJSON files.

Positions are laid out in the default terrain's local metres around its centre and stored as WGS84
lon/lat, so the files open in QGIS / geojson.io. Run from the repo root:

    python scripts/make_scenarios.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from colmas_app.scenario import (
    PALETTE,
    Constraint,
    Event,
    LearningSettings,
    Motion,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    Uav,
    Zone,
    write_scenario,
)
from colmas_app.terrain import default_terrain

ROOT = Path(__file__).resolve().parents[1]
T = default_terrain()
CX, CY = T.width_m / 2, T.height_m / 2


def ll(x: float, y: float) -> tuple[float, float]:
    """Local offset from the terrain centre [m] → (lon, lat) rounded to ~1 cm."""
    lon, lat = T.to_lonlat(CX + x, CY + y)
    return (round(float(lon), 7), round(float(lat), 7))


def targets(points: list[tuple[float, float]], prefix: str = "t") -> tuple[Target, ...]:
    return tuple(Target(id=f"{prefix}-{i + 1}", position=ll(x, y)) for i, (x, y) in enumerate(points))


def uavs(points: list[tuple[float, float]], speed_mps: float = 25.0) -> tuple[Uav, ...]:
    return tuple(Uav(id=f"u-{i + 1}", position=ll(x, y), speed_mps=speed_mps, colour=PALETTE[i])
                 for i, (x, y) in enumerate(points))


def circle(zid: str, kind: str, x: float, y: float, r: float) -> Zone:
    return Zone(id=zid, kind=kind, centre=ll(x, y), radius_m=r)  # type: ignore[arg-type]


def settings(name: str, description: str, *, horizon_s: float, seed: int = 1, events: tuple[Event, ...] = (),
             altitude_m: float | None = None, learner: str = "planned") -> Settings:
    return Settings(name=name, description=description, events=events,
                    simulation=SimulationSettings(seed=seed, horizon_s=horizon_s, altitude_m=altitude_m),
                    learning=LearningSettings(learner=learner))  # type: ignore[arg-type]


SQUARE4 = [(-2500.0, -2000.0), (2500.0, -2500.0), (2000.0, 2500.0), (-2000.0, 2000.0)]


def exp1() -> Scenario:
    return Scenario(settings(
        "Experiment 1: 1 UAV, 4 targets",
        "Paper §6, Figure 6 (left): one UAV learns a cycle through four targets. The learned pattern should be "
        "the perimeter tour (either direction); its period is the tour length over the UAV speed.",
        horizon_s=400_000), targets=targets(SQUARE4), uavs=uavs([(0.0, 0.0)]))


def exp2() -> Scenario:
    return Scenario(settings(
        "Experiment 2: 2 UAVs, 4 targets",
        "Paper §6, Figure 6 (middle): two UAVs share four targets; good patterns split the work (two pairs, or "
        "both on the perimeter half a period apart).",
        horizon_s=400_000), targets=targets(SQUARE4), uavs=uavs([(-500.0, 0.0), (500.0, 0.0)]))


def exp3() -> Scenario:
    base = exp2()
    zone = Zone(id="nfz-appears", kind="no_flight_zone", centre=ll(-2250.0, 0.0), radius_m=900.0,
                name="appears at 100 000 s")
    return Scenario(settings(
        "Experiment 3: a no-flight zone appears",
        "Paper §6, Figure 6 (right): Experiment 2, then at 100 000 s a no-flight zone appears on the western "
        "leg, where the learned patterns fly. Paths re-plan around it and the patterns re-stabilise; compare the patterns before and after.",
        horizon_s=400_000, events=(Event(at_s=100_000.0, add=zone),)), targets=base.targets, uavs=base.uavs)


def exp4() -> Scenario:
    pts = [(-4000.0, -3500.0), (-1000.0, -4000.0), (2500.0, -3800.0), (4200.0, -1000.0), (3500.0, 2500.0),
           (1000.0, 4000.0), (-2000.0, 3800.0), (-4200.0, 1000.0), (-500.0, 200.0), (1800.0, -300.0)]
    zones = (circle("nfz-1", "no_flight_zone", -2300.0, -1500.0, 900.0),
             circle("nfz-2", "no_flight_zone", 600.0, 2200.0, 1000.0),
             circle("nfz-3", "no_flight_zone", 3100.0, 600.0, 700.0),
             circle("dz-1", "danger_zone", 0.0, -2000.0, 800.0))
    return Scenario(settings(
        "Experiment 4: 3 UAVs, 10 targets, obstacles",
        "Paper §6, Figure 7 (left): three UAVs patrol ten targets among three no-flight zones (red) and a "
        "danger zone (yellow, crossings counted). Patterns follow the paths around the zones.",
        horizon_s=600_000), targets=targets(pts), uavs=uavs([(-3000.0, 0.0), (0.0, -2500.0), (3000.0, -1500.0)]),
        zones=zones)


def exp5() -> Scenario:
    centres = [(-3500.0, -3500.0), (3500.0, -3500.0), (3500.0, 3500.0), (-3500.0, 3500.0)]
    offs = [(-500.0, -400.0), (500.0, -500.0), (450.0, 450.0), (-400.0, 500.0)]
    pts = [(cx + ox, cy + oy) for cx, cy in centres for ox, oy in offs]
    return Scenario(settings(
        "Experiment 5: 4 UAVs, 16 targets in clusters",
        "Paper §6, Figure 7 (right): four clusters of four targets far apart. Good patterns give each UAV a "
        "cluster (partitioning beats one shared tour here).",
        horizon_s=600_000), targets=targets(pts), uavs=uavs([(-1000.0, -1000.0), (1000.0, -1000.0),
                                                               (1000.0, 1000.0), (-1000.0, 1000.0)]))


def paper_25x5() -> Scenario:
    rng = np.random.default_rng(2008)
    pts = [(float(x), float(y)) for x, y in rng.uniform(-5000.0, 5000.0, size=(25, 2))]
    starts = [(float(x), float(y)) for x, y in rng.uniform(-1000.0, 1000.0, size=(5, 2))]
    return Scenario(settings(
        "25 targets, 5 UAVs",
        "Paper §6: the 25-target / 5-UAV scenario on which COLMAS gave the best solution. Targets uniformly "
        "placed (seed 2008) in a 10 km square; compare with `colmas compare` (cyclic = one shared TSP tour).",
        horizon_s=1_000_000), targets=targets(pts), uavs=uavs(starts))


def moving() -> Scenario:
    pts = [(-3000.0, -2500.0), (3000.0, -2500.0), (3000.0, 2500.0), (-3000.0, 2500.0), (0.0, 0.0), (0.0, 3500.0)]
    ts = list(targets(pts))
    ts[4] = Target(id="t-5", position=ll(0.0, 0.0), name="convoy (random waypoint)",
                   motion=Motion(model="random_waypoint", speed_mps=8.0, area_radius_m=1500.0))
    loop = tuple(ll(x, y) for x, y in [(-1500.0, 3500.0), (1500.0, 3500.0), (1500.0, 4500.0), (-1500.0, 4500.0)])
    ts[5] = Target(id="t-6", position=ll(0.0, 3500.0), name="patrol boat (loop)",
                   motion=Motion(model="loop", speed_mps=6.0, path=loop))
    return Scenario(settings(
        "Moving targets: 2 UAVs, 6 targets (2 moving)",
        "Two targets move (a random-waypoint convoy in a 1.5 km circle, a vehicle looping a scripted path): the "
        "engine steps in dt and UAVs pursue the targets' current positions.",
        horizon_s=60_000), targets=tuple(ts), uavs=uavs([(-1000.0, 0.0), (1000.0, 0.0)]),
        zones=(circle("nfz-1", "no_flight_zone", -3000.0, 0.0, 800.0),))


def ridges() -> Scenario:
    """Terrain as obstacle: flying at 900 m AMSL, Cross Mountain's summit ridges must be flown around."""
    cx, cy = 1700.0, -11500.0  # Cross Mountain (36.19833 N, 84.23056 W) from the terrain centre
    offs = [(-4500.0, -3000.0), (-4500.0, 3000.0), (1000.0, 4500.0), (4500.0, 3000.0), (5000.0, -2500.0),
            (0.0, -4000.0), (-1500.0, 0.0), (2500.0, 500.0)]
    return Scenario(settings(
        "Terrain as obstacle: 2 UAVs around Cross Mountain at 900 m",
        "The UAVs fly at 900 m AMSL, below Cross Mountain (1077 m) and its ridges: the ObstacleMap marks the "
        "terrain above the flight altitude and paths go around it (paper §4's HeightMap/ObstacleMap).",
        horizon_s=600_000, altitude_m=900.0),
        targets=targets([(cx + dx, cy + dy) for dx, dy in offs]),
        uavs=uavs([(cx - 3000.0, cy), (cx + 3000.0, cy)]))


def default() -> Scenario:
    """The editor's opening scenario: Figure 3/4 in one — zones, a danger zone and each constraint kind."""
    s = exp4()
    cons = (Constraint(id="c-1", kind="desired_path", uav="u-1", from_target="t-8", to_target="t-1",
                       line=(s.targets[7].position, s.targets[0].position)),
            Constraint(id="c-2", kind="no_flight_path", uav="u-2", from_target="t-9", to_target="t-10",
                       line=(s.targets[8].position, s.targets[9].position)),
            Constraint(id="c-3", kind="no_flight_target", uav="u-3", target="t-7"))
    st = settings("COLMAS Studio default: 3 UAVs over the Jacksboro fault",
                  "Ten targets around Cross Mountain, Tennessee (real 3-arc-second DEM), three no-flight zones, a "
                  "danger zone, and one constraint of each kind (paper Figures 3-4). Press Start to watch the "
                  "UAVs learn their patterns.", horizon_s=600_000, seed=2)
    return Scenario(st, targets=s.targets, uavs=s.uavs, zones=s.zones, constraints=cons)


def main() -> None:
    out = ROOT / "scenarios"
    out.mkdir(exist_ok=True)
    files = {"exp1_1uav_4targets": exp1, "exp2_2uavs_4targets": exp2, "exp3_zone_appears": exp3,
             "exp4_3uavs_10targets_obstacles": exp4, "exp5_4uavs_16targets_clusters": exp5,
             "paper_25targets_5uavs": paper_25x5, "moving_targets": moving,
             "terrain_ridges": ridges}
    for name, make in files.items():
        write_scenario(make(), out / f"{name}.geojson")
        print(f"wrote scenarios/{name}.geojson")
    write_scenario(default(), ROOT / "colmas_app" / "data" / "default_scenario.geojson")
    print("wrote colmas_app/data/default_scenario.geojson")


if __name__ == "__main__":
    main()
