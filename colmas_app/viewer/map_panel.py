"""How the map is shown: the Map panel (vertical exaggeration, labels, extent) and the initial camera.

The camera looks at the scenario's features from the south-south-west, far enough to see them all
(the whole map when there are none); "Reset View" in the browser returns there.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain
from colmas_app.viewer.messages import Notices
from colmas_app.viewer.scene import MapScene
from colmas_app.world.world import terrain_bounds_lonlat

__all__ = ["MapPanel", "extent_markdown", "frame_camera"]


def extent_markdown(terrain: Terrain, exaggeration: float) -> str:
    """What the map covers, in one markdown paragraph."""
    lon0, lat0, lon1, lat1 = terrain_bounds_lonlat(terrain)
    ny, nx = terrain.shape
    text = (f"**{terrain.width_m / 1000:.1f} km × {terrain.height_m / 1000:.1f} km** ({nx} × {ny} cells of "
            f"{terrain.cell_m:g} m, EPSG:{terrain.epsg})  \n"
            f"lon {lon0:.4f} … {lon1:.4f}, lat {lat0:.4f} … {lat1:.4f}  \n"
            f"elevation {terrain.min_elevation_m:.0f}–{terrain.max_elevation_m:.0f} m, "
            f"drawn ×{exaggeration:g} vertically")
    if terrain.attribution:
        text += f"  \n_{terrain.attribution}_"
    return text


class MapPanel:
    """Display settings of the map."""

    def __init__(self, server: viser.ViserServer, scene: MapScene, notices: Notices,
                 on_redraw: Callable[[], None]) -> None:
        self.scene = scene
        self.on_redraw = on_redraw
        gui = server.gui
        self.exaggeration = gui.add_slider("Vertical exaggeration", min=1.0, max=10.0, step=0.5,
                                           initial_value=scene.frame.exaggeration)
        self.labels = gui.add_checkbox("Labels", scene.labels)
        self.extent = gui.add_markdown(extent_markdown(scene.terrain, scene.frame.exaggeration))
        self.exaggeration.on_update(notices.guard(lambda _: self._exaggerate()))
        self.labels.on_update(notices.guard(lambda _: self._labels()))

    def _exaggerate(self) -> None:
        if float(self.exaggeration.value) == self.scene.frame.exaggeration:
            return
        self.scene.set_exaggeration(float(self.exaggeration.value))
        self.refresh()
        self.on_redraw()

    def _labels(self) -> None:
        self.scene.set_labels(bool(self.labels.value))
        self.on_redraw()

    def refresh(self) -> None:
        """Show the current terrain's extent."""
        self.extent.content = extent_markdown(self.scene.terrain, self.scene.frame.exaggeration)


def frame_camera(server: viser.ViserServer, scene: MapScene, scenario: Scenario, *, move_tabs: bool = False) -> None:
    """Point the initial camera (new tabs, "Reset View") at the scenario's features on the map (else the whole map).

    ``move_tabs`` also moves the camera of every open tab there (after a terrain switch or a new scenario).
    """
    terrain = scene.terrain
    pts = []
    for feat in scenario.features:
        p = scene.anchor_point(feat.id)
        xy = scene.frame.scene_to_xy(float(p[0]), float(p[1])) if p is not None else None
        if p is not None and xy is not None and terrain.contains_xy(*xy):
            pts.append(p)
    if pts:
        lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
        centre = (lo + hi) / 2.0
        span = max(float(np.max(hi[:2] - lo[:2])) * 1.15, max(terrain.width_m, terrain.height_m) / 5.0)
    else:
        centre = np.zeros(3)
        span = max(terrain.width_m, terrain.height_m)
    cam = server.initial_camera
    cam.look_at = (float(centre[0]), float(centre[1]), float(centre[2]))
    cam.position = (float(centre[0]) - 0.15 * span, float(centre[1]) - 0.75 * span, float(centre[2]) + 0.6 * span)
    cam.up = (0.0, 0.0, 1.0)
    cam.near = max(1.0, 0.0005 * scene.frame.extent_m)
    cam.far = 20.0 * scene.frame.extent_m
    if move_tabs:
        for client in server.get_clients().values():
            with client.atomic():
                client.camera.look_at = cam.look_at
                client.camera.position = cam.position
                client.camera.up_direction = (0.0, 0.0, 1.0)
                client.camera.near = cam.near
                client.camera.far = cam.far
