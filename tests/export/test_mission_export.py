"""Mission exports: QGroundControl .plan fields (per its documented Plan format), KML parsed as XML, solution Z and winding."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from colmas_app.cli import main
from colmas_app.engine.runner import SimulationRunner
from colmas_app.export.kml import KML_NS, kml_colour, solution_kml
from colmas_app.export.plan import (
    MAV_CMD_DO_JUMP,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    mission_plan,
    mission_plans,
    mission_waypoints,
)
from colmas_app.export.solution import solution_geojson
from colmas_app.scenario.geojson_io import scenario_from_dict
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import default_terrain

K = f"{{{KML_NS}}}"


@pytest.fixture
def scenario(small_doc: dict[str, Any]) -> Scenario:
    return scenario_from_dict(small_doc)


@pytest.fixture
def learnt(scenario: Scenario) -> Iterator[SimulationRunner]:
    """The small two-UAV scenario after 40 000 simulated s of Q-learning (both UAVs have patterns)."""
    runner = SimulationRunner(scenario, default_terrain())
    runner.step(40_000.0)
    yield runner
    runner.close()


def _segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip((c - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0))
    return float(np.hypot(*(a + t * d - c)))


def test_plan_fields_follow_the_qgroundcontrol_format(learnt: SimulationRunner) -> None:
    engine, terrain = learnt.engine, learnt.terrain
    plans = mission_plans(engine, terrain)
    assert set(plans) == {"u-1", "u-2"}
    doc = json.loads(json.dumps(plans["u-1"], allow_nan=False))  # plain JSON, no NaN
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and doc["groundStation"] == "QGroundControl"
    m = doc["mission"]
    assert m["version"] == 2 and m["vehicleType"] == 1 and m["cruiseSpeed"] == 25.0
    assert {"firmwareType", "hoverSpeed", "plannedHomePosition", "items"} <= set(m)
    assert doc["rallyPoints"] == {"points": [], "version": 2} and doc["geoFence"]["version"] == 2
    items = m["items"]
    assert all(i["type"] == "SimpleItem" and len(i["params"]) == 7 and i["autoContinue"] is True for i in items)
    assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
    spec = engine.space.uavs["u-1"]
    u1 = learnt.scenario.uavs[0]
    take = items[0]
    assert take["command"] == MAV_CMD_NAV_TAKEOFF and take["frame"] == 0 and take["AltitudeMode"] == 2
    assert take["params"][4:] == [pytest.approx(u1.position[1], abs=1e-6), pytest.approx(u1.position[0], abs=1e-6),
                                  spec.altitude_m]
    assert m["plannedHomePosition"][:2] == take["params"][4:6]
    # One waypoint per target of the learnt cycle, in its order, at the UAV's altitude AMSL.
    cycle = learnt.snapshot().patterns["u-1"].targets
    waypoints = [i for i in items if i["command"] == MAV_CMD_NAV_WAYPOINT]
    assert all(w["frame"] == 0 and w["params"][6] == spec.altitude_m == w["Altitude"] for w in waypoints)
    visits = [w for w in waypoints if w["params"][1] > 0]  # targets accept the visit radius, turn points 0
    assert len(visits) == len(cycle)
    for w, tid in zip(visits, cycle, strict=True):
        lon, lat = learnt.scenario.target(tid).position
        assert w["params"][4] == pytest.approx(lat, abs=1e-6) and w["params"][5] == pytest.approx(lon, abs=1e-6)
        assert w["params"][1] == engine.space.visit_radius_m
    # DO_JUMP last, back to the first target of the cycle, repeating for ever.
    jump = items[-1]
    assert jump["command"] == MAV_CMD_DO_JUMP and jump["params"][:2] == [visits[0]["doJumpId"], -1]
    assert "Altitude" not in jump
    # The no-flight zone is an exclusion fence, and no leg of the mission cuts through it.
    (fence,) = doc["geoFence"]["circles"]
    assert fence["inclusion"] is False and fence["circle"]["radius"] == 300.0
    pts = np.array([terrain.to_xy(i["params"][5], i["params"][4]) for i in items[:-1]])
    first = next(k for k, i in enumerate(items) if i is visits[0])
    loop = np.vstack([pts, pts[first]])
    nfz = np.array(terrain.to_xy(*learnt.scenario.get("nfz-1").centre))
    assert min(_segment_distance(nfz, a, b) for a, b in zip(loop[:-1], loop[1:], strict=True)) >= 300.0 - 1.0
    assert mission_plan(engine, terrain, "u-1", repeats=5)["mission"]["items"][-1]["params"][1] == 5


def test_no_pattern_no_plan(scenario: Scenario) -> None:
    runner = SimulationRunner(scenario, default_terrain())
    try:
        assert mission_plans(runner.engine, runner.terrain) == {}
        assert mission_waypoints(runner.engine, runner.terrain, "u-1") is None
    finally:
        runner.close()


def test_kml_parses_with_one_coloured_line_per_uav(learnt: SimulationRunner) -> None:
    root = ET.fromstring(solution_kml(learnt.engine, learnt.terrain, name="small <&>"))
    doc = root.find(f"{K}Document")
    assert doc is not None and doc.findtext(f"{K}name") == "small <&>"
    styles = {s.get("id"): s.findtext(f"{K}LineStyle/{K}color") for s in doc.iter(f"{K}Style")}
    assert styles["uav-u-1"] == kml_colour("#e6194b") == "ff4b19e6"
    lines = [pm for pm in doc.iter(f"{K}Placemark") if pm.find(f"{K}LineString") is not None]
    assert sorted(pm.findtext(f"{K}name") for pm in lines) == ["u-1 pattern", "u-2 pattern"]
    for pm in lines:
        uav = pm.findtext(f"{K}name").split()[0]
        assert pm.findtext(f"{K}styleUrl") == f"#uav-{uav}"
        assert pm.findtext(f"{K}LineString/{K}altitudeMode") == "absolute"
        coords = [tuple(float(v) for v in c.split(",")) for c in pm.findtext(f"{K}LineString/{K}coordinates").split()]
        assert coords[0] == coords[-1] and len(coords) >= 3  # closed
        assert {c[2] for c in coords} == {round(learnt.engine.space.uavs[uav].altitude_m, 1)}
    points = [pm.findtext(f"{K}name") for pm in doc.iter(f"{K}Placemark") if pm.find(f"{K}Point") is not None]
    assert sorted(points) == ["t-1", "t-2", "t-3", "t-4", "u-1 start", "u-2 start"]


def test_solution_has_z_everywhere_uav_starts_and_ccw_polygons(learnt: SimulationRunner) -> None:
    sol = solution_geojson(learnt.engine, learnt.terrain, strategy="qlearning")
    kinds = [f["properties"]["kind"] for f in sol["features"]]
    assert kinds.count("uav_start") == 2
    for f in sol["features"]:
        g = f["geometry"]
        coords = np.asarray(g["coordinates"], dtype=float)
        assert coords.shape[-1] == 3, f["id"]
        if g["type"] == "Polygon":
            ring = coords[0][:, :2]
            area2 = float(np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1]))
            assert area2 > 0, f"{f['id']}: exterior must be counter-clockwise"
        if f["properties"]["kind"] == "pattern":
            assert set(coords[:, 2]) == {round(learnt.engine.space.uavs[f["properties"]["uav"]].altitude_m, 1)}


def test_colmas_run_writes_plans_and_kml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = Path(__file__).resolve().parents[2] / "scenarios" / "exp4_3uavs_10targets_obstacles.geojson"
    out, plans, kml = tmp_path / "sol.geojson", tmp_path / "plans", tmp_path / "patrol.kml"
    assert main(["run", str(scen), "-o", str(out), "--strategy", "cyclic", "--sim-time", "50000",
                 "--plan", str(plans), "--kml", str(kml)]) == 0
    files = sorted(p.name for p in plans.iterdir())
    assert files == ["u-1.plan", "u-2.plan", "u-3.plan"]
    assert json.loads((plans / "u-1.plan").read_text())["fileType"] == "Plan"
    assert ET.parse(kml).getroot().tag == f"{K}kml"
    assert main(["run", str(scen), "-o", str(out), "--kml", str(tmp_path / "nope" / "x.kml")]) == 2
    assert "does not exist" in capsys.readouterr().err
