"""Degenerate geometry: self-intersecting and empty rings, co-located targets (and the watchdog behind
them), motion off the terrain or through zones, events that move things off the map or close every target."""

from __future__ import annotations

import pytest

from colmas_app.engine.engine import Engine
from colmas_app.engine.watchdog import SimulationStalled, Watchdog
from colmas_app.errors import ScenarioError
from colmas_app.policies.registry import make_policy
from colmas_app.scenario import scenario_from_dict
from colmas_app.world.load import build_world
from colmas_app.world.world import zone_geometry
from tests.conftest import lonlat, point_feature
from tests.scenario.hostile import base, feature, refused, verdict


def polygon_zone(fid: str, corners: list[tuple[float, float]], kind: str = "no_flight_zone") -> dict:
    ring = [lonlat(x, y) for x, y in corners]
    return {"type": "Feature", "id": fid, "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
            "properties": {"kind": kind}}


def test_bow_tie_polygon_is_refused(tmp_path, capsys):
    """A ring crossing itself into two triangles: refused (which half was meant is a guess)."""
    doc = base()
    doc["features"].append(polygon_zone("nfz-bow", [(-500, 1500), (500, 2500), (500, 1500), (-500, 2500)]))
    refused(doc, tmp_path, capsys, "feature 'nfz-bow': geometry.coordinates[0]: the ring crosses itself",
            "splits into 2 pieces")


def test_ring_with_a_spike_is_repaired(tmp_path, capsys):
    """A ring that doubles back on one edge (a zero-width spike) is one polygon once repaired: accepted."""
    doc = base()
    spiked = [(-600, 1200), (600, 1200), (600, 1800), (0, 1800), (0, 2500), (0, 1800), (-600, 1800)]
    doc["features"].append(polygon_zone("nfz-spike", spiked))
    code_v, err_v, code_r, err_r = verdict(doc, tmp_path, capsys)
    assert (code_v, code_r) == (0, 0), err_v + err_r
    s = scenario_from_dict(doc)
    zone = next(z for z in s.zones if z.id == "nfz-spike")
    poly = zone_geometry(zone, build_world(s).terrain)
    assert poly.is_valid and poly.geom_type == "Polygon" and poly.area == pytest.approx(1200 * 600, rel=0.02)


def test_zero_area_polygon_is_refused(tmp_path, capsys):
    doc = base()
    doc["features"].append(polygon_zone("dz-line", [(0, 1000), (500, 1000), (1000, 1000)], kind="danger_zone"))
    refused(doc, tmp_path, capsys, "feature 'dz-line': geometry.coordinates[0]: the ring encloses no area")


