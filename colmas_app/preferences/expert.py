"""The expert solution: read from a solution GeoJSON (possibly edited in QGIS), or written from cycles.

A solution file (:mod:`colmas_app.export.solution`) holds one ``kind: "pattern"`` LineString per UAV
with ``properties.uav`` and ``properties.targets``. The order of a UAV's targets is read from the
*geometry* first: every vertex within :func:`snap_m` of a target snaps to it (the other vertices are
the turns around no-flight zones), repeated and closing vertices are dropped. QGIS edits geometry
(drag a vertex onto another target, delete one), so what the line shows is what counts; when the
line yields fewer than two targets (no geometry, a hand-written file), ``properties.targets`` is used.
Every problem (unknown UAV or target, a target in no pattern, no pattern at all) is reported together
in one :class:`ScenarioError`.

:func:`solution_document` writes planned cycles in the same format, so a planned solution can be
given back as an expert, and opened in QGIS.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from colmas_app import __version__
from colmas_app.errors import Problem, ScenarioError
from colmas_app.evaluation.features import Cycles, LegTable
from colmas_app.world.world import World

__all__ = ["Expert", "drawn_expert", "expert_from_document", "read_expert", "snap_m", "solution_document"]

SNAP_FLOOR_M = 150.0
"""A vertex snaps to a target within max(this, 2 × the visit radius) [m]."""


@dataclass(frozen=True)
class Expert:
    """Per-UAV closed walks the user gave, and where each order was read from."""

    cycles: dict[str, tuple[str, ...]]
    source: dict[str, str]
    """UAV → ``"geometry"``, ``"properties.targets"`` or ``"drawn"``."""


def snap_m(world: World) -> float:
    return max(SNAP_FLOOR_M, 2.0 * world.visit_radius_m)


def _from_line(world: World, coords: Any) -> list[str]:
    if not isinstance(coords, list) or len(coords) < 2:
        return []
    try:
        lonlat = np.array([[float(c[0]), float(c[1])] for c in coords])
    except (TypeError, ValueError, IndexError):
        return []
    x, y = world.terrain.to_xy(lonlat[:, 0], lonlat[:, 1])
    pts = world.targets_array()
    if pts.size == 0:
        return []
    d = np.hypot(x[:, None] - pts[None, :, 0], y[:, None] - pts[None, :, 1])
    nearest = d.argmin(axis=1)
    ids = world.target_ids
    walk: list[str] = []
    for k, i in enumerate(nearest.tolist()):
        if d[k, i] <= snap_m(world) and (not walk or walk[-1] != ids[i]):
            walk.append(ids[i])
    while len(walk) > 1 and walk[-1] == walk[0]:
        walk.pop()
    return walk


def expert_from_document(doc: Any, world: World, *, source: str = "expert") -> Expert:
    """The expert cycles of a solution GeoJSON document (see the module docstring)."""
    problems: list[Problem] = []
    feats = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(feats, list):
        raise ScenarioError(Problem("top level", "features", "expected a GeoJSON FeatureCollection of patterns "
                                    "(a solution file written by `colmas run` or `colmas preferences apply`)"),
                            source=source)
    cycles: dict[str, tuple[str, ...]] = {}
    origin: dict[str, str] = {}
    known = set(world.target_ids)
    for k, f in enumerate(feats):
        props = f.get("properties") if isinstance(f, dict) else None
        if not isinstance(props, dict) or props.get("kind") != "pattern":
            continue
        place = f"features[{k}]" + (f" ('{f['id']}')" if isinstance(f.get("id"), str) else "")
        uav = props.get("uav")
        if uav not in world.uavs:
            problems.append(Problem(place, "properties.uav", f"{uav!r} is not a UAV of the scenario "
                                    f"(UAVs: {', '.join(world.uavs)}): fix the id or remove the pattern"))
            continue
        geom = f.get("geometry")
        walk = _from_line(world, geom.get("coordinates") if isinstance(geom, dict) else None)
        where = "geometry"
        if len(walk) < 2:
            listed = props.get("targets")
            where = "properties.targets"
            if not isinstance(listed, list) or not all(isinstance(t, str) for t in listed):
                problems.append(Problem(place, "geometry", "the line passes near fewer than two targets and "
                                        "properties.targets is not a list of target ids: draw the line through "
                                        f"the targets (within {snap_m(world):.0f} m) or list them"))
                continue
            unknown = [t for t in listed if t not in known]
            if unknown:
                problems.append(Problem(place, "properties.targets", f"unknown targets {unknown}: use ids of the "
                                        "scenario's targets"))
                continue
            walk = list(listed)
        if uav in cycles:
            problems.append(Problem(place, "properties.uav", f"a second pattern for {uav}: keep one per UAV"))
            continue
        cycles[uav], origin[uav] = tuple(walk), where
    if not cycles and not problems:
        problems.append(Problem("top level", "features", "no pattern features (properties.kind = \"pattern\"): "
                                "give one closed LineString per UAV"))
    covered = {t for c in cycles.values() for t in c}
    missing = [t for t in world.target_ids if t not in covered]
    if cycles and missing:
        problems.append(Problem("patterns", "", f"targets {missing} are in no pattern, so their idleness grows "
                                "forever: add each to some UAV's line"))
    if problems:
        raise ScenarioError(problems, source=source)
    return Expert(cycles, origin)


def read_expert(path: str | Path, world: World) -> Expert:
    """:func:`expert_from_document` of a file; unreadable JSON is a ScenarioError too."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(Problem(str(path), "", f"cannot read the expert solution: {exc}")) from None
    return expert_from_document(doc, world, source=str(path))


