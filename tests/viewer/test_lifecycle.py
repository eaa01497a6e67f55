"""Reading points to import, importing them, and moving a layout onto another terrain."""

from __future__ import annotations

import json

import numpy as np
import pytest

from colmas_app.errors import ScenarioError
from colmas_app.scenario.model import Scenario, Settings
from colmas_app.terrain import Terrain, default_terrain
from colmas_app.viewer.lifecycle import import_points, new_scenario, outside_terrain, read_points, relocate


def test_csv_columns_are_found_by_name_and_every_bad_row_is_reported() -> None:
    found = read_points("a.csv", b"Name;Latitude;Longitude\nx;46.1;7.2\n\ny;46.2;7.3\n")
    assert found.points == (("x", (7.2, 46.1)), ("y", (7.3, 46.2)))
    with pytest.raises(ScenarioError) as exc:
        read_points("b.csv", b"lon,lat\n7,46\nabc,46\n7,95\n8\n")
    places = [p.place for p in exc.value.problems]
    assert places == ["b.csv line 3", "b.csv line 4", "b.csv line 5"]
    with pytest.raises(ScenarioError, match="no lon/lat columns"):
        read_points("c.csv", b"east,north\n1,2\n")
    with pytest.raises(ScenarioError, match="not a text file"):
        read_points("dem.tif", b"II*\x00\xc8\xff\xfe")


def test_geojson_points_and_polygons_become_targets_or_zones(scenario: Scenario) -> None:
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "well"}, "geometry": {"type": "Point", "coordinates": [7.0, 46.0, 300]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "MultiPoint", "coordinates": [[7.1, 46.0], [7.2, 46.0]]}},
        {"type": "Feature", "properties": {"name": "field"}, "geometry": {"type": "Polygon", "coordinates": [
            [[7.0, 46.0], [7.01, 46.0], [7.01, 46.01], [7.0, 46.0]]]}},
    ]}
    found = read_points("f.geojson", json.dumps(doc).encode())
    assert len(found.points) == 3 and found.polygons == (("field", ((7.0, 46.0), (7.01, 46.0), (7.01, 46.01))),)
    with pytest.raises(ScenarioError, match="cannot be targets"):
        import_points(scenario, found, "targets", 300.0)
    s, added = import_points(scenario, found, "danger zones", 300.0)
    assert added == ["dz-2", "dz-3", "dz-4", "dz-5"]  # dz-1 exists in the small scenario
    zones = {z.id: z for z in s.zones}
    assert zones["dz-2"].name == "well" and zones["dz-2"].radius_m == 300.0 and zones["dz-5"].polygon is not None
    bad = {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": {"type": "LineString",
                                                                                       "coordinates": [[0, 0], [1, 1]]}}]}
    with pytest.raises(ScenarioError, match="only Point"):
        read_points("g.geojson", json.dumps(bad).encode())


def test_new_keeps_the_terrain_and_clear_keeps_the_settings(scenario: Scenario) -> None:
    assert new_scenario(scenario, keep_settings=True) == Scenario(settings=scenario.settings)
    fresh = new_scenario(scenario, keep_settings=False)
    assert not fresh.features and fresh.settings == Settings(terrain=scenario.settings.terrain)


def _flat(width_cells: int, origin_e: float, z: float = 500.0) -> Terrain:
    return Terrain(np.full((40, width_cells), z), cell_m=100.0, crs=32632, origin_e=origin_e,
                   origin_n=5_100_000.0, source="flat")


def test_relocation_keeps_the_layout_or_shrinks_it_to_fit(scenario: Scenario) -> None:
    old = default_terrain()
    big = _flat(200, 300_000.0, z=900.0)  # 20 x 4 km: the ~5 km-tall layout must shrink to 90 % of 4 km
    assert outside_terrain(scenario, big) == len(scenario.targets) + len(scenario.uavs) + len(scenario.zones)
    moved, scale = relocate(scenario, old, big)
    assert outside_terrain(moved, big) == 0
    height = 4000.0 + 2 * 400.0  # targets 4 km apart, padded by the largest zone radius
    assert scale == pytest.approx(0.9 * 4000.0 / height, rel=1e-6)
    zr = {z.id: z.radius_m for z in moved.zones}
    assert zr["dz-1"] == pytest.approx(400.0 * scale)
    a, b = (np.array(big.to_xy(*moved.target(t).position)) for t in ("t-1", "t-3"))
    assert np.hypot(*(a - b)) == pytest.approx(np.hypot(4000.0, 4000.0) * scale, rel=1e-3)
    wide = Terrain(np.full((120, 200), 500.0), cell_m=100.0, crs=32632, origin_e=300_000.0, origin_n=5_100_000.0,
                   source="flat")
    same, one = relocate(scenario, old, wide)
    assert one == 1.0 and outside_terrain(same, wide) == 0
    a, b = (np.array(wide.to_xy(*same.target(t).position)) for t in ("t-1", "t-3"))
    assert np.hypot(*(a - b)) == pytest.approx(np.hypot(4000.0, 4000.0), rel=1e-3)
