"""Solution GeoJSON (RFC 7946, WGS84): the UAVs' patterns, the targets with their metrics, the zones, the UAV starts.

Every coordinate carries Z in metres above mean sea level: a pattern at its UAV's flight altitude,
targets, UAV starts and zone outlines on the ground. Polygon exteriors run counter-clockwise (RFC 7946 §3.1.6).

One closed LineString per UAV pattern along the path actually flown around the zones, with the UAV id,
colour, ordered target ids, cycle length [m], period [s] as flown (holds included) and the visit schedule
(target and time offset within the cycle, plus the phase: the simulated time at which the UAV last started
the cycle; :func:`~colmas_app.experiments.plans.cycle_timing`), so anyone can recompute the steady-state
idleness, and ``plan_metrics`` is that timetable flown. Metrics come from the ledger and from the caller
(the extracted-plan evaluation); this module only lays them out.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from shapely.geometry import Point
from shapely.geometry.polygon import orient

from colmas_app import __version__
from colmas_app.engine.engine import Engine
from colmas_app.engine.snapshot import pattern_view
from colmas_app.evaluation.idleness import IdlenessSummary
from colmas_app.experiments.plans import cycle_timing, leg_offsets_s
from colmas_app.scenario.geojson_io import write_json_atomic
from colmas_app.terrain import Terrain
from colmas_app.world.world import zone_geometry

__all__ = ["solution_geojson", "write_solution", "summary_dict", "SOLUTION_SCHEMA"]

SOLUTION_SCHEMA = 1


def _r(v: float, nd: int = 3) -> float | None:
    return None if not math.isfinite(v) else round(float(v), nd)


def summary_dict(s: IdlenessSummary) -> dict[str, Any]:
    """An IdlenessSummary as JSON-ready figures (per-target table left out; see the target features)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(s):
        v = getattr(s, f.name)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[f.name] = _r(v) if isinstance(v, float) else v
        elif isinstance(v, IdlenessSummary):
            out[f.name] = summary_dict(v)
    return out


def _lonlat_line(terrain: Terrain, xy: np.ndarray, altitude_m: float | None = None) -> list[list[float]]:
    """[lon, lat, z] of local points: z = ``altitude_m``, or the ground's elevation when None."""
    lon, lat = terrain.to_lonlat(xy[:, 0], xy[:, 1])
    if altitude_m is None:
        z = np.asarray(terrain.elevation_at(xy[:, 0], xy[:, 1]), dtype=float)
        z = np.where(np.isfinite(z), z, terrain.min_elevation_m)
    else:
        z = np.full(len(xy), altitude_m)
    return [[round(float(a), 7), round(float(b), 7), round(float(c), 1)] for a, b, c in zip(lon, lat, z, strict=True)]


def _pattern_features(engine: Engine, terrain: Terrain) -> list[dict[str, Any]]:
    feats = []
    space = engine.space
    for uav in space.uavs:
        view = pattern_view(engine, uav)
        if view is None:
            continue
        targets = view.targets
        timing = cycle_timing(engine, uav, targets)
        if timing is not None:  # as flown: holds included (a paced team flies every leg at its pace)
            offsets, period = list(timing.offsets_s), timing.period_s
        else:
            offsets, period = leg_offsets_s(space, uav, targets)[0], view.period_s
        schedule = [{"target": t, "offset_s": _r(o)} for t, o in zip(targets, offsets, strict=True)]
        phase = next((v.time_s for v in reversed(engine.visits) if v.uav == uav and v.target == targets[0]), None)
        line = view.polyline
        if len(line) >= 2 and not np.allclose(line[0], line[-1]):
            line = np.vstack([line, line[:1]])
        if len(line) < 2:
            line = np.vstack([line, line])
        feats.append({
            "type": "Feature", "id": f"pattern-{uav}",
            "geometry": {"type": "LineString", "coordinates": _lonlat_line(terrain, line, space.uavs[uav].altitude_m)},
            "properties": {"kind": "pattern", "uav": uav, "colour": space.uavs[uav].colour,
                           "altitude_m": _r(space.uavs[uav].altitude_m, 1),
                           "targets": list(targets), "cycle_length_m": _r(view.length_m),
                           "period_s": _r(period), "schedule": schedule,
                           "phase_s": _r(phase) if phase is not None else None, "stable": view.stable},
        })
    return feats


