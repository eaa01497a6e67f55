"""Scenario lifecycle: a new or cleared scenario, points imported from CSV or GeoJSON, moving a layout to a new DEM.

Pure functions of scenarios and terrains (no GUI): :func:`read_points` reads a CSV with lon/lat
columns or a GeoJSON of Points / Polygons (every bad row or feature reported at once, as a
``ScenarioError``); :func:`import_points` adds them to a scenario as targets or zones;
:func:`relocate` moves every feature of a scenario from one terrain to another, keeping its layout
in metres (shrunk only when it does not fit). The GUI for them is
:class:`colmas_app.viewer.scenario_panel.ScenarioPanel`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from colmas_app.errors import Problem, ScenarioError
from colmas_app.scenario.model import LonLat, Scenario, Settings, Target, Zone
from colmas_app.terrain import Terrain
from colmas_app.world.world import CLEARANCE_M

__all__ = ["ImportKind", "Imported", "import_points", "new_scenario", "read_points", "relocate", "outside_terrain"]

ImportKind = Literal["targets", "no-flight zones", "danger zones"]
LON_NAMES = ("lon", "lng", "long", "longitude", "x")
LAT_NAMES = ("lat", "latitude", "y")
NAME_NAMES = ("name", "id", "label", "title")
FIT_FRACTION = 0.9
"""A moved layout wider than this share of the new terrain is shrunk to it."""


@dataclass(frozen=True)
class Imported:
    """What a file held: named points and polygon rings, in WGS84 lon/lat."""

    points: tuple[tuple[str, LonLat], ...]
    polygons: tuple[tuple[str, tuple[LonLat, ...]], ...]


def new_scenario(current: Scenario, *, keep_settings: bool) -> Scenario:
    """An empty scenario: Clear keeps the settings; New keeps only the terrain."""
    if keep_settings:
        return Scenario(settings=current.settings)
    return Scenario(settings=Settings(terrain=current.settings.terrain))


def _lonlat(lon: Any, lat: Any, place: str, problems: list[Problem], field: str) -> LonLat | None:
    try:
        x, y = float(lon), float(lat)
    except (TypeError, ValueError):
        problems.append(Problem(place, field, f"lon/lat must be numbers, got {lon!r}, {lat!r}"))
        return None
    if not (math.isfinite(x) and math.isfinite(y) and -180 <= x <= 180 and -90 <= y <= 90):
        problems.append(Problem(place, field, f"lon {x}, lat {y} is not a WGS84 position (lon -180…180, lat -90…90)"))
        return None
    return x, y


def _read_csv(text: str, source: str) -> Imported:
    sample = text[:4096]
    try:
        dialect: Any = csv.Sniffer().sniff(sample, delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(io.StringIO(text), dialect))
    if not rows:
        raise ScenarioError(Problem(source, "", "the file is empty"), source=source)
    header = [h.strip().lower() for h in rows[0]]

    def column(names: tuple[str, ...]) -> int | None:
        return next((header.index(n) for n in names if n in header), None)

    i_lon, i_lat, i_name = column(LON_NAMES), column(LAT_NAMES), column(NAME_NAMES)
    if i_lon is None or i_lat is None:
        raise ScenarioError(Problem(source, "header", f"no lon/lat columns in {rows[0]!r}: name them lon and lat "
                                                      "(or longitude/latitude), in WGS84 degrees"), source=source)
    problems: list[Problem] = []
    points = []
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        place = f"{source} line {n}"
        if len(row) <= max(i_lon, i_lat):
            problems.append(Problem(place, "", f"{len(row)} columns, the header has {len(header)}"))
            continue
        p = _lonlat(row[i_lon].strip(), row[i_lat].strip(), place, problems, "lon/lat")
        name = row[i_name].strip() if i_name is not None and i_name < len(row) else ""
        if p is not None:
            points.append((name, p))
    if problems:
        raise ScenarioError(problems, source=source)
    return Imported(tuple(points), ())


def _read_geojson(doc: Any, source: str) -> Imported:
    if isinstance(doc, dict) and doc.get("type") == "FeatureCollection":
        features = doc.get("features")
    elif isinstance(doc, dict) and doc.get("type") == "Feature":
        features = [doc]
    elif isinstance(doc, dict) and "coordinates" in doc:
        features = [{"type": "Feature", "geometry": doc, "properties": {}}]
    else:
        raise ScenarioError(Problem(source, "type", "expected a GeoJSON FeatureCollection, Feature or geometry"),
                            source=source)
    if not isinstance(features, list):
        raise ScenarioError(Problem(source, "features", "must be a list"), source=source)
    problems: list[Problem] = []
    points: list[tuple[str, LonLat]] = []
    polygons: list[tuple[str, tuple[LonLat, ...]]] = []
    for i, f in enumerate(features):
        place = f"{source} features[{i}]"
        geom = f.get("geometry") if isinstance(f, dict) else None
        props: dict[str, Any] = {}
        if isinstance(f, dict) and isinstance(f.get("properties"), dict):
            props = f["properties"]
        name = str(props.get("name") or (f.get("id") if isinstance(f, dict) else "") or "")
        if not isinstance(geom, dict):
            problems.append(Problem(place, "geometry", "no geometry"))
            continue
        kind, coords = geom.get("type"), geom.get("coordinates")
        parts = ([coords] if kind in ("Point", "Polygon") else coords if kind in ("MultiPoint", "MultiPolygon")
                 else None)
        if not isinstance(parts, list):
            problems.append(Problem(place, "geometry.type", f"{kind!r}: only Point, MultiPoint, Polygon and "
                                                            "MultiPolygon can be imported"))
            continue
        for part in parts:
            if kind in ("Point", "MultiPoint"):
                ok = isinstance(part, list) and len(part) >= 2
                p = _lonlat(part[0], part[1], place, problems, "geometry.coordinates") if ok else None
                if not ok:
                    problems.append(Problem(place, "geometry.coordinates", "a point needs [lon, lat]"))
                if p is not None:
                    points.append((name, p))
                continue
            ring = part[0] if isinstance(part, list) and part and isinstance(part[0], list) else None
            pts = [_lonlat(c[0], c[1], place, problems, "geometry.coordinates")
                   for c in ring or [] if isinstance(c, list) and len(c) >= 2]
            if ring is None or len(pts) != len(ring) or any(q is None for q in pts):
                if ring is None:
                    problems.append(Problem(place, "geometry.coordinates", "a polygon needs a ring of [lon, lat]"))
                continue
            verts = [q for q in pts if q is not None]
            if len(verts) > 1 and verts[0] == verts[-1]:
                verts = verts[:-1]
            if len(verts) < 3:
                problems.append(Problem(place, "geometry.coordinates", "a polygon needs at least 3 corners"))
                continue
            polygons.append((name, tuple(verts)))
    if problems:
        raise ScenarioError(problems, source=source)
    return Imported(tuple(points), tuple(polygons))


def read_points(name: str, content: bytes) -> Imported:
    """Points and polygons of a CSV (lon/lat columns) or GeoJSON file; ScenarioError naming every bad row."""
    try:
        text = content.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ScenarioError(Problem(name, "", "not a text file: import a CSV with lon/lat columns or a GeoJSON "
                                              "file"), source=name) from None
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ScenarioError(Problem(name, f"line {exc.lineno}", f"not valid JSON: {exc.msg}"), source=name) from None
        found = _read_geojson(doc, name)
    else:
        found = _read_csv(text, name)
    if not found.points and not found.polygons:
        raise ScenarioError(Problem(name, "", "no points or polygons in the file"), source=name)
    return found


def import_points(scenario: Scenario, found: Imported, kind: ImportKind, radius_m: float) -> tuple[Scenario, list[str]]:
    """The scenario with the file's features added: points as targets or circular zones, polygons as zones.

    Polygons imported "as targets" are refused (say which kind of zone they are).
    """
    if kind == "targets" and found.polygons:
        raise ScenarioError(Problem("import", "", f"{len(found.polygons)} polygon(s) cannot be targets: import the "
                                                  "file as no-flight or danger zones"))
    added: list[str] = []
    s = scenario
    for name, p in found.points:
        if kind == "targets":
            fid = s.new_id("t")
            s = s.with_feature(Target(id=fid, position=p, name=name))
        else:
            fid = s.new_id("nfz" if kind == "no-flight zones" else "dz")
            s = s.with_feature(Zone(id=fid, kind=_zone_kind(kind), centre=p, radius_m=radius_m, name=name))
        added.append(fid)
    for name, ring in found.polygons:
        fid = s.new_id("nfz" if kind == "no-flight zones" else "dz")
        s = s.with_feature(Zone(id=fid, kind=_zone_kind(kind), polygon=ring, name=name))
        added.append(fid)
    return s, added


def _zone_kind(kind: ImportKind) -> Literal["no_flight_zone", "danger_zone"]:
    return "no_flight_zone" if kind == "no-flight zones" else "danger_zone"


# ---------------------------------------------------------------------- moving to another terrain
def _all_lonlat(s: Scenario) -> list[LonLat]:
    pts: list[LonLat] = []
    for t in s.targets:
        pts += [t.position, *(t.motion.area or ()), *(t.motion.path or ())]
    pts += [u.position for u in s.uavs]
    for z in s.zones:
        pts += [z.centre] if z.centre is not None else list(z.polygon or ())
    return pts


def outside_terrain(s: Scenario, terrain: Terrain) -> int:
    """How many of the scenario's positions lie off ``terrain``."""
    pts = _all_lonlat(s)
    if not pts:
        return 0
    x, y = terrain.to_xy(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    return int(np.count_nonzero(~np.asarray(terrain.contains_xy(x, y))))


def _map_scenario(s: Scenario, fn: Callable[[LonLat], LonLat], scale: float, lift_m: float) -> Scenario:
    def many(pts: tuple[LonLat, ...] | None) -> tuple[LonLat, ...] | None:
        return None if pts is None else tuple(fn(p) for p in pts)

    def alt(a: float | None) -> float | None:
        return None if a is None else a + lift_m

    targets = tuple(replace(t, position=fn(t.position), motion=replace(
        t.motion, area=many(t.motion.area), path=many(t.motion.path),
        area_radius_m=None if t.motion.area_radius_m is None else t.motion.area_radius_m * scale)) for t in s.targets)
    uavs = tuple(replace(u, position=fn(u.position), altitude_m=alt(u.altitude_m)) for u in s.uavs)
    zones = tuple(replace(z, centre=None if z.centre is None else fn(z.centre), polygon=many(z.polygon),
                          radius_m=None if z.radius_m is None else z.radius_m * scale) for z in s.zones)
    constraints = tuple(replace(c, line=many(c.line)) for c in s.constraints)
    sim = s.settings.simulation
    settings = replace(s.settings, simulation=replace(sim, altitude_m=alt(sim.altitude_m)))
    return replace(s, settings=settings, targets=targets, uavs=uavs, zones=zones, constraints=constraints)


def relocate(s: Scenario, old: Terrain, new: Terrain) -> tuple[Scenario, float]:
    """The scenario moved from ``old`` to ``new``: its layout centred on the new terrain, same metres apart.

    Returns (moved scenario, scale): the scale is 1 unless the layout (zone radii included) is wider
    than FIT_FRACTION of the new terrain, then it is shrunk to fit. Explicit altitudes keep their
    height above the highest ground (shifted by the difference of the terrains' highest points).
    """
    pts = _all_lonlat(s)
    if not pts:
        return s, 1.0
    x, y = old.to_xy(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    pad = max([z.radius_m or 0.0 for z in s.zones] + [0.0])
    lo = np.array([np.min(x) - pad, np.min(y) - pad])
    hi = np.array([np.max(x) + pad, np.max(y) + pad])
    centre = (lo + hi) / 2.0
    span = np.maximum(hi - lo, 1e-9)
    scale = float(min(1.0, FIT_FRACTION * new.width_m / span[0], FIT_FRACTION * new.height_m / span[1]))
    new_centre = np.array([new.width_m / 2.0, new.height_m / 2.0])

    def fn(p: LonLat) -> LonLat:
        ox, oy = old.to_xy(p[0], p[1])
        nx, ny = new_centre + scale * (np.array([ox, oy]) - centre)
        lon, lat = new.to_lonlat(float(nx), float(ny))
        return round(float(lon), 7), round(float(lat), 7)

    lift = (new.max_elevation_m + CLEARANCE_M) - (old.max_elevation_m + CLEARANCE_M)
    return _map_scenario(s, fn, scale, lift), scale
