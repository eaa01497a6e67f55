"""Every range and option check of a scenario's settings and feature properties, in one place.

The reader (:mod:`colmas_app.scenario.geojson_io`, :mod:`colmas_app.scenario.settings_io`) checks
*shapes* (an object where an object belongs, a number where a number belongs) and calls this module for
*values*; the world checks geometry against the terrain (:meth:`colmas_app.world.world.World.geometry_problems`);
the policies keep internal asserts only. Option lists come from the ``Literal`` types of
:mod:`colmas_app.scenario.model` (``typing.get_args``), never from a copy. Resource limits (file bytes,
features, DEM cells) are in :mod:`colmas_app.limits`. Every function returns :class:`Problem` s, so a
file with ten mistakes gets ten lines in one :class:`~colmas_app.errors.ScenarioError`.

Every number must be finite (JSON ``NaN`` / ``Infinity`` and ``1e400`` are refused) and lie in its range:

| setting or property | range | why this bound |
|---|---|---|
| ``simulation.seed`` | integer in [0, 2⁶³ − 1] | numpy's SeedSequence takes non-negative integers |
| ``simulation.horizon_s`` | (0, 10⁹] s | 30 simulated years |
| ``simulation.altitude_m`` | [−500, 20 000] m AMSL | Dead Sea shore to the top of any UAV's ceiling |
| ``simulation.visit_radius_m`` | (0, 10 000] m | a target is a place, not a region |
| ``simulation.dt_s`` | [0.01, 3 600] s | smaller steps make a moving-target run endless |
| ``simulation.warmup_fraction`` | [0, 1) | some of the run must be steady state |
| ``terrain.cell_m`` | [0.5, 10 000] m | below 0.5 m a 4 000-cell raster covers 2 km only |
| ``learning.strategy`` | one of ``Strategy`` | |
| ``learning.actions`` | integer in [1, 100] | candidates per decision |
| ``learning.alpha`` | (0, 1] | learning rate |
| ``learning.gamma`` | [0, 1) | discount; 1 makes the paper's values diverge |
| ``learning.initial_q`` | [−10⁶, 10⁶] | |
| ``learning.pattern_window`` | integer in [2, 10 000] | a pattern needs 2 actions; the window is kept per UAV |
| ``learning.stable_decisions`` | integer in [0, 10⁷] | |
| ``learning.exploration.temperature``, ``min_temperature`` | (0, 10⁶] | softmax divides by it |
| ``learning.exploration.epsilon``, ``min_epsilon`` | [0, 1] | a probability |
| ``learning.exploration.decay`` | (0, 1] | multiplicative, per decision |
| UAV ``speed_mps`` | (0, 340] m/s | the speed of sound |
| UAV ``altitude_m`` | [−500, 20 000] m AMSL | as ``simulation.altitude_m`` |
| UAV ``perception_radius_m`` | [0, 100 000] m | |
| zone ``radius_m`` | (0, 100 000] m | a 100 km circle still fits a UTM zone |
| target ``motion.speed_mps`` | (0, 340] m/s | |
| target ``motion.area_radius_m`` | (0, 100 000] m | clipped to the terrain by the world |
| event ``at_s`` | [0, 10⁹] s | as ``horizon_s`` |
| target ``priority`` | (0, 10⁶] | a relative weight of the ``weighted`` objective |
| ``preferences.*`` | ``PREFERENCE_WEIGHT_RANGE`` = [0, 100] | relative weights of normalised features |

Structure checked here too: a polygon ring that crosses itself is repaired with shapely's
``make_valid`` when that gives one polygon (a spike, a repeated corner) and refused when it splits into
several (a bow tie: draw it as separate zones) or has no area; a constraint's ``uav`` must be a UAV
(not a target); a team needs a UAV and a target, and every UAV some target it may visit.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, fields
from typing import Any, get_args

import shapely
from shapely.geometry import Polygon

from colmas_app import limits
from colmas_app.errors import Problem
from colmas_app.scenario.model import (
    PREFERENCE_WEIGHT_RANGE,
    ConstraintKind,
    Event,
    ExplorationRule,
    Feature,
    LearnerDesign,
    LonLat,
    Motion,
    MotionModel,
    Navigation,
    PreferenceSettings,
    Scenario,
    Settings,
    Strategy,
    Target,
    Uav,
    Zone,
    ZoneKind,
)

__all__ = [
    "KINDS", "MOTION_MODELS", "STRATEGIES", "OPTIONS", "Range", "SETTING_RANGES", "PROPERTY_RANGES",
    "suggest", "option_problem", "number_problem", "range_problem", "settings_problems", "feature_problems",
    "event_problems", "reference_problems", "team_problems", "ring_problem", "json_depth",
]

KINDS: tuple[str, ...] = ("target", "uav", *get_args(ZoneKind), *get_args(ConstraintKind))
"""Every feature ``kind``."""
MOTION_MODELS: tuple[str, ...] = get_args(MotionModel)
STRATEGIES: tuple[str, ...] = get_args(Strategy)
OPTIONS: dict[str, tuple[str, ...]] = {
    "simulation.navigation": get_args(Navigation),
    "learning.strategy": STRATEGIES,
    "learning.learner": get_args(LearnerDesign),
    "learning.exploration.rule": get_args(ExplorationRule),
    "motion.model": MOTION_MODELS,
    "kind": KINDS,
}
"""Every option list, from the model's ``Literal`` types."""


