"""Authoring on the map (paper Figures 3 and 4): the Mode dropdown and what a click on the terrain does.

A scene click arrives as a ray. What is drawn under the cursor comes first
(:func:`colmas_app.viewer.picking.pick_ray`: UAV glyphs, targets, constraint arrows and rings, zone
volumes and tops, nearest to the camera): a click on a drawn feature selects it in every mode (or
uses the target in the constraint modes). Only a click on bare terrain, found by
:meth:`SceneFrame.pick`, places something in the current mode: add a target / UAV / zone there,
a polygon corner; in select mode it clears the selection, as does a click off the map. Pickable
nodes also carry a click handler so viser outlines them under the cursor. Shift+click on a drawn
feature adds it to the selection or takes it out (viser sends the held modifiers with a scene
click); shift+click on bare terrain moves the one selected feature there. The selected point
feature also gets a drag handle. Delete removes every selected feature in one undoable step. The
**inspect** and **measure** modes answer a click with the terrain under it
(:mod:`colmas_app.viewer.measure`). Undo/redo are here too. Every edit goes through the session.

A click on a pickable node reaches the server twice (a node report and a scene report, either may be
late or missing): :class:`~colmas_app.viewer.clicks.ClickPairs` handles the first and skips its
other report, and every callback of the editor runs on one
:class:`~colmas_app.viewer.clicks.SerialQueue`, in the order the browsers sent them.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any, Literal, cast

import numpy as np
import viser

from colmas_app.scenario.model import ConstraintKind, Scenario, Target, Uav, Zone, ZoneKind
from colmas_app.viewer.authoring import (
    KIND_LABELS,
    add_constraint,
    add_polygon_zone,
    add_target,
    add_uav,
    add_zone,
    default_zone_radius_m,
    describe_change,
    move_feature,
    pick_feature,
)
from colmas_app.viewer.clicks import ClickPairs, ReportKind, SerialQueue, screen_tolerance
from colmas_app.viewer.measure import MeasureTool, point_readout
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.picking import pick_ray
from colmas_app.viewer.scene import MapScene, flight_altitude_m
from colmas_app.viewer.session import EditSession

__all__ = ["MODES", "Editor", "Mode"]

Mode = Literal["select", "inspect", "measure", "add target", "add UAV", "add no-flight zone", "add danger zone",
               "draw no-flight polygon", "draw danger polygon", "desired path", "no-flight path", "no-flight target"]
MODES: tuple[Mode, ...] = ("select", "inspect", "measure", "add target", "add UAV", "add no-flight zone", "add danger zone",
                           "draw no-flight polygon", "draw danger polygon", "desired path", "no-flight path",
                           "no-flight target")
_POLYGON_KIND: dict[str, ZoneKind] = {"draw no-flight polygon": "no_flight_zone", "draw danger polygon": "danger_zone"}
_CONSTRAINT_OF: dict[str, ConstraintKind] = {"desired path": "desired_path", "no-flight path": "no_flight_path",
                                             "no-flight target": "no_flight_target"}
_HINTS: dict[str, str] = {
    "select": "Click a feature to select it; shift+click adds it to the selection (or takes it out); "
              "shift+click on bare terrain moves the one selected feature there.",
    "inspect": "Click the terrain: its lon/lat, elevation AMSL and the height of the flight altitude above it.",
    "measure": "Click points on the terrain to measure the ground distance along them; Esc clears.",
    "add target": "Click the terrain to add a target.",
    "add UAV": "Click the terrain to add a UAV start.",
    "add no-flight zone": "Click the terrain to add a no-flight zone (red).",
    "add danger zone": "Click the terrain to add a danger zone (yellow).",
    "draw no-flight polygon": "Click the polygon's corners on the terrain, then press **Finish polygon**.",
    "draw danger polygon": "Click the polygon's corners on the terrain, then press **Finish polygon**.",
    "desired path": "Choose the UAV, then click the initial and the final target.",
    "no-flight path": "Choose the UAV, then click the initial and the final target.",
    "no-flight target": "Choose the UAV, then click the target it must never visit.",
}
PICK_PIXELS = 18.0
"""How far from a target (in screen pixels) a constraint click on the ground still takes it."""
_TERRAIN_TOOLS = ("inspect", "measure")
SELECTION_COLOUR = (255, 255, 255)
SLACK_PIXELS = 6.0
"""How many screen pixels beyond a marker's drawn edge a click still hits it."""
NO_UAV = "(no UAV)"


