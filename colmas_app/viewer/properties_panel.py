"""The properties panel of the selected feature: radius, speed, colour, motion model, altitude, perception.

It is rebuilt when the selection changes and synchronised (widget values set, callbacks muted) when
the selected feature changes by other means (undo, another tab). Each widget edit builds a new
feature with ``dataclasses.replace`` and applies it through the session.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import viser

from colmas_app.scenario.model import Constraint, Feature, Motion, Target, Uav, Zone
from colmas_app.viewer.authoring import KIND_LABELS, kind_label, move_feature, with_radius, with_speed
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.session import EditSession
from colmas_app.viewer.shapes import hex_rgb

__all__ = ["PropertiesPanel"]

MOTION_MODELS = ("static", "random_waypoint", "loop")
DEFAULT_AREA_RADIUS_M = 1000.0
"""Area (random waypoint) or loop half-size [m] given to a target that starts to move."""
ZONE_KIND_LABELS = {k: KIND_LABELS[k] for k in ("no_flight_zone", "danger_zone")}
_ZONE_KIND_OF = {v: k for k, v in ZONE_KIND_LABELS.items()}


def _where(f: Feature | None) -> tuple[float, float] | None:
    """Where a point feature is (a circle's centre); None for polygons and constraints."""
    if isinstance(f, (Target, Uav)):
        return f.position
    if isinstance(f, Zone) and f.is_circle:
        return f.centre
    return None


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(int(c) for c in rgb))


def loop_around(target: Target, half_m: float) -> tuple[tuple[float, float], ...]:
    """A square loop path (lon/lat) of half-side ``half_m`` around a target, for a target switched to ``loop``."""
    lon, lat = target.position
    dlat = half_m / 111_320.0
    dlon = dlat / max(0.05, abs(math.cos(math.radians(lat))))
    return ((lon - dlon, lat - dlat), (lon + dlon, lat - dlat), (lon + dlon, lat + dlat), (lon - dlon, lat + dlat))


