"""The embedded default terrain: the shipped Jacksboro fault DEM as :func:`~colmas_app.terrain.load_dem` makes it.

Reprojecting the GeoTIFF takes rasterio (GDAL) and about a third of a second with its imports, on
every start. The result is the same every time, so it ships beside the GeoTIFF as an ``.npz``
(:data:`DEFAULT_TERRAIN_CACHE`, written by ``python scripts/make_default_dem.py``) that records the
SHA-256 of the GeoTIFF it was made from: when the GeoTIFF changes without it, the GeoTIFF is
reprojected as any other DEM is. A test checks that the cache equals a fresh reprojection bit for bit.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np

from colmas_app.terrain.surface import Terrain

__all__ = ["DEFAULT_DEM", "DEFAULT_TERRAIN_CACHE", "default_terrain", "read_terrain_cache", "terrain_cache_arrays"]

_DATA = Path(__file__).resolve().parent.parent / "data"
DEFAULT_DEM: Path = _DATA / "jacksboro_fault_dem.tif"
"""The shipped DEM: Jacksboro fault area, Tennessee (see colmas_app/data/ATTRIBUTION.md)."""
DEFAULT_TERRAIN_CACHE: Path = _DATA / "jacksboro_fault_dem_utm.npz"
""":data:`DEFAULT_DEM` reprojected to its UTM zone at its native cell size, as arrays."""


@functools.cache
def default_terrain() -> Terrain:
    """The shipped Jacksboro fault DEM (Tennessee) as a Terrain, loaded once and cached."""
    cached = read_terrain_cache(DEFAULT_TERRAIN_CACHE, DEFAULT_DEM)
    if cached is not None:
        return cached
    from colmas_app.terrain.dem import load_dem

    return load_dem(DEFAULT_DEM)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_terrain_cache(cache: Path, dem: Path) -> Terrain | None:
    """The Terrain stored in ``cache`` if it was made from ``dem`` as it is now (same SHA-256), else None."""
    if not cache.is_file():
        return None
    with np.load(cache) as z:
        if str(z["dem_sha256"]) != _sha256(dem):
            return None
        return Terrain(z["elevation_m"], valid=z["valid"], cell_m=float(z["cell_m"]), crs=int(z["epsg"]),
                       origin_e=float(z["origin_e"]), origin_n=float(z["origin_n"]), source=str(dem),
                       attribution=str(z["attribution"]))


def terrain_cache_arrays(terrain: Terrain, dem: Path) -> dict[str, object]:
    """What :func:`read_terrain_cache` reads back: ``terrain`` (loaded from ``dem``) as ``np.savez`` arguments."""
    return {"elevation_m": terrain.elevation_m, "valid": terrain.valid, "cell_m": terrain.cell_m,
            "epsg": terrain.epsg, "origin_e": terrain.origin_e, "origin_n": terrain.origin_n,
            "attribution": terrain.attribution, "dem_sha256": _sha256(dem)}
