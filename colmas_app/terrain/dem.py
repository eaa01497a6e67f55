"""Loading DEMs: any single-band GeoTIFF in any CRS, reprojected into its local UTM zone as a Terrain.

The UTM zone is the one containing the DEM's centre (``pyproj.database.query_utm_crs_info``, WGS 84
datum). Reprojection is cubic convolution, not bilinear: bilinear flattens peaks and valleys (on the
default DEM at 83 m it gives 1072.8 m for the 1076 m summit and 242 m for the 236 m river; cubic gives
1075.4 m and 236.5 m). When coarsening by more than 2x it is an area average. Nodata margins are
cropped to the bounding box of valid cells and the rest filled from the nearest valid cell, with the
``valid`` mask kept. Every problem a user can cause raises :class:`ScenarioError` naming the file and
the fix.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import rasterio
from numpy.typing import NDArray
from pyproj import CRS, Transformer
from pyproj.aoi import AreaOfInterest
from pyproj.database import query_utm_crs_info
from pyproj.exceptions import ProjError
from rasterio._err import CPLE_BaseError
from rasterio.errors import RasterioError, RasterioIOError
from rasterio.io import DatasetReader
from rasterio.warp import Resampling, calculate_default_transform, reproject
from scipy.ndimage import distance_transform_edt

from colmas_app.errors import Problem, ScenarioError
from colmas_app.limits import MAX_CELLS_PER_SIDE, MAX_DEM_CELLS, MAX_DEM_LON_SPAN_DEG
from colmas_app.terrain.surface import Terrain

__all__ = ["MAX_CELLS_PER_SIDE", "Terrain", "load_dem", "utm_crs_for"]
MIN_CELL_M = 0.5
"""Smallest simulation cell [m] (``terrain.cell_m``'s lower bound in :mod:`colmas_app.scenario.validation`)."""
_COARSEN_AVERAGE_FACTOR = 2.0


def load_dem(path: str | os.PathLike[str], *, cell_m: float | None = None) -> Terrain:
    """Load a single-band DEM (elevations in metres AMSL) into a :class:`Terrain` in its local UTM zone.

    ``cell_m`` is the output cell size [m]; by default the DEM's native resolution expressed in metres,
    rounded to a whole metre (two significant digits below 1 m).
    """
    place = str(path)
    file = Path(path)
    if not file.is_file():
        what = "is a directory, not a file" if file.is_dir() else "does not exist"
        raise ScenarioError(Problem(place, "", f"the DEM file {what}: check the path "
                                               f"(relative paths are resolved from {Path.cwd()})"))
    if cell_m is not None and not (math.isfinite(cell_m) and cell_m > 0):
        raise ScenarioError(Problem(place, "cell_m", f"cell size must be a positive number of metres, got {cell_m}"))
    try:
        with rasterio.open(file) as src:
            return _load_open(src, place, cell_m)
    except RasterioIOError as exc:
        raise ScenarioError(Problem(place, "", f"not a readable raster ({exc}): give a single-band "
                                               "GeoTIFF of elevations in metres")) from exc
    except (RasterioError, CPLE_BaseError, ProjError) as exc:  # a damaged header: no usable grid or CRS
        raise ScenarioError(Problem(place, "", f"the raster's georeferencing cannot be used ({exc}): give a "
                                               "single-band GeoTIFF with a valid CRS and geotransform")) from exc


def utm_crs_for(lon: float, lat: float, *, place: str = "DEM") -> CRS:
    """The WGS 84 UTM zone containing (lon, lat) [deg]; on a zone border, the zone to the east."""
    infos = query_utm_crs_info(datum_name="WGS 84", area_of_interest=AreaOfInterest(lon, lat, lon, lat))
    infos = [i for i in infos if i.auth_name == "EPSG" and "UTM zone" in i.name and i.area_of_use is not None]
    if not infos:
        raise ScenarioError(Problem(place, "", f"no UTM zone covers the DEM centre ({lon:.5f}, {lat:.5f}): "
                                               "UTM spans 80 S to 84 N; use a DEM within that band"))
    # Half-open [west, east) so a centre on a zone border picks one zone deterministically.
    inside = [i for i in infos if i.area_of_use is not None and i.area_of_use.west <= lon < i.area_of_use.east]
    return CRS.from_epsg(int((inside or infos)[0].code))


def _load_open(src: DatasetReader, place: str, cell_m: float | None) -> Terrain:
    """Validate an open rasterio dataset, reproject it to UTM and build the Terrain."""
    if src.count != 1:
        raise ScenarioError(Problem(place, "bands", f"the DEM has {src.count} bands, a DEM needs exactly one "
                                                    f"(elevation): extract it, e.g. gdal_translate -b 1 "
                                                    f"{place} elevation.tif"))
    if src.crs is None:
        raise ScenarioError(Problem(place, "crs", "the DEM has no CRS: assign one, e.g. "
                                                  f"gdal_edit.py -a_srs EPSG:4326 {place}"))
    if src.transform.is_identity:
        raise ScenarioError(Problem(place, "transform", "the DEM has no georeferencing (geotransform): "
                                                        f"assign one, e.g. gdal_edit.py -a_ullr ULX ULY LRX LRY {place}"))
    # from the header, before a single pixel is decompressed (a 634 KB deflated file can hold 16000² cells)
    if src.width * src.height > MAX_DEM_CELLS:
        raise ScenarioError(Problem(place, "size", f"the DEM is {src.width} x {src.height} = "
                                                   f"{src.width * src.height:,} cells once decompressed, more than "
                                                   f"the limit of {MAX_DEM_CELLS:,}: downsample it first, e.g. "
                                                   f"gdalwarp -ts {src.width // 4} 0 -r average {place} smaller.tif"))
    source_crs = CRS.from_user_input(src.crs)
    _check_extent(src, source_crs, place)
    data = src.read(1, masked=True).astype(np.float64).filled(np.nan)
    if not np.isfinite(data).any():
        raise ScenarioError(Problem(place, "values", f"every cell is nodata (nodata = {src.nodata}): check the "
                                                     f"nodata value, e.g. gdalinfo -stats {place}"))
    left, bottom, right, top = src.bounds
    lon, lat = Transformer.from_crs(source_crs, CRS.from_epsg(4326), always_xy=True).transform(
        (left + right) / 2.0, (bottom + top) / 2.0)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise ScenarioError(Problem(place, "crs", f"the DEM centre cannot be located on Earth in {source_crs.name}: "
                                                  "check the CRS and the geotransform (gdalinfo)"))
    utm = utm_crs_for(lon, lat, place=place)
    native_transform, _, _ = calculate_default_transform(source_crs, utm, src.width, src.height, *src.bounds)
    native_m = abs(float(native_transform.a))
    if cell_m is None and not native_m >= MIN_CELL_M:
        raise ScenarioError(Problem(place, "cell_m", f"the DEM's cells are {native_m:.3g} m, finer than the "
                                                     f"{MIN_CELL_M:g} m the simulation accepts: set "
                                                     "colmas.terrain.cell_m (e.g. 1), or resample the file, e.g. "
                                                     f"gdalwarp -tr 1 1 -t_srs EPSG:{utm.to_epsg()} {place} coarser.tif"))
    cell = _round_cell(native_m) if cell_m is None else float(cell_m)
    dst_transform, width, height = calculate_default_transform(
        source_crs, utm, src.width, src.height, *src.bounds, resolution=cell)
    if max(width, height) > MAX_CELLS_PER_SIDE:
        need = math.ceil(cell * max(width, height) / MAX_CELLS_PER_SIDE)
        raise ScenarioError(Problem(place, "cell_m", f"at {cell:g} m cells the DEM becomes {width} x {height} cells, "
                                                     f"more than {MAX_CELLS_PER_SIDE} x {MAX_CELLS_PER_SIDE}: load it "
                                                     f"with cell_m >= {need}, or downsample the file, e.g. "
                                                     f"gdalwarp -t_srs EPSG:{utm.to_epsg()} -tr {need} {need} "
                                                     f"-r average {place} smaller.tif"))
    grid = np.full((height, width), np.nan, dtype=np.float64)
    coarsening = cell > _COARSEN_AVERAGE_FACTOR * native_m
    reproject(
        source=data,
        destination=grid,
        src_transform=src.transform,
        src_crs=source_crs,
        src_nodata=np.nan,
        dst_transform=dst_transform,
        dst_crs=utm,
        dst_nodata=np.nan,
        resampling=Resampling.average if coarsening else Resampling.cubic,
    )
    elevation, valid, (row0, row1, col0, col1) = _crop_and_fill(grid, place, cell)
    attribution = src.tags().get("TIFFTAG_COPYRIGHT") or f"Elevation data: {Path(place).name}"
    return Terrain(
        elevation[::-1],
        valid=valid[::-1],
        cell_m=cell,
        crs=utm,
        origin_e=float(dst_transform.c) + col0 * cell,
        origin_n=float(dst_transform.f) - row1 * cell,
        source=place,
        attribution=attribution,
    )


def _check_extent(src: DatasetReader, source_crs: CRS, place: str) -> None:
    """Refuse a DEM wider than one UTM zone or reaching beyond UTM's latitudes (from its bounds only)."""
    left, bottom, right, top = src.bounds
    xs = np.array([left, right, right, left, (left + right) / 2, (left + right) / 2])
    ys = np.array([bottom, bottom, top, top, bottom, top])
    lon, lat = Transformer.from_crs(source_crs, CRS.from_epsg(4326), always_xy=True).transform(xs, ys)
    lon, lat = np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)
    if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
        raise ScenarioError(Problem(place, "crs", f"the DEM's corners cannot be located on Earth in {source_crs.name}: "
                                                  "check the CRS and the geotransform (gdalinfo)"))
    span = float(np.max(lon) - np.min(lon))
    if span > MAX_DEM_LON_SPAN_DEG or float(np.min(lat)) < -80.0 or float(np.max(lat)) > 84.0:
        raise ScenarioError(Problem(place, "extent", f"the DEM spans lon {np.min(lon):.2f}..{np.max(lon):.2f}, "
                                                     f"lat {np.min(lat):.2f}..{np.max(lat):.2f}: the simulation runs "
                                                     f"in one UTM zone (at most {MAX_DEM_LON_SPAN_DEG:g}° of longitude, "
                                                     "latitudes 80 S to 84 N); crop it to the area you patrol, e.g. "
                                                     f"gdal_translate -projwin ULX ULY LRX LRY {place} area.tif"))