class Editor:
    """The Edit panel and the scene click handlers."""

    def __init__(self, server: viser.ViserServer, session: EditSession, scene: MapScene, notices: Notices) -> None:
        self.server = server
        self.session = session
        self.map = scene
        self.notices = notices
        self.pending: str | None = None
        """First target of a path constraint being drawn."""
        gui = server.gui
        self.mode = gui.add_dropdown("Mode", MODES, initial_value="select", hint="What a click on the map does")
        self.uav = gui.add_dropdown("Constraint UAV", (NO_UAV,), hint="The UAV a drawn constraint applies to")
        self.hint = gui.add_markdown(_HINTS["select"])
        self.readout = gui.add_markdown("", visible=False)
        """What inspect and measure clicks found."""
        self.measure = MeasureTool(server, scene, self.readout)
        self._marks: viser.LineSegmentsHandle | None = None
        self.undo_button = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP, disabled=True, hint="Ctrl+Z")
        self.redo_button = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP, disabled=True, hint="Ctrl+Y")
        self.delete_button = gui.add_button("Delete selected", icon=viser.Icon.TRASH, color="red", disabled=True,
                                            hint="Delete key")
        self.deselect_button = gui.add_button("Deselect", icon=viser.Icon.X,
                                              hint="Esc: clear the selection, cancel a polygon or path being drawn")
        self.finish_button = gui.add_button("Finish polygon", icon=viser.Icon.POLYGON, disabled=True,
                                            hint="Close the polygon being drawn into a zone (3 corners or more)")
        self._drag: viser.TransformControlsHandle | None = None
        self.corners: list[tuple[float, float]] = []
        """Local [m] corners of the polygon zone being drawn."""
        self._draft: viser.LineSegmentsHandle | None = None

        self._mode_seen: str = self.mode.value
        """The mode whose draft (pending, corners, measure points) the editor holds."""
        self._mode_lock = threading.Lock()
        self.queue = SerialQueue("colmas-editor")
        """The editor's callbacks, one at a time in the order the browsers sent them."""
        self.pairs = ClickPairs()
        """Which click reports are a node click's scene report (or the other way round)."""
        self.click_listeners: list[Callable[[Any], None]] = []
        """Also told of every click (its first report) after the editor, on the editor's queue."""
        serial = self.serial
        self.mode.on_update(serial(lambda _: self.follow_mode()))
        self.undo_button.on_click(serial(self._undo))
        self.redo_button.on_click(serial(self._redo))
        self.delete_button.on_click(serial(lambda _: self.delete_selected()))
        self.deselect_button.on_click(serial(lambda _: self.escape()))
        self.finish_button.on_click(serial(lambda _: self.finish_polygon()))
        scene.on_node_click = serial(lambda e: self.click_report(e, "node"))
        server.scene.on_click()(serial(lambda e: self.click_report(e, "scene")))
        server.scene.on_click(modifier="shift")(serial(self._on_shift_click))
        self.refresh()

    def serial(self, func: Callable[[Any], Any]) -> Any:
        """``func`` as a viser callback run on the editor's queue, its errors shown as messages."""
        return self.queue.wrap(self.notices.guard(func))

    def close(self) -> None:
        """Handle no more queued callbacks (the app is stopping)."""
        self.queue.close()

    # ------------------------------------------------------------------ state shown
    def refresh(self) -> None:
        """Follow the session: undo/redo availability, the UAV choices, the drag handle."""
        s = self.session
        self.undo_button.disabled = not s.can_undo
        self.redo_button.disabled = not s.can_redo
        self.delete_button.disabled = not s.selection
        ids = tuple(u.id for u in s.scenario.uavs) or (NO_UAV,)
        if tuple(self.uav.options) != ids:
            current = self.uav.value
            self.uav.options = ids
            self.uav.value = current if current in ids else ids[0]  # type: ignore[misc]  # viser's setter
        self._place_drag_handle()
        self._mark_selection()
        self.measure.follow_frame()

    def _mark_selection(self) -> None:
        """A white ring around every feature selected besides the primary one (which the scene highlights)."""
        if self._marks is not None:
            self._marks.remove()
            self._marks = None
        m = self.map.frame.marker_m
        centres = [p for fid in self.session.selection[:-1] if (p := self.map.anchor_point(fid, above_m=m)) is not None]
        if not centres:
            return
        a = np.linspace(0.0, 2.0 * math.pi, 25)
        circle = 2.6 * m * np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        rings = np.array(centres)[:, None, :] + circle[None, :, :]
        segs = np.stack([rings[:, :-1], rings[:, 1:]], axis=2).reshape(-1, 2, 3).astype(np.float32)
        self._marks = self.server.scene.add_line_segments("/selection_extra", points=segs, colors=SELECTION_COLOUR,
                                                          thickness=3.0, thickness_units="screen")

    def _undo(self, _: object) -> None:
        before = self.session.scenario
        if not self.session.undo():
            self.notices.show("Nothing to undo.")
            return
        self.notices.show(f"Undone: {describe_change(before, self.session.scenario)}.")

    def _redo(self, _: object) -> None:
        before = self.session.scenario
        if not self.session.redo():
            self.notices.show("Nothing to redo.")
            return
        self.notices.show(f"Redone: {describe_change(before, self.session.scenario)}.")

    def escape(self) -> None:
        """Esc: drop the selection and whatever is half-drawn (polygon corners, a path's first target)."""
        self.pending = None
        self._set_corners([])
        self.measure.clear()
        self.readout.content = ""
        self.session.select(None)
        self.hint.content = _HINTS[self.mode.value]

    def follow_mode(self) -> None:
        """A new mode drops what the last one had half-drawn (a path's first target, corners, measure points).

        Called on a mode change and before every click, so a click in the new mode never lands in the
        old mode's draft, and a late mode callback never wipes the new mode's first click, whichever of
        the two runs first (a mode set by the server runs its callback later, on the queue).
        """
        with self._mode_lock:
            mode = self.mode.value
            if mode == self._mode_seen:
                return
            self._mode_seen = mode
            self.pending = None
            self._set_corners([])
            self.measure.clear()
            self.readout.content = ""
            self.readout.visible = mode in _TERRAIN_TOOLS
            self.hint.content = _HINTS[mode]

    # ------------------------------------------------------------------ polygon zones
    def _set_corners(self, corners: list[tuple[float, float]]) -> None:
        self.corners = corners
        self.finish_button.disabled = len(corners) < 3
        if self._draft is not None:
            self._draft.remove()
            self._draft = None
        if len(corners) >= 2:
            f = self.map.frame
            xy = np.array(corners)
            pts = f.ground(xy[:, 0], xy[:, 1], above_m=f.marker_m)
            ring = np.vstack([pts, pts[:1]]) if len(corners) >= 3 else pts
            segs = np.stack([ring[:-1], ring[1:]], axis=1)
            self._draft = self.server.scene.add_line_segments("/polygon_draft", points=segs,
                                                              colors=(40, 40, 40), thickness=3.0,
                                                              thickness_units="screen")

    def finish_polygon(self) -> None:
        """Turn the corners clicked so far into a polygon zone of the mode's kind."""
        self.follow_mode()
        kind = _POLYGON_KIND.get(self.mode.value)
        if kind is None or len(self.corners) < 3:
            self.hint.content = "Click at least three corners first."
            return
        xy = np.array(self.corners)
        lon, lat = self.map.frame.terrain.to_lonlat(xy[:, 0], xy[:, 1])
        ring = [(float(a), float(b)) for a, b in zip(lon, lat, strict=True)]
        self._set_corners([])
        scenario, fid = add_polygon_zone(self.session.scenario, kind, ring)
        self.session.apply(scenario, f"add {fid}")
        self.session.select(fid)
        self.hint.content = _HINTS[self.mode.value]
        self.notices.show(f"Added polygon zone {fid} ({len(ring)} corners).")

    # ------------------------------------------------------------------ clicks
    def click_report(self, event: Any, kind: ReportKind) -> None:
        """A scene click or a click on a pickable node: the first report of a click is handled, its other one not."""
        screen = (float(event.screen_pos[0]), float(event.screen_pos[1]))
        origin = (float(event.ray_origin[0]), float(event.ray_origin[1]), float(event.ray_origin[2]))
        if self.pairs.is_second_report(kind, int(event.client_id), screen, origin, screen_tolerance(event.client)):
            return
        self._on_click(event)
        for listener in self.click_listeners:
            listener(event)

    def _on_click(self, event: Any) -> None:
        """What a click (either report of it) does: a drawn feature under it first, else the terrain."""
        self.follow_mode()
        f = self.map.frame
        xy = f.pick(event.ray_origin, event.ray_direction)
        if self.mode.value in _TERRAIN_TOOLS:
            if xy is None:
                self.hint.content = "That click missed the terrain."
            elif self.mode.value == "inspect":
                self.inspect(xy)
            else:
                self.measure.add(xy)
            return
        hit = None
        if self.mode.value not in _POLYGON_KIND:
            terrain_t = None
            if xy is not None:
                terrain_t = float(np.linalg.norm(f.ground(xy[0], xy[1]) - np.asarray(event.ray_origin)))
            hit = pick_ray(self.map.pick_shapes(), event.ray_origin, event.ray_direction, terrain_t=terrain_t,
                           slack_rad=SLACK_PIXELS * _radians_per_pixel(event.client))
        if hit is not None:
            self.click_feature(hit)
            return
        if xy is None or self.mode.value == "select":
            self.session.select(None)  # nothing drawn under the cursor: off the map, or bare terrain
            if xy is None:
                self.hint.content = "That click missed the terrain: nothing selected."
            return
        self.click_at(xy, tolerance_m=self._tolerance_m(event, xy))

    def click_feature(self, fid: str) -> None:
        """A click on a drawn feature: the target of a constraint being drawn, else select it."""
        self.follow_mode()
        mode = self.mode.value
        if mode in _CONSTRAINT_OF and isinstance(self.session.scenario.get(fid), Target):
            self._constraint_click(_CONSTRAINT_OF[mode], None, 0.0, target=fid)
            return
        self.session.select(fid)
        if mode != "select":
            self.hint.content = f"Selected {fid} (click bare terrain to place)."

    def inspect(self, xy: tuple[float, float]) -> None:
        """The readout of the terrain at local ``xy`` [m], for the selected UAV's altitude (else the default)."""
        s = self.session.scenario
        uav = self.session.selected if isinstance(s.get(self.session.selected or ""), Uav) else None
        altitude = flight_altitude_m(s, self.session.terrain, uav)
        readout = point_readout(self.session.terrain, xy, altitude)
        self.readout.content = readout.markdown(f"UAV {escape_md(uav)}" if uav else "The flight altitude")

    def _on_shift_click(self, event: viser.SceneClickEvent) -> None:
        """Shift+click: a drawn feature joins (or leaves) the selection; bare terrain moves the one selected."""
        f = self.map.frame
        xy = f.pick(event.ray_origin, event.ray_direction)
        terrain_t = None if xy is None else float(np.linalg.norm(f.ground(xy[0], xy[1]) - np.asarray(event.ray_origin)))
        hit = pick_ray(self.map.pick_shapes(), event.ray_origin, event.ray_direction, terrain_t=terrain_t,
                       slack_rad=SLACK_PIXELS * _radians_per_pixel(event.client))
        if hit is not None:
            self.session.toggle(hit)
            n = len(self.session.selection)
            self.hint.content = f"{n} feature{'s' if n != 1 else ''} selected (shift+click adds or removes)."
        elif xy is not None and len(self.session.selection) == 1:
            self.move_selected(xy)

    def _tolerance_m(self, event: viser.SceneClickEvent, xy: tuple[float, float]) -> float:
        """Metres on the ground covered by PICK_PIXELS at the clicked place (at least two marker radii)."""
        f = self.map.frame
        hit = f.ground(xy[0], xy[1])
        distance = float(np.linalg.norm(hit - np.asarray(event.ray_origin)))
        return max(2.0 * f.marker_m, PICK_PIXELS * distance * _radians_per_pixel(event.client))

    def click_at(self, xy: tuple[float, float], *, tolerance_m: float) -> None:
        """What a click at local ``xy`` [m] does in the current mode."""
        self.follow_mode()
        mode = self.mode.value
        s = self.session.scenario
        at = self.map.frame.terrain.to_lonlat(xy[0], xy[1])
        new: tuple[Scenario, str | None]
        if mode == "select":
            self.session.select(pick_feature(s, self.map.frame, xy, tolerance_m))
            return
        if mode == "add target":
            new = add_target(s, at)
        elif mode == "add UAV":
            new = add_uav(s, at)
        elif mode in _POLYGON_KIND:
            self._set_corners([*self.corners, xy])
            n = len(self.corners)
            self.hint.content = (f"{n} corner{'s' if n != 1 else ''}: "
                                 + ("click more, or press **Finish polygon**." if n >= 3 else "click more corners."))
            return
        elif mode in ("add no-flight zone", "add danger zone"):
            kind: ZoneKind = "no_flight_zone" if mode == "add no-flight zone" else "danger_zone"
            new = add_zone(s, kind, at, default_zone_radius_m(self.map.frame))
        else:
            self._constraint_click(_CONSTRAINT_OF[mode], xy, tolerance_m)
            return
        scenario, fid = new
        assert fid is not None
        self.session.apply(scenario, f"add {fid}")
        self.session.select(fid)
        self.notices.show(f"Added {fid} at {at[0]:.5f}, {at[1]:.5f}.")

    def _constraint_click(self, kind: ConstraintKind, xy: tuple[float, float] | None, tolerance_m: float, *,
                          target: str | None = None) -> None:
        s = self.session.scenario
        uav = self.uav.value
        if uav not in {u.id for u in s.uavs}:
            self.hint.content = "Add a UAV first: constraints belong to one UAV."
            return
        if target is None and xy is not None:
            target = pick_feature(s, self.map.frame, xy, tolerance_m, kinds=("target",))
        if target is None:
            self.hint.content = "Click on a target (none is close to that click)."
            return
        if kind != "no_flight_target" and self.pending is None:
            self.pending = target
            self.session.select(target)
            self.hint.content = f"From **{escape_md(target)}**: now click the final target."
            return
        first, second = (target, None) if kind == "no_flight_target" else (cast(str, self.pending), target)
        if second == first:
            self.hint.content = "The final target must differ from the initial one."
            return
        self.pending = None
        scenario, fid = add_constraint(s, kind, uav, first, second)
        if fid is None:
            self.hint.content = "That constraint exists already."
            return
        self.session.apply(scenario, f"add {fid}")
        self.session.select(fid)
        self.hint.content = _HINTS[self.mode.value]
        self.notices.show(f"Added {KIND_LABELS[kind]} {fid} for {uav}.")

    # ------------------------------------------------------------------ selection edits
    def move_selected(self, xy: tuple[float, float]) -> None:
        fid = self.session.selected
        if fid is None:
            return
        at = self.map.frame.terrain.to_lonlat(xy[0], xy[1])
        moved = move_feature(self.session.scenario, fid, at)
        if self.session.apply(moved, f"move {fid}"):
            self.notices.show(f"Moved {fid} to {at[0]:.5f}, {at[1]:.5f}.")

    def delete_selected(self) -> None:
        """Delete every selected feature (and the constraints naming them): one undo step brings all back."""
        ids = self.session.selection
        scenario = self.session.scenario
        for fid in ids:
            scenario = scenario.without(fid)
        if ids and self.session.apply(scenario, f"delete {', '.join(ids)}"):
            self.notices.show(f"Deleted {', '.join(ids)} (and the constraints naming {'them' if len(ids) > 1 else 'it'}).")

    def _place_drag_handle(self) -> None:
        """A drag handle (x/y only) on the selected target, UAV start or circular zone (one selected only)."""
        fid = self.session.selected if len(self.session.selection) == 1 else None
        feature = self.session.scenario.get(fid) if fid else None
        movable = isinstance(feature, (Target, Uav)) or (isinstance(feature, Zone) and feature.is_circle)
        p = self.map.anchor_point(fid, above_m=2.0 * self.map.frame.marker_m) if fid and movable else None
        if p is None:
            if self._drag is not None:
                self._drag.remove()
                self._drag = None
            return
        if self._drag is None:
            size = 6.0 * self.map.frame.marker_m
            self._drag = self.server.scene.add_transform_controls(
                "/drag_handle", scale=size, disable_rotations=True, active_axes=(True, True, False),
                disable_sliders=True, depth_test=False, position=p,
                translation_limits=((-1e7, 1e7), (-1e7, 1e7), (-1e7, 1e7)))
            self._drag.on_update(self.serial(self._dragged))
        else:
            self._drag.position = p

    def _dragged(self, event: viser.TransformControlsEvent) -> None:
        if event.phase != "end":
            return
        pos = event.target.position
        self.move_selected(self.map.frame.scene_to_xy(float(pos[0]), float(pos[1])))


def _radians_per_pixel(client: Any) -> float:
    """The view angle one screen pixel covers for this client's camera."""
    cam = client.camera
    px = int(cam.image_height) if getattr(cam, "image_height", None) else 800
    return 2.0 * math.tan(cam.fov / 2.0) / max(px, 1)
