"""Hypothesis strategies that mutate a valid scenario, and the oracle every mutant must satisfy.

A mutant is the shared base scenario (:mod:`tests.scenario.hostile`, plus moving targets, a polygon zone,
constraints and an event so every part of the format is present) with one to four mutations: a value
anywhere in the document replaced (wrong type, NaN, ±inf, huge or tiny numbers, negative, zero, huge
integers, long strings, nesting), a key deleted or added, geometry broken (positions swapped, off the map,
co-located, rings crossed or flattened), references pointed at the wrong feature, and the bytes encoded
oddly (UTF-16, a BOM, Latin-1, truncated). The oracle (:func:`check`): reading and validating either
raises :class:`ScenarioError` or gives a scenario whose short run (the engine to ``run_s``, its idleness
summary, the solution GeoJSON) completes and serialises as strict JSON. Anything else (another exception, a stall) is a bug. Used by
``tests/scenario/test_fuzz.py`` (derandomized, in CI) and ``benchmarks/bench_fuzz.py`` (many more).
"""

from __future__ import annotations

import contextlib
import copy
import json
import re
from collections import Counter
from typing import Any

from hypothesis import strategies as st

from colmas_app.errors import ScenarioError
from tests.conftest import lonlat, point_feature
from tests.scenario.hostile import BASE

__all__ = ["FUZZ_BASE", "mutants", "check", "Outcome"]

RUN_S = 2000.0
"""Simulated seconds of the short run of each accepted mutant (the benchmark's; the test suite runs 400 s,
which still passes both events, to stay under a minute on a loaded machine)."""


def _fuzz_base() -> dict[str, Any]:
    doc = copy.deepcopy(BASE)
    feats = doc["features"]
    feats[1]["properties"]["motion"] = {"model": "loop", "speed_mps": 4,
                                        "path": [lonlat(2000, -2500), lonlat(2500, -1500), lonlat(1500, -1500)]}
    feats[2]["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 3, "area_radius_m": 400}
    ring = [lonlat(-3000, 500), lonlat(-2500, 500), lonlat(-2500, 1000), lonlat(-3000, 1000)]
    feats.append({"type": "Feature", "id": "dz-2", "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
                  "properties": {"kind": "danger_zone"}})
    feats.append({"type": "Feature", "id": "c-1", "geometry": None,
                  "properties": {"kind": "no_flight_target", "uav": "u-2", "target": "t-1"}})
    feats.append({"type": "Feature", "id": "c-2", "geometry": None,
                  "properties": {"kind": "desired_path", "uav": "u-1", "from": "t-4", "to": "t-1"}})
    doc["colmas"]["learning"] = {"strategy": "qlearning", "actions": 3, "alpha": 0.1, "gamma": 0.9,
                                 "pattern_window": 100, "stable_decisions": 200,
                                 "exploration": {"rule": "softmax", "temperature": 1.0, "decay": 0.999}}
    doc["colmas"]["simulation"].update({"visit_radius_m": 50.0, "dt_s": 50.0, "warmup_fraction": 0.5})
    doc["colmas"]["events"] = [{"at_s": 100, "add": point_feature("nfz-9", "no_flight_zone", 0, 2000, radius_m=300)},
                               {"at_s": 250, "move": {"id": "t-4", "coordinates": lonlat(-2200, 2200)}}]
    return doc


FUZZ_BASE = _fuzz_base()

_NUMBERS = [0, -1, 1, -0.0, 2, 1e-300, 1e12, 1e308, -1e308, float("nan"), float("inf"), float("-inf"),
            10**30, 2**63, -(2**63), 0.5, 3.7]
_ODD = [None, True, False, "", "x" * 10_000, "t-1", "u-1", "nfz-1", "💥", [], {}, [[[[[]]]]], {"a": {"b": {}}},
        [0, 0], [1e308, 1e308], [-200, 100], [[0, 0], [0, 0]]]


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and indices) to a value in the document."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


BASE_PATHS = _paths(FUZZ_BASE)


def _parent(doc: Any, path: tuple[Any, ...]) -> tuple[Any, Any]:
    node = doc
    for part in path[:-1]:
        node = node[part]
    return node, path[-1]


