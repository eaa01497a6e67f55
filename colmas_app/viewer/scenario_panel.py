"""The Scenario folder of the Edit tab: New, Clear, import points, and the offer to move features onto a new DEM.

Every action is one undoable edit of the session. Imports read a CSV with lon/lat columns or a
GeoJSON of Points / Polygons (:func:`colmas_app.viewer.lifecycle.read_points`) and add them to the
current scenario as targets or zones. After a DEM upload whose terrain leaves features off the map,
:meth:`ScenarioPanel.offer_relocation` asks every tab: move the features onto it (same layout), start
empty there, or keep them as they are; the camera then frames the result.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from colmas_app.errors import ScenarioError
from colmas_app.limits import MAX_IMPORT_BYTES
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain
from colmas_app.viewer.authoring import default_zone_radius_m
from colmas_app.viewer.lifecycle import (
    ImportKind,
    import_points,
    new_scenario,
    outside_terrain,
    read_points,
    relocate,
)
from colmas_app.viewer.messages import Notices, problems_markdown
from colmas_app.viewer.scene import MapScene
from colmas_app.viewer.session import EditSession

__all__ = ["IMPORT_KINDS", "ScenarioPanel"]

IMPORT_KINDS: tuple[ImportKind, ...] = ("targets", "no-flight zones", "danger zones")


class ScenarioPanel:
    """New / Clear / Import, and moving the scenario onto a newly uploaded terrain."""

    def __init__(self, server: viser.ViserServer, session: EditSession, scene: MapScene, notices: Notices, *,
                 reframe: Callable[[], None]) -> None:
        self.server = server
        self.session = session
        self.map = scene
        self.notices = notices
        self.reframe = reframe
        """Frames every tab's camera on the current scenario (or the whole terrain)."""
        gui = server.gui
        with gui.add_folder("Scenario", expand_by_default=False):
            self.new = gui.add_button("New scenario", icon=viser.Icon.FILE_PLUS,
                                      hint="An empty scenario on the current terrain, default settings (undoable)")
            self.clear = gui.add_button("Clear features", icon=viser.Icon.ERASER,
                                        hint="Remove every feature, keep the settings (undoable)")
            self.import_kind = gui.add_dropdown("Import as", IMPORT_KINDS, initial_value="targets",
                                                hint="Points become targets or circular zones; polygons become zones")
            self.import_file = gui.add_upload_button("Import points (CSV / GeoJSON)", icon=viser.Icon.FILE_IMPORT,
                                                     mime_type=".csv,.txt,.geojson,.json,text/csv,application/json")
            self.report = gui.add_markdown("")
        g = notices.guard
        self.new.on_click(g(lambda _: self.start_over(keep_settings=False)))
        self.clear.on_click(g(lambda _: self.start_over(keep_settings=True)))
        self.import_file.on_upload(g(self._import))

    def start_over(self, *, keep_settings: bool) -> None:
        s = self.session.scenario
        label = "clear" if keep_settings else "new scenario"
        if self.session.apply(new_scenario(s, keep_settings=keep_settings), label):
            self.notices.show(("Cleared every feature" if keep_settings else "New scenario")
                              + f" ({len(s.features)} features removed; Undo brings them back).")
        self.reframe()

    def _import(self, event: viser.GuiEvent[Any]) -> None:
        uploaded = self.import_file.value
        self.import_text(uploaded.name, uploaded.content, self.import_kind.value, client=event.client)

    def import_text(self, name: str, content: bytes, kind: ImportKind, *, client: viser.ClientHandle | None = None) -> None:
        """Add a file's points / polygons to the scenario; every problem listed and nothing changed on failure."""
        if len(content) > MAX_IMPORT_BYTES:
            self.notices.show(f"{name}: larger than {MAX_IMPORT_BYTES // 2**20} MB; nothing imported.",
                              client=client, error=True)
            return
        try:
            found = read_points(name, content)
            scenario, added = import_points(self.session.scenario, found, kind, default_zone_radius_m(self.map.frame))
        except ScenarioError as exc:
            self.report.content = f"**{name} was not imported** (the scenario is unchanged):\n\n" \
                                  + problems_markdown(exc.problems)
            self.notices.show(f"{name}: {len(exc.problems)} problem(s); nothing imported.", client=client, error=True)
            return
        self.report.content = ""
        self.session.apply(scenario, f"import {name}")
        off = outside_terrain(scenario, self.session.terrain) - outside_terrain(self.session.scenario, self.session.terrain)
        where = f" ({off} outside the terrain: see Problems)" if off > 0 else ""
        self.notices.show(f"Imported {len(added)} {kind} from {name}: {', '.join(added[:8])}"
                          f"{' …' if len(added) > 8 else ''}{where}.")

    # ------------------------------------------------------------------ a new terrain
    def offer_relocation(self, old: Terrain, before: Scenario) -> None:
        """After a terrain switch: if features are off the new map, ask whether to move them onto it."""
        s = self.session.scenario
        off = outside_terrain(s, self.session.terrain)
        if not s.features or off == 0:
            self.reframe()
            return
        gui = self.server.gui
        with gui.add_modal("Features outside the new terrain") as modal:
            gui.add_markdown(f"{off} position(s) of **{len(s.features)} features** lie outside the new terrain.")
            move = gui.add_button("Move the features here (same layout)", color="green")
            empty = gui.add_button("Start empty here")
            keep = gui.add_button("Keep them where they are")
        self.modal = modal

        def answer(choice: str) -> None:
            modal.close()
            if choice == "move":
                self.move_here(old)
            elif choice == "empty":
                self.start_over(keep_settings=True)
            self.reframe()

        g = self.notices.guard
        move.on_click(g(lambda _: answer("move")))
        empty.on_click(g(lambda _: answer("empty")))
        keep.on_click(g(lambda _: answer("keep")))

    def move_here(self, old: Terrain) -> None:
        """Move every feature from the ``old`` terrain onto the current one, keeping the layout."""
        moved, scale = relocate(self.session.scenario, old, self.session.terrain)
        self.session.apply(moved, "move onto the new terrain")
        shrink = f", shrunk to {scale:.0%} to fit" if scale < 1.0 else ", same distances"
        self.notices.show(f"Moved {len(moved.features)} features onto the new terrain{shrink} (undoable).")
        self.reframe()
