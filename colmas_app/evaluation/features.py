"""Features of a solution: what an operator may care about in a set of per-UAV cyclic patterns.

A *solution* is one closed walk of target ids per UAV (:data:`Cycles`), flown forever along the
world's planned paths (around the no-flight zones, straight through danger zones). Every figure is a
steady-state one, computed exactly from the cyclic schedules (:class:`CyclicPlan`: period, offsets,
phase) rather than simulated:

========================  =======  ===============================================================
feature                   unit     meaning
========================  =======  ===============================================================
``average_idleness_s``    s        time-averaged idleness per target, mean over targets
``weighted_idleness_s``   s        the same, weighted by ``properties.priority`` (float, default 1)
``worst_idleness_s``      s        longest time between two visits of any target
``distance_km_per_h``     km/h     distance the team flies per hour (a hovering UAV flies 0)
``danger_time_s_per_h``   s/h      UAV-seconds spent inside danger zones per hour
``danger_length_km_per_h`` km/h    distance flown inside danger zones per hour
``desired_paths_missed``  1        fraction of desired paths (UAV, from → to) the UAV does not fly
``overlap``               1        area covered by two or more UAV territories ÷ area of their union
``clearance_m``           m        lowest height above the DEM along the patterns
========================  =======  ===============================================================

A target visited every P s has time-averaged idleness P/2 (the project's convention); with visits
at gaps g_i over one period it is Σ g_i² / (2 Σ g_i). When every UAV visiting a target shares one
period (one UAV per target, or a shared tour) this is exact; otherwise the visits of
:data:`MIXED_PERIODS` periods of the longest cycle are merged. A UAV's *territory* is the convex hull
of its targets grown by :data:`TERRITORY_BUFFER_M`.

:meth:`FeatureScales.normalise` turns the figures into the dimensionless vector the objective weighs
(the order of :data:`FEATURE_NAMES`, lower is better): idleness ÷ the cyclic reference L/(2·n·v̄),
worst ÷ twice that, distance and danger length ÷ the team's non-stop flight, danger time ÷ the
team's flight time, clearance as −clearance ÷ :data:`CLEARANCE_SCALE_M`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint

from colmas_app.evaluation.patterns import CyclicPlan, cycle_schedule
from colmas_app.scenario.model import PreferenceSettings

if TYPE_CHECKING:
    from colmas_app.world.world import World

__all__ = [
    "CLEARANCE_SCALE_M",
    "FEATURE_NAMES",
    "MIXED_PERIODS",
    "TERRITORY_BUFFER_M",
    "feature_scales",
    "flown_danger_s_per_h",
    "Cycles",
    "CycleStats",
    "FeatureScales",
    "LegTable",
    "SolutionFeatures",
    "solution_features",
    "target_idleness",
    "weight_vector",
]

Cycles = Mapping[str, Sequence[str]]
"""UAV id → its closed walk of target ids (the last leads back to the first)."""

FEATURE_NAMES: tuple[str, ...] = tuple(f.name for f in fields(PreferenceSettings))
"""The objective's features, in the order of ``colmas.preferences`` and of normalised vectors."""
TERRITORY_BUFFER_M = 300.0
"""A UAV's territory is the convex hull of its targets grown by this much [m]."""
CLEARANCE_SCALE_M = 100.0
"""Clearance enters the objective as −clearance ÷ this [m]."""
MIXED_PERIODS = 200
"""Periods of the longest cycle merged when the UAVs visiting a target have different periods."""
SAMPLE_M = 25.0
"""Spacing [m] of the DEM samples along a leg for the clearance."""


def weight_vector(prefs: PreferenceSettings) -> np.ndarray:
    """The weights of ``colmas.preferences`` in :data:`FEATURE_NAMES` order."""
    return np.array([float(getattr(prefs, n)) for n in FEATURE_NAMES])


