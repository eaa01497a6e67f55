"""The 3D map of the scenario (paper Figures 3 and 4): terrain, targets, zones, constraints, highlights.

:class:`MapScene` owns the scene nodes of everything the user authors. :meth:`MapScene.draw` takes a
Scenario and re-sends only what changed (zones and constraints are keyed by their content; targets
are one batched mesh). The live layer (:mod:`colmas_app.viewer.live`) recolours and moves the target
markers while a run streams. Scene coordinates come from :class:`colmas_app.viewer.frame.SceneFrame`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from colmas_app.scenario.model import Constraint, Scenario, Zone
from colmas_app.terrain import Terrain
from colmas_app.viewer.authoring import anchor_xy
from colmas_app.viewer.basemap import BasemapGlb, basemap_glb, check_attribution, check_template
from colmas_app.viewer.frame import SceneFrame
from colmas_app.viewer.picking import Shapes
from colmas_app.viewer.shapes import extruded_polygon, hex_rgb, ring, sphere
from colmas_app.viewer.terrain_mesh import DEFAULT_DETAIL, DETAIL_LEVELS, terrain_glb
from colmas_app.world.world import CLEARANCE_M

__all__ = ["LABEL_LIMIT", "LAYERS", "MapScene", "TARGET_RGB", "marker_subdivisions"]

TARGET_RGB = (30, 100, 230)
"""Target marker colour while no run streams idleness."""
NO_FLIGHT_RGB = (220, 30, 30)
DANGER_RGB = (245, 200, 0)
LAYERS = ("targets", "uavs", "zones", "constraints", "patterns", "trails")
"""Scene layers the user can hide (Map panel); each is a frame node whose children are its shapes."""
LABEL_LIMIT = 60
"""Targets are labelled only up to this many (labels cost as much as separate scene nodes)."""
TARGET_TRIANGLES = 20_000
"""Most triangles of all target markers together. Software WebGL slows with them: at 50 UAVs / 500 targets
a run drew 3.5 frames/s with 320-face spheres (160 000 triangles), 5 with 80-face ones, 20 with 20-face ones."""


def marker_subdivisions(count: int) -> int:
    """Icosphere subdivisions of the target markers: the finest (at most 2) within ``TARGET_TRIANGLES``."""
    return next((s for s in (2, 1) if 20 * 4**s * count <= TARGET_TRIANGLES), 0)


def flight_altitude_m(scenario: Scenario, terrain: Terrain, uav: str | None = None) -> float:
    """A UAV's flight altitude [m AMSL] (the scenario's default when ``uav`` is None or has none)."""
    for u in scenario.uavs:
        if u.id == uav and u.altitude_m is not None:
            return u.altitude_m
    alt = scenario.settings.simulation.altitude_m
    return alt if alt is not None else terrain.max_elevation_m + CLEARANCE_M


def nice_length_m(span_m: float) -> float:
    """A 1-2-5 round length close to a quarter of ``span_m``, for the scale bar."""
    raw = span_m / 4.0
    p = 10.0 ** math.floor(math.log10(raw))
    return max(m * p for m in (1.0, 2.0, 5.0) if m * p <= raw)


class MapScene:
    """Scene nodes of the terrain and the authored scenario."""

    def __init__(self, server: viser.ViserServer, terrain: Terrain, *, exaggeration: float = 2.0,
                 detail: int = DETAIL_LEVELS[DEFAULT_DETAIL]) -> None:
        self.server = server
        self.scene = server.scene
        self.frame = SceneFrame(terrain, exaggeration=exaggeration)
        self.labels = True
        """Whether features carry text labels."""
        self.scenario = Scenario()
        self.target_ids: tuple[str, ...] = ()
        self._target_xy: NDArray[np.float64] | None = None
        """Where the live layer last put the targets (local metres), to skip unchanged updates."""
        self._targets: viser.BatchedMeshHandle | None = None
        self._target_labels: dict[str, viser.LabelHandle] = {}
        self._zones: dict[str, tuple[Any, list[Any]]] = {}
        self._constraints: dict[str, tuple[Any, list[Any]]] = {}
        self._highlight: list[Any] = []
        self._problems: Any = None
        self._selected: str | None = None
        self._problem_ids: set[str] = set()
        self._sphere = sphere()
        self._ring = ring()
        self._terrain_node: viser.GlbHandle | None = None
        self.basemap: tuple[str, str] | None = None
        """(URL template, attribution) of the tiles draped instead of the hillshade; None: the hillshade."""
        self._basemap_nodes: list[Any] = []
        self.basemap_sent: BasemapGlb | None = None
        """The basemap as last sent (zoom, tiles, URLs), None while the hillshade shows."""
        self.detail = detail
        """Most vertices per side of the drawn terrain."""
        self.uav_markers: tuple[tuple[str, ...], NDArray[np.float64], float] = ((), np.zeros((0, 3)), 0.0)
        """(ids, scene centres, radius) of the UAV glyphs as the live layer last drew them."""
        self.on_node_click: Any = None
        """Called with the click event of any pickable node (it also gives viser's hover outline)."""
        self.layers = {name: self.scene.add_frame(f"/layers/{name}", show_axes=False) for name in LAYERS}
        """Frame nodes of the hideable layers (hiding one hides, and stops picking, its shapes)."""
        self._build_terrain()

    def set_layer(self, name: str, visible: bool) -> None:
        self.layers[name].visible = visible

    def layer_visible(self, name: str) -> bool:
        return bool(self.layers[name].visible)

    # ------------------------------------------------------------------ terrain
    @property
    def terrain(self) -> Terrain:
        return self.frame.terrain

    def set_detail(self, vertices_per_side: int) -> None:
        """Draw the terrain with at most this many vertices per side (display only; picking keeps the full grid)."""
        if vertices_per_side != self.detail:
            self.detail = vertices_per_side
            self._send_terrain_mesh()

    def _send_terrain_mesh(self) -> None:
        f = self.frame
        self._terrain_node = self.scene.add_glb("/terrain", terrain_glb(f.terrain, f, self.detail),
                                                scale=(1.0, 1.0, f.exaggeration), cast_shadow=False,
                                                receive_shadow=False, visible=self.basemap is None)
        self._send_basemap()

    # ------------------------------------------------------------------ basemap
    def show_basemap(self, template: str | None, attribution: str = "") -> BasemapGlb | None:
        """Drape XYZ tiles from ``template`` on the terrain in place of the hillshade (None: the hillshade again).

        The browser fetches the tiles (see :mod:`colmas_app.viewer.basemap`); ``attribution`` is shown on the map.
        """
        self.basemap = (check_template(template), check_attribution(attribution)) if template is not None else None
        if self._terrain_node is not None:
            self._terrain_node.visible = self.basemap is None
        return self._send_basemap()

    def _send_basemap(self) -> BasemapGlb | None:
        for h in self._basemap_nodes:
            h.remove()
        self._basemap_nodes = []
        self.basemap_sent = None
        if self.basemap is None:
            return None
        f = self.frame
        template, attribution = self.basemap
        out = basemap_glb(f.terrain, f, template, vertex_budget=self.detail ** 2)
        self._basemap_nodes.append(self.scene.add_glb("/basemap", out.glb, scale=(1.0, 1.0, f.exaggeration),
                                                      cast_shadow=False, receive_shadow=False))
        self._basemap_nodes.append(self.scene.add_label(
            "/basemap_attribution", attribution, anchor="top-right", font_screen_scale=0.9,
            position=(f.terrain.width_m / 2, -f.terrain.height_m / 2 - 2.0 * f.marker_m, 0.0)))
        self.basemap_sent = out
        return out

    def _build_terrain(self) -> None:
        f = self.frame
        self._send_terrain_mesh()
        bar_m = nice_length_m(f.terrain.width_m)
        x0 = -f.centre_x_m + 0.05 * f.terrain.width_m
        y0 = -f.centre_y_m - 0.04 * f.terrain.height_m
        pts = np.array([[[x0, y0, 0.0], [x0 + bar_m, y0, 0.0]]])
        ticks = np.array([[[x, y0 - f.marker_m, 0.0], [x, y0 + f.marker_m, 0.0]] for x in (x0, x0 + bar_m)])
        self.scene.add_line_segments("/scale_bar", np.vstack([pts, ticks]), colors=(20, 20, 20),
                                     thickness=3.0, thickness_units="screen")
        text = f"{bar_m / 1000:g} km" if bar_m >= 1000 else f"{bar_m:g} m"
        self.scene.add_label("/scale_bar/label", text, position=(x0 + bar_m / 2, y0 - 2 * f.marker_m, 0.0),
                             anchor="top-center")
        # A compass: a red arrow pointing north (+y) beyond the map's north-east corner.
        cx, cy = f.terrain.width_m / 2 + 0.04 * f.terrain.width_m, f.terrain.height_m / 2 - 0.08 * f.terrain.height_m
        top = float(f.scene_z(f.terrain.max_elevation_m))
        length = 0.08 * f.terrain.height_m
        self.scene.add_arrows("/compass", np.array([[[cx, cy, top], [cx, cy + length, top]]]), colors=(200, 20, 20),
                              shaft_radius=0.4 * f.marker_m, head_radius=1.2 * f.marker_m, head_length=3.0 * f.marker_m)
        self.scene.add_label("/compass/label", "N", position=(cx, cy + length + 2 * f.marker_m, top),
                             anchor="bottom-center")

    def set_terrain(self, terrain: Terrain) -> None:
        """Show another terrain; every feature is redrawn in the new frame."""
        self.frame = SceneFrame(terrain, exaggeration=self.frame.exaggeration)
        self._build_terrain()
        self.redraw()

    def set_exaggeration(self, exaggeration: float) -> None:
        self.frame = SceneFrame(self.frame.terrain, exaggeration=exaggeration)
        if self._terrain_node is not None:
            self._terrain_node.scale = (1.0, 1.0, exaggeration)
        if self._basemap_nodes:
            self._basemap_nodes[0].scale = (1.0, 1.0, exaggeration)
        self.redraw()

    def set_labels(self, on: bool) -> None:
        self.labels = on
        self.redraw()

    def redraw(self) -> None:
        """Re-send every feature (after a frame change)."""
        for fid in list(self._zones):
            self._drop(self._zones, fid)
        for fid in list(self._constraints):
            self._drop(self._constraints, fid)
        self.target_ids = ()
        self.draw(self.scenario)

    # ------------------------------------------------------------------ features
    def draw(self, scenario: Scenario) -> None:
        """Show ``scenario``, re-sending only the nodes whose content changed."""
        self.scenario = scenario
        with self.server.atomic():
            self._draw_targets(scenario)
            self._sync(self._zones, {z.id: z for z in scenario.zones}, self._zone_key, self._add_zone)
            self._sync(self._constraints, {c.id: c for c in scenario.constraints}, self._constraint_key,
                       self._add_constraint)
            self._draw_highlights()

    def _sync(self, drawn: dict[str, tuple[Any, list[Any]]], wanted: dict[str, Any],
              key_of: Any, add: Any) -> None:
        for fid in [f for f in drawn if f not in wanted]:
            self._drop(drawn, fid)
        for fid, feature in wanted.items():
            key = key_of(feature)
            if fid in drawn and drawn[fid][0] == key:
                continue
            self._drop(drawn, fid)
            handles = add(feature)
            if handles:
                drawn[fid] = (key, handles)

    @staticmethod
    def _drop(drawn: dict[str, tuple[Any, list[Any]]], fid: str) -> None:
        entry = drawn.pop(fid, None)
        for h in entry[1] if entry else []:
            h.remove()

    def target_points(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Scene centres of target markers at local (M, 2) positions (resting on the ground)."""
        m = self.frame.marker_m
        return self.frame.ground(xy[:, 0], xy[:, 1], above_m=m).reshape(-1, 3)

    def _draw_targets(self, scenario: Scenario) -> None:
        ids = tuple(t.id for t in scenario.targets)
        xy = self.frame.lonlat_to_xy([t.position[0] for t in scenario.targets],
                                     [t.position[1] for t in scenario.targets]).reshape(-1, 2)
        pts = self.target_points(xy)
        if len(ids) != len(self.target_ids) or self._targets is None:
            if self._targets is not None:
                self._targets.remove()
                self._targets = None
            if ids:
                v, f = sphere(marker_subdivisions(len(ids)))
                self._targets = self._clickable(self.scene.add_batched_meshes_simple(
                    "/layers/targets/markers", v * self.frame.marker_m, f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (len(ids), 1)),
                    batched_positions=pts, batched_colors=np.tile(TARGET_RGB, (len(ids), 1)).astype(np.uint8),
                    cast_shadow=False, receive_shadow=False, lod="off"))
        elif self._targets is not None:
            self._targets.batched_positions = pts.astype(np.float32)
        self.target_ids = ids
        self._target_xy = None
        self._draw_target_labels(ids, pts)

    def _draw_target_labels(self, ids: tuple[str, ...], pts: NDArray[np.float64]) -> None:
        wanted = dict(zip(ids, pts, strict=True)) if self.labels and len(ids) <= LABEL_LIMIT else {}
        for fid in [f for f in self._target_labels if f not in wanted]:
            self._target_labels.pop(fid).remove()
        for fid, p in wanted.items():
            pos = p + np.array([0.0, 0.0, 1.2 * self.frame.marker_m])
            label = self._target_labels.get(fid)
            if label is None:
                self._target_labels[fid] = self.scene.add_label(f"/layers/targets/labels/{fid}", fid, position=pos,
                                                                 anchor="bottom-center", font_screen_scale=0.8)
            elif not np.allclose(label.position, pos):
                label.position = pos

    def show_target_state(self, ids: tuple[str, ...], xy: NDArray[np.float64], colours: NDArray[np.uint8]) -> None:
        """Live update of the target markers (moving targets, idleness colours); ignored if the set differs."""
        if self._targets is None or ids != self.target_ids:
            return
        if self._target_xy is None or not np.array_equal(xy, self._target_xy):
            self._targets.batched_positions = self.target_points(xy).astype(np.float32)
            self._target_xy = np.array(xy, dtype=float)
        if not np.array_equal(colours, self._targets.batched_colors):
            self._targets.batched_colors = colours

    def target_colours(self) -> NDArray[np.uint8]:
        """The target markers' current colours."""
        if self._targets is None:
            return np.zeros((0, 3), dtype=np.uint8)
        return np.asarray(self._targets.batched_colors, dtype=np.uint8)

    def reset_target_colours(self) -> None:
        if self._targets is not None:
            self._targets.batched_colors = np.tile(TARGET_RGB, (len(self.target_ids), 1)).astype(np.uint8)

    def _zone_key(self, z: Zone) -> tuple[Any, ...]:
        return (z, flight_altitude_m(self.scenario, self.terrain), self.labels)

    def _zone_top(self) -> float:
        """Scene z of every zone's top: a little above the flight altitude."""
        return float(self.frame.scene_z(flight_altitude_m(self.scenario, self.terrain))) + 3.0 * self.frame.marker_m

    def _clickable(self, handle: Any) -> Any:
        if self.on_node_click is not None:
            handle.on_click(self.on_node_click)
        return handle

    def _add_zone(self, z: Zone) -> list[Any]:
        f = self.frame
        rgb = NO_FLIGHT_RGB if z.kind == "no_flight_zone" else DANGER_RGB
        top = self._zone_top()
        name = f"/layers/zones/{z.id}"
        handles: list[Any] = []
        if z.centre is not None and z.radius_m is not None:
            x, y = f.lonlat_to_xy(z.centre[0], z.centre[1])
            centre = f.to_scene(x, y, f.base_m)
            handles.append(self._clickable(self.scene.add_cylinder(
                name, radius=z.radius_m, height=top, color=rgb, opacity=0.35, radial_segments=48,
                position=centre + np.array([0.0, 0.0, top / 2]), cast_shadow=False, receive_shadow=False)))
            label_at = np.array([0.0, 0.0, top / 2])
        else:
            assert z.polygon is not None
            xy = f.lonlat_to_xy([p[0] for p in z.polygon], [p[1] for p in z.polygon])
            sxy = xy - np.array([f.centre_x_m, f.centre_y_m])
            v, faces = extruded_polygon(sxy, 0.0, top)
            handles.append(self._clickable(self.scene.add_mesh_simple(
                name, v, faces, color=rgb, opacity=0.35, side="double", cast_shadow=False, receive_shadow=False)))
            loop = np.column_stack([sxy, np.full(len(sxy), top)])
            segs = np.stack([loop, np.roll(loop, -1, axis=0)], axis=1)
            handles.append(self.scene.add_line_segments(f"{name}_outline", segs, colors=rgb, thickness=3.0,
                                                        thickness_units="screen"))
            label_at = np.array([*sxy.mean(axis=0), top])
        if self.labels:
            handles.append(self.scene.add_label(f"{name}_label", z.name or z.id, anchor="bottom-center",
                                                position=label_at + (handles[0].position if z.centre is not None else 0.0)))
        return handles

    def _constraint_key(self, c: Constraint) -> tuple[Any, ...]:
        ends = [c.target] if c.kind == "no_flight_target" else [c.from_target, c.to_target]
        where = tuple(t.position for t in self.scenario.targets if t.id in ends)
        colour = next((u.colour for u in self.scenario.uavs if u.id == c.uav), "")
        return (c, where, colour, self.labels)

    def _add_constraint(self, c: Constraint) -> list[Any]:
        f, m = self.frame, self.frame.marker_m
        s = self.scenario
        name = f"/layers/constraints/{c.id}"
        if c.kind == "no_flight_target":
            t = next((t for t in s.targets if t.id == c.target), None)
            if t is None:
                return []
            x, y = f.lonlat_to_xy(*t.position)
            p = f.ground(x, y, above_m=0.3 * m)
            v, faces = self._ring
            handles: list[Any] = [self._clickable(self.scene.add_mesh_simple(
                name, v * (2.0 * m), faces, color=(0, 0, 0), position=p, side="double", cast_shadow=False,
                receive_shadow=False))]
            if self.labels:  # a child node: removed with the ring, so not kept as a handle of its own
                self.scene.add_label(f"{name}/label", f"not {c.uav}", position=(0.0, -2.2 * m, 0.0),
                                     anchor="top-center", font_screen_scale=0.8)
            return handles
        ends = self._arrow_ends(c)
        if ends is None:
            return []
        pts = np.array([ends])
        uav = next((x for x in s.uavs if x.id == c.uav), None)
        rgb = hex_rgb(uav.colour) if c.kind == "desired_path" and uav is not None else (0, 0, 0)
        return [self.scene.add_arrows(name, pts, colors=rgb, shaft_radius=0.25 * m, head_radius=0.7 * m,
                                      head_length=1.8 * m)]

    def _arrow_ends(self, c: Constraint) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """Scene start and end of a path constraint's arrow (None when not drawn)."""
        f, m = self.frame, self.frame.marker_m
        ends = [next((t for t in self.scenario.targets if t.id == tid), None) for tid in (c.from_target, c.to_target)]
        if ends[0] is None or ends[1] is None:
            return None
        xy = f.lonlat_to_xy([e.position[0] for e in ends if e], [e.position[1] for e in ends if e])
        a, b = f.ground(xy[:, 0], xy[:, 1], above_m=2.5 * m)
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 3.0 * m:
            return None
        u = d / length
        return a + 1.2 * m * u, b - 1.2 * m * u

    # ------------------------------------------------------------------ picking
    def pick_shapes(self) -> Shapes:
        """Every pickable shape as drawn now (see :mod:`colmas_app.viewer.picking`)."""
        f, m, s = self.frame, self.frame.marker_m, self.scenario
        spheres: list[tuple[str, NDArray[np.float64], float]] = []
        if self._targets is not None and len(self.target_ids) and self.layer_visible("targets"):
            pts = np.asarray(self._targets.batched_positions, dtype=float).reshape(-1, 3)
            spheres += [(fid, p, m) for fid, p in zip(self.target_ids, pts, strict=False)]
        ids, uav_pts, radius = self.uav_markers
        if self.layer_visible("uavs"):
            spheres += [(fid, p, radius) for fid, p in zip(ids, uav_pts, strict=False)]
        rings, capsules = [], []
        for c in s.constraints if self.layer_visible("constraints") else ():
            if c.kind == "no_flight_target":
                t = next((t for t in s.targets if t.id == c.target), None)
                if t is not None:
                    x, y = f.lonlat_to_xy(*t.position)
                    rings.append((c.id, f.ground(x, y, above_m=0.3 * m), 1.6 * m, 2.0 * m))
            elif (ends := self._arrow_ends(c)) is not None:
                capsules.append((c.id, ends[0], ends[1], 0.7 * m))
        top = self._zone_top()
        cylinders, prisms = [], []
        for z in s.zones if self.layer_visible("zones") else ():
            if z.centre is not None and z.radius_m is not None:
                cylinders.append((z.id, f.lonlat_to_xy(*z.centre) - [f.centre_x_m, f.centre_y_m], z.radius_m, 0.0, top))
            elif z.polygon is not None:
                xy = f.lonlat_to_xy([p[0] for p in z.polygon], [p[1] for p in z.polygon])
                prisms.append((z.id, xy - [f.centre_x_m, f.centre_y_m], 0.0, top))
        return Shapes(spheres, rings, capsules, cylinders, prisms)

    # ------------------------------------------------------------------ highlights
    def show_selection(self, feature_id: str | None) -> None:
        self._selected = feature_id
        self._draw_highlights()

    @property
    def problem_ids(self) -> set[str]:
        """Features ringed in red."""
        return set(self._problem_ids)

    def show_problems(self, feature_ids: set[str]) -> None:
        self._problem_ids = set(feature_ids)
        self._draw_highlights()

    def anchor_point(self, feature_id: str, *, above_m: float = 0.0) -> NDArray[np.float64] | None:
        """Scene point on the ground under a feature's anchor (see :func:`anchor_xy`)."""
        feature = self.scenario.get(feature_id)
        xy = anchor_xy(feature, self.scenario, self.frame) if feature is not None else None
        if xy is None:
            return None
        return self.frame.ground(xy[0], xy[1], above_m=above_m)

    def _draw_highlights(self) -> None:
        for h in self._highlight:
            h.remove()
        self._highlight = []
        m = self.frame.marker_m
        feature = self.scenario.get(self._selected) if self._selected else None
        p = self.anchor_point(self._selected, above_m=m) if self._selected else None
        if feature is not None and p is not None:
            radius = (feature.radius_m or 0.0) + m if isinstance(feature, Zone) and feature.radius_m else 2.2 * m
            v, faces = self._sphere
            self._highlight.append(self.scene.add_mesh_simple(
                "/selection", v * np.array([radius, radius, 2.2 * m], dtype=np.float32), faces, color=(255, 255, 255),
                wireframe=True, position=p, cast_shadow=False, receive_shadow=False))
        pts = [q for fid in sorted(self._problem_ids) if (q := self.anchor_point(fid, above_m=0.5 * m)) is not None]
        if pts:
            v, faces = self._ring
            self._highlight.append(self.scene.add_batched_meshes_simple(
                "/problems", v * (3.0 * m), faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (len(pts), 1)),
                batched_positions=np.array(pts), batched_colors=np.tile((255, 0, 0), (len(pts), 1)).astype(np.uint8),
                side="double", cast_shadow=False, receive_shadow=False, lod="off"))
