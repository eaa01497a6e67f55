"""Scenario GeoJSON: read (collecting every problem), write (atomically), and convert to/from dicts.

A scenario file is an RFC 7946 FeatureCollection in WGS84 lon/lat. Settings live in the top-level
foreign member ``colmas`` (RFC 7946 §6.1), so QGIS and geojson.io open the file as ordinary layers.
Each feature has a string ``id`` (top level, or ``properties.id``) and ``properties.kind``.
Unknown feature properties are kept in ``extra`` and written back, so read → write → read is lossless.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from colmas_app import limits
from colmas_app.errors import ColmasError, Problem, ScenarioError
from colmas_app.scenario import validation
from colmas_app.scenario.atomic import write_text_atomic
from colmas_app.scenario.model import (
    PALETTE,
    SCHEMA_VERSION,
    Constraint,
    Event,
    Feature,
    LearningSettings,
    LonLat,
    Motion,
    PreferenceSettings,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    TerrainSettings,
    Uav,
    Zone,
)
from colmas_app.scenario.settings_io import from_mapping, to_mapping
from colmas_app.scenario.validation import KINDS, MOTION_MODELS, suggest

__all__ = [
    "KINDS",
    "read_scenario",
    "parse_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "feature_from_dict",
    "feature_to_dict",
    "write_scenario",
    "write_json_atomic",
    "dumps_scenario",
]

_KNOWN_PROPS = {
    "target": {"kind", "id", "name", "motion", "priority"},
    "uav": {"kind", "id", "name", "speed_mps", "altitude_m", "perception_radius_m", "colour"},
    "no_flight_zone": {"kind", "id", "name", "radius_m"},
    "danger_zone": {"kind", "id", "name", "radius_m"},
    "desired_path": {"kind", "id", "uav", "from", "to"},
    "no_flight_path": {"kind", "id", "uav", "from", "to"},
    "no_flight_target": {"kind", "id", "uav", "target"},
}


class _Reader:
    """Collects problems while reading one FeatureCollection."""

    def __init__(self) -> None:
        self.problems: list[Problem] = []

    def add(self, place: str, field: str, message: str) -> None:
        self.problems.append(Problem(place, field, message))

    def number(self, props: dict[str, Any], key: str, place: str, *, default: float | None,
               prefix: str = "properties.") -> float | None:
        """A finite number (its range is checked by :mod:`~colmas_app.scenario.validation` once read)."""
        value = props.get(key, default)
        if value is None:
            return None
        bad = validation.number_problem(value, place, f"{prefix}{key}")
        if bad is not None:
            self.problems.append(bad)
            return default
        return float(value)

    def lonlat(self, value: Any, place: str, field: str) -> LonLat | None:
        if not isinstance(value, (list, tuple)) or len(value) < 2:
            self.add(place, field, f"expected a position [lon, lat], got {value!r}")
            return None
        lon, lat = value[0], value[1]
        if any(validation.number_problem(v, place, field) is not None for v in (lon, lat)):
            self.add(place, field, f"coordinates must be finite numbers [lon, lat], got {list(value)!r}")
            return None
        if not (-180 <= lon <= 180 and -90 <= lat <= 90):
            hint = " (lat and lon swapped? GeoJSON order is [lon, lat])" if -90 <= lon <= 90 and -180 <= lat <= 180 else ""
            self.add(place, field, f"[{lon}, {lat}] is not a WGS84 lon/lat{hint}")
            return None
        return (float(lon), float(lat))

    def ring(self, value: Any, place: str, field: str, *, closed: bool) -> tuple[LonLat, ...] | None:
        if not isinstance(value, list) or len(value) < 2:
            self.add(place, field, "expected a list of [lon, lat] positions")
            return None
        if len(value) > limits.MAX_RING_POINTS:
            self.add(place, field, f"{len(value)} positions, more than the limit of {limits.MAX_RING_POINTS}: "
                     "simplify the line")
            return None
        pts = [self.lonlat(v, place, f"{field}[{i}]") for i, v in enumerate(value)]
        if any(p is None for p in pts):
            return None
        out = tuple(p for p in pts if p is not None)
        if closed:
            if len(out) >= 2 and out[0] == out[-1]:
                out = out[:-1]
            if len(out) < 3:
                self.add(place, field, "a polygon ring needs at least 3 distinct positions")
                return None
        return out


def _place(feature_id: str | None, index: int) -> str:
    return f"feature '{feature_id}'" if feature_id else f"features[{index}]"


def _extra(props: dict[str, Any], kind: str) -> dict[str, Any]:
    return {k: v for k, v in props.items() if k not in _KNOWN_PROPS[kind]}


def _ref(r: _Reader, props: dict[str, Any], key: str, place: str) -> str | None:
    value = props.get(key)
    if not isinstance(value, str) or not value:
        r.add(place, f"properties.{key}", f"expected the id of a {'UAV' if key == 'uav' else 'target'}, got {value!r}")
        return None
    return value


def _motion(r: _Reader, value: Any, place: str) -> Motion:
    if value is None:
        return Motion()
    if not isinstance(value, dict):
        r.add(place, "properties.motion", f"expected an object like {{\"model\": \"static\"}}, got {value!r}")
        return Motion()
    model = value.get("model", "static")
    bad = validation.option_problem(model, MOTION_MODELS, place, "properties.motion.model", what="motion model")
    if bad is not None:
        r.problems.append(bad)
        return Motion()
    for key in value:
        if key not in ("model", "speed_mps", "area", "area_radius_m", "path"):
            r.add(place, f"properties.motion.{key}", "unknown motion setting; known: model, speed_mps, area, "
                  "area_radius_m, path")
    if model == "static":
        return Motion()
    speed = r.number(value, "speed_mps", place, default=None, prefix="properties.motion.")
    if speed is None:
        if "speed_mps" not in value:
            r.add(place, "properties.motion.speed_mps", f"a {model} target needs a positive speed_mps")
        speed = 1.0
    if model == "loop":
        path = r.ring(value.get("path"), place, "properties.motion.path", closed=False)
        if path is None or len(path) < 2:
            if path is not None:
                r.add(place, "properties.motion.path", "a loop needs at least 2 positions")
            return Motion(model="loop", speed_mps=speed, path=None)
        return Motion(model="loop", speed_mps=speed, path=path)
    area = None
    if value.get("area") is not None:
        area = r.ring(value.get("area"), place, "properties.motion.area", closed=True)
    radius = r.number(value, "area_radius_m", place, default=None, prefix="properties.motion.")
    if area is None and radius is None and value.get("area") is None:
        r.add(place, "properties.motion", "a random_waypoint target needs an 'area' ring or an 'area_radius_m'")
    return Motion(model="random_waypoint", speed_mps=speed, area=area, area_radius_m=radius)


def feature_from_dict(feat: Any, index: int, r: _Reader, uav_index: int = 0) -> Feature | None:
    """One feature, or None (with problems recorded) when it cannot be read."""
    if not isinstance(feat, dict) or feat.get("type") != "Feature":
        r.add(f"features[{index}]", "type", "expected a GeoJSON Feature object")
        return None
    props = feat.get("properties")
    if props is None:
        props = {}
    if not isinstance(props, dict):
        r.add(f"features[{index}]", "properties", "expected an object")
        return None
    fid = feat.get("id", props.get("id"))
    if isinstance(fid, (int, float)) and not isinstance(fid, bool):
        fid = str(fid)
    if not isinstance(fid, str) or not fid:
        r.add(f"features[{index}]", "id", "every feature needs a unique string id (e.g. \"t-1\")")
        fid = None
    place = _place(fid, index)
    kind: Any = props.get("kind")
    bad = validation.option_problem(kind, KINDS, place, "properties.kind", what="kind")
    if bad is not None:
        r.problems.append(bad)
        return None
    geom = feat.get("geometry")
    gtype = geom.get("type") if isinstance(geom, dict) else None
    coords = geom.get("coordinates") if isinstance(geom, dict) else None
    name = props.get("name", "")
    if not isinstance(name, str):
        r.add(place, "properties.name", "expected a string")
        name = ""
    fid = fid or f"#{index}"
    if kind in ("target", "uav"):
        if gtype != "Point":
            r.add(place, "geometry", f"a {kind} needs a Point geometry, got {gtype or geom!r}")
            return None
        pos = r.lonlat(coords, place, "geometry.coordinates")
        if pos is None:
            return None
        if kind == "target":
            priority = r.number(props, "priority", place, default=1.0)
            return Target(id=fid, position=pos, motion=_motion(r, props.get("motion"), place), name=name,
                          extra=_extra(props, kind), priority=1.0 if priority is None else priority)
        speed = r.number(props, "speed_mps", place, default=25.0)
        colour = props.get("colour", PALETTE[uav_index % len(PALETTE)])
        if not (isinstance(colour, str) and len(colour) == 7 and colour.startswith("#")
                and all(c in "0123456789abcdefABCDEF" for c in colour[1:])):
            r.add(place, "properties.colour", f"expected a colour like \"#e6194b\", got {colour!r}")
            colour = PALETTE[uav_index % len(PALETTE)]
        return Uav(id=fid, position=pos, speed_mps=25.0 if speed is None else speed,
                   altitude_m=r.number(props, "altitude_m", place, default=None),
                   perception_radius_m=r.number(props, "perception_radius_m", place, default=1000.0) or 0.0,
                   colour=colour.lower(), name=name, extra=_extra(props, kind))
    if kind in ("no_flight_zone", "danger_zone"):
        if gtype == "Point":
            centre = r.lonlat(coords, place, "geometry.coordinates")
            radius = r.number(props, "radius_m", place, default=None)
            if "radius_m" not in props:
                r.add(place, "properties.radius_m", "a circular zone (Point geometry) needs radius_m > 0 [m]")
            if centre is None or radius is None:
                return None
            return Zone(id=fid, kind=kind, centre=centre, radius_m=radius, name=name, extra=_extra(props, kind))
        if gtype == "Polygon":
            if not isinstance(coords, list) or not coords:
                r.add(place, "geometry.coordinates", "expected a list of rings")
                return None
            if len(coords) > 1:
                r.add(place, "geometry.coordinates", "zones with holes are not supported: split the polygon")
            ring = r.ring(coords[0], place, "geometry.coordinates[0]", closed=True)
            if ring is None:
                return None
            return Zone(id=fid, kind=kind, polygon=ring, name=name, extra=_extra(props, kind))
        r.add(place, "geometry", f"a zone is a Point with radius_m or a Polygon, got {gtype or geom!r}")
        return None
    uav = _ref(r, props, "uav", place)
    line = None
    if gtype == "LineString":
        line = r.ring(coords, place, "geometry.coordinates", closed=False)
    if kind == "no_flight_target":
        target = _ref(r, props, "target", place)
        if uav is None or target is None:
            return None
        return Constraint(id=fid, kind=kind, uav=uav, target=target, extra=_extra(props, kind))
    a, b = _ref(r, props, "from", place), _ref(r, props, "to", place)
    if uav is None or a is None or b is None:
        return None
    if a == b:
        r.add(place, "properties.to", f"a {kind} goes from one target to another; both are {a!r}")
    return Constraint(id=fid, kind=kind, uav=uav, from_target=a, to_target=b, line=line, extra=_extra(props, kind))


def _events(r: _Reader, value: Any, uav_count: int) -> tuple[Event, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        r.add("colmas.events", "", "expected a list of events like {\"at_s\": 7200, \"add\": {feature}}")
        return ()
    out = []
    for i, ev in enumerate(value):
        place = f"colmas.events[{i}]"
        if not isinstance(ev, dict):
            r.add(place, "", "expected an object")
            continue
        at = ev.get("at_s")
        bad = validation.range_problem(at, validation.PROPERTY_RANGES["event.at_s"], place, "at_s")
        if bad is not None or not isinstance(at, int | float):
            r.problems += [bad] if bad is not None else []
            continue
        actions = [k for k in ("add", "remove", "move") if k in ev]
        for k in ev:
            if k not in ("at_s", "add", "remove", "move"):
                r.add(place, k, f"unknown event key{suggest(k, ['at_s', 'add', 'remove', 'move'])}")
        if len(actions) != 1:
            r.add(place, "", "an event does exactly one of: add (a feature), remove (an id), move ({id, coordinates})")
            continue
        if "add" in ev:
            sub = _Reader()
            feat = feature_from_dict(ev["add"], i, sub, uav_count)
            r.problems += [Problem(f"{place}.add", p.field, f"{p.place}: {p.message}") for p in sub.problems]
            if feat is not None:
                out.append(Event(at_s=float(at), add=feat))
        elif "remove" in ev:
            if not isinstance(ev["remove"], str):
                r.add(place, "remove", "expected the id of the feature to remove")
                continue
            out.append(Event(at_s=float(at), remove=ev["remove"]))
        else:
            mv = ev["move"]
            if not isinstance(mv, dict) or not isinstance(mv.get("id"), str):
                r.add(place, "move", "expected {\"id\": \"t-1\", \"coordinates\": [lon, lat]}")
                continue
            pos = r.lonlat(mv.get("coordinates"), place, "move.coordinates")
            if pos is not None:
                out.append(Event(at_s=float(at), move=(mv["id"], pos)))
    return tuple(sorted(out, key=lambda e: e.at_s))


def _settings(r: _Reader, value: Any, uav_count: int, source: str | None) -> Settings:
    if value is None:
        return Settings()
    if not isinstance(value, dict):
        r.add("colmas", "", "expected an object with the scenario settings")
        return Settings()
    schema = value.get("schema", SCHEMA_VERSION)
    if schema != SCHEMA_VERSION:
        r.add("colmas", "schema", f"unknown schema version {schema!r}: this COLMAS reads version {SCHEMA_VERSION}; "
              "upgrade COLMAS or re-save the scenario with this version")
        raise ScenarioError(r.problems, source=source)
    settings = from_mapping(Settings, value, "colmas", r.problems, skip=("events", "terrain", "simulation", "learning",
                                                                           "preferences"))
    sections = {"terrain": TerrainSettings, "simulation": SimulationSettings, "learning": LearningSettings,
                "preferences": PreferenceSettings}
    parts: dict[str, Any] = {}
    for key, cls in sections.items():
        sub = value.get(key)
        if sub is None:
            continue
        if not isinstance(sub, dict):
            r.add("colmas", key, "expected an object")
            continue
        parts[key] = from_mapping(cls, sub, f"colmas.{key}", r.problems)
    return Settings(schema=settings.schema, name=settings.name, description=settings.description,
                    events=_events(r, value.get("events"), uav_count), **parts)


def scenario_from_dict(data: Any, *, base_dir: str | None = None, source: str | None = None) -> Scenario:
    """Build a scenario from parsed JSON; raises one ScenarioError listing every structural problem."""
    r = _Reader()
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        got = data.get("type") if isinstance(data, dict) else type(data).__name__
        r.add("top level", "type", f"expected a GeoJSON FeatureCollection, got {got!r}")
        raise ScenarioError(r.problems, source=source)
    feats = data.get("features")
    if not isinstance(feats, list):
        r.add("top level", "features", "expected a list of features")
        raise ScenarioError(r.problems, source=source)
    if validation.json_depth(data) > limits.MAX_JSON_DEPTH:
        r.add("top level", "", f"the JSON is nested more than {limits.MAX_JSON_DEPTH} levels deep; a scenario "
              "needs 6: remove the deeply nested values")
        raise ScenarioError(r.problems, source=source)
    events = data["colmas"].get("events") if isinstance(data.get("colmas"), dict) else None
    if len(feats) + (len(events) if isinstance(events, list) else 0) > limits.MAX_FEATURES:
        r.add("top level", "features", f"{len(feats)} features, more than the limit of {limits.MAX_FEATURES}: "
              "split the scenario")
        raise ScenarioError(r.problems, source=source)
    n_uav = sum(1 for f in feats if isinstance(f, dict) and isinstance(f.get("properties"), dict)
                and f["properties"].get("kind") == "uav")
    settings = _settings(r, data.get("colmas"), n_uav, source)
    groups: dict[type, list[Any]] = {Target: [], Uav: [], Zone: [], Constraint: []}
    seen: dict[str, int] = {}
    for i, feat in enumerate(feats):
        f = feature_from_dict(feat, i, r, uav_index=len(groups[Uav]))
        if f is None:
            continue
        if f.id in seen:
            r.add(_place(f.id, i), "id", f"duplicate id: features[{seen[f.id]}] has it too; ids must be unique")
            continue
        seen[f.id] = i
        groups[type(f)].append(f)
    scenario = Scenario(settings=settings, targets=tuple(groups[Target]), uavs=tuple(groups[Uav]),
                        zones=tuple(groups[Zone]), constraints=tuple(groups[Constraint]), base_dir=base_dir)
    # Features that failed to read still have their ids: naming them is not a second mistake.
    raw_ids = {str(f["id"]) for f in feats if isinstance(f, dict) and "id" in f}
    raw_ids |= {str(f["properties"]["id"]) for f in feats if isinstance(f, dict)
                and isinstance(f.get("properties"), dict) and "id" in f["properties"]}
    r.problems += validation.reference_problems(scenario, unread=raw_ids - scenario.ids())
    r.problems += validation.settings_problems(settings)
    r.problems += validation.event_problems(settings.events)
    for f in scenario.features:
        r.problems += validation.feature_problems(f, _place(f.id, seen[f.id]))
    if r.problems:
        raise ScenarioError(r.problems, source=source)
    return scenario


def parse_scenario(text: str | bytes, *, base_dir: str | None = None, source: str = "scenario") -> Scenario:
    """Parse GeoJSON text (e.g. an upload)."""
    if len(text) > limits.MAX_SCENARIO_BYTES:
        raise ScenarioError(Problem("file", "", f"{len(text):,} bytes, more than the limit of "
                                    f"{limits.MAX_SCENARIO_BYTES:,} for a scenario"), source=source)
    try:
        data = json.loads(text)
    except RecursionError:
        raise ScenarioError(Problem("file", "", f"the JSON is nested too deeply to read (a scenario needs 6 levels, "
                                    f"at most {limits.MAX_JSON_DEPTH} are accepted)"), source=source) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        where = f"line {exc.lineno}, column {exc.colno}" if isinstance(exc, json.JSONDecodeError) else "encoding"
        raise ScenarioError(Problem("file", where, f"not valid JSON: {exc.msg if isinstance(exc, json.JSONDecodeError) else exc}"),
                            source=source) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ScenarioError(Problem("file", "", f"not usable JSON: {exc}"), source=source) from None
    return scenario_from_dict(data, base_dir=base_dir, source=source)


def read_scenario(path: str | os.PathLike[str]) -> Scenario:
    p = Path(path)
    try:
        info = p.stat()
        if not stat.S_ISREG(info.st_mode):  # a FIFO or /dev/zero would block or never end
            what = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file (a device, pipe or socket)"
            raise ScenarioError(Problem(str(p), "", f"{what}: give the path of a scenario file"), source=str(p))
        size = info.st_size
        if size > limits.MAX_SCENARIO_BYTES:
            raise ScenarioError(Problem(str(p), "", f"{size:,} bytes, more than the limit of "
                                        f"{limits.MAX_SCENARIO_BYTES:,} for a scenario"), source=str(p))
        text = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(Problem(str(p), "", f"cannot read the file: {exc.strerror or exc}"), source=str(p)) from None
    return parse_scenario(text, base_dir=str(p.resolve().parent), source=str(p))


def _point(pos: LonLat) -> dict[str, Any]:
    return {"type": "Point", "coordinates": [pos[0], pos[1]]}


def feature_to_dict(f: Feature) -> dict[str, Any]:
    props: dict[str, Any]
    geom: dict[str, Any] | None
    if isinstance(f, Target):
        props = {"kind": "target"}
        if f.name:
            props["name"] = f.name
        if f.priority != 1.0:
            props["priority"] = f.priority
        m = f.motion
        if m.model == "static":
            props["motion"] = {"model": "static"}
        else:
            motion: dict[str, Any] = {"model": m.model, "speed_mps": m.speed_mps}
            if m.area is not None:
                motion["area"] = [list(p) for p in (*m.area, m.area[0])]
            if m.area_radius_m is not None:
                motion["area_radius_m"] = m.area_radius_m
            if m.path is not None:
                motion["path"] = [list(p) for p in m.path]
            props["motion"] = motion
        geom = _point(f.position)
    elif isinstance(f, Uav):
        props = {"kind": "uav", "speed_mps": f.speed_mps, "perception_radius_m": f.perception_radius_m,
                 "colour": f.colour}
        if f.altitude_m is not None:
            props["altitude_m"] = f.altitude_m
        if f.name:
            props["name"] = f.name
        geom = _point(f.position)
    elif isinstance(f, Zone):
        props = {"kind": f.kind}
        if f.name:
            props["name"] = f.name
        if f.polygon is None:
            assert f.centre is not None and f.radius_m is not None
            props["radius_m"] = f.radius_m
            geom = _point(f.centre)
        else:
            geom = {"type": "Polygon", "coordinates": [[list(p) for p in (*f.polygon, f.polygon[0])]]}
    else:
        props = {"kind": f.kind, "uav": f.uav}
        if f.kind == "no_flight_target":
            props["target"] = f.target
        else:
            props["from"], props["to"] = f.from_target, f.to_target
        geom = {"type": "LineString", "coordinates": [list(p) for p in f.line]} if f.line else None
    props.update(f.extra)
    return {"type": "Feature", "id": f.id, "geometry": geom, "properties": props}


def scenario_to_dict(s: Scenario) -> dict[str, Any]:
    settings = to_mapping(s.settings, skip=("events",))
    events = []
    for ev in s.settings.events:
        if ev.add is not None:
            events.append({"at_s": ev.at_s, "add": feature_to_dict(ev.add)})
        elif ev.remove is not None:
            events.append({"at_s": ev.at_s, "remove": ev.remove})
        elif ev.move is not None:
            events.append({"at_s": ev.at_s, "move": {"id": ev.move[0], "coordinates": list(ev.move[1])}})
    settings["events"] = events
    return {"type": "FeatureCollection", "colmas": settings, "features": [feature_to_dict(f) for f in s.features]}


def dumps_scenario(s: Scenario) -> str:
    return json.dumps(scenario_to_dict(s), indent=1)


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> None:
    """Write JSON atomically (see :func:`~colmas_app.scenario.atomic.write_text_atomic`); non-finite
    numbers are refused before anything is written."""
    try:
        text = json.dumps(data, indent=1, allow_nan=False)
    except ValueError as exc:
        raise ColmasError(f"cannot write {path}: {exc} (a value is NaN or infinite; nothing was written)") from None
    write_text_atomic(path, text + "\n")


def write_scenario(s: Scenario, path: str | os.PathLike[str]) -> None:
    write_json_atomic(path, scenario_to_dict(s))
