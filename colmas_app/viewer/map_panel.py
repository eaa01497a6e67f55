"""How the map is shown: the Map panel (camera views, go-to, live update rate, terrain detail, exaggeration,
labels, basemap, legend).

The camera looks at the scenario's features from the south-south-west, far enough to see them all
(the whole map when there are none); "Reset View" in the browser returns there. The panel's buttons
move every tab's camera: fit to the scenario, fit to the whole terrain, top-down with north up, or
centred on typed coordinates. The legend explains every colour and glyph the map draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from urllib.parse import urlsplit

import numpy as np
import viser

from colmas_app.errors import ColmasError
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain
from colmas_app.viewer.basemap import OSM_ATTRIBUTION, OSM_TEMPLATE
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.scene import LAYERS, MapScene
from colmas_app.viewer.terrain_mesh import DEFAULT_DETAIL, DETAIL_LEVELS
from colmas_app.world.world import terrain_bounds_lonlat

__all__ = ["LEGEND", "MapPanel", "UPDATE_RATES", "extent_markdown", "frame_camera", "parse_lonlat", "set_view"]

UPDATE_RATES = ("1", "2", "5", "10", "20")
"""Live scene updates per second offered; software-rendered browsers keep up with the low ones only."""
LEGEND = """\
- **blue sphere**: target; while running, green (just visited) → yellow → red (long unvisited)
- **arrow glyph** in a UAV's colour: the UAV at its flight altitude; **thick closed line**: its learnt
  pattern; **thin light line**: its recent trail
