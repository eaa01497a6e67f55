"""`colmas preferences learn / apply`: files in, files out, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

from colmas_app.cli import main
from colmas_app.preferences.layouts import random_layout
from colmas_app.scenario.geojson_io import dumps_scenario, read_scenario


def _layout(tmp_path: Path, seed: int, **prefs: float) -> Path:
    doc = json.loads(dumps_scenario(random_layout(seed, targets=8, uavs=2)))
    if prefs:
        doc["colmas"]["preferences"] = prefs
    path = tmp_path / f"layout{seed}.geojson"
    path.write_text(json.dumps(doc))
    return path


def test_learn_then_transfer(tmp_path: Path, capsys) -> None:
    averse = _layout(tmp_path, 25, average_idleness=1.0, danger_time=4.0)
    expert = tmp_path / "expert.geojson"
    assert main(["preferences", "apply", str(averse), "-o", str(expert)]) == 0
    plain = _layout(tmp_path, 25)
    learned = tmp_path / "learned.geojson"
    capsys.readouterr()
    assert main(["preferences", "learn", str(plain), str(expert), "-o", str(learned), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    prefs = read_scenario(learned).settings.preferences
    assert prefs.danger_time + prefs.danger_length > prefs.average_idleness
    assert report["margin"] >= -1e-9 and set(report["expert_source"].values()) == {"geometry"}
    other = _layout(tmp_path, 29)
    assert main(["preferences", "apply", str(other), "--weights-from", str(learned)]) == 0
    out = capsys.readouterr().out
    assert "these weights" in out and "default weights" in out and "time in danger zones [s/h]" in out


def test_bad_expert_and_bad_output_exit_2(tmp_path: Path, capsys) -> None:
    scenario = _layout(tmp_path, 25)
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": None, "properties": {"kind": "pattern", "uav": "u-7", "targets": ["t-1"]}}]}))
    assert main(["preferences", "learn", str(scenario), str(bad), "-o", str(tmp_path / "x.geojson")]) == 2
    err = capsys.readouterr().err
    assert "u-7" in err and "bad.geojson" in err
    assert not (tmp_path / "x.geojson").exists()
    assert main(["preferences", "apply", str(scenario), "-o", str(tmp_path / "missing" / "s.geojson")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_all_zero_weights_are_refused(tmp_path: Path, capsys) -> None:
    zero = {n: 0.0 for n in ("average_idleness", "weighted_idleness")}
    assert main(["preferences", "apply", str(_layout(tmp_path, 25, **zero))]) == 2
    assert "every weight is 0" in capsys.readouterr().err
