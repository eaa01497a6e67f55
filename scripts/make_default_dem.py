"""Build the shipped default DEM (colmas_app/data/jacksboro_fault_dem.tif) from matplotlib's sample data,
and its reprojection (jacksboro_fault_dem_utm.npz, which the default terrain is read from).

matplotlib ships ``jacksboro_fault_dem.npz``: 344 x 403 int16 elevations in metres on a 3 arc-second
grid, row 0 = north. Its key ``ymax`` (36.44625) is the *north* edge; its key ``ymin`` is wrong (it
lies north of ``ymax``), so the south edge is derived as ``ymax - rows * dy``. With that origin the
highest cell falls on Cross Mountain, TN. Run from the repository root::

    python scripts/make_default_dem.py
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rasterio
from matplotlib import cbook
from rasterio.transform import from_origin

from colmas_app.terrain.default import DEFAULT_TERRAIN_CACHE, terrain_cache_arrays
from colmas_app.terrain.dem import load_dem

__all__ = ["ATTRIBUTION", "NORTH_EDGE_DEG", "OUTPUT", "main", "write_default_dem", "write_terrain_cache"]

OUTPUT = Path(__file__).resolve().parent.parent / "colmas_app" / "data" / "jacksboro_fault_dem.tif"
NORTH_EDGE_DEG = 36.44625  # the npz's ``ymax``; its ``ymin`` is not the south edge
ATTRIBUTION = (
    "Elevation: USGS-derived DEM of the Jacksboro fault area (Campbell/Anderson counties, Tennessee), "
    "from matplotlib's sample data"
)


def write_default_dem(output: Path = OUTPUT) -> Path:
    """Convert the sample npz into a compressed EPSG:4326 GeoTIFF at ``output``, written atomically."""
    npz_path = cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)
    with np.load(npz_path) as data:
        elevation = np.asarray(data["elevation"], dtype=np.int16)
        xmin = float(data["xmin"])
        dx = float(data["dx"])
        dy = float(data["dy"])
        ymax = float(data["ymax"])
    if abs(ymax - NORTH_EDGE_DEG) > 1e-9:
        raise SystemExit(f"unexpected npz: ymax = {ymax}, expected the north edge {NORTH_EDGE_DEG}")
    rows, cols = elevation.shape
    transform = from_origin(xmin, NORTH_EDGE_DEG, dx, dy)
    profile = {
        "driver": "GTiff",
        "height": rows,
        "width": cols,
        "count": 1,
        "dtype": "int16",
        "crs": "EPSG:4326",
        "transform": transform,
        "compress": "deflate",
        "predictor": 2,
        "tiled": False,
    }

    def write(tmp_name: str) -> None:
        with rasterio.open(tmp_name, "w", **profile) as dst:
            dst.write(elevation, 1)
            # load_dem reads TIFFTAG_COPYRIGHT as the terrain's attribution.
            dst.update_tags(TIFFTAG_COPYRIGHT=ATTRIBUTION, UNITS="metres")

    _write_atomic(output, write)
    south = NORTH_EDGE_DEG - rows * dy
    print(f"wrote {output} ({output.stat().st_size} bytes): {rows} x {cols}, "
          f"lon {xmin:.5f}..{xmin + cols * dx:.5f}, lat {south:.5f}..{NORTH_EDGE_DEG:.5f}, "
          f"elevation {elevation.min()}..{elevation.max()} m")
    return output


def write_terrain_cache(dem: Path = OUTPUT, cache: Path = DEFAULT_TERRAIN_CACHE) -> Path:
    """Reproject ``dem`` as load_dem does and store the Terrain's arrays in ``cache`` (the default terrain)."""
    terrain = load_dem(dem)
    _write_atomic(cache, lambda tmp_name: np.savez_compressed(tmp_name, **terrain_cache_arrays(terrain, dem)))
    print(f"wrote {cache} ({cache.stat().st_size} bytes): {terrain}")
    return cache


def _write_atomic(output: Path, write: Callable[[str], None]) -> None:
    """``write(temporary path)`` next to ``output``, then rename it over ``output``."""
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(suffix=output.suffix, dir=output.parent)
    os.close(fd)
    try:
        write(tmp_name)
        os.replace(tmp_name, output)
    finally:
        if os.path.exists(tmp_name):
            os.remove(tmp_name)


def main() -> None:
    write_default_dem()
    write_terrain_cache()


if __name__ == "__main__":
    main()
