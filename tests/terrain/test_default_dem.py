"""The shipped default DEM lands where the real landscape is (Cross Mountain, Clinch River), and its shipped
reprojection is what loading the GeoTIFF gives."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import rasterio
from pyproj import Geod

from colmas_app.terrain import DEFAULT_DEM, Terrain, default_terrain, load_dem
from colmas_app.terrain.default import DEFAULT_TERRAIN_CACHE, read_terrain_cache

CROSS_MOUNTAIN_LONLAT = (-84.23056, 36.19833)  # summit 1077 m
GEOD = Geod(ellps="WGS84")


def _cell_lonlat(terrain: Terrain, flat_index: int) -> tuple[float, float]:
    i, j = np.unravel_index(flat_index, terrain.shape)
    return terrain.to_lonlat(float(terrain.x_centres_m[j]), float(terrain.y_centres_m[i]))


def test_highest_cell_is_cross_mountain(terrain: Terrain) -> None:
    lon, lat = _cell_lonlat(terrain, int(terrain.elevation_m.argmax()))
    distance_m = GEOD.inv(lon, lat, *CROSS_MOUNTAIN_LONLAT)[2]
    assert distance_m < 200.0
    assert abs(terrain.max_elevation_m - 1076.0) <= 1.0


def test_lowest_cell_is_the_clinch_river_below_norris_dam(terrain: Terrain) -> None:
    assert abs(terrain.min_elevation_m - 236.0) <= 2.0
    lon, lat = _cell_lonlat(terrain, int(terrain.elevation_m.argmin()))
    assert GEOD.inv(lon, lat, -84.124, 36.206)[2] < 500.0


def test_frame_and_maps(terrain: Terrain) -> None:
    assert terrain.epsg == 32616
    assert terrain.crs.to_epsg() == 32616
    assert terrain.elevation_m.shape == terrain.valid.shape == terrain.height_map_m.shape
    assert terrain.width_m == terrain.shape[1] * terrain.cell_m
    assert terrain.height_map_m.min() == 0.0
    np.testing.assert_allclose(terrain.height_map_m + terrain.min_elevation_m, terrain.elevation_m)
    assert 0.9 < terrain.valid.mean() < 1.0  # a lon/lat rectangle is a tilted quadrilateral in UTM
    assert np.isfinite(terrain.elevation_m).all()
    assert not terrain.elevation_m.flags.writeable
    assert "Jacksboro" in terrain.attribution
    assert default_terrain() is terrain


def test_row_zero_is_south(terrain: Terrain) -> None:
    with rasterio.open(DEFAULT_DEM) as src:
        north, south = src.bounds.top, src.bounds.bottom
    column = terrain.shape[1] // 2
    rows = np.flatnonzero(terrain.valid[:, column])
    x = float(terrain.x_centres_m[column])
    _, lat_first = terrain.to_lonlat(x, float(terrain.y_centres_m[rows[0]]))
    _, lat_last = terrain.to_lonlat(x, float(terrain.y_centres_m[rows[-1]]))
    one_cell_deg = terrain.cell_m / 111_000.0
    assert abs(lat_first - south) < one_cell_deg
    assert abs(lat_last - north) < one_cell_deg


def test_elevation_matches_the_source_file(terrain: Terrain) -> None:
    """Sampling the local frame at source cell centres gives the source values (flat areas, loosely)."""
    with rasterio.open(DEFAULT_DEM) as src:
        data = src.read(1).astype(float)
        rows, cols = np.mgrid[20:320:7, 20:380:7]
        lon, lat = rasterio.transform.xy(src.transform, rows.ravel(), cols.ravel())
    got = terrain.elevation_at(*terrain.to_xy(np.asarray(lon), np.asarray(lat)))
    diff = np.abs(got - data[rows.ravel(), cols.ravel()])
    assert np.median(diff) < 5.0
    assert np.percentile(diff, 95) < 25.0


def test_the_shipped_cache_is_the_geotiff_reprojected_bit_for_bit(terrain: Terrain) -> None:
    """The default terrain comes from the shipped .npz; it must equal a fresh reprojection of the GeoTIFF
    (if GDAL's resampling changes, regenerate it: python scripts/make_default_dem.py)."""
    fresh = load_dem(DEFAULT_DEM)
    assert read_terrain_cache(DEFAULT_TERRAIN_CACHE, DEFAULT_DEM) is not None, "the cache is stale or missing"
    np.testing.assert_array_equal(terrain.elevation_m, fresh.elevation_m)
    np.testing.assert_array_equal(terrain.valid, fresh.valid)
    assert (terrain.cell_m, terrain.epsg, terrain.origin_e, terrain.origin_n) == \
        (fresh.cell_m, fresh.epsg, fresh.origin_e, fresh.origin_n)
    assert (terrain.source, terrain.attribution) == (fresh.source, fresh.attribution)
    assert terrain.crs == fresh.crs


def test_a_cache_of_another_geotiff_is_not_used(tmp_path: Path) -> None:
    changed = tmp_path / "dem.tif"
    changed.write_bytes(DEFAULT_DEM.read_bytes() + b"\0")
    assert read_terrain_cache(DEFAULT_TERRAIN_CACHE, changed) is None
    assert read_terrain_cache(tmp_path / "missing.npz", DEFAULT_DEM) is None


def test_the_default_terrain_loads_without_rasterio() -> None:
    code = ("import sys; from colmas_app.terrain import default_terrain; default_terrain(); "
            "print(sorted(m for m in ('rasterio', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