class PropertiesPanel:
    """Widgets for the one selected feature."""

    def __init__(self, server: viser.ViserServer, session: EditSession, notices: Notices) -> None:
        self.server = server
        self.session = session
        self.notices = notices
        self.folder = server.gui.add_folder("Selected feature")
        with self.folder:
            self.empty = server.gui.add_markdown("Nothing selected (Mode **select**, then click a feature).")
        self.widgets: dict[str, Any] = {}
        self._shown: Feature | None = None
        self._syncing = False

    # ------------------------------------------------------------------ following the session
    def selection_changed(self, feature_id: str | None) -> None:
        feature = self.session.scenario.get(feature_id) if feature_id else None
        self._rebuild(feature)

    def scenario_changed(self) -> None:
        fid = self.session.selected
        feature = self.session.scenario.get(fid) if fid else None
        if feature is None or self._shown is None or type(feature) is not type(self._shown) \
                or getattr(feature, "kind", None) != getattr(self._shown, "kind", None):
            self._rebuild(feature)
        elif feature != self._shown:
            self._sync(feature)

    # ------------------------------------------------------------------ building
    def _rebuild(self, feature: Feature | None) -> None:
        for w in self.widgets.values():
            w.remove()
        self.widgets = {}
        self._shown = feature
        self.empty.visible = feature is None
        if feature is None:
            return
        gui = self.server.gui
        with self.folder:
            self.widgets["title"] = gui.add_markdown(self._title(feature))
        if isinstance(feature, (Target, Uav, Zone)):
            self._text("name", "Name", feature.name, lambda f, v: replace(f, name=v))
        at = _where(feature)
        if at is not None:
            self._coordinates(at)
        if isinstance(feature, Target):
            self._target_widgets(feature)
        elif isinstance(feature, Uav):
            self._uav_widgets(feature)
        elif isinstance(feature, Zone):
            self._zone_widgets(feature)

    def _title(self, f: Feature) -> str:
        if isinstance(f, Constraint):
            what = {"desired_path": f"desired path {f.from_target} → {f.to_target}",
                    "no_flight_path": f"no-flight path {f.from_target} → {f.to_target}",
                    "no_flight_target": f"no-flight target {f.target}"}[f.kind]
            return f"**{escape_md(f.id)}**: {escape_md(what)} for UAV **{escape_md(f.uav)}**"
        kind = kind_label(f)
        where = f.position if isinstance(f, (Target, Uav)) else f.centre
        at = f" at {where[0]:.5f}, {where[1]:.5f}" if where else ""
        return f"**{escape_md(f.id)}** ({escape_md(kind)}){at}"

    def _target_widgets(self, t: Target) -> None:
        gui = self.server.gui
        with self.folder:
            model = gui.add_dropdown("Motion", MOTION_MODELS, initial_value=t.motion.model)
            speed = gui.add_number("Motion speed (m/s)", t.motion.speed_mps, min=0.0, step=0.5)
        self.widgets.update(motion=model, motion_speed=speed)

        def set_model(f: Target, v: str) -> Target:
            m = f.motion
            area_r = m.area_radius_m if (m.area_radius_m or m.area) else DEFAULT_AREA_RADIUS_M
            path = m.path or (loop_around(f, DEFAULT_AREA_RADIUS_M) if v == "loop" else None)
            speed_mps = m.speed_mps if m.speed_mps > 0 or v == "static" else 5.0
            return replace(f, motion=Motion(model=v, speed_mps=speed_mps, area=m.area,  # type: ignore[arg-type]
                                            area_radius_m=area_r if v == "random_waypoint" else m.area_radius_m,
                                            path=path))

        self._bind(model, set_model)
        self._bind(speed, with_speed)

    def _uav_widgets(self, u: Uav) -> None:
        gui = self.server.gui
        with self.folder:
            speed = gui.add_number("Speed (m/s)", u.speed_mps, min=0.1, step=1.0)
            own = gui.add_checkbox("Own altitude", u.altitude_m is not None,
                                   hint="Off: the scenario's flight altitude")
            alt = gui.add_number("Altitude (m AMSL)", u.altitude_m if u.altitude_m is not None else
                                 round(self.session.terrain.max_elevation_m + 150.0), step=10.0,
                                 disabled=u.altitude_m is None)
            perception = gui.add_number("Perception radius (m)", u.perception_radius_m, min=1.0, step=50.0)
            colour = gui.add_rgb("Colour", hex_rgb(u.colour))
        self.widgets.update(speed=speed, own_altitude=own, altitude=alt, perception=perception, colour=colour)
        self._bind(speed, with_speed)
        self._bind(own, lambda f, v: replace(f, altitude_m=float(alt.value) if v else None))
        self._bind(alt, lambda f, v: replace(f, altitude_m=float(v)) if own.value else f)
        self._bind(perception, lambda f, v: replace(f, perception_radius_m=float(v)))
        self._bind(colour, lambda f, v: replace(f, colour=_hex(v)))

    def _zone_widgets(self, z: Zone) -> None:
        gui = self.server.gui
        with self.folder:
            kind = gui.add_dropdown("Kind", tuple(ZONE_KIND_LABELS.values()), initial_value=ZONE_KIND_LABELS[z.kind])
            self.widgets["kind"] = kind
            if z.is_circle:
                self.widgets["radius"] = gui.add_number("Radius (m)", float(z.radius_m or 0.0), min=1.0, step=50.0)
        self._bind(kind, lambda f, v: replace(f, kind=_ZONE_KIND_OF[v]))
        if "radius" in self.widgets:
            self._bind(self.widgets["radius"], with_radius)

    def _coordinates(self, at: tuple[float, float]) -> None:
        """Longitude / latitude fields of a point feature (or a circle's centre); edits move it like a drag."""
        gui = self.server.gui
        with self.folder:
            lon = gui.add_number("Longitude", round(at[0], 7), min=-180.0, max=180.0, step=0.00001)
            lat = gui.add_number("Latitude", round(at[1], 7), min=-90.0, max=90.0, step=0.00001)
        self.widgets.update(lon=lon, lat=lat)

        def moved(_: object) -> None:
            fid = self.session.selected
            if self._syncing or fid is None:
                return
            to = (float(lon.value), float(lat.value))
            if self.session.apply(move_feature(self.session.scenario, fid, to), f"move {fid}"):
                self.notices.show(f"Moved {fid} to {to[0]:.5f}, {to[1]:.5f}.")

        lon.on_update(self.notices.guard(moved))
        lat.on_update(self.notices.guard(moved))

    def _text(self, key: str, label: str, value: str, change: Callable[[Any, Any], Feature]) -> None:
        with self.folder:
            self.widgets[key] = self.server.gui.add_text(label, value)
        self._bind(self.widgets[key], change)

    def _bind(self, widget: Any, change: Callable[[Any, Any], Feature]) -> None:
        @widget.on_update
        @self.notices.guard
        def _(_: object) -> None:
            if self._syncing:
                return
            fid = self.session.selected
            f = self.session.scenario.get(fid) if fid else None
            if f is None:
                return
            new = change(f, widget.value)
            self._shown = new
            self.session.apply(self.session.scenario.with_feature(new), f"edit {f.id}")

    # ------------------------------------------------------------------ syncing
    def _sync(self, f: Feature) -> None:
        values: dict[str, Any] = {}
        if isinstance(f, (Target, Uav, Zone)):
            values["name"] = f.name
        if isinstance(f, Target):
            values.update(motion=f.motion.model, motion_speed=f.motion.speed_mps)
        elif isinstance(f, Uav):
            values.update(speed=f.speed_mps, own_altitude=f.altitude_m is not None, perception=f.perception_radius_m,
                          colour=hex_rgb(f.colour))
            if f.altitude_m is not None:
                values["altitude"] = f.altitude_m
        elif isinstance(f, Zone):
            values["kind"] = ZONE_KIND_LABELS[f.kind]
            if f.radius_m is not None:
                values["radius"] = f.radius_m
        at = _where(f)
        if at is not None:
            values.update(lon=round(at[0], 7), lat=round(at[1], 7))
        self._syncing = True
        try:
            for key, v in values.items():
                if key in self.widgets:
                    self.widgets[key].value = v
            if "altitude" in self.widgets and isinstance(f, Uav):
                self.widgets["altitude"].disabled = f.altitude_m is None
            self.widgets["title"].content = self._title(f)
        finally:
            self._syncing = False
        self._shown = f