@dataclass(frozen=True)
class SolutionFeatures:
    """The figures of one solution (units in the names; see the module docstring)."""

    average_idleness_s: float
    weighted_idleness_s: float
    worst_idleness_s: float
    distance_km_per_h: float
    danger_time_s_per_h: float
    danger_length_km_per_h: float
    desired_paths_missed: float
    overlap: float
    clearance_m: float

    def as_dict(self) -> dict[str, float]:
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class FeatureScales:
    """What makes the features of a scenario dimensionless, so weights mean the same on every scenario."""

    reference_idleness_s: float
    """The cyclic reference L/(2·n·v̄) [s] (one TSP tour shared by the team)."""
    team_speed_mps: float
    """Sum of the UAVs' speeds [m/s]."""
    uavs: int

    def normalise(self, f: SolutionFeatures) -> np.ndarray:
        """The normalised vector (order of :data:`FEATURE_NAMES`); lower is better for every entry."""
        ref = max(self.reference_idleness_s, 1e-9)
        fly_km_per_h = max(self.team_speed_mps * 3.6, 1e-9)
        return np.array([
            f.average_idleness_s / ref,
            f.weighted_idleness_s / ref,
            f.worst_idleness_s / (2.0 * ref),
            f.distance_km_per_h / fly_km_per_h,
            f.danger_time_s_per_h / (3600.0 * max(self.uavs, 1)),
            f.danger_length_km_per_h / fly_km_per_h,
            f.desired_paths_missed,
            f.overlap,
            -f.clearance_m / CLEARANCE_SCALE_M,
        ])


@dataclass(frozen=True)
class CycleStats:
    """One UAV's closed walk reduced to what the team figures need."""

    uav: str
    walk: tuple[int, ...]
    """Target indices in visiting order."""
    length_m: float
    period_s: float
    danger_m: float
    """Distance [m] of the loop inside danger zones."""
    clearance_m: float
    """Lowest height [m] above the DEM along the loop (inf for an empty or hovering UAV)."""
    desired_hits: int
    """Desired paths of this UAV that the loop flies."""
    speed_mps: float


