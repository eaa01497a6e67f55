"""Numbers out of their documented ranges (colmas_app.scenario.validation) are refused by validate and run alike."""

from __future__ import annotations

import pytest

from colmas_app.errors import ScenarioError
from colmas_app.scenario import scenario_from_dict
from colmas_app.scenario.validation import SETTING_RANGES, Range, range_problem
from tests.scenario.hostile import base, feature, refused, section


@pytest.mark.parametrize("path,key,value,needle", [
    ("simulation", "seed", -1, "colmas.simulation: seed: must be an integer >= 0"),
    ("learning.exploration", "decay", 0, "colmas.learning.exploration: decay: must be > 0 and <= 1, got 0"),
    ("learning.exploration", "temperature", 0, "colmas.learning.exploration: temperature: must be > 0"),
    ("learning.exploration", "epsilon", 2, "colmas.learning.exploration: epsilon: must be >= 0 and <= 1, got 2"),
    ("learning", "stable_decisions", -1, "colmas.learning: stable_decisions: must be an integer >= 0"),
    ("learning", "pattern_window", 0, "colmas.learning: pattern_window: must be an integer >= 2 and <= 10000, got 0"),
    ("learning", "pattern_window", -5, "pattern_window: must be an integer >= 2 and <= 10000, got -5"),
    ("learning", "pattern_window", 1e12, "pattern_window: must be an integer >= 2 and <= 10000, got 1000000000000"),
    ("learning", "alpha", 0.0, "colmas.learning: alpha: must be > 0 and <= 1"),
    ("terrain", "cell_m", -10, "colmas.terrain: cell_m: must be >= 0.5 and <= 10000 m, got -10"),
    ("terrain", "cell_m", 0, "colmas.terrain: cell_m: must be >= 0.5"),
    ("terrain", "cell_m", 1e308, "colmas.terrain: cell_m: must be >= 0.5 and <= 10000 m, got 1e+308"),
    ("simulation", "horizon_s", 10**400, "colmas.simulation: horizon_s: expected a finite number"),
])
def test_setting_out_of_range(tmp_path, capsys, path, key, value, needle):
    doc = base()
    section(doc, path)[key] = value
    refused(doc, tmp_path, capsys, needle)


@pytest.mark.parametrize("fid,key,value,needle", [
    ("u-1", "speed_mps", 1e308, "feature 'u-1': properties.speed_mps: must be > 0 and <= 340 m/s, got 1e+308"),
    ("u-1", "speed_mps", -5, "feature 'u-1': properties.speed_mps: must be > 0"),
    ("u-2", "perception_radius_m", float("nan"), "feature 'u-2': properties.perception_radius_m: expected a finite"),
    ("dz-1", "radius_m", 1e308, "feature 'dz-1': properties.radius_m: must be > 0 and <= 100000 m, got 1e+308"),
    ("nfz-1", "radius_m", float("inf"), "feature 'nfz-1': properties.radius_m: expected a finite number"),
])
def test_property_out_of_range(tmp_path, capsys, fid, key, value, needle):
    doc = base()
    feature(doc, fid)["properties"][key] = value
    refused(doc, tmp_path, capsys, needle)


def test_random_waypoint_radius_of_ten_thousand_km(tmp_path, capsys):
    doc = base()
    feature(doc, "t-1")["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 5, "area_radius_m": 1e7}
    refused(doc, tmp_path, capsys, "feature 't-1': properties.motion.area_radius_m: must be > 0 and <= 100000 m")


def test_bad_learner_settings_once_checked_by_the_policies():
    """What QLearningPolicy and Explorer used to refuse with ValueError is refused when reading."""
    for path, key, value in (("learning", "learner", "deep"), ("learning", "alpha", 0.0),
                             ("learning.exploration", "rule", "boltzmann"), ("learning.exploration", "decay", 1.5),
                             ("learning.exploration", "min_temperature", -1.0)):
        doc = base()
        section(doc, path)[key] = value
        with pytest.raises(ScenarioError) as info:
            scenario_from_dict(doc)
        (p,) = info.value.problems
        assert p.place == f"colmas.{path}" and p.field == key


def test_every_problem_reported_at_once():
    doc = base()
    section(doc, "learning")["pattern_window"] = 0
    section(doc, "simulation")["seed"] = -1
    feature(doc, "u-1")["properties"]["speed_mps"] = 1e308
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    assert {(p.place, p.field) for p in info.value.problems} == {
        ("colmas.learning", "pattern_window"), ("colmas.simulation", "seed"), ("feature 'u-1'", "properties.speed_mps")}


def test_range_bounds_are_open_or_closed_as_documented():
    r = Range(0.0, 1.0, low_open=True)
    assert not r.admits(0.0) and r.admits(1.0) and r.admits(1e-12)
    assert range_problem(0.5, SETTING_RANGES["learning.gamma"], "p", "f") is None
    assert range_problem(1.0, SETTING_RANGES["learning.gamma"], "p", "f") is not None
    assert range_problem(2.5, SETTING_RANGES["learning.actions"], "p", "f") is not None  # not an integer
    assert range_problem(True, SETTING_RANGES["learning.alpha"], "p", "f") is not None  # a boolean is no number