@st.composite
def _replace_value(draw: st.DrawFn, doc: Any) -> None:
    path = draw(st.sampled_from(BASE_PATHS))
    try:
        node, key = _parent(doc, path)
        node[key]  # noqa: B018 - an earlier mutation may have removed it
    except (KeyError, IndexError, TypeError):
        return
    value = draw(st.one_of(st.sampled_from(_NUMBERS), st.sampled_from(_ODD),
                           st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**6), 10**6),
                           st.text(max_size=8)))
    node[key] = value


@st.composite
def _delete_or_add_key(draw: st.DrawFn, doc: Any) -> None:
    path = draw(st.sampled_from(BASE_PATHS))
    try:
        node, key = _parent(doc, path)
        if draw(st.booleans()):
            del node[key]
        elif isinstance(node, dict):
            node[draw(st.sampled_from(["radius_m", "speed_mps", "motion", "kind", "uav", "target", "id", "zz"]))] = \
                draw(st.sampled_from(_NUMBERS + _ODD))
    except (KeyError, IndexError, TypeError):
        return


def _features(doc: Any) -> list[Any]:
    feats = doc.get("features") if isinstance(doc, dict) else None
    return [f for f in feats if isinstance(f, dict)] if isinstance(feats, list) else []


@st.composite
def _geometry(draw: st.DrawFn, doc: Any) -> None:
    feats = [f for f in _features(doc) if isinstance(f.get("geometry"), dict)]
    if not feats:
        return
    f = draw(st.sampled_from(feats))
    geom = f["geometry"]
    how = draw(st.sampled_from(["swap", "origin", "colocate", "flatten", "bowtie", "far", "huge-ring", "jitter"]))
    points = [g["geometry"]["coordinates"] for g in feats if g["geometry"].get("type") == "Point"]
    if how == "swap" and geom.get("type") == "Point" and isinstance(geom.get("coordinates"), list):
        geom["coordinates"] = list(reversed(geom["coordinates"]))
    elif how == "origin":
        geom["coordinates"] = [0, 0]
    elif how == "colocate" and points:
        geom["type"], geom["coordinates"] = "Point", copy.deepcopy(draw(st.sampled_from(points)))
    elif how == "flatten":
        p = lonlat(100, 100)
        geom["type"], geom["coordinates"] = "Polygon", [[p, p, p, p]]
    elif how == "bowtie":
        a, b, c, d = lonlat(-500, 1500), lonlat(500, 2500), lonlat(500, 1500), lonlat(-500, 2500)
        geom["type"], geom["coordinates"] = "Polygon", [[a, b, c, d, a]]
    elif how == "far":
        geom["type"], geom["coordinates"] = "Point", [draw(st.floats(-180, 180)), draw(st.floats(-90, 90))]
    elif how == "huge-ring":
        geom["type"] = "Polygon"
        geom["coordinates"] = [[lonlat(x, y) for x, y in [(-9e3, -9e3), (9e3, -9e3), (9e3, 9e3), (-9e3, 9e3), (-9e3, -9e3)]]]
    elif how == "jitter":
        dx, dy = draw(st.floats(-30, 30)), draw(st.floats(-30, 30))
        geom["type"], geom["coordinates"] = "Point", lonlat(-2000 + dx, -2000 + dy)  # near t-1, or just beyond


@st.composite
def _reference(draw: st.DrawFn, doc: Any) -> None:
    feats = _features(doc)
    ids = [f.get("id") for f in feats] + ["nope", "", None, 7]
    cons = [f for f in feats if isinstance(f.get("properties"), dict)
            and f["properties"].get("kind") in ("no_flight_target", "desired_path", "no_flight_path")]
    if cons:
        c = draw(st.sampled_from(cons))
        c["properties"][draw(st.sampled_from(["uav", "target", "from", "to"]))] = draw(st.sampled_from(ids))
    if feats and draw(st.booleans()):
        draw(st.sampled_from(feats))["id"] = draw(st.sampled_from(ids))


