"""Terrain clearance along a UAV's pattern: the altitude profile plot of the Run tab.

For the chosen UAV (the dropdown, or the UAV last selected on the map), the current pattern's closed path (the legs flown between its targets, from the
runner's snapshot) is sampled every half DEM cell or closer; :func:`altitude_profile` gives the
terrain elevation there (the DEM's bilinear value) and the UAV's flight altitude AMSL, against the
distance flown. The panel plots both (uPlot) and prints the minimum clearance and where it is. It is
redrawn only when that UAV's pattern or altitude changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot
from numpy.typing import NDArray

from colmas_app.engine.runner import SimulationRunner
from colmas_app.engine.snapshot import Snapshot
from colmas_app.terrain import Terrain
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.scene import flight_altitude_m
from colmas_app.viewer.session import EditSession

__all__ = ["AltitudeProfile", "ProfilePanel", "altitude_profile"]

NO_UAV = "(no UAV)"


@dataclass(frozen=True)
class AltitudeProfile:
    """Terrain and flight altitude along a path."""

    distance_m: NDArray[np.float64]
    """Distance flown from the path's first point [m], increasing."""
    elevation_m: NDArray[np.float64]
    """Terrain elevation [m AMSL] under each sample."""
    altitude_m: float
    """Flight altitude [m AMSL]."""

    @property
    def clearance_m(self) -> NDArray[np.float64]:
        return self.altitude_m - self.elevation_m

    @property
    def min_clearance_m(self) -> float:
        return float(np.min(self.clearance_m))

    @property
    def at_distance_m(self) -> float:
        """Where along the path the clearance is smallest [m]."""
        return float(self.distance_m[int(np.argmin(self.clearance_m))])


def altitude_profile(polyline_xy: NDArray[np.float64], terrain: Terrain, altitude_m: float, *,
                     step_m: float | None = None) -> AltitudeProfile:
    """Sample a (K, 2) local-metre path every ``step_m`` (default half a DEM cell) and at every vertex."""
    p = np.asarray(polyline_xy, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        raise ValueError(f"a profile needs a path of at least 2 points, got {len(p)}")
    step = float(step_m) if step_m is not None else terrain.cell_m / 2.0
    seg = np.hypot(*(p[1:] - p[:-1]).T)
    start = np.concatenate([[0.0], np.cumsum(seg)])
    d_parts, xy_parts = [], []
    for i, length in enumerate(seg):
        n = max(1, int(math.ceil(length / step)))
        s = np.arange(n) / n
        d_parts.append(start[i] + s * length)
        xy_parts.append(p[i] + s[:, None] * (p[i + 1] - p[i]))
    d_parts.append(start[-1:])
    xy_parts.append(p[-1:])
    d = np.concatenate(d_parts)
    xy = np.concatenate(xy_parts)
    z = np.asarray(terrain.elevation_at(xy[:, 0], xy[:, 1]), dtype=np.float64)
    z = np.where(np.isfinite(z), z, terrain.min_elevation_m)  # off the grid: the lowest ground
    return AltitudeProfile(d, z, float(altitude_m))


class ProfilePanel:
    """The Run tab's altitude-profile folder: a UAV dropdown, the minimum clearance, the plot."""

    def __init__(self, server: viser.ViserServer, runner: Callable[[], SimulationRunner], session: EditSession,
                 notices: Notices) -> None:
        self.runner = runner
        self.session = session
        gui = server.gui
        with gui.add_folder("Altitude profile", expand_by_default=False):
            self.uav = gui.add_dropdown("Profile of", (NO_UAV,), hint="The UAV whose current pattern is profiled")
            self.summary = gui.add_markdown("No pattern yet: start a run.")
            self.plot = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1), np.zeros(1)),
                series=(uplot.Series(label="distance (km)"),
                        uplot.Series(label="terrain (m AMSL)", stroke="#8c564b", fill="rgba(140, 86, 75, 0.25)",
                                     width=1.5),
                        uplot.Series(label="flight altitude (m AMSL)", stroke="#1f77b4", width=2)),
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                legend=uplot.Legend(show=True, live=True), cursor=uplot.Cursor(show=True),
                title="Terrain clearance along the pattern", aspect=1.6)
        self._key: Any = None
        self.profile: AltitudeProfile | None = None
        self.uav.on_update(notices.guard(lambda _: self.show(self.runner().snapshot())))
        self.scenario_changed()

    def scenario_changed(self) -> None:
        """Follow the scenario's UAVs (the dropdown) and altitudes (the plot)."""
        ids = tuple(u.id for u in self.session.scenario.uavs) or (NO_UAV,)
        if tuple(self.uav.options) != ids:
            current = self.uav.value
            self.uav.options = ids
            self.uav.value = current if current in ids else ids[0]  # type: ignore[misc]  # viser's setter
        self.show(self.runner().snapshot())

    def follow_selection(self, fid: str | None) -> None:
        """A UAV selected on the map (or in the table) becomes the profiled one."""
        if fid is not None and fid in self.uav.options and fid != self.uav.value:
            self.uav.value = fid  # type: ignore[misc]  # viser's setter; its callback redraws

    def show(self, snap: Snapshot) -> None:
        """Snapshot consumer: redraw when the chosen UAV's pattern or altitude changed."""
        uav = self.uav.value
        pattern = snap.patterns.get(uav)
        altitude = flight_altitude_m(self.session.scenario, self.session.terrain, uav)
        key = (uav, altitude, None if pattern is None else (pattern.targets, pattern.polyline.tobytes()))
        if key == self._key:
            return
        self._key = key
        if pattern is None or len(pattern.polyline) < 2:
            self.profile = None
            self.summary.content = (f"{escape_md(uav)} has no pattern yet: start a run (Run tab) and the profile "
                                    "follows its current pattern." if uav != NO_UAV else "Add a UAV first.")
            self.plot.data = (np.zeros(1), np.zeros(1), np.zeros(1))
            return
        prof = altitude_profile(pattern.polyline, self.session.terrain, altitude)
        self.profile = prof
        low = prof.min_clearance_m
        warning = " · **below the terrain**" if low < 0 else ""
        self.summary.content = (f"**{escape_md(uav)}**: pattern {escape_md(' → '.join(pattern.targets))} · "
                                f"{prof.distance_m[-1] / 1000:,.2f} km at {altitude:,.0f} m AMSL  \n"
                                f"minimum terrain clearance **{low:,.0f} m** at {prof.at_distance_m / 1000:,.2f} km"
                                f"{warning}")
        self.plot.data = (prof.distance_m / 1000.0, prof.elevation_m, np.full_like(prof.distance_m, altitude))
