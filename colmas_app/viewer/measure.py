"""The Inspect and Measure modes: what a click on the terrain tells (viser sends no pointer-move events).

viser 1.1.1 reports scene pointer events of two kinds only, ``click`` and ``rect-select``
(``ScenePointerEventType`` in ``viser/_messages.py``), so a live cursor readout under a moving
pointer is not possible; a click is the nearest. In **inspect** mode a click shows the place's
lon/lat, the terrain elevation AMSL (the DEM's bilinear value) and how high the flight altitude is
above that ground. In **measure** mode clicks add points to a path drawn on the terrain, and the
readout gives each segment's and the total ground distance on the WGS84 ellipsoid
(:class:`pyproj.Geod`). Esc (or Deselect) ends it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser
from pyproj import Geod

from colmas_app.terrain import Terrain
from colmas_app.viewer.frame import SceneFrame
from colmas_app.viewer.scene import MapScene

__all__ = ["MeasureTool", "PointReadout", "geodesic_segments_m", "point_readout"]

_WGS84 = Geod(ellps="WGS84")
SAMPLES_PER_SEGMENT = 32
"""Points along each measured segment when it is drawn draped over the terrain."""


@dataclass(frozen=True)
class PointReadout:
    """What the terrain is at one clicked place."""

    lon: float
    lat: float
    elevation_m: float
    """Terrain elevation [m AMSL] (bilinear in the DEM)."""
    altitude_m: float
    """The flight altitude [m AMSL] the height below is measured from."""

    @property
    def height_above_ground_m(self) -> float:
        """How high the flight altitude is above this ground [m] (negative: the terrain is higher)."""
        return self.altitude_m - self.elevation_m

    def markdown(self, altitude_of: str) -> str:
        return (f"**{self.lon:.6f}, {self.lat:.6f}** · elevation **{self.elevation_m:,.1f} m** AMSL  \n"
                f"{altitude_of} at {self.altitude_m:,.0f} m AMSL flies "
                f"**{self.height_above_ground_m:,.1f} m** above this ground")


def point_readout(terrain: Terrain, xy: tuple[float, float], altitude_m: float) -> PointReadout:
    """The readout at local ``xy`` [m] for a flight altitude [m AMSL]."""
    lon, lat = terrain.to_lonlat(xy[0], xy[1])
    return PointReadout(float(lon), float(lat), float(terrain.elevation_at(xy[0], xy[1])), float(altitude_m))


def geodesic_segments_m(lonlats: Sequence[tuple[float, float]]) -> list[float]:
    """Ground distance [m] on the WGS84 ellipsoid of each segment of a lon/lat path."""
    if len(lonlats) < 2:
        return []
    lon = np.array([p[0] for p in lonlats], dtype=np.float64)
    lat = np.array([p[1] for p in lonlats], dtype=np.float64)
    _, _, dist = _WGS84.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    return [float(d) for d in np.atleast_1d(dist)]


def _km(m: float) -> str:
    return f"{m / 1000:,.3f} km" if m >= 1000 else f"{m:,.1f} m"


class MeasureTool:
    """The clicked measure points, their line on the map, and the readout markdown."""

    def __init__(self, server: viser.ViserServer, scene: MapScene, readout: viser.GuiMarkdownHandle) -> None:
        self.server = server
        self.map = scene
        self.readout = readout
        self.points: list[tuple[float, float]] = []
        """Local (x, y) [m] of the measured path's points."""
        self._line: viser.LineSegmentsHandle | None = None
        self._drawn_on: SceneFrame | None = None

    @property
    def frame(self) -> SceneFrame:
        return self.map.frame

    @property
    def lonlats(self) -> list[tuple[float, float]]:
        t = self.frame.terrain
        return [(float(a), float(b)) for a, b in (t.to_lonlat(x, y) for x, y in self.points)]

    def add(self, xy: tuple[float, float]) -> None:
        self.points.append(xy)
        self._draw()
        segs = geodesic_segments_m(self.lonlats)
        if not segs:
            self.readout.content = "Measure: first point set; click the next one."
            return
        lines = [f"{i + 1}. {_km(d)}" for i, d in enumerate(segs)]
        self.readout.content = (f"Measured **{_km(sum(segs))}** over {len(segs)} segment"
                                f"{'s' if len(segs) != 1 else ''} (ground distance, WGS84)  \n" + "  \n".join(lines))

    def clear(self) -> None:
        self.points = []
        self._draw()

    def follow_frame(self) -> None:
        """Redraw the path when the scene frame changed (another vertical exaggeration)."""
        if self._line is not None and self._drawn_on is not self.frame:
            self._draw()

    def _draw(self) -> None:
        if self._line is not None:
            self._line.remove()
            self._line = None
        self._drawn_on = self.frame
        if len(self.points) < 2:
            return
        # Each segment is sampled so the line follows the ground instead of cutting through ridges.
        p = np.array(self.points)
        s = np.linspace(0.0, 1.0, SAMPLES_PER_SEGMENT + 1)
        xy = (p[:-1, None, :] + s[None, :, None] * (p[1:] - p[:-1])[:, None, :]).reshape(-1, 2)
        pts = self.frame.ground(xy[:, 0], xy[:, 1], above_m=0.5 * self.frame.marker_m).reshape(
            len(p) - 1, SAMPLES_PER_SEGMENT + 1, 3)
        segs = np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3).astype(np.float32)
        # A click adds a point now and then: re-creating the one node is simpler than resizing it.
        self._line = self.server.scene.add_line_segments("/measure", points=segs, colors=(255, 140, 0),
                                                         thickness=4.0, thickness_units="screen")
