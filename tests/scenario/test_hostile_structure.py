"""Hostile structure: nesting, wrong types, empty teams, wrong references, unknown options, limits."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from colmas_app import limits
from colmas_app.cli import main
from colmas_app.errors import ScenarioError
from colmas_app.scenario import parse_scenario
from tests.scenario.hostile import base, feature, refused, section, verdict


@pytest.mark.parametrize("depth", [100, 5000, 200_000])
def test_deep_nesting(tmp_path, capsys, depth):
    text = json.dumps(base())[:-1] + ', "extra": ' + "[" * depth + "]" * depth + "}"
    err = refused(text, tmp_path, capsys)
    assert "nested" in err and "s.geojson" in err.splitlines()[0]


def test_properties_not_an_object(tmp_path, capsys):
    doc = base()
    doc["features"][0]["properties"] = 1
    refused(doc, tmp_path, capsys, "features[0]: properties: expected an object")


@pytest.mark.parametrize("kind,needle", [("uav", "the scenario has no UAV"), ("target", "the scenario has no target")])
def test_empty_team(tmp_path, capsys, kind, needle):
    doc = base()
    doc["features"] = [f for f in doc["features"] if f["properties"]["kind"] != kind]
    refused(doc, tmp_path, capsys, needle)


def test_no_uav_and_no_target(tmp_path, capsys):
    doc = base()
    doc["features"] = [f for f in doc["features"] if "zone" in f["properties"]["kind"]]
    refused(doc, tmp_path, capsys, "2 problems", "no UAV", "no target")


def test_constraint_whose_uav_is_a_target(tmp_path, capsys):
    doc = base()
    doc["features"].append({"type": "Feature", "id": "c-1", "geometry": None,
                            "properties": {"kind": "no_flight_target", "uav": "t-2", "target": "t-1"}})
    refused(doc, tmp_path, capsys, "feature 'c-1': properties.uav: no UAV has id 't-2': 't-2' is a target, not a UAV")


def test_constraint_whose_target_is_a_uav(tmp_path, capsys):
    doc = base()
    doc["features"].append({"type": "Feature", "id": "c-1", "geometry": None,
                            "properties": {"kind": "desired_path", "uav": "u-1", "from": "t-1", "to": "u-2"}})
    refused(doc, tmp_path, capsys, "feature 'c-1': properties.to: no target has id 'u-2': 'u-2' is a UAV")


def test_every_target_forbidden_to_a_uav(tmp_path, capsys):
    doc = base()
    doc["features"] += [{"type": "Feature", "id": f"c-{i}", "geometry": None,
                         "properties": {"kind": "no_flight_target", "uav": "u-1", "target": f"t-{i}"}}
                        for i in range(1, 5)]
    refused(doc, tmp_path, capsys, "feature 'u-1': no_flight_target constraints forbid this UAV every target")


def test_unknown_strategy_suggests(tmp_path, capsys):
    doc = base()
    section(doc, "learning")["strategy"] = "cylcic"
    refused(doc, tmp_path, capsys, "colmas.learning: strategy: unknown strategy 'cylcic' (did you mean 'cyclic'?)")


@pytest.mark.parametrize("path,key,value", [("simulation", "navigation", "teleport"),
                                            ("learning", "learner", "deep"),
                                            ("learning.exploration", "rule", "ucb")])
def test_unknown_option_lists_the_literal_options(tmp_path, capsys, path, key, value):
    doc = base()
    section(doc, path)[key] = value
    err = refused(doc, tmp_path, capsys, f"colmas.{path}: {key}: expected one of the options, got {value!r}")
    assert "use one of" in err


def test_unknown_motion_model(tmp_path, capsys):
    doc = base()
    feature(doc, "t-1")["properties"]["motion"] = {"model": "teleport"}
    refused(doc, tmp_path, capsys, "properties.motion.model: unknown motion model 'teleport'; use one of 'static'")


def test_schema_version_error_names_the_file(tmp_path, capsys):
    doc = base()
    doc["colmas"]["schema"] = 7
    err = refused(doc, tmp_path, capsys, "unknown schema version 7")
    assert err.splitlines()[0].startswith(str(tmp_path / "s.geojson"))


def test_integer_of_five_thousand_digits(tmp_path, capsys):
    text = json.dumps(base()).replace('"seed": 3', '"seed": ' + "9" * 5000)
    refused(text, tmp_path, capsys, "not usable JSON")


@pytest.mark.parametrize("encoding", ["utf-16", "utf-8-sig"])
def test_other_unicode_encodings_are_read(tmp_path, capsys, encoding):
    path = tmp_path / "s.geojson"
    path.write_bytes(json.dumps(base()).encode(encoding))
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


def test_not_utf8(tmp_path, capsys):
    path = tmp_path / "s.geojson"
    path.write_bytes(json.dumps(base()).encode().replace(b"hostile base", b"caf\xe9"))  # Latin-1, not UTF-8
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "file: encoding: not valid JSON" in err and "Traceback" not in err


def test_too_many_features(monkeypatch):
    monkeypatch.setattr(limits, "MAX_FEATURES", 5)
    with pytest.raises(ScenarioError, match="more than the limit of 5"):
        parse_scenario(json.dumps(base()))


def test_file_too_large(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(limits, "MAX_SCENARIO_BYTES", 100)
    code_v, err_v, _, _ = verdict(base(), tmp_path, capsys, run=False)
    assert code_v == 2 and "more than the limit of 100 for a scenario" in err_v


def test_event_naming_nothing(tmp_path, capsys):
    doc = base()
    doc["colmas"]["events"] = [{"at_s": 10, "remove": "t-9"}, {"at_s": -1, "remove": "t-1"}]
    refused(doc, tmp_path, capsys, "colmas.events[0]: remove: no feature has id 't-9'",
            "colmas.events[1]: at_s: must be >= 0 and <= 1e+09 s, got -1")


@pytest.mark.parametrize("kind", ["folder", "fifo", "device", "missing"])
def test_not_a_regular_file(tmp_path, capsys, kind):
    import os

    path = tmp_path / "x.geojson"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)  # reading it would block forever
    elif kind == "device":
        path = Path("/dev/zero")  # reading it would never end
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err
    assert ("does not" in err or "No such file" in err) if kind == "missing" else "give the path of a scenario file" in err