- **translucent red volume**: no-flight zone, up to just above the flight altitude
- **translucent yellow volume**: danger zone (allowed; crossings are counted)
- **arrow between targets**: desired path (the UAV's colour) or no-flight path (black)
- **black ring "not u-N"** under a target: a no-flight target for that UAV
- **red ring**: a feature with a problem (see Problems); **white wire sphere**: the selection
- **black bar**: scale; **red N arrow**: north"""


BASEMAP_OFF = "Off: the terrain shows its elevation tint and hillshade. Nothing is fetched until you tick it."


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
                 on_redraw: Callable[[], None], *, scenario: Callable[[], Scenario],
                 set_rate: Callable[[float], None], initial_rate: str = "1") -> None:
        self.server = server
        self.scene = scene
        self.on_redraw = on_redraw
        self.scenario = scenario
        self.notices = notices
        gui = server.gui
        self.fit_scenario = gui.add_button("Fit to scenario", icon=viser.Icon.ZOOM_IN_AREA,
                                           hint="Every tab's camera on the scenario's features")
        self.fit_terrain = gui.add_button("Fit to terrain", icon=viser.Icon.ZOOM_OUT_AREA,
                                          hint="Every tab's camera on the whole DEM")
        self.top_down = gui.add_button("Top-down, north up", icon=viser.Icon.COMPASS,
                                       hint="Look straight down at the whole terrain, north at the top")
        self.goto = gui.add_text("Go to lon, lat", "", hint="WGS84 degrees, e.g. -84.25, 36.21")
        self.rate = gui.add_dropdown("Live updates per second", UPDATE_RATES, initial_value=initial_rate,
                                     hint="Lower it when the page stutters while a run streams (software rendering)")
        self.exaggeration = gui.add_slider("Vertical exaggeration", min=1.0, max=10.0, step=0.5,
                                           initial_value=scene.frame.exaggeration)
        self.detail = gui.add_dropdown("Terrain detail", tuple(DETAIL_LEVELS), initial_value=DEFAULT_DETAIL,
                                       hint="Vertices drawn per side of the terrain (low 97, medium 161, high 257): "
                                            "lower it when the page stutters; picking always uses the full DEM")
        self.labels = gui.add_checkbox("Labels", scene.labels)
        self.extent = gui.add_markdown(extent_markdown(scene.terrain, scene.frame.exaggeration))
        with gui.add_folder("Layers", expand_by_default=False):
            self.layers = {name: gui.add_checkbox(name.capitalize() if name != "uavs" else "UAVs", True)
                           for name in LAYERS}
        for name, box in self.layers.items():
            box.on_update(notices.guard(lambda _, n=name, b=box: scene.set_layer(n, bool(b.value))))
        with gui.add_folder("Basemap", expand_by_default=False):
            self.basemap_on = gui.add_checkbox("Basemap tiles", False,
                                               hint="Drape web map tiles on the terrain instead of the hillshade; "
                                                    "your browser fetches them from the tile server (the editor never does)")
            self.tile_url = gui.add_text("Tile URL", OSM_TEMPLATE, hint="Any XYZ raster tile template: http(s), "
                                         "with {z}, {x} and {y}")
            self.tile_attribution = gui.add_text("Tile attribution", OSM_ATTRIBUTION,
                                                 hint="Shown on the map and here, as the tile provider requires")
            self.basemap_status = gui.add_markdown(BASEMAP_OFF)
        for handle in (self.basemap_on, self.tile_url, self.tile_attribution):
            handle.on_update(notices.guard(lambda _: self._basemap()))
        with gui.add_folder("Legend", expand_by_default=False):
            self.legend = gui.add_markdown(LEGEND)
        self.exaggeration.on_update(notices.guard(lambda _: self._exaggerate()))
        self.labels.on_update(notices.guard(lambda _: self._labels()))
        self.detail.on_update(notices.guard(lambda _: scene.set_detail(DETAIL_LEVELS[str(self.detail.value)])))
        self.fit_scenario.on_click(notices.guard(lambda _: frame_camera(server, scene, scenario(), move_tabs=True)))
        self.fit_terrain.on_click(notices.guard(lambda _: frame_camera(server, scene, Scenario(), move_tabs=True)))
        self.top_down.on_click(notices.guard(lambda _: self.look_down()))
        self.goto.on_update(notices.guard(lambda _: self._go_to()))
        self.rate.on_update(notices.guard(lambda _: set_rate(float(self.rate.value))))
        set_rate(float(initial_rate))

    def look_down(self, centre: tuple[float, float] | None = None, span_m: float | None = None) -> None:
        """Every tab looks straight down (north up) at ``centre`` (scene x, y; default the map centre)."""
        t = self.scene.terrain
        span = span_m if span_m is not None else max(t.width_m, t.height_m)
        cx, cy = centre if centre is not None else (0.0, 0.0)
        top = float(self.scene.frame.scene_z(t.max_elevation_m))
        height = top + 0.5 * span / math.tan(math.radians(25.0)) * 1.1
        # Straight down with +y (north) at the top of the screen: a tiny southward offset fixes the heading.
        set_view(self.server, self.scene, (cx, cy - 1e-3 * span, height), (cx, cy, 0.0))

    def _go_to(self) -> None:
        text = str(self.goto.value).strip()
        if not text:
            return
        lon, lat = parse_lonlat(text)
        x, y = self.scene.terrain.to_xy(lon, lat)
        if not self.scene.terrain.contains_xy(x, y):
            self.notices.show(f"{lon:.5f}, {lat:.5f} is outside the terrain (see its extent below).", error=True)
            return
        sx, sy = x - self.scene.frame.centre_x_m, y - self.scene.frame.centre_y_m
        self.look_down((sx, sy), span_m=max(self.scene.terrain.width_m, self.scene.terrain.height_m) / 6.0)
        self.notices.show(f"Centred on {lon:.5f}, {lat:.5f}.")

    def _basemap(self) -> None:
        if not self.basemap_on.value:
            if self.scene.basemap is not None:
                self.scene.show_basemap(None)
            self.basemap_status.content = BASEMAP_OFF
            return
        wanted = (str(self.tile_url.value).strip(), " ".join(str(self.tile_attribution.value).split()))
        if self.scene.basemap == wanted:
            return
        try:
            self.scene.show_basemap(*wanted)
        except ColmasError:
            self.basemap_on.value = False  # type: ignore[misc]  # viser's setter
            raise
        self._basemap_status()

    def _basemap_status(self) -> None:
        shown, chosen = self.scene.basemap_sent, self.scene.basemap
        if shown is None or chosen is None:
            self.basemap_status.content = BASEMAP_OFF
            return
        host = urlsplit(chosen[0]).netloc
        self.basemap_status.content = (f"Zoom {shown.zoom}: {len(shown.tiles)} tiles from **{escape_md(host)}**, fetched "
                                       f"by your browser. Tiles drawn plain grey were refused by that server (it must "
                                       f"allow cross-origin requests) or could not be reached.  \n_{escape_md(chosen[1])}_")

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
        """Show the current terrain's extent (and the basemap's tiles over it)."""
        self.extent.content = extent_markdown(self.scene.terrain, self.scene.frame.exaggeration)
        self._basemap_status()


def parse_lonlat(text: str) -> tuple[float, float]:
    """``lon, lat`` (comma or space separated, WGS84 degrees); ColmasError naming the fix otherwise."""
    parts = text.replace(",", " ").replace(";", " ").split()
    try:
        lon, lat = (float(v) for v in parts)
    except ValueError:
        raise ColmasError(f"{text!r}: type two numbers, longitude then latitude (e.g. -84.25, 36.21)") from None
    if not (-180 <= lon <= 180 and -90 <= lat <= 90):
        raise ColmasError(f"{text!r}: longitude must be within -180…180 and latitude within -90…90")
    return lon, lat


def set_view(server: viser.ViserServer, scene: MapScene, position: tuple[float, float, float],
             look_at: tuple[float, float, float]) -> None:
    """Move every tab's camera (and "Reset View") to look from ``position`` at ``look_at``."""
    cam = server.initial_camera
    cam.position, cam.look_at, cam.up = position, look_at, (0.0, 0.0, 1.0)
    cam.near = max(1.0, 0.0005 * scene.frame.extent_m)
    cam.far = 20.0 * scene.frame.extent_m
    for client in server.get_clients().values():
        with client.atomic():  # position first: viser's position setter shifts look_at along with it
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = position
            client.camera.look_at = look_at
            client.camera.near = cam.near
            client.camera.far = cam.far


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
        span = 1.35 * max(terrain.width_m, terrain.height_m)  # the whole DEM, corners included
    look_at = (float(centre[0]), float(centre[1]), float(centre[2]))
    position = (float(centre[0]) - 0.15 * span, float(centre[1]) - 0.75 * span, float(centre[2]) + 0.6 * span)
    if move_tabs:
        set_view(server, scene, position, look_at)
        return
    cam = server.initial_camera
    cam.position, cam.look_at, cam.up = position, look_at, (0.0, 0.0, 1.0)
    cam.near = max(1.0, 0.0005 * scene.frame.extent_m)
    cam.far = 20.0 * scene.frame.extent_m
