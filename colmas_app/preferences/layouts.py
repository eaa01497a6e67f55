"""Seeded scenario layouts for measuring preference learning: targets, UAVs, danger zones, priorities.

:func:`random_layout` scatters targets uniformly in a square around the default terrain's centre,
starts the UAVs on a ring, lays danger zones across the middle (where short tours want to pass) and
gives a share of the targets a higher ``priority``, so the three preference profiles of the tests
(idleness only, danger-averse, priority-heavy) have different optima. :func:`ring_layout` puts the
targets on a jittered ring around one danger zone: patrolling along the ring never enters it, while
a shortcut to a target across the ring does. Same seed, same scenario.
"""

from __future__ import annotations

import numpy as np

from colmas_app.scenario.model import PALETTE, Scenario, Settings, SimulationSettings, Target, Uav, Zone
from colmas_app.terrain import Terrain, default_terrain

__all__ = ["random_layout", "ring_layout"]


def random_layout(seed: int, *, targets: int = 12, uavs: int = 3, danger_zones: int = 2,
                  high_priority: float = 0.25, priority: float = 4.0, half_width_m: float = 6000.0,
                  danger_radius_m: float = 1200.0, terrain: Terrain | None = None) -> Scenario:
    """A scenario on the default terrain (or ``terrain``), drawn from ``seed``.

    ``high_priority`` of the targets (rounded) get ``properties.priority = priority``; the rest keep
    the default 1. Danger zones sit on a line across the centre, ``danger_radius_m`` wide, and never
    cover a target (targets drawn inside one are drawn again).
    """
    rng = np.random.default_rng(seed)
    t = terrain if terrain is not None else default_terrain()
    cx, cy = t.width_m / 2.0, t.height_m / 2.0
    angle = rng.uniform(0.0, np.pi)
    spots = np.linspace(-0.5, 0.5, danger_zones) * half_width_m if danger_zones > 1 else np.zeros(danger_zones)
    centres = np.column_stack([cx + spots * np.cos(angle), cy + spots * np.sin(angle)])
    xy: list[np.ndarray] = []
    while len(xy) < targets:
        p = np.array([cx, cy]) + rng.uniform(-half_width_m, half_width_m, 2)
        if centres.size == 0 or np.min(np.hypot(*(centres - p).T)) > danger_radius_m + 200.0:
            xy.append(p)
    chosen = set(rng.choice(targets, size=int(round(high_priority * targets)), replace=False).tolist())

    def lonlat(p: np.ndarray) -> tuple[float, float]:
        lon, lat = t.to_lonlat(float(p[0]), float(p[1]))
        return float(lon), float(lat)

    items = tuple(Target(id=f"t-{i + 1}", position=lonlat(p), priority=priority if i in chosen else 1.0)
                  for i, p in enumerate(xy))
    ring = [np.array([cx, cy]) + 1.1 * half_width_m * np.array([np.cos(a), np.sin(a)])
            for a in np.linspace(0.0, 2.0 * np.pi, uavs, endpoint=False) + rng.uniform(0.0, np.pi)]
    team = tuple(Uav(id=f"u-{k + 1}", position=lonlat(p), speed_mps=25.0, colour=PALETTE[k % len(PALETTE)])
                 for k, p in enumerate(ring))
    zones = tuple(Zone(id=f"dz-{k + 1}", kind="danger_zone", centre=lonlat(c), radius_m=danger_radius_m)
                  for k, c in enumerate(centres))
    settings = Settings(name=f"random layout {seed}: {targets} targets, {uavs} UAVs",
                        simulation=SimulationSettings(seed=seed))
    return Scenario(settings=settings, targets=items, uavs=team, zones=zones)


def ring_layout(seed: int, *, targets: int = 10, uavs: int = 3, ring_m: float = 4000.0,
                danger_radius_m: float = 2500.0, jitter_m: float = 400.0, terrain: Terrain | None = None) -> Scenario:
    """Targets on a ring of radius ``ring_m`` (each moved up to ``jitter_m``) around a danger zone of
    ``danger_radius_m`` at the terrain's centre; UAVs start outside the ring. Drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    t = terrain if terrain is not None else default_terrain()
    centre = np.array([t.width_m / 2.0, t.height_m / 2.0])

    def lonlat(p: np.ndarray) -> tuple[float, float]:
        lon, lat = t.to_lonlat(float(p[0]), float(p[1]))
        return float(lon), float(lat)

    angles = np.linspace(0.0, 2.0 * np.pi, targets, endpoint=False) + rng.uniform(0.0, 2.0 * np.pi)
    xy = [centre + ring_m * np.array([np.cos(a), np.sin(a)]) + rng.uniform(-jitter_m, jitter_m, 2) for a in angles]
    items = tuple(Target(id=f"t-{i + 1}", position=lonlat(p)) for i, p in enumerate(xy))
    starts = np.linspace(0.0, 2.0 * np.pi, uavs, endpoint=False) + rng.uniform(0.0, 2.0 * np.pi)
    team = tuple(Uav(id=f"u-{k + 1}", position=lonlat(centre + 1.4 * ring_m * np.array([np.cos(a), np.sin(a)])),
                     speed_mps=25.0, colour=PALETTE[k % len(PALETTE)]) for k, a in enumerate(starts))
    zone = Zone(id="dz-1", kind="danger_zone", centre=lonlat(centre), radius_m=danger_radius_m)
    settings = Settings(name=f"ring layout {seed}: {targets} targets around a danger zone, {uavs} UAVs",
                        simulation=SimulationSettings(seed=seed))
    return Scenario(settings=settings, targets=items, uavs=team, zones=(zone,))