def _crop_and_fill(
    grid: NDArray[np.float64], place: str, cell_m: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], tuple[int, int, int, int]]:
    """Crop a north-up grid to the bounding box of finite cells, fill the rest by nearest valid cell.

    Returns the filled grid, its valid mask and the crop window (row0, row1, col0, col1), end-exclusive.
    """
    finite = np.isfinite(grid)
    rows = np.flatnonzero(finite.any(axis=1))
    cols = np.flatnonzero(finite.any(axis=0))
    if len(rows) < 2 or len(cols) < 2:
        raise ScenarioError(Problem(place, "cell_m", f"the DEM covers fewer than 2 x 2 cells of {cell_m:g} m: "
                                                     "load it with a smaller cell_m"))
    row0, row1, col0, col1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    cropped = grid[row0:row1, col0:col1]
    valid = finite[row0:row1, col0:col1]
    if valid.all():
        return cropped.copy(), valid.copy(), (row0, row1, col0, col1)
    nearest = distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return cropped[tuple(nearest)], valid.copy(), (row0, row1, col0, col1)


def _round_cell(native_m: float) -> float:
    """A native resolution in metres rounded for use as a cell size: whole metres, or 2 digits below 1 m."""
    if native_m >= 1.0:
        return float(round(native_m))
    return float(f"{native_m:.2g}")
