"""The Terrain: an elevation grid in a local metric frame, with geo conversions and terrain queries.

Local frame: UTM metres (of the zone the DEM was reprojected into) minus the grid's south-west
corner, so ``x`` runs east over ``[0, width_m]`` and ``y`` north over ``[0, height_m]``. Arrays are
indexed ``[row, column]`` with row 0 = south: cell ``(i, j)`` is centred at
``((j + 0.5) * cell_m, (i + 0.5) * cell_m)``. Elevations are metres above mean sea level.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer

from colmas_app.terrain.visibility import bilinear
from colmas_app.terrain.visibility import line_of_sight as _line_of_sight

if TYPE_CHECKING:  # the raster tools (rasterio) load only when high ground or a raster transform is asked for
    from rasterio.transform import Affine
    from shapely.geometry import Polygon

__all__ = ["Terrain"]

_WGS84 = CRS.from_epsg(4326)


_A = TypeVar("_A", bound=NDArray[np.generic])


def _read_only(a: _A) -> _A:
    a.flags.writeable = False
    return a


class Terrain:
    """An elevation grid (row 0 = south) in a local metric frame anchored at a UTM south-west corner.

    Usually made by :func:`colmas_app.terrain.load_dem` or :func:`colmas_app.terrain.default_terrain`;
    constructing one directly (synthetic terrains in tests) takes a south-up grid of finite values.
    Point queries accept scalars or arrays and answer in the same shape (floats for scalars).
    """

    def __init__(
        self,
        elevation_m: ArrayLike,
        *,
        cell_m: float,
        crs: CRS | int | str,
        origin_e: float,
        origin_n: float,
        valid: ArrayLike | None = None,
        source: str = "",
        attribution: str = "",
    ) -> None:
        elevation = np.array(elevation_m, dtype=np.float64)
        if elevation.ndim != 2 or min(elevation.shape) < 2:
            raise ValueError(f"elevation_m must be 2-D with at least 2 x 2 cells, got shape {elevation.shape}")
        if not np.isfinite(elevation).all():
            raise ValueError("elevation_m must be finite everywhere (fill gaps and pass a valid mask)")
        if not (math.isfinite(cell_m) and cell_m > 0):
            raise ValueError(f"cell_m must be positive, got {cell_m}")
        mask = np.ones(elevation.shape, dtype=bool) if valid is None else np.array(valid, dtype=bool)
        if mask.shape != elevation.shape:
            raise ValueError(f"valid has shape {mask.shape}, elevation_m {elevation.shape}")
        projected = CRS.from_user_input(crs)
        epsg = projected.to_epsg()
        if epsg is None or not projected.is_projected:
            raise ValueError(f"crs must be a projected CRS with an EPSG code, got {projected.name}")

        self.crs: CRS = projected
        """The projected CRS (a UTM zone when loaded from a DEM)."""
        self.epsg: int = epsg
        """EPSG code of :attr:`crs`."""
        self.origin_e = float(origin_e)
        """Easting of the grid's south-west corner in :attr:`crs` [m]."""
        self.origin_n = float(origin_n)
        """Northing of the grid's south-west corner in :attr:`crs` [m]."""
        self.cell_m = float(cell_m)
        """Cell size [m] (square cells)."""
        self.elevation_m: NDArray[np.float64] = _read_only(elevation)
        """(ny, nx) elevations above mean sea level [m], row 0 = south; gaps filled from the nearest valid cell."""
        self.valid: NDArray[np.bool_] = _read_only(mask)
        """(ny, nx) True where the DEM had data (False where :attr:`elevation_m` was filled)."""
        self.min_elevation_m = float(elevation[mask].min()) if mask.any() else float(elevation.min())
        """Lowest valid elevation [m]."""
        self.max_elevation_m = float(elevation[mask].max()) if mask.any() else float(elevation.max())
        """Highest valid elevation [m]."""
        self.height_map_m: NDArray[np.float64] = _read_only(elevation - self.min_elevation_m)
        """The paper's HeightMap: :attr:`elevation_m` minus :attr:`min_elevation_m` [m]."""
        self.source = source
        """Where the elevations came from (a file path), for messages."""
        self.attribution = attribution
        """Credit line for the elevation data, to show with the map."""
        self._to_local = Transformer.from_crs(_WGS84, projected, always_xy=True)
        self._to_geo = Transformer.from_crs(projected, _WGS84, always_xy=True)

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (ny, nx)."""
        ny, nx = self.elevation_m.shape
        return ny, nx

    @property
    def width_m(self) -> float:
        """Extent in x (east) [m]."""
        return self.elevation_m.shape[1] * self.cell_m

    @property
    def height_m(self) -> float:
        """Extent in y (north) [m]."""
        return self.elevation_m.shape[0] * self.cell_m

    @property
    def x_centres_m(self) -> NDArray[np.float64]:
        """Local x of the cell centres of each column [m]."""
        return self.cell_m * (np.arange(self.elevation_m.shape[1], dtype=np.float64) + 0.5)

    @property
    def y_centres_m(self) -> NDArray[np.float64]:
        """Local y of the cell centres of each row [m] (row 0 = south)."""
        return self.cell_m * (np.arange(self.elevation_m.shape[0], dtype=np.float64) + 0.5)

    @property
    def local_transform(self) -> Affine:
        """Affine from (column, row) to local (x, y) metres, for rasterio.features on this grid."""
        from colmas_app.terrain.obstacle_map import local_transform

        return local_transform(self.cell_m)

    @overload
    def to_xy(self, lon: float, lat: float) -> tuple[float, float]: ...
    @overload
    def to_xy(self, lon: ArrayLike, lat: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def to_xy(
        self, lon: ArrayLike, lat: ArrayLike
    ) -> tuple[float, float] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """WGS 84 longitude/latitude [deg] to local (x, y) [m]."""
        lo, la = np.broadcast_arrays(np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64))
        if lo.ndim == 0:
            e, n = self._to_local.transform(float(lo), float(la))
            return float(e) - self.origin_e, float(n) - self.origin_n
        e, n = self._to_local.transform(lo, la)
        return np.asarray(e) - self.origin_e, np.asarray(n) - self.origin_n

    @overload
    def to_lonlat(self, x: float, y: float) -> tuple[float, float]: ...
    @overload
    def to_lonlat(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def to_lonlat(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[float, float] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Local (x, y) [m] to WGS 84 longitude/latitude [deg]."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        if xa.ndim == 0:
            lon, lat = self._to_geo.transform(float(xa) + self.origin_e, float(ya) + self.origin_n)
            return float(lon), float(lat)
        lon, lat = self._to_geo.transform(xa + self.origin_e, ya + self.origin_n)
        return np.asarray(lon), np.asarray(lat)

    @overload
    def contains_xy(self, x: float, y: float) -> bool: ...
    @overload
    def contains_xy(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]: ...
    def contains_xy(self, x: ArrayLike, y: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether local (x, y) [m] lies in a cell where the DEM has data."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        ny, nx = self.elevation_m.shape
        inside = (xa >= 0.0) & (xa < self.width_m) & (ya >= 0.0) & (ya < self.height_m)
        j = np.where(inside, xa / self.cell_m, 0.0).astype(np.intp).clip(0, nx - 1)
        i = np.where(inside, ya / self.cell_m, 0.0).astype(np.intp).clip(0, ny - 1)
        out = inside & self.valid[i, j]
        return bool(out) if out.ndim == 0 else out

    @overload
    def elevation_at(self, x: float, y: float) -> float: ...
    @overload
    def elevation_at(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]: ...
    def elevation_at(self, x: ArrayLike, y: ArrayLike) -> float | NDArray[np.float64]:
        """Bilinear terrain elevation AMSL [m] at local (x, y) [m]; NaN outside the grid extent."""
        out = bilinear(self.elevation_m, self.cell_m, x, y)
        return float(out) if out.ndim == 0 else out

    def line_of_sight(self, p: ArrayLike, q: ArrayLike, *, clearance_m: float = 1.0) -> NDArray[np.bool_]:
        """Whether the segments p -> q clear the terrain (one vectorised pass over all pairs).

        ``p`` and ``q`` are local (x, y, z) [m], z above mean sea level, shapes ``(3,)`` or
        ``(..., 3)`` (broadcast). A segment is hidden when the terrain rises more than
        ``clearance_m`` above it at one of its samples (spacing <= cell_m / 2); off the grid nothing
        blocks. Returns bools of the broadcast shape without the last axis (0-d for one pair; use
        ``bool(...)``). See :func:`colmas_app.terrain.visibility.line_of_sight`.
        """
        return _line_of_sight(self.elevation_m, self.cell_m, p, q, clearance_m=clearance_m)

    def high_ground(self, altitude_m: float) -> list[Polygon]:
        """Polygons (local metres) where the terrain rises above ``altitude_m`` AMSL; [] when it clears all.

        Slightly grown outward (about 1.2 cells), so a path outside every polygon is really clear of
        the terrain at that altitude.
        """
        from colmas_app.terrain.obstacle_map import high_ground_polygons

        return high_ground_polygons(self.elevation_m, self.cell_m, altitude_m)

    def __repr__(self) -> str:
        ny, nx = self.elevation_m.shape
        return (f"Terrain({nx}x{ny} cells of {self.cell_m:g} m in EPSG:{self.epsg}, "
                f"{self.min_elevation_m:.0f}-{self.max_elevation_m:.0f} m, source={self.source!r})")