def solution_geojson(engine: Engine, terrain: Terrain | None, *, strategy: str,
                     plan: IdlenessSummary | None = None, run_time_s: float | None = None,
                     extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The solution of a run as a GeoJSON FeatureCollection (a dict, ready for ``json.dumps``)."""
    space = engine.space
    t_end = engine.time_s
    steady_from = max(engine.settings.warmup_fraction * t_end, engine.ledger.t0_s)  # a long live run forgets its start
    summary = engine.ledger.summary(t_end, steady_from_s=steady_from) if t_end > 0 else None
    feats: list[dict[str, Any]] = []
    scenario = space.scenario
    geo = scenario is not None and terrain is not None
    if geo:
        assert terrain is not None
        feats += _pattern_features(engine, terrain)
    for tid in space.target_ids:
        xy = space.target_position(tid)
        props: dict[str, Any] = {"kind": "target"}
        if summary is not None and tid in summary.per_target:
            props.update({k: (_r(v) if isinstance(v, float) else v)
                          for k, v in dataclasses.asdict(summary.per_target[tid]).items()})
        geom = None
        if geo:
            assert terrain is not None
            geom = {"type": "Point", "coordinates": _lonlat_line(terrain, np.asarray(xy, dtype=float)[None, :])[0]}
        feats.append({"type": "Feature", "id": tid, "geometry": geom, "properties": props})
    if geo:
        assert terrain is not None
        for uav, spec in space.uavs.items():
            start = _lonlat_line(terrain, np.asarray(spec.start_xy, dtype=float)[None, :])[0]
            feats.append({"type": "Feature", "id": f"start-{uav}", "geometry": {"type": "Point", "coordinates": start},
                          "properties": {"kind": "uav_start", "uav": uav, "colour": spec.colour,
                                         "speed_mps": spec.speed_mps, "altitude_m": _r(spec.altitude_m, 1)}})
    if geo:
        assert terrain is not None and scenario is not None
        for z in scenario.zones:
            ob = zone_geometry(z, terrain)
            poly = ob if not hasattr(ob, "radius_m") else Point(ob.x, ob.y).buffer(ob.radius_m, quad_segs=16)  # type: ignore[union-attr]
            ring = np.asarray(orient(poly, sign=1.0).exterior.coords)  # type: ignore[arg-type]  # RFC 7946: CCW
            feats.append({"type": "Feature", "id": z.id,
                          "geometry": {"type": "Polygon", "coordinates": [_lonlat_line(terrain, ring)]},
                          "properties": {"kind": z.kind, **({"radius_m": z.radius_m} if z.radius_m else {})}})
    meta: dict[str, Any] = {
        "solution_schema": SOLUTION_SCHEMA, "colmas_version": __version__, "scenario": engine.settings.name,
        "strategy": strategy, "seed": engine.seed, "sim_time_s": _r(t_end), "decisions": engine.decisions,
        "converged": engine.converged(), "steady_from_s": _r(steady_from),
        "danger_crossings": int(sum(engine.danger_crossings.values())),
        "distance_m": _r(sum(engine.flown_m().values())),
        "metrics": summary_dict(summary) if summary is not None else None,
        "plan_metrics": summary_dict(plan) if plan is not None else None,
        # plan_metrics: the exported patterns flown as they are; targets_without_pattern lists the targets
        # no pattern visits (they stay unvisited in plan_metrics)
        "run_time_s": _r(run_time_s) if run_time_s is not None else None,
        "conventions": "idleness figures are time-averaged (a target visited every P s has P/2); "
                       "*global* figures are sums over targets, others per-target means; interval_* are "
                       "times between visits (P)",
    }
    current = set(space.target_ids)
    cycles = [c.targets for u in space.uavs if (c := engine.tracker.pattern(u)) is not None]
    patterned = {t for c in cycles if set(c) <= current for t in c}  # the patterns this file exports
    meta["targets_without_pattern"] = [t for t in space.target_ids if t not in patterned]
    if extra:
        meta.update(extra)
    return {"type": "FeatureCollection", "colmas": meta, "features": feats}


def write_solution(path: str, solution: dict[str, Any]) -> None:
    write_json_atomic(path, solution)