def test_degenerate_random_waypoint_area(tmp_path, capsys):
    doc = base()
    p = lonlat(-2000, -2000)
    feature(doc, "t-1")["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 5, "area": [p, p, p, p]}
    refused(doc, tmp_path, capsys, "feature 't-1': properties.motion.area: the ring encloses no area")


def test_random_waypoint_area_inside_a_no_flight_zone(tmp_path, capsys):
    doc = base()
    feature(doc, "t-1")["geometry"]["coordinates"] = lonlat(0, 400)
    feature(doc, "t-1")["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 5,
                                                   "area": [lonlat(-50, -50), lonlat(50, -50), lonlat(50, 50),
                                                            lonlat(-50, 50)]}
    refused(doc, tmp_path, capsys, "feature 't-1': properties.motion.area: the random-waypoint area has less than")


def test_random_waypoint_area_larger_than_the_terrain_runs(tmp_path, capsys):
    """100 km around the target: clipped to the terrain, so waypoints are found and the run ends."""
    doc = base()
    feature(doc, "t-1")["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 5, "area_radius_m": 1e5}
    code_v, err_v, code_r, err_r = verdict(doc, tmp_path, capsys)
    assert (code_v, code_r) == (0, 0), err_v + err_r


def test_loop_off_the_terrain(tmp_path, capsys):
    doc = base()
    feature(doc, "t-1")["properties"]["motion"] = {"model": "loop", "speed_mps": 5,
                                                   "path": [lonlat(-2000, -2000), [-80.0, 36.0]]}
    refused(doc, tmp_path, capsys, "feature 't-1': properties.motion.path[1]: 1 position(s) of the loop lie outside")


def test_loop_through_a_no_flight_zone_names_it(tmp_path, capsys):
    doc = base()
    feature(doc, "t-1")["properties"]["motion"] = {"model": "loop", "speed_mps": 5,
                                                   "path": [lonlat(-2000, 0), lonlat(2000, 0)]}
    refused(doc, tmp_path, capsys, "the loop drives through no-flight zone 'nfz-1'")


def test_co_located_targets_are_refused(tmp_path, capsys):
    doc = base()
    feature(doc, "t-2")["geometry"]["coordinates"] = feature(doc, "t-1")["geometry"]["coordinates"]
    err = refused(doc, tmp_path, capsys, "feature 't-1': geometry.coordinates: 0.0 m from target 't-2', closer than "
                                         "visit_radius_m (50 m)")  # a pair is named at its first target
    assert err.count("closer than visit_radius_m") == 1  # one pair, one problem


def test_targets_just_beyond_the_visit_radius_run(tmp_path, capsys):
    doc = base()
    feature(doc, "t-2")["geometry"]["coordinates"] = lonlat(-2000 + 60, -2000)
    code_v, err_v, code_r, err_r = verdict(doc, tmp_path, capsys)
    assert (code_v, code_r) == (0, 0), err_v + err_r


def test_watchdog_stops_a_run_whose_time_stands_still():
    """Co-located targets that get past validation (check=False, as a live edit could) end in
    SimulationStalled instead of a hang, on the plain loop and on the compiled path."""
    doc = base()
    doc["features"] = [point_feature("a", "target", 0, 1000), point_feature("b", "target", 0, 1000),
                       point_feature("u", "uav", 0, 900)]
    for fast in (False, True):
        engine = Engine(build_world(scenario_from_dict(doc), check=False), make_policy("qlearning"))
        engine.fast_forward = fast
        engine.watchdog = Watchdog(max_decisions=2000)
        with pytest.raises(SimulationStalled, match="stalled at t = "):
            engine.run(1000.0)
        assert engine.decisions < 1_000_000  # the compiled path is checked after each chunk of decisions


def test_watchdog_lets_short_legs_through():
    w = Watchdog(max_decisions=10, min_step_s=0.1)
    for k in range(100):
        w.tick(k * 0.2)  # 0.2 s per decision: fast, but time advances
    with pytest.raises(SimulationStalled):
        for _ in range(20):
            w.tick(20.0)


def test_event_moving_a_target_off_the_terrain(tmp_path, capsys):
    doc = base()
    doc["colmas"]["events"] = [{"at_s": 100, "move": {"id": "t-1", "coordinates": [0, 0]}}]
    refused(doc, tmp_path, capsys, "colmas.events[0]: move.coordinates: [0.00000, 0.00000] lies outside the terrain")


def test_event_moving_a_target_onto_another(tmp_path, capsys):
    doc = base()
    doc["colmas"]["events"] = [{"at_s": 100, "move": {"id": "t-1", "coordinates": lonlat(2000, -2000)}}]
    refused(doc, tmp_path, capsys, "colmas.events[0]: after this event at 100 s", "closer than visit_radius_m")


def test_event_zone_covering_everything(tmp_path, capsys):
    doc = base()
    doc["colmas"]["events"] = [{"at_s": 100, "add": point_feature("nfz-9", "no_flight_zone", 0, 0, radius_m=50000)}]
    refused(doc, tmp_path, capsys, "colmas.events[0]: after this event at 100 s, UAV 'u-1' has no target")


def test_event_zone_over_some_targets_runs(tmp_path, capsys):
    """Experiment 3's kind of event: a zone appears over one target; the others stay reachable."""
    doc = base()
    doc["colmas"]["events"] = [{"at_s": 500, "add": point_feature("nfz-9", "no_flight_zone", -2000, -2000,
                                                                  radius_m=500)}]
    code_v, err_v, code_r, err_r = verdict(doc, tmp_path, capsys)
    assert (code_v, code_r) == (0, 0), err_v + err_r


def test_uav_walled_in_alone(tmp_path, capsys):
    doc = base()
    import numpy as np

    doc["features"] += [point_feature(f"w-{k}", "no_flight_zone", 3000 + 600 * np.cos(a), 3000 + 600 * np.sin(a),
                                      radius_m=250) for k, a in enumerate(np.linspace(0, 2 * np.pi, 12, endpoint=False))]
    feature(doc, "u-2")["geometry"]["coordinates"] = lonlat(3000, 3000)
    refused(doc, tmp_path, capsys, "feature 'u-2': geometry.coordinates: this UAV can reach no target")


def test_scenario_error_for_reading_every_hostile_ring():
    doc = base()
    doc["features"].append(polygon_zone("nfz-bow", [(-500, 1500), (500, 2500), (500, 1500), (-500, 2500)]))
    doc["features"].append(polygon_zone("dz-line", [(0, 1000), (500, 1000), (1000, 1000)], kind="danger_zone"))
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    assert [p.place for p in info.value.problems] == ["feature 'nfz-bow'", "feature 'dz-line'"]
