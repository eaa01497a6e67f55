"""The feature table: every feature with its kind, id and name, editable lon/lat, radius or speed.

viser has no table widget, so the table is a page of :data:`ROWS` rows made once, each a button
(id · kind · name: a click selects the feature) above a lon/lat field and one number field (a UAV's
or a moving target's speed, a circular zone's radius). Paging and the kind filter only re-label
those rows, and a scenario change only re-sends the cells that changed, so 50 or 500 features cost
the same. A cell edit is checked (:func:`edit_cell`: a place on the terrain, the property ranges of
:mod:`colmas_app.scenario.validation`) and applied through the session as the properties panel
applies it (``move`` / ``edit``, one undo step); a refused value is named and the cell put back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import viser

from colmas_app.scenario.model import Constraint, Feature, Scenario, Target, Uav, Zone
from colmas_app.scenario.validation import PROPERTY_RANGES
from colmas_app.terrain import Terrain
from colmas_app.viewer.authoring import KIND_LABELS, kind_label, move_feature, with_radius, with_speed
from colmas_app.viewer.messages import Notices
from colmas_app.viewer.session import EditSession

__all__ = ["CellError", "FILTERS", "FeatureTable", "ROWS", "Row", "edit_cell", "table_rows"]

ROWS = 8
"""Rows per page."""
FILTERS: dict[str, tuple[type, ...]] = {"all": (Target, Uav, Zone, Constraint), "targets": (Target,),
                                        "UAVs": (Uav,), "zones": (Zone,), "constraints": (Constraint,)}
Column = Literal["lonlat", "value"]
SELECTED_COLOUR = "orange"
"""Rows of selected features (the others keep viser's default blue)."""


class CellError(ValueError):
    """A table cell edit that is refused; the message names the feature, the value and what is accepted."""


@dataclass(frozen=True)
class Row:
    """What one table row shows."""

    fid: str
    label: str
    """``id · kind · name`` (a constraint: its UAV and targets)."""
    lonlat: tuple[float, float] | None
    """Editable position (point features and circle centres); None for polygons and constraints."""
    value_label: str | None
    """``speed (m/s)`` or ``radius (m)``; None when the feature has neither."""
    value: float | None


def _row(f: Feature) -> Row:
    kind = kind_label(f)
    if isinstance(f, Constraint):
        ends = f.target if f.kind == "no_flight_target" else f"{f.from_target} → {f.to_target}"
        return Row(f.id, f"{f.id} · {KIND_LABELS[f.kind]} · {f.uav}: {ends}", None, None, None)
    name = f" · {f.name}" if f.name else ""
    if isinstance(f, Uav):
        return Row(f.id, f"{f.id} · {kind}{name}", f.position, "speed (m/s)", f.speed_mps)
    if isinstance(f, Target):
        moving = f.motion.model != "static"
        return Row(f.id, f"{f.id} · {kind}{name}", f.position, "speed (m/s)" if moving else None,
                   f.motion.speed_mps if moving else None)
    if f.is_circle:
        return Row(f.id, f"{f.id} · {kind}{name}", f.centre, "radius (m)", f.radius_m)
    assert f.polygon is not None
    return Row(f.id, f"{f.id} · {kind} (polygon, {len(f.polygon)} corners){name}", None, None, None)


def table_rows(scenario: Scenario, show: str = "all") -> list[Row]:
    """Every feature of the kinds ``show`` names (a key of :data:`FILTERS`), in the scenario's order."""
    kinds = FILTERS[show]
    return [_row(f) for f in scenario.features if isinstance(f, kinds)]


def edit_cell(scenario: Scenario, terrain: Terrain, fid: str, column: Column, value: Any) -> Scenario:
    """The scenario with one cell of feature ``fid`` set; CellError when the value is refused."""
    f = scenario.get(fid)
    if f is None:
        raise CellError(f"{fid} no longer exists")
    if column == "lonlat":
        lon, lat = (float(v) for v in value)
        if not (math.isfinite(lon) and math.isfinite(lat)) or not bool(terrain.contains_xy(*terrain.to_xy(lon, lat))):
            raise CellError(f"{fid}: {lon:.6f}, {lat:.6f} is off the terrain; enter a lon/lat on the map")
        return move_feature(scenario, fid, (lon, lat))
    v = float(value)
    key = "uav.speed_mps" if isinstance(f, Uav) else "motion.speed_mps" if isinstance(f, Target) else "zone.radius_m"
    allowed = PROPERTY_RANGES[key]
    if not (math.isfinite(v) and allowed.admits(v)):
        what = "radius" if key == "zone.radius_m" else "speed"
        raise CellError(f"{fid}: a {what} of {v:g} is refused; it must be {allowed.text()}")
    new = with_radius(f, v) if key == "zone.radius_m" else with_speed(f, v)
    return scenario.with_feature(new)


class _Slot:
    """One row's widgets and the feature they show now."""

    def __init__(self, gui: Any) -> None:
        self.button = gui.add_button("", visible=False)
        self.lonlat = gui.add_vector2("lon, lat", (0.0, 0.0), step=0.00001, visible=False)
        self.value = gui.add_number("value", 0.0, step=1.0, visible=False)
        self.row: Row | None = None
        self.selected = False


class FeatureTable:
    """The table panel (a folder), following the session."""

    def __init__(self, server: viser.ViserServer, session: EditSession, notices: Notices) -> None:
        self.session = session
        self.notices = notices
        gui = server.gui
        self.folder = gui.add_folder("Feature table", expand_by_default=False)
        with self.folder:
            self.show = gui.add_dropdown("Show", tuple(FILTERS), initial_value="all")
            self.page = gui.add_dropdown("Page", ("1",), initial_value="1")
            self.count = gui.add_markdown("")
            self.slots = [_Slot(gui) for _ in range(ROWS)]
        self._syncing = False
        self.show.on_update(notices.guard(lambda _: self._turned(first_page=True)))
        self.page.on_update(notices.guard(lambda _: self._turned(first_page=False)))
        for slot in self.slots:
            self._bind(slot)
        self.refresh()

    def _turned(self, *, first_page: bool) -> None:
        if not self._syncing:
            self.refresh(first_page=first_page)

    def _bind(self, slot: _Slot) -> None:
        def clicked(_: object) -> None:
            if slot.row is not None:
                self.session.select(slot.row.fid)

        slot.button.on_click(self.notices.guard(clicked))

        def edited(column: Column, widget: Any) -> None:
            if self._syncing or slot.row is None:
                return
            fid = slot.row.fid
            try:
                new = edit_cell(self.session.scenario, self.session.terrain, fid, column, widget.value)
            except CellError as exc:
                self.notices.show(f"{exc}.", error=True)
                self._fill(slot, slot.row, force=True)
                return
            if self.session.apply(new, f"{'move' if column == 'lonlat' else 'edit'} {fid}"):
                self.notices.show(f"Table: {fid} {'moved' if column == 'lonlat' else 'changed'}.")

        slot.lonlat.on_update(self.notices.guard(lambda _: edited("lonlat", slot.lonlat)))
        slot.value.on_update(self.notices.guard(lambda _: edited("value", slot.value)))

    # ------------------------------------------------------------------ following the session
    def refresh(self, *, first_page: bool = False) -> None:
        """Show the current page of the current filter; only cells that changed are sent."""
        rows = table_rows(self.session.scenario, self.show.value)
        pages = max(1, math.ceil(len(rows) / ROWS))
        options = tuple(str(i + 1) for i in range(pages))
        self._syncing = True
        try:
            if tuple(self.page.options) != options:
                self.page.options = options
            if first_page or self.page.value not in options:
                self.page.value = "1"  # type: ignore[misc]  # viser's setter
            text = f"{len(rows)} feature{'s' if len(rows) != 1 else ''} · page {self.page.value} of {pages}"
            if self.count.content != text:
                self.count.content = text
            start = (int(self.page.value) - 1) * ROWS
            for i, slot in enumerate(self.slots):
                self._fill(slot, rows[start + i] if start + i < len(rows) else None)
        finally:
            self._syncing = False

    def selection_changed(self, fid: str | None) -> None:
        """Turn to the page that shows the selected feature (under the current filter, else under ``all``)."""
        if fid is not None:
            self._syncing = True
            try:
                if all(r.fid != fid for r in table_rows(self.session.scenario, self.show.value)):
                    self.show.value = "all"  # type: ignore[misc]  # viser's setter
                ids = [r.fid for r in table_rows(self.session.scenario, self.show.value)]
                if fid in ids:
                    self.page.value = str(ids.index(fid) // ROWS + 1)  # type: ignore[misc]  # viser's setter
            finally:
                self._syncing = False
        self.refresh()

    def _fill(self, slot: _Slot, row: Row | None, *, force: bool = False) -> None:
        selected = row is not None and row.fid in self.session.selection
        if row == slot.row and selected == slot.selected and not force:
            return
        was_syncing, self._syncing = self._syncing, True
        try:
            old = slot.row
            slot.row, slot.selected = row, selected
            if row is None:
                for w in (slot.button, slot.lonlat, slot.value):
                    w.visible = False
                return
            if old is None or old.label != row.label:
                slot.button.label = row.label
            slot.button.color = SELECTED_COLOUR if selected else None
            slot.button.visible = True
            slot.lonlat.visible = row.lonlat is not None
            if row.lonlat is not None:
                slot.lonlat.value = (round(row.lonlat[0], 7), round(row.lonlat[1], 7))
            slot.value.visible = row.value_label is not None
            if row.value_label is not None and row.value is not None:
                if old is None or old.value_label != row.value_label:
                    slot.value.label = row.value_label
                slot.value.value = float(row.value)
        finally:
            self._syncing = was_syncing
