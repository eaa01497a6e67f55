"""Terrain: DEM loading into a local UTM metric frame, HeightMap, ObstacleMap, line of sight, shading.

Import from here::

    from colmas_app.terrain import default_terrain, load_dem

Only :class:`Terrain` is imported with the package; the DEM reader (rasterio), the obstacle map and
the shading (matplotlib) are imported on first use, so a command that reads no DEM never loads them.
The default terrain is read from its shipped reprojection (:mod:`colmas_app.terrain.default`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.lazy import lazy_attributes
from colmas_app.terrain.surface import Terrain

if TYPE_CHECKING:
    from colmas_app.terrain.default import DEFAULT_DEM, default_terrain
    from colmas_app.terrain.dem import load_dem
    from colmas_app.terrain.obstacle_map import ObstacleMap, build_obstacle_map
    from colmas_app.terrain.shading import elevation_colours, hillshade

_LAZY = {
    "DEFAULT_DEM": "colmas_app.terrain.default",
    "default_terrain": "colmas_app.terrain.default",
    "load_dem": "colmas_app.terrain.dem",
    "ObstacleMap": "colmas_app.terrain.obstacle_map",
    "build_obstacle_map": "colmas_app.terrain.obstacle_map",
    "elevation_colours": "colmas_app.terrain.shading",
    "hillshade": "colmas_app.terrain.shading",
}

__all__ = [
    "DEFAULT_DEM",
    "ObstacleMap",
    "Terrain",
    "build_obstacle_map",
    "default_terrain",
    "elevation_colours",
    "hillshade",
    "load_dem",
]


__getattr__ = lazy_attributes(__name__, _LAZY)