@dataclass(frozen=True)
class Range:
    """An interval of accepted values, with its unit, for the messages."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    """``low`` itself is refused (``> low``)."""
    high_open: bool = False
    """``high`` itself is refused (``< high``)."""
    integer: bool = False

    def admits(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        fmt = "d" if self.integer else "g"
        lo = f"> {self.low:{fmt}}" if self.low_open else f">= {self.low:{fmt}}"
        hi = f"< {self.high:{fmt}}" if self.high_open else f"<= {self.high:{fmt}}"
        return f"{'an integer ' if self.integer else ''}{lo} and {hi}{unit}"


_ALTITUDE = Range(-500.0, 20_000.0, "m")
_SPEED = Range(0.0, 340.0, "m/s", low_open=True)
_FAR = Range(0.0, 100_000.0, "m", low_open=True)
_TIME = Range(0.0, 1e9, "s")
_PROBABILITY = Range(0.0, 1.0)
_TEMPERATURE = Range(0.0, 1e6, low_open=True)

SETTING_RANGES: dict[str, Range] = {
    "simulation.seed": Range(0, 2**63 - 1, integer=True),
    "simulation.horizon_s": Range(0.0, 1e9, "s", low_open=True),
    "simulation.altitude_m": _ALTITUDE,
    "simulation.visit_radius_m": Range(0.0, 10_000.0, "m", low_open=True),
    "simulation.dt_s": Range(0.01, 3600.0, "s"),
    "simulation.warmup_fraction": Range(0.0, 1.0, high_open=True),
    "terrain.cell_m": Range(0.5, 10_000.0, "m"),
    "learning.actions": Range(1, 100, integer=True),
    "learning.alpha": Range(0.0, 1.0, low_open=True),
    "learning.gamma": Range(0.0, 1.0, high_open=True),
    "learning.initial_q": Range(-1e6, 1e6),
    "learning.pattern_window": Range(2, 10_000, integer=True),
    "learning.stable_decisions": Range(0, 10_000_000, integer=True),
    "learning.exploration.temperature": _TEMPERATURE,
    "learning.exploration.min_temperature": _TEMPERATURE,
    "learning.exploration.epsilon": _PROBABILITY,
    "learning.exploration.min_epsilon": _PROBABILITY,
    "learning.exploration.decay": Range(0.0, 1.0, low_open=True),
    **{f"preferences.{f.name}": Range(*PREFERENCE_WEIGHT_RANGE) for f in fields(PreferenceSettings)},
}
"""Range of every numeric setting, by its path under the ``colmas`` member."""

PROPERTY_RANGES: dict[str, Range] = {
    "uav.speed_mps": _SPEED,
    "uav.altitude_m": _ALTITUDE,
    "uav.perception_radius_m": Range(0.0, 100_000.0, "m"),
    "zone.radius_m": _FAR,
    "motion.speed_mps": _SPEED,
    "motion.area_radius_m": _FAR,
    "event.at_s": _TIME,
    "target.priority": Range(0.0, 1e6, low_open=True),
}
"""Range of every numeric feature property and event field."""


MIN_AREA_M2 = 100.0
"""Smallest area [m²] of a polygon zone or random-waypoint ring, measured in lon/lat scaled to metres (pieces
below it count as no area; the scaling is exact to a few m² per km of ring, hence 10 m × 10 m)."""
_M_PER_DEG = 111_320.0
"""Metres per degree of latitude (and of longitude at the equator), for that area test."""


def suggest(word: str, options: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` when a close option exists, else ``""``."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def option_problem(value: Any, options: Sequence[Any], place: str, field: str, *, what: str = "") -> Problem | None:
    """A problem when ``value`` is not one of ``options``."""
    if isinstance(value, str | int | float | bool | type(None)) and value in options:
        return None
    hint = suggest(value, [str(o) for o in options]) if isinstance(value, str) else ""
    label = f"unknown {what} " if what else "expected one of the options, got "
    return Problem(place, field, f"{label}{_short(value)}{hint}; use one of {', '.join(repr(o) for o in options)}")


def number_problem(value: Any, place: str, field: str) -> Problem | None:
    """A problem when ``value`` is not a finite JSON number (booleans are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return Problem(place, field, f"expected a number, got {_short(value)}")
    if (isinstance(value, float) and not math.isfinite(value)) or (isinstance(value, int) and abs(value) > 1e308):
        return Problem(place, field, f"expected a finite number, got {_short(value)}")
    return None


def range_problem(value: Any, rng: Range, place: str, field: str) -> Problem | None:
    """A problem when ``value`` is not a finite number inside ``rng``."""
    bad = number_problem(value, place, field)
    if bad is not None:
        return bad
    if (rng.integer and not float(value).is_integer()) or not rng.admits(value):
        return Problem(place, field, f"must be {rng.text()}, got {value:g}"
                       if isinstance(value, float) else f"must be {rng.text()}, got {value}")
    return None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _get(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def settings_problems(settings: Settings) -> list[Problem]:
    """Every setting outside its range (``SETTING_RANGES``), and an unknown strategy."""
    out: list[Problem] = []
    for path, rng in SETTING_RANGES.items():
        value = _get(settings, path)
        if value is None:  # optional settings (altitude_m, cell_m): None means "automatic"
            continue
        section, _, name = path.rpartition(".")
        p = range_problem(value, rng, f"colmas.{section}", name)
        if p is not None:
            out.append(p)
    p = option_problem(settings.learning.strategy, STRATEGIES, "colmas.learning", "strategy", what="strategy")
    if p is not None:
        out.append(p)
    if len(settings.events) > limits.MAX_EVENTS:
        out.append(Problem("colmas.events", "", f"{len(settings.events)} events, more than the limit of "
                                                f"{limits.MAX_EVENTS}: merge or drop some"))
    return out


def _prop(out: list[Problem], value: Any, key: str, place: str, field: str) -> None:
    if value is not None:
        p = range_problem(value, PROPERTY_RANGES[key], place, field)
        if p is not None:
            out.append(p)


def ring_problem(ring: Sequence[LonLat], place: str, field: str) -> tuple[Problem | None, bool]:
    """(problem, repaired) for a polygon ring in lon/lat: refused when it has no area or crosses itself
    into several pieces; ``repaired`` when ``make_valid`` turned it into one valid polygon."""
    if len(ring) > limits.MAX_RING_POINTS:
        return Problem(place, field, f"{len(ring)} positions, more than the limit of {limits.MAX_RING_POINTS}: "
                                     "simplify the ring"), False
    poly = Polygon(ring)
    lat = math.radians(max(-89.0, min(89.0, poly.centroid.y))) if not poly.is_empty else 0.0
    min_area = MIN_AREA_M2 / (_M_PER_DEG**2 * math.cos(lat))  # in square degrees there
    if poly.is_valid and poly.area >= min_area:
        return None, False
    fixed = shapely.make_valid(poly)
    parts = [g for g in shapely.get_parts(fixed) if g.geom_type == "Polygon" and g.area >= min_area]
    if not parts:
        return Problem(place, field, f"the ring encloses no area (less than {MIN_AREA_M2:g} m²: its positions are "
                                     "repeated or on one line): draw at least 3 corners that are not aligned"), False
    if len(parts) > 1:
        return Problem(place, field, f"the ring crosses itself ({shapely.is_valid_reason(poly)}) and splits into "
                                     f"{len(parts)} pieces: redraw it without crossing edges, or draw one zone "
                                     "per piece"), False
    return None, True


def _motion_problems(m: Motion, place: str) -> list[Problem]:
    out: list[Problem] = []
    if m.model == "static":
        return out
    _prop(out, m.speed_mps, "motion.speed_mps", place, "properties.motion.speed_mps")
    _prop(out, m.area_radius_m, "motion.area_radius_m", place, "properties.motion.area_radius_m")
    if m.area is not None:
        p, _ = ring_problem(m.area, place, "properties.motion.area")
        if p is not None:
            out.append(p)
    if m.path is not None:
        if len(m.path) > limits.MAX_RING_POINTS:
            out.append(Problem(place, "properties.motion.path", f"more than {limits.MAX_RING_POINTS} positions"))
        elif len(set(m.path)) < 2:
            out.append(Problem(place, "properties.motion.path", "a loop needs at least 2 distinct positions"))
    return out


def feature_problems(f: Feature, place: str) -> list[Problem]:
    """Every property of one feature outside its range, and a polygon that cannot be a zone."""
    out: list[Problem] = []
    if isinstance(f, Uav):
        _prop(out, f.speed_mps, "uav.speed_mps", place, "properties.speed_mps")
        _prop(out, f.altitude_m, "uav.altitude_m", place, "properties.altitude_m")
        _prop(out, f.perception_radius_m, "uav.perception_radius_m", place, "properties.perception_radius_m")
    elif isinstance(f, Target):
        _prop(out, f.priority, "target.priority", place, "properties.priority")
        out += _motion_problems(f.motion, place)
    elif isinstance(f, Zone):
        _prop(out, f.radius_m, "zone.radius_m", place, "properties.radius_m")
        if f.polygon is not None:
            p, _ = ring_problem(f.polygon, place, "geometry.coordinates[0]")
            if p is not None:
                out.append(p)
    return out


def event_problems(events: Sequence[Event]) -> list[Problem]:
    """Event times outside their range and added features with bad properties."""
    out: list[Problem] = []
    for i, ev in enumerate(events):
        place = f"colmas.events[{i}]"
        _prop(out, ev.at_s, "event.at_s", place, "at_s")
        if ev.add is not None:
            out += [Problem(f"{place}.add", p.field, f"{p.place}: {p.message}")
                    for p in feature_problems(ev.add, f"feature '{ev.add.id}'")]
    return out


def reference_problems(scenario: Scenario, *, unread: AbstractSet[str] = frozenset()) -> list[Problem]:
    """Constraints and events that name UAVs or targets the scenario does not have (or of the wrong kind).

    ``unread`` holds ids of features that failed to read: naming them is not a second mistake.
    """
    problems = []
    targets = {t.id for t in scenario.targets}
    uavs = {u.id for u in scenario.uavs}
    for c in scenario.constraints:
        place = f"feature '{c.id}'"
        if c.uav not in uavs and c.uav not in unread:
            what = f": {c.uav!r} is a target, not a UAV" if c.uav in targets else suggest(c.uav, uavs)
            problems.append(Problem(place, "properties.uav", f"no UAV has id {c.uav!r}{what}"))
        for key, ref in (("from", c.from_target), ("to", c.to_target), ("target", c.target)):
            if ref is not None and ref not in targets and ref not in unread:
                what = f": {ref!r} is a UAV, not a target" if ref in uavs else suggest(ref, targets)
                problems.append(Problem(place, f"properties.{key}", f"no target has id {ref!r}{what}"))
    known = scenario.ids()
    for i, ev in enumerate(scenario.settings.events):
        known |= {ev.add.id} if ev.add is not None else set()
        ref = ev.remove or (ev.move[0] if ev.move else None)
        if ref is not None and ref not in known and ref not in unread:
            problems.append(Problem(f"colmas.events[{i}]", "remove" if ev.remove else "move.id",
                                    f"no feature has id {ref!r}{suggest(ref, known)}"))
    return problems


def team_problems(scenario: Scenario) -> list[Problem]:
    """What makes a scenario impossible to run: no UAV, no target, a UAV forbidden every target."""
    out: list[Problem] = []
    if not scenario.uavs:
        out.append(Problem("features", "", "the scenario has no UAV: add a feature with \"kind\": \"uav\""))
    if not scenario.targets:
        out.append(Problem("features", "", "the scenario has no target: add a feature with \"kind\": \"target\""))
    targets = {t.id for t in scenario.targets}
    forbidden: dict[str, set[str]] = {}
    for c in scenario.constraints:
        if c.kind == "no_flight_target" and c.target is not None:
            forbidden.setdefault(c.uav, set()).add(c.target)
    for u in scenario.uavs:
        if targets and targets <= forbidden.get(u.id, set()):
            out.append(Problem(f"feature '{u.id}'", "", "no_flight_target constraints forbid this UAV every target: "
                                                        "remove one of them or remove the UAV"))
    return out


def json_depth(data: Any) -> int:
    """Nesting depth of parsed JSON (0 for a scalar), without recursion, stopping past ``MAX_JSON_DEPTH``."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Iterable[Any] = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, depth)
        if deepest > limits.MAX_JSON_DEPTH:
            break
        stack.extend((c, depth + 1) for c in children if isinstance(c, dict | list))
    return deepest
