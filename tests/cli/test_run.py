"""`colmas run`: headless runs write a valid, deterministic solution GeoJSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from colmas_app.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"
TIMING = ("run_time_s",)


def run_json(args: list[str], capsys) -> dict:
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def strip_timing(sol: dict) -> dict:
    sol = json.loads(json.dumps(sol))
    for k in TIMING:
        sol["colmas"].pop(k, None)
    return sol


def test_solution_is_valid_geojson(tmp_path, capsys):
    out = tmp_path / "sol.geojson"
    summary = run_json([ "run", str(SCEN / "exp4_3uavs_10targets_obstacles.geojson"), "-o", str(out),
                        "--strategy", "cyclic", "--sim-time", "50000"], capsys)
    assert summary["output"] == str(out)
    sol = json.loads(out.read_text())
    assert sol["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in sol["features"]]
    assert kinds.count("pattern") == 3 and kinds.count("target") == 10
    assert kinds.count("no_flight_zone") == 3 and kinds.count("danger_zone") == 1
    for f in sol["features"]:
        if f["properties"]["kind"] == "pattern":
            coords = f["geometry"]["coordinates"]
            assert f["geometry"]["type"] == "LineString" and coords[0] == coords[-1]
            p = f["properties"]
            assert len(p["schedule"]) == len(p["targets"]) and p["period_s"] > 0
            assert p["schedule"][0]["offset_s"] == 0
            assert all(-85 < c[0] < -84 and 36 < c[1] < 37 for c in coords)
        if f["properties"]["kind"] in ("no_flight_zone", "danger_zone"):
            ring = f["geometry"]["coordinates"][0]
            assert f["geometry"]["type"] == "Polygon" and ring[0] == ring[-1]
    meta = sol["colmas"]
    assert meta["strategy"] == "cyclic" and meta["metrics"]["steady"]["average_idleness_s"] > 0


def test_same_seed_same_solution(tmp_path, capsys):
    files = []
    for i in range(2):
        out = tmp_path / f"s{i}.geojson"
        assert main(["run", str(SCEN / "exp2_2uavs_4targets.geojson"), "-o", str(out), "--seed", "5",
                     "--sim-time", "60000"]) == 0
        files.append(strip_timing(json.loads(out.read_text())))
    capsys.readouterr()
    assert files[0] == files[1]


def test_pattern_schedule_recomputes_period(tmp_path, capsys):
    out = tmp_path / "sol.geojson"
    run_json(["run", str(SCEN / "exp1_1uav_4targets.geojson"), "-o", str(out), "--strategy", "cyclic",
              "--sim-time", "20000"], capsys)
    (pat,) = [f for f in json.loads(out.read_text())["features"] if f["properties"]["kind"] == "pattern"]
    p = pat["properties"]
    assert len(p["targets"]) == 4
    assert p["period_s"] == pytest.approx(p["cycle_length_m"] / 25.0, rel=1e-6)
    offsets = [s["offset_s"] for s in p["schedule"]]
    assert offsets == sorted(offsets) and offsets[-1] < p["period_s"]


def test_bad_output_folder(tmp_path, capsys):
    assert main(["run", str(SCEN / "exp1_1uav_4targets.geojson"), "-o", str(tmp_path / "no" / "x.geojson")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_unknown_strategy(tmp_path, capsys):
    assert main(["run", str(SCEN / "exp1_1uav_4targets.geojson"), "-o", str(tmp_path / "x.geojson"),
                 "--strategy", "cyclc"]) == 2
    err = capsys.readouterr().err
    assert "cyclic" in err and "Traceback" not in err
    assert not (tmp_path / "x.geojson").exists()


def test_a_run_on_the_default_terrain_loads_none_of_the_heavy_libraries(tmp_path):
    """The lean start: on open terrain (every pair of targets in sight) with the embedded DEM, a short
    learner run needs neither scipy, nor a DEM reader, nor graphs, nor the compiled path, nor plots."""
    heavy = ("scipy", "rasterio", "networkx", "numba", "matplotlib", "viser")
    code = ("import sys; from colmas_app.cli import main; "
            f"code = main(['run', {str(SCEN / 'paper_25targets_5uavs.geojson')!r}, '-o', {str(tmp_path / 'o.geojson')!r}, "
            "'--sim-time', '20000', '--json']); "
            f"print(code, sorted(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr.strip().splitlines()[-1] == "0 []"