@st.composite
def _settings(draw: st.DrawFn, doc: Any) -> None:
    colmas = doc.get("colmas") if isinstance(doc, dict) else None
    if not isinstance(colmas, dict):
        return
    section = draw(st.sampled_from(["simulation", "learning", "terrain", "learning.exploration"]))
    node: Any = colmas
    for part in section.split("."):
        if not isinstance(node, dict):
            return
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        return
    keys = {"simulation": ["seed", "horizon_s", "altitude_m", "visit_radius_m", "dt_s", "warmup_fraction",
                           "navigation"],
            "learning": ["strategy", "learner", "actions", "alpha", "gamma", "initial_q", "pattern_window",
                         "stable_decisions"],
            "terrain": ["dem", "cell_m"],
            "learning.exploration": ["rule", "temperature", "min_temperature", "epsilon", "min_epsilon", "decay"]}
    node[draw(st.sampled_from(keys[section]))] = draw(st.one_of(
        st.sampled_from(_NUMBERS), st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 10**13),
        st.sampled_from(["softmax", "greedy", "epsilon_greedy", "reactive", "cyclic", "paper", "bogus", "x.tif"])))


@st.composite
def _nesting(draw: st.DrawFn, doc: Any) -> None:
    feats = _features(doc)
    if feats and isinstance(feats[0].get("properties"), dict):
        # json.dumps cannot write 2 000 levels either: a placeholder the text is spliced into (see mutants)
        feats[0]["properties"]["deep"] = f"{_DEEP}{draw(st.sampled_from([10, 70, 2000, 100_000]))}"


@st.composite
def _nudge(draw: st.DrawFn, doc: Any) -> None:
    """A number scaled by 0.5-2 or shifted a little: often still valid, so accepted mutants run too."""
    numeric = [p for p in BASE_PATHS if isinstance(p[-1], str) and p[-1] != "schema"
               and isinstance(_value(FUZZ_BASE, p), int | float) and not isinstance(_value(FUZZ_BASE, p), bool)]
    node, key = _parent(doc, draw(st.sampled_from(numeric)))
    if isinstance(node[key], int | float) and not isinstance(node[key], bool):
        node[key] = node[key] * draw(st.floats(0.5, 2.0)) + draw(st.sampled_from([0, 0, 1e-4, -1e-4]))


def _value(doc: Any, path: tuple[Any, ...]) -> Any:
    node, key = _parent(doc, path)
    return node[key]


_DEEP = "__nested_lists__"

MUTATIONS = [_replace_value, _delete_or_add_key, _geometry, _reference, _settings, _nesting, _nudge, _nudge, _nudge]


@st.composite
def mutants(draw: st.DrawFn) -> bytes:
    """The bytes of a mutated scenario file."""
    doc = copy.deepcopy(FUZZ_BASE)
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 3, 4]))):
        # an earlier mutation may have left nothing for this one to change
        with contextlib.suppress(KeyError, IndexError, TypeError, AttributeError, ValueError):
            draw(draw(st.sampled_from(MUTATIONS))(doc))
    text = re.sub(f'"{_DEEP}(\\d+)"', lambda m: "[" * int(m.group(1)) + "]" * int(m.group(1)), json.dumps(doc))
    encoding = draw(st.sampled_from(["utf-8"] * 6 + ["utf-16", "utf-8-sig", "latin-1", "truncated"]))
    if encoding == "truncated":
        return text.encode()[: draw(st.integers(0, max(0, len(text) - 1)))]
    return (text.replace("hostile", "hostilé") if encoding == "latin-1" else text).encode(encoding)


class Outcome(Counter[str]):
    """Counts of outcomes: ``refused`` (ScenarioError), ``ran`` (validated, ran and serialised)."""


def check(data: bytes, base_dir: str, *, run_s: float = RUN_S) -> str:
    """The oracle: ``"refused"`` or ``"ran"``; any other exception propagates (a bug)."""
    from colmas_app.engine.engine import Engine
    from colmas_app.export.solution import solution_geojson
    from colmas_app.policies.registry import make_policy
    from colmas_app.scenario import parse_scenario
    from colmas_app.world.load import build_world

    try:
        scenario = parse_scenario(data, base_dir=base_dir, source="mutant")
        world = build_world(scenario)
    except ScenarioError:
        return "refused"
    strategy = scenario.settings.learning.strategy
    # one Engine.run to the end (run_headless's 200 progress chunks would step moving targets in 2 s bites)
    engine = Engine(world, make_policy(strategy, scenario.settings.learning))
    engine.run(run_s)
    engine.ledger.summary(engine.time_s, steady_from_s=scenario.settings.simulation.warmup_fraction * engine.time_s)
    json.dumps(solution_geojson(engine, world.terrain, strategy=strategy), allow_nan=False)
    return "ran"