class LegTable:
    """Per-leg figures of a world (length, distance inside danger zones, clearance), per flight altitude.

    Legs are planned once on first use (the world caches the paths) and kept as (M, M) matrices.
    """

    def __init__(self, world: World) -> None:
        from colmas_app.world.world import obstacle_polygon  # at call time: evaluation/ sits below world/

        self.world = world
        self.target_ids = list(world.target_ids)
        self.index = {t: i for i, t in enumerate(self.target_ids)}
        self.points = world.targets_array()
        m = len(self.target_ids)
        self.priority = np.array([_priority(world, t) for t in self.target_ids])
        self.desired: dict[str, np.ndarray] = {u: np.zeros((m, m), dtype=bool) for u in world.uavs}
        for c in world.scenario.constraints:
            if c.kind == "desired_path" and c.from_target in self.index and c.to_target in self.index \
                    and c.uav in self.desired:
                self.desired[c.uav][self.index[c.from_target], self.index[c.to_target]] = True
        self.desired_total = int(sum(int(d.sum()) for d in self.desired.values()))
        self._danger = shapely.unary_union([obstacle_polygon(z) for z in world.danger]) if world.danger else None
        self._tables: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def legs(self, uav: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(length [m], inside danger [m], clearance [m]) matrices at the UAV's altitude."""
        alt = round(self.world.uavs[uav].altitude_m, 1)
        if alt not in self._tables:
            self._tables[alt] = self._build(uav, alt)
        return self._tables[alt]

    def _build(self, uav: str, alt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = len(self.target_ids)
        length = np.array(self.world.cost_matrix(alt), dtype=float)
        danger = np.zeros((m, m))
        clear = np.full((m, m), math.inf)
        terrain = self.world.terrain
        for i, a in enumerate(self.target_ids):
            for j, b in enumerate(self.target_ids):
                if i == j or not math.isfinite(length[i, j]):
                    continue
                path = self.world.plan(uav, self.points[i], b, from_target=a)
                line = LineString(path.points) if len(path.points) >= 2 else None
                if line is None:
                    continue
                if self._danger is not None:
                    danger[i, j] = float(line.intersection(self._danger).length)
                samples = path.points_at(np.linspace(0.0, path.length_m, max(2, int(path.length_m / SAMPLE_M) + 1)))
                clear[i, j] = alt - float(np.max(terrain.elevation_at(samples[:, 0], samples[:, 1])))
        return length, danger, clear

    def cycle(self, uav: str, walk: Sequence[int]) -> CycleStats:
        """The stats of ``uav`` flying ``walk`` (target indices) forever."""
        spec = self.world.uavs[uav]
        w = np.asarray(walk, dtype=int)
        if w.size < 2:
            return CycleStats(uav, tuple(w.tolist()), 0.0, 0.0, 0.0, math.inf, 0, spec.speed_mps)
        length, danger, clear = self.legs(uav)
        nxt = np.empty_like(w)
        nxt[:-1], nxt[-1] = w[1:], w[0]
        moving = w != nxt
        a, b = w[moving], nxt[moving]
        total = float(length[a, b].sum())
        return CycleStats(uav, tuple(w.tolist()), total, total / spec.speed_mps, float(danger[a, b].sum()),
                          float(clear[a, b].min()) if a.size else math.inf, int(self.desired[uav][a, b].sum()),
                          spec.speed_mps)

    def territory(self, walk: Sequence[int]) -> shapely.Geometry | None:
        if not walk:
            return None
        return MultiPoint(self.points[list(walk)]).convex_hull.buffer(TERRITORY_BUFFER_M, quad_segs=8)


def feature_scales(table: LegTable) -> FeatureScales:
    """The scales of the table's world: one TSP tour over every target shared by the whole team."""
    from colmas_app.policies.tsp import (  # at call time: evaluation/ sits below policies/
        solve_tour,
        tour_length,
    )

    speeds = [u.speed_mps for u in table.world.uavs.values()]
    n = max(len(speeds), 1)
    mean_speed = float(np.mean(speeds)) if speeds else 1.0
    reference = 1.0
    if len(table.target_ids) >= 2 and speeds:
        cost = table.legs(next(iter(table.world.uavs)))[0]
        reference = tour_length(cost, solve_tour(cost)) / (2.0 * n * mean_speed)
    return FeatureScales(reference, float(sum(speeds)), n)


def _priority(world: World, target_id: str) -> float:
    return world.scenario.target(target_id).priority


def plans_of(table: LegTable, stats: Sequence[CycleStats], phases_s: Mapping[str, float] | None = None
             ) -> list[CyclicPlan]:
    """The cyclic schedules of the loops (offsets from the leg lengths at each UAV's speed)."""
    out = []
    for s in stats:
        if not s.walk:
            continue
        seconds = table.legs(s.uav)[0] / s.speed_mps
        ids = [table.target_ids[i] for i in s.walk]

        def leg_s(u: str, v: str, sec: np.ndarray = seconds) -> float:
            return 0.0 if u == v else float(sec[table.index[u], table.index[v]])

        period, offsets = cycle_schedule(ids, leg_s)
        out.append(CyclicPlan(s.uav, tuple(ids), period, offsets, (phases_s or {}).get(s.uav, 0.0)))
    return out


def target_idleness(plans: Sequence[CyclicPlan], target_ids: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state (time-averaged, worst) idleness [s] of every target under the plans (inf if unvisited).

    >>> p = CyclicPlan("u", ("a", "b", "a", "c"), 40.0, (0.0, 10.0, 20.0, 30.0))
    >>> avg, worst = target_idleness([p], ["a", "b", "c"])
    >>> avg.tolist(), worst.tolist()
    ([5.0, 20.0, 20.0], [20.0, 40.0, 40.0])
    """
    visits: dict[str, list[tuple[float, float]]] = {t: [] for t in target_ids}
    for plan in plans:
        for target, offset in zip(plan.targets, plan.offsets_s, strict=True):
            if target in visits:
                visits[target].append((plan.period_s, plan.start_s + offset))
    avg = np.full(len(target_ids), math.inf)
    worst = np.full(len(target_ids), math.inf)
    for k, t in enumerate(target_ids):
        v = visits[t]
        if not v:
            continue
        periods = np.array([p for p, _ in v])
        if np.min(periods) <= 0.0:  # a UAV hovering over it: never idle
            avg[k] = worst[k] = 0.0
            continue
        if np.allclose(periods, periods[0], rtol=1e-9, atol=1e-9):
            span = float(periods[0])
            times = np.sort(np.mod([o for _, o in v], span))
            gaps = np.diff(np.append(times, times[0] + span))
        else:
            span = MIXED_PERIODS * float(periods.max())
            times = np.sort(np.concatenate([o % p + p * np.arange(math.ceil(2 * span / p) + 1) for p, o in v]))
            times = times[(times >= span) & (times <= 2 * span)]
            gaps = np.diff(times)
            span = float(gaps.sum())
        avg[k] = float(np.sum(gaps ** 2) / (2.0 * span)) if span > 0 else 0.0
        worst[k] = float(gaps.max()) if gaps.size else math.inf
    return avg, worst


def team_features(table: LegTable, stats: Sequence[CycleStats], avg_s: np.ndarray, worst_s: np.ndarray,
                  *, with_overlap: bool = True) -> SolutionFeatures:
    """The team figures from the per-UAV loops and the per-target idleness (``with_overlap=False``: 0)."""
    p = table.priority
    flying = [s for s in stats if s.period_s > 0]
    hits = sum(s.desired_hits for s in stats)
    return SolutionFeatures(
        average_idleness_s=float(np.mean(avg_s)) if avg_s.size else 0.0,
        weighted_idleness_s=float(np.sum(p * avg_s) / max(float(p.sum()), 1e-12)) if avg_s.size else 0.0,
        worst_idleness_s=float(np.max(worst_s)) if worst_s.size else 0.0,
        distance_km_per_h=3.6 * sum(s.length_m / s.period_s for s in flying),
        danger_time_s_per_h=3600.0 * sum(s.danger_m / s.speed_mps / s.period_s for s in flying),
        danger_length_km_per_h=3.6 * sum(s.danger_m / s.period_s for s in flying),
        desired_paths_missed=1.0 - hits / table.desired_total if table.desired_total else 0.0,
        overlap=overlap_share([table.territory(s.walk) for s in stats]) if with_overlap else 0.0,
        clearance_m=min((s.clearance_m for s in flying), default=math.inf),
    )


def overlap_share(territories: Sequence[shapely.Geometry | None]) -> float:
    """Area covered by at least two of the territories ÷ area of their union (0 for fewer than two)."""
    shapes = [t for t in territories if t is not None and not t.is_empty]
    if len(shapes) < 2:
        return 0.0
    union = shapely.unary_union(shapes)
    shared = shapely.unary_union([a.intersection(b) for i, a in enumerate(shapes) for b in shapes[i + 1:]])
    return float(shared.area / union.area) if union.area > 0 else 0.0


def solution_features(table: LegTable, cycles: Cycles, *, phases_s: Mapping[str, float] | None = None
                      ) -> SolutionFeatures:
    """The features of ``cycles`` (UAV → closed walk of target ids) on the table's world.

    ``phases_s`` gives each UAV's time at offset 0 of its loop (default 0: they matter only for
    targets several UAVs visit). Unknown UAVs or targets raise a ValueError naming them.
    """
    unknown = sorted(set(cycles) - set(table.world.uavs))
    bad = sorted({t for walk in cycles.values() for t in walk} - set(table.index))
    if unknown or bad:
        raise ValueError(f"the solution names unknown UAVs {unknown} or targets {bad}")
    stats = [table.cycle(u, [table.index[t] for t in walk]) for u, walk in cycles.items()]
    avg, worst = target_idleness(plans_of(table, stats, phases_s), table.target_ids)
    return team_features(table, stats, avg, worst)


def flown_danger_s_per_h(visits: Iterable[tuple[float, str, str]], table: LegTable, from_s: float, to_s: float
                         ) -> float:
    """Team seconds inside danger zones per hour over [``from_s``, ``to_s``] of a run, from its visits
    (time [s], UAV, target) in time order: every leg between two visits of one UAV that ends in the
    window counts its length inside danger zones (:meth:`LegTable.legs`) at the UAV's speed."""
    last: dict[str, str] = {}
    inside_s = 0.0
    for time_s, uav, target in visits:
        prev = last.get(uav)
        last[uav] = target
        if from_s <= time_s <= to_s and prev is not None and prev != target:
            inside_s += table.legs(uav)[1][table.index[prev], table.index[target]] / table.world.uavs[uav].speed_mps
    return 3600.0 * inside_s / (to_s - from_s) if to_s > from_s else 0.0
