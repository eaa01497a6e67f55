"""Features of cyclic solutions: hand-computed figures on the small square scenario and on schedules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colmas_app.evaluation.features import (
    FEATURE_NAMES,
    LegTable,
    feature_scales,
    solution_features,
    target_idleness,
    weight_vector,
)
from colmas_app.evaluation.patterns import CyclicPlan
from colmas_app.scenario.geojson_io import scenario_from_dict
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.load import build_world
from tests.conftest import edited


def _table(doc) -> LegTable:
    return LegTable(build_world(scenario_from_dict(doc)))


def test_shared_tour_evenly_spaced_halves_the_gaps() -> None:
    a = CyclicPlan("a", ("x", "y"), 100.0, (0.0, 50.0))
    b = CyclicPlan("b", ("x", "y"), 100.0, (0.0, 50.0), start_s=50.0)
    avg, worst = target_idleness([a, b], ["x", "y"])
    assert avg.tolist() == [25.0, 25.0] and worst.tolist() == [50.0, 50.0]


def test_mixed_periods_match_the_hand_computed_average() -> None:
    # x every 10 s (from 0) and every 15 s (from 0): over 30 s gaps 10, 5, 5, 10 → (100+25+25+100)/60
    plans = [CyclicPlan("a", ("x",), 10.0, (0.0,)), CyclicPlan("b", ("x",), 15.0, (0.0,))]
    plans = [CyclicPlan(p.uav_id, ("x", "z"), p.period_s, (0.0, p.period_s / 2)) for p in plans]
    avg, worst = target_idleness(plans, ["x"])
    assert avg[0] == pytest.approx(250.0 / 60.0, rel=0.01)
    assert worst[0] == pytest.approx(10.0)


def test_unvisited_target_is_infinitely_idle() -> None:
    avg, worst = target_idleness([CyclicPlan("a", ("x", "y"), 10.0, (0.0, 5.0))], ["x", "y", "z"])
    assert math.isinf(avg[2]) and math.isinf(worst[2])


def test_square_loop_through_the_danger_zone(small_doc) -> None:
    # t-1..t-4: a 4 km square; the leg t-1 → t-2 crosses dz-1 (r = 400 m) through its centre
    table = _table(small_doc)
    f = solution_features(table, {"u-1": ["t-1", "t-2", "t-3", "t-4"]})
    period = 16_000.0 / 25.0
    assert f.average_idleness_s == pytest.approx(period / 2, rel=1e-3)
    assert f.weighted_idleness_s == pytest.approx(period / 2, rel=1e-3)
    assert f.worst_idleness_s == pytest.approx(period, rel=1e-3)
    assert f.distance_km_per_h == pytest.approx(90.0, rel=1e-6)
    assert f.danger_length_km_per_h == pytest.approx(0.8 / period * 3600, rel=0.01)
    assert f.danger_time_s_per_h == pytest.approx(800.0 / 25.0 / period * 3600, rel=0.01)
    assert f.desired_paths_missed == 0.0  # u-1 flies its desired t-1 → t-2
    assert f.overlap == 0.0
    world = table.world
    assert 150.0 - 1e-6 <= f.clearance_m <= world.altitude_m - world.terrain.min_elevation_m


def test_reversed_loop_misses_the_desired_path_and_priorities_weigh(small_doc) -> None:
    doc = edited(small_doc)
    doc["features"][0]["properties"]["priority"] = 3.0
    table = _table(doc)
    f = solution_features(table, {"u-1": ["t-1", "t-2"], "u-2": ["t-4", "t-3"]})
    p1, p2 = 4000.0 * 2 / 25.0, 4000.0 * 2 / 20.0
    assert f.average_idleness_s == pytest.approx((p1 + p2) / 4, rel=1e-3)
    assert f.weighted_idleness_s == pytest.approx((3 * p1 / 2 + p1 / 2 + p2) / 6, rel=1e-3)
    assert f.worst_idleness_s == pytest.approx(p2, rel=1e-3)
    assert f.overlap == 0.0  # 4 km apart, territories 300 m wide
    g = solution_features(table, {"u-1": ["t-2", "t-1", "t-4", "t-3"], "u-2": ["t-3", "t-4"]})
    assert g.desired_paths_missed == 1.0
    assert 0.0 < g.overlap < 1.0


def test_normalised_vector_and_default_weights(small_doc) -> None:
    table = _table(small_doc)
    scales = feature_scales(table)
    # the best tour is the square (16 km); two UAVs at a mean 22.5 m/s
    assert scales.reference_idleness_s == pytest.approx(16_000.0 / (2 * 2 * 22.5), rel=1e-3)
    phi = scales.normalise(solution_features(table, {"u-1": ["t-1", "t-2", "t-3", "t-4"]}))
    assert phi.shape == (len(FEATURE_NAMES),)
    assert phi[FEATURE_NAMES.index("average_idleness")] == pytest.approx(320.0 / scales.reference_idleness_s, rel=1e-3)
    assert phi[FEATURE_NAMES.index("clearance")] < 0
    w = weight_vector(PreferenceSettings())
    assert w.tolist() == [1.0] + [0.0] * (len(FEATURE_NAMES) - 1)


def test_unknown_ids_are_named(small_doc) -> None:
    with pytest.raises(ValueError, match="u-9.*t-9|t-9"):
        solution_features(_table(small_doc), {"u-9": ["t-1", "t-9"]})


def test_hovering_uav_keeps_its_target_at_zero(small_doc) -> None:
    f = solution_features(_table(small_doc), {"u-1": ["t-1", "t-2", "t-3"], "u-2": ["t-4"]})
    assert np.isfinite(f.average_idleness_s)
    assert f.distance_km_per_h == pytest.approx(90.0)  # only u-1 flies
