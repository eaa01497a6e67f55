"""Generated layouts for the learning benchmarks, on the embedded default terrain (seeded, reproducible).

``uniform``  M targets and n UAVs uniform in a square;  ``clusters``  four far clusters;
``wall``     a row of no-flight zones with one gap between two halves;  ``mixed``  UAV speeds 15/25/40 m/s;
``priority`` uniform targets, every fifth one of priority 5;  ``moving``  12 targets / 3 UAVs, every third
target driving random waypoints (8 m/s, 1.5 km circle).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from colmas_app.scenario.model import (
    LearningSettings,
    Motion,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    Uav,
    Zone,
)
from colmas_app.terrain import default_terrain

__all__ = ["LAYOUTS", "layout"]


def _frame() -> tuple[Callable[[np.ndarray], tuple[float, float]], float, float]:
    t = default_terrain()
    cx, cy = t.width_m / 2, t.height_m / 2

    def lonlat(p: np.ndarray) -> tuple[float, float]:
        lon, lat = t.to_lonlat(cx + p[0], cy + p[1])
        return float(lon), float(lat)

    return lonlat, float(t.width_m), float(t.height_m)


MIN_GAP_M = 150.0
"""Targets are drawn at least this far apart (the scenario check refuses two within the 50 m visit radius)."""


def _spread(draw: Callable[[int], np.ndarray], n: int) -> np.ndarray:
    """n points from ``draw(i)``, each redrawn until it lies :data:`MIN_GAP_M` from every earlier one."""
    pts: list[np.ndarray] = []
    for i in range(n):
        p = draw(i)
        while pts and np.min(np.hypot(*(np.array(pts) - p).T)) < MIN_GAP_M:
            p = draw(i)
        pts.append(p)
    return np.array(pts)


def _beside_wall(rng: np.random.Generator, half: float) -> np.ndarray:
    """A uniform point of the square at least 0.2 · half from the wall's line (x = 0)."""
    p = rng.uniform(-half, half, 2)
    while abs(p[0]) < 0.2 * half:
        p = rng.uniform(-half, half, 2)
    return p


def layout(kind: str, seed: int, *, objective: str = "average", horizon_s: float = 200_000.0) -> Scenario:
    """One generated scenario (centred on the terrain; positions in metres from its centre)."""
    rng = np.random.default_rng([seed, sum(map(ord, kind))])
    lonlat, width, height = _frame()
    half = 0.4 * min(width, height, 12_000.0)
    zones: list[Zone] = []
    speeds: list[float]
    if kind.startswith("uniform"):
        m, n = (int(x) for x in kind.split("_")[1].split("x"))
        pts = _spread(lambda i: rng.uniform(-half, half, 2), m)
        speeds = [25.0] * n
    elif kind == "clusters":
        centres = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=float) * 0.8 * half
        pts = _spread(lambda i: centres[i % 4] + rng.normal(0, 0.06 * half, 2), 60)
        speeds = [25.0] * 8
    elif kind == "wall":
        pts = _spread(lambda i: _beside_wall(rng, half), 40)
        r = 0.08 * half
        for k, y in enumerate(np.arange(-half, half + 1, 1.8 * r)):
            if abs(y) < 2.5 * r:
                continue  # the gap
            zones.append(Zone(f"nfz-{k}", "no_flight_zone", centre=lonlat(np.array([0.0, y])), radius_m=r))
        speeds = [25.0] * 6
    elif kind == "mixed":
        pts = _spread(lambda i: rng.uniform(-half, half, 2), 50)
        speeds = [15.0, 25.0, 40.0, 25.0, 15.0]
    elif kind == "priority":
        pts = _spread(lambda i: rng.uniform(-half, half, 2), 30)
        speeds = [25.0] * 4
    elif kind == "moving":
        pts = _spread(lambda i: rng.uniform(-half, half, 2), 12)
        speeds = [25.0] * 3
    else:
        raise ValueError(f"unknown layout {kind!r}: choose one of {', '.join(LAYOUTS)}")
    starts = np.array([_beside_wall(rng, half) if kind == "wall" else rng.uniform(-half, half, 2) for _ in speeds])
    drive = Motion("random_waypoint", speed_mps=8.0, area_radius_m=1500.0)
    targets = tuple(Target(f"t-{i + 1}", lonlat(p), priority=5.0 if kind == "priority" and i % 5 == 0 else 1.0,
                           motion=drive if kind == "moving" and i % 3 == 0 else Motion())
                    for i, p in enumerate(pts))
    uavs = tuple(Uav(f"u-{k + 1}", lonlat(p), speed_mps=v) for k, (p, v) in enumerate(zip(starts, speeds, strict=True)))
    settings = Settings(name=f"{kind} seed {seed}", simulation=SimulationSettings(seed=seed, horizon_s=horizon_s),
                        learning=LearningSettings(objective=objective))  # type: ignore[arg-type]
    return Scenario(settings=settings, targets=targets, uavs=uavs, zones=tuple(zones))


LAYOUTS = ("uniform_100x10", "uniform_200x20", "clusters", "wall", "mixed", "priority", "uniform_25x5", "moving")
