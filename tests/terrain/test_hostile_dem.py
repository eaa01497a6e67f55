"""Odd DEMs: decompression bombs refused from the header, sub-millimetre pixels, whole-world rasters,
and ``cell_m`` applied to the default terrain."""

from __future__ import annotations

import json
import time
import tracemalloc

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from colmas_app.cli import main
from colmas_app.errors import ScenarioError
from colmas_app.limits import MAX_DEM_CELLS
from colmas_app.scenario import scenario_from_dict
from colmas_app.terrain import load_dem
from colmas_app.world.load import load_terrain
from tests.scenario.hostile import base


def test_deflated_16000_square_dem_is_refused_without_reading(tmp_path, monkeypatch):
    """A few KB on disk (deflated, sparse tiles), 16000 × 16000 cells (~2 GB as float64) once decompressed."""
    path = tmp_path / "bomb.tif"
    with rasterio.open(path, "w", driver="GTiff", width=16000, height=16000, count=1, dtype="float32",
                       crs="EPSG:4326", transform=from_origin(-84.5, 36.5, 1e-5, 1e-5), tiled=True,
                       blockxsize=1024, blockysize=1024, compress="deflate", sparse_ok=True) as dst:
        dst.write(np.zeros((1024, 1024), dtype="float32"), 1, window=rasterio.windows.Window(0, 0, 1024, 1024))
    assert path.stat().st_size < 700_000 and MAX_DEM_CELLS < 16000 * 16000

    def no_read(*a, **k):
        raise AssertionError("the DEM's pixels were read")

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", no_read)
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        load_dem(path)
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    (p,) = info.value.problems
    assert p.field == "size" and "16000 x 16000 = 256,000,000 cells once decompressed" in p.message
    assert peak < 20e6 and wall < 5.0


def _dem(tmp_path, name, *, width, height, west, north, pixel_deg):
    path = tmp_path / name
    with rasterio.open(path, "w", driver="GTiff", width=width, height=height, count=1, dtype="float32",
                       crs="EPSG:4326", transform=from_origin(west, north, pixel_deg, pixel_deg)) as dst:
        dst.write(np.linspace(100, 300, width * height, dtype="float32").reshape(1, height, width))
    return path


def test_sub_millimetre_pixels_are_refused_with_the_fix(tmp_path):
    path = _dem(tmp_path, "tiny.tif", width=100, height=100, west=-84.3, north=36.3, pixel_deg=1e-7)
    with pytest.raises(ScenarioError) as info:
        load_dem(path)
    (p,) = info.value.problems
    assert p.field == "cell_m" and "finer than the 0.5 m" in p.message and "colmas.terrain.cell_m" in p.message
    with pytest.raises(ScenarioError, match="fewer than 2 x 2 cells of 1 m"):
        load_dem(path, cell_m=1.0)  # 1 cm across: nothing to fly over


def test_whole_world_dem_is_not_taken_as_one_utm_zone(tmp_path, capsys):
    path = _dem(tmp_path, "world.tif", width=360, height=170, west=-180.0, north=85.0, pixel_deg=1.0)
    with pytest.raises(ScenarioError) as info:
        load_dem(path)
    (p,) = info.value.problems
    assert p.field == "extent" and "spans lon -180.00..180.00" in p.message and "one UTM zone" in p.message
    doc = base()
    doc["colmas"]["terrain"] = {"dem": "world.tif"}
    s = tmp_path / "s.geojson"
    s.write_text(json.dumps(doc))
    assert main(["validate", str(s)]) == 2
    err = capsys.readouterr().err
    assert "world.tif: extent" in err and "Traceback" not in err


def test_seven_degree_wide_dem_is_refused_six_is_not(tmp_path):
    with pytest.raises(ScenarioError, match="at most 6° of longitude"):
        load_dem(_dem(tmp_path, "wide.tif", width=70, height=10, west=-90.0, north=36.5, pixel_deg=0.1))
    assert load_dem(_dem(tmp_path, "ok.tif", width=58, height=10, west=-90.0, north=36.5, pixel_deg=0.1)).cell_m > 0


def test_cell_m_applies_to_the_default_terrain():
    doc = base()
    doc["colmas"]["terrain"] = {"cell_m": 400}
    terrain = load_terrain(scenario_from_dict(doc))
    assert terrain.cell_m == 400 and terrain.shape[0] < 100


@pytest.mark.parametrize("offset", [150, 300])
def test_a_damaged_georeferencing_header_is_a_clear_refusal(tmp_path, offset):
    # found by benchmarks/bench_upload_fuzz.py: one zeroed byte in the GeoTIFF tags left a grid that
    # cannot be inverted (rasterio) or a CRS pyproj cannot transform, which escaped load_dem as a traceback
    path = _dem(tmp_path, "hill.tif", width=60, height=50, west=-84.30, north=36.32, pixel_deg=0.001)
    data = bytearray(path.read_bytes())
    data[offset] = 0
    path.write_bytes(bytes(data))
    try:
        load_dem(path)
    except ScenarioError as exc:
        assert str(path) in str(exc)