def _r(v: float) -> float | None:
    return round(float(v), 3) if math.isfinite(v) else None


def solution_document(table: LegTable, cycles: Cycles, *, meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Planned cycles as a solution GeoJSON (patterns along the planned paths, WGS84), ready for ``json.dumps``."""
    world = table.world
    feats: list[dict[str, Any]] = []
    for uav, walk in cycles.items():
        if not walk:
            continue
        spec = world.uavs[uav]
        pts: list[np.ndarray] = [world.target_position(walk[0])[None, :]]
        schedule, offset = [], 0.0
        for a, b in zip(walk, [*walk[1:], walk[0]], strict=True):
            schedule.append({"target": a, "offset_s": _r(offset)})
            if a != b:
                path = world.plan(uav, world.target_position(a), b, from_target=a)
                pts.append(path.points[1:])
                offset += path.length_m / spec.speed_mps
        line = np.vstack(pts)
        if len(line) < 2:
            line = np.vstack([line, line])
        lon, lat = world.terrain.to_lonlat(line[:, 0], line[:, 1])
        feats.append({"type": "Feature", "id": f"pattern-{uav}",
                      "geometry": {"type": "LineString",
                                   "coordinates": [[round(float(a), 7), round(float(b), 7)] for a, b in zip(lon, lat, strict=True)]},
                      "properties": {"kind": "pattern", "uav": uav, "colour": spec.colour, "targets": list(walk),
                                     "cycle_length_m": _r(offset * spec.speed_mps), "period_s": _r(offset),
                                     "schedule": schedule, "phase_s": 0.0, "stable": True}})
    for tid in world.target_ids:
        lon0, lat0 = world.terrain.to_lonlat(*(float(v) for v in world.target_position(tid)))
        feats.append({"type": "Feature", "id": tid, "geometry": {"type": "Point", "coordinates": [round(lon0, 7), round(lat0, 7)]},
                      "properties": {"kind": "target"}})
    head = {"solution_schema": 1, "colmas_version": __version__, "scenario": world.scenario.settings.name,
            "strategy": "preferences", **(meta or {})}
    return {"type": "FeatureCollection", "colmas": head, "features": feats}


def drawn_expert(cycles: Mapping[str, Sequence[str]]) -> Expert:
    """An expert drawn in the editor (walks as clicked)."""
    return Expert({u: tuple(w) for u, w in cycles.items() if w}, {u: "drawn" for u, w in cycles.items() if w})
