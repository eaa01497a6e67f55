"""The weighted planner (inner solver) and expert solutions read from solution GeoJSON."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from colmas_app.errors import ScenarioError
from colmas_app.evaluation.features import FEATURE_NAMES, solution_features
from colmas_app.preferences.candidates import PreferenceContext, generate
from colmas_app.preferences.expert import expert_from_document, read_expert, solution_document
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.recovery import PROFILES, profile_weights
from colmas_app.scenario.geojson_io import dumps_scenario, parse_scenario, scenario_from_dict
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.load import build_world


@pytest.fixture(scope="module")
def layout() -> PreferenceContext:
    return PreferenceContext(build_world(random_layout(11, targets=10, uavs=3)))


def test_planner_fast_path_agrees_with_the_schedule_figures(layout: PreferenceContext) -> None:
    w = profile_weights(PROFILES["idleness-only"])
    cycles = layout.planner.plan(w)
    assert sorted(t for c in cycles.values() for t in c) == sorted(layout.table.target_ids)
    walks = {u: [layout.table.index[t] for t in c] for u, c in cycles.items()}
    assert layout.planner.features(walks) == solution_features(layout.table, cycles)


def test_danger_weight_trades_idleness_for_safety(layout: PreferenceContext) -> None:
    plain = layout.plan(profile_weights(PROFILES["idleness-only"]))
    averse = layout.plan(profile_weights(PROFILES["danger-averse"]))
    assert plain.features.danger_time_s_per_h > 0  # the layout puts danger where short tours pass
    assert averse.features.danger_time_s_per_h < 0.5 * plain.features.danger_time_s_per_h
    assert averse.features.average_idleness_s >= plain.features.average_idleness_s - 1e-6


def test_planner_is_deterministic_and_beats_its_alternatives(layout: PreferenceContext) -> None:
    w = profile_weights(PROFILES["priority-heavy"])
    a, b = layout.planner.plan(w, seed=4), layout.planner.plan(w, seed=4)
    assert a == b
    best = float(w @ layout.candidate("x", a).phi)
    cyclic = layout.cyclic()
    assert best <= float(w @ cyclic.phi) + 1e-9


def test_planner_respects_no_flight_targets(small_doc) -> None:
    ctx = PreferenceContext(build_world(scenario_from_dict(small_doc)))
    for profile in PROFILES.values():
        cycles = ctx.planner.plan(profile_weights(profile))
        assert "t-1" not in cycles["u-2"]


def test_candidates_are_distinct(layout: PreferenceContext) -> None:
    cands = generate(layout, family=[("a", np.eye(len(FEATURE_NAMES))[0]), ("b", np.eye(len(FEATURE_NAMES))[0])])
    assert len({tuple(sorted(c.cycles.items())) for c in cands}) == len(cands)


def test_solution_round_trip_reads_the_order_from_the_geometry(layout: PreferenceContext, tmp_path) -> None:
    cycles = layout.planner.plan(profile_weights(PROFILES["danger-averse"]))
    doc = solution_document(layout.table, cycles)
    path = tmp_path / "expert.geojson"
    path.write_text(json.dumps(doc))
    expert = read_expert(path, layout.world)
    assert {u: list(c) for u, c in expert.cycles.items()} == {u: c for u, c in cycles.items() if c}
    assert set(expert.source.values()) == {"geometry"}


def test_qgis_edit_of_the_line_wins_over_stale_properties(layout: PreferenceContext) -> None:
    cycles = layout.planner.plan(profile_weights(PROFILES["idleness-only"]))
    u = max(cycles, key=lambda k: len(cycles[k]))
    doc = solution_document(layout.table, cycles)
    feat = next(f for f in doc["features"] if f["properties"].get("uav") == u)
    # the user swaps the first two stops by redrawing the line through the targets' points only
    order = list(cycles[u])
    order[0], order[1] = order[1], order[0]
    pts = {f["id"]: f["geometry"]["coordinates"] for f in doc["features"] if f["properties"]["kind"] == "target"}
    feat["geometry"]["coordinates"] = [pts[t] for t in [*order, order[0]]]
    expert = expert_from_document(doc, layout.world)
    assert list(expert.cycles[u]) == order
    feat["geometry"] = None  # no geometry: the listed targets count
    assert list(expert_from_document(doc, layout.world).cycles[u]) == list(cycles[u])
    assert expert_from_document(doc, layout.world).source[u] == "properties.targets"


def test_bad_expert_reports_every_problem(layout: PreferenceContext) -> None:
    cycles = layout.planner.plan(profile_weights(PROFILES["idleness-only"]))
    doc = solution_document(layout.table, cycles)
    pats = [f for f in doc["features"] if f["properties"]["kind"] == "pattern"]
    pats[0]["properties"]["uav"] = "u-99"
    pats[1]["geometry"] = None
    pats[1]["properties"]["targets"] = ["t-1", "t-404"]
    with pytest.raises(ScenarioError) as err:
        expert_from_document(doc, layout.world, source="e.geojson")
    text = str(err.value)
    assert "u-99" in text and "t-404" in text and "in no pattern" in text and "e.geojson" in text
    with pytest.raises(ScenarioError, match="no pattern features"):
        expert_from_document({"type": "FeatureCollection", "features": []}, layout.world)


def test_preferences_round_trip_and_range(small_doc) -> None:
    doc = copy.deepcopy(small_doc)
    doc["colmas"]["preferences"] = {"average_idleness": 0.4, "danger_time": 0.6}
    s = scenario_from_dict(doc)
    assert s.settings.preferences == PreferenceSettings(average_idleness=0.4, danger_time=0.6)
    assert parse_scenario(dumps_scenario(s)).settings.preferences == s.settings.preferences
    doc["colmas"]["preferences"] = {"danger_time": -1, "dangr": 2}
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert "danger_time" in str(err.value) and "did you mean 'danger" in str(err.value)


def test_learner_patterns_join_the_alternatives(layout: PreferenceContext) -> None:
    learner = layout.learner(30_000.0, seed=1)
    assert learner.name == "qlearning"
    assert {t for c in learner.cycles.values() for t in c} == set(layout.table.target_ids)  # missed ones inserted
    assert np.isfinite(learner.phi).all()
