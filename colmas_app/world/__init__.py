"""The geosimulator: zones and exact paths around them, reactive avoidance, target motion, the World.

The grid planner (raster obstacles only) is imported on first use of :func:`grid_path`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.lazy import lazy_attributes
from colmas_app.world.geometry import (
    INSIDE_TOL_M,
    Circle,
    NoPathError,
    Obstacle,
    Path,
    ZoneSet,
    crossings,
    inside_any,
    segment_blocked,
    segments_blocked,
)
from colmas_app.world.planner import PathTable, Planner
from colmas_app.world.reactive import navigate, reactive_path

if TYPE_CHECKING:
    from colmas_app.world.grid_planner import grid_path

__all__ = [
    "INSIDE_TOL_M", "Circle", "NoPathError", "Obstacle", "Path", "PathTable", "Planner", "ZoneSet", "crossings",
    "grid_path", "inside_any", "navigate", "reactive_path", "segment_blocked", "segments_blocked",
]


__getattr__ = lazy_attributes(__name__, {"grid_path": "colmas_app.world.grid_planner"})
