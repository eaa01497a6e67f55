"""The COLMAS Studio browser app: a viser server with the scenario editor and the live simulation view.

:func:`serve` starts it without blocking and returns a :class:`ViewerApp`; :func:`serve_forever`
(what ``colmas serve`` calls) prints the URL and blocks until Ctrl+C. Every browser tab shares one
session: the GUI and scene are the server's (``server.gui`` / ``server.scene``), so tabs see each
other's edits. The simulation runs in a :class:`SimulationRunner`; the viewer only sends it
commands and edited scenarios, and draws its snapshots; its errors and its watchdog reach every tab.

Only the user drives it (:mod:`colmas_app.viewer.security`): WebSockets from other origins are
refused, an access token is required off loopback, client messages cannot change the shared GUI
beyond an input's value, uploads are bounded while they stream. Each edit is autosaved
(:mod:`colmas_app.viewer.autosave`) and a crashed session is offered back.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import replace
from pathlib import Path

import viser

from colmas_app.engine.runner import SimulationRunner
from colmas_app.engine.snapshot import Snapshot
from colmas_app.errors import ColmasError
from colmas_app.limits import MAX_IMPORT_BYTES, MAX_SCENARIO_UPLOAD_BYTES
from colmas_app.scenario.geojson_io import read_scenario
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain, default_terrain
from colmas_app.viewer.autosave import Autosaver, CrashedSession
from colmas_app.viewer.camera_steps import CameraSteps
from colmas_app.viewer.editor import Editor
from colmas_app.viewer.feature_table import FeatureTable
from colmas_app.viewer.files_panel import FilesPanel
from colmas_app.viewer.keyboard import install_shortcuts
from colmas_app.viewer.live import LiveLayer, SnapshotPump
from colmas_app.viewer.map_panel import UPDATE_RATES, MapPanel, frame_camera
from colmas_app.viewer.messages import Notices, ProblemsPanel, escape_md
from colmas_app.viewer.mission_export import MissionExport
from colmas_app.viewer.preferences_panel import PreferencesPanel
from colmas_app.viewer.profile import ProfilePanel
from colmas_app.viewer.properties_panel import PropertiesPanel
from colmas_app.viewer.run_panel import RunPanel
from colmas_app.viewer.scenario_panel import ScenarioPanel
from colmas_app.viewer.scene import MapScene
from colmas_app.viewer.security import (
    AccessPolicy,
    ConnectionGuard,
    UploadGuard,
    guard_client_messages,
    is_loopback,
    make_token,
    start_viser,
    url_host,
)
from colmas_app.viewer.session import Change, EditSession
from colmas_app.world.load import DEFAULT_SCENARIO, load_terrain

__all__ = ["ViewerApp", "is_loopback", "serve", "serve_forever"]

SNAPSHOT_OVERSAMPLING = 1.5
RESTART_LABELS = ("load", "new scenario", "clear", "move onto the new terrain")
"""Session changes after which the run starts over (a different scenario, not an edit of the running one)."""


class ViewerApp:
    """One running editor: the viser server, the shared session, the runner and the panels."""

    def __init__(self, scenario: Scenario, terrain: Terrain, *, host: str = "127.0.0.1", port: int = 8080,
                 update_hz: float = 1.0, token: str | None = None, autosave: Autosaver | None = None,
                 crashed: CrashedSession | None = None) -> None:
        """``token``: required of every request (None = none); ``autosave``: where each edit is written;
        ``crashed``: an earlier session to offer back (a notice with a Restore button)."""
        self.host = host
        self.token = token
        self.guard = ConnectionGuard(AccessPolicy(host, token))
        self.server = start_viser(host, port, self.guard)
        self.autosave = autosave
        self._configure()
        self.lock = threading.RLock()
        """Serialises scene updates between GUI callbacks and the snapshot stream."""
        self.snapshot_hz = SNAPSHOT_OVERSAMPLING * max(update_hz, float(UPDATE_RATES[-1]))
        """The runner publishes a little faster than the scene updates, so every update has a fresh snapshot."""
        self.session = EditSession(scenario, terrain)
        self.runner = self._make_runner(scenario, terrain)
        self.scene = MapScene(self.server, terrain)
        gui = self.server.gui
        self.notices = Notices(self.server)
        self.uploads = UploadGuard(self.server, self._tell_client)
        guard_client_messages(self.server, self.uploads)
        self.crashed = crashed
        self.restore = self._restore_offer(crashed) if crashed is not None else None
        tabs = gui.add_tab_group()
        with tabs.add_tab("Edit", viser.Icon.PENCIL):
            self.editor = Editor(self.server, self.session, self.scene, self.notices)
            self.properties = PropertiesPanel(self.server, self.session, self.notices)
            self.table = FeatureTable(self.server, self.session, self.notices)
            self.scenario_panel = ScenarioPanel(self.server, self.session, self.scene, self.notices,
                                                reframe=self.reframe)
        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
            self.run_panel = RunPanel(self.server, lambda: self.runner, self.session, self.notices)
            self.profile = ProfilePanel(self.server, lambda: self.runner, self.session, self.notices)
        with tabs.add_tab("Files", viser.Icon.FOLDER):
            self.files = FilesPanel(self.server, self.session, lambda: self.runner, self.notices,
                                    load_scenario=self.load_scenario, use_terrain=self.use_terrain,
                                    uploads=self.uploads)
            self.mission_export = MissionExport(self.server, lambda: self.runner, self.notices,
                                                self.files._send)
        with tabs.add_tab("Map", viser.Icon.MAP):
            self.map_panel = MapPanel(self.server, self.scene, self.notices, self._redraw_live,
                                      scenario=lambda: self.session.scenario, set_rate=self._set_rate,
                                      initial_rate=min(UPDATE_RATES, key=lambda r: abs(float(r) - update_hz)))
            self.camera_steps = CameraSteps(self.server, self.scene, self.notices)
        with tabs.add_tab("Preferences", viser.Icon.ADJUSTMENTS):
            self.preferences = PreferencesPanel(self.server, self.session, self.scene, self.notices,
                                                before_drawing=lambda: setattr(self.editor.mode, "value", "select"),
                                                tolerance_m=self.editor._tolerance_m, run_patterns=self._run_patterns,
                                                on_click=self.editor.click_listeners.append)
        # every upload button has a limit: the guard refuses uploads to buttons it does not know
        self.uploads.limit(self.scenario_panel.import_file, MAX_IMPORT_BYTES, "points file")
        self.uploads.limit(self.preferences.upload, MAX_SCENARIO_UPLOAD_BYTES, "expert solution")
        self.problems = ProblemsPanel(self.server)
        self.live = LiveLayer(self.server, self.scene, lambda: self.session.scenario,
                              trail_sample_s=self.runner.trails.every_s)
        self.pump = SnapshotPump(self.server, hz=update_hz, lock=self.lock)
        self._last_error = ""
        self._set_rate(float(self.map_panel.rate.value))
        self.pump.consumers += [self.live.show, self.run_panel.show, self.profile.show, self._watch]
        self.session.on_change(self._changed)
        self.session.on_select(self._selected)
        self.scene.draw(self.session.scenario)
        self._push(self.session.scenario)
        self.editor.refresh()
        self.live.refresh()
        frame_camera(self.server, self.scene, self.session.scenario)
        self.run_panel.apply_speed()
        self.pump.attach(self.runner)
        self.run_panel.follow(self.runner)
        install_shortcuts(self.server)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The address to open (with the token when one is required)."""
        query = f"?token={self.token}" if self.token else ""
        return f"http://{url_host(self.host)}:{self.port}/{query}"

    # ------------------------------------------------------------------ setup
    def _configure(self) -> None:
        s = self.server
        s.gui.configure_theme(show_share_button=False, show_logo=False, control_width="medium",
                              titlebar_content=None)
        s.scene.configure_environment_map(None)
        s.scene.configure_default_lights(True, cast_shadow=False)
        s.scene.set_up_direction("+z")

    def _run_patterns(self) -> tuple[str, dict[str, tuple[str, ...]]] | None:
        """The run's current patterns for the Preferences tab (None before any UAV repeats a tour)."""
        snap = self.runner.snapshot()
        cycles = {u: p.targets for u, p in snap.patterns.items() if p.targets}
        return (f"the {snap.status} run at {snap.time_s:,.0f} s", cycles) if cycles else None

    def _make_runner(self, scenario: Scenario, terrain: Terrain) -> SimulationRunner:
        """A runner on the scenario if it is valid, else on its settings alone (nothing to simulate yet)."""
        if self.session.valid:
            try:
                return SimulationRunner(scenario, terrain, snapshot_hz=self.snapshot_hz)
            except Exception:  # shown in the problems panel through the message below
                traceback.print_exc()
        return SimulationRunner(Scenario(settings=scenario.settings), terrain, snapshot_hz=self.snapshot_hz)

    def _tell_client(self, client_id: int, text: str) -> None:
        """A refusal for the tab ``client_id`` (also in the shared status line)."""
        self.notices.show(text, client=self.server.get_clients().get(client_id), error=True)

    def _restore_offer(self, crashed: CrashedSession) -> viser.GuiMarkdownHandle:
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(crashed.saved_at))
        with self.server.gui.add_folder("Restore"):
            text = self.server.gui.add_markdown(
                f"The previous session did not stop cleanly. Its last edit ({when}, "
                f"{len(crashed.scenario.targets)} targets, {len(crashed.scenario.uavs)} UAVs) was autosaved "
                f"to {escape_md(crashed.path)}.")
            button = self.server.gui.add_button("Restore autosaved session", icon=viser.Icon.RESTORE)
        button.on_click(self.notices.guard(lambda _: self.restore_crashed()))
        self._restore_button = button
        return text

    def restore_crashed(self) -> None:
        """Take the crashed session's scenario back (undoable); the offer goes away."""
        if self.crashed is None:
            return
        self.load_scenario(self.crashed.scenario)
        self.notices.show(f"Restored the autosave {self.crashed.path.name}.")
        self.crashed = None
        if self.restore is not None:
            self.restore.content = "Restored."
            self._restore_button.disabled = True

    def _watch(self, snap: Snapshot) -> None:
        """The simulation thread's errors and its watchdog, told to every tab once each."""
        if snap.status != "error":
            self._last_error = ""
            return
        if snap.message == self._last_error:
            return
        self._last_error = snap.message
        self.notices.show(f"{snap.message}. Reset (Run tab) starts again.", error=True)
        for client in self.server.get_clients().values():
            client.add_notification("Simulation stopped", snap.message, color="red",
                                    auto_close_seconds=12.0)

    # ------------------------------------------------------------------ following the session
    def _changed(self, change: Change) -> None:
        if self.autosave is not None:
            try:
                self.autosave.save(change.scenario)
            except (OSError, ColmasError) as exc:  # a full or read-only disk must not stop the editing
                self.notices.show(f"Autosave to {self.autosave.folder} failed: {exc}", error=True)
        with self.lock:
            self.scene.draw(change.scenario)
            self.editor.refresh()
            self.properties.scenario_changed()
            self.table.refresh()
            self.profile.scenario_changed()
            self.run_panel.sync()
            self.live.refresh()
        self._push(change.scenario, restart=change.label in RESTART_LABELS)

    def _push(self, scenario: Scenario, *, restart: bool = False) -> None:
        """Hand a valid edited scenario to the runner (a running simulation re-plans at once)."""
        if self.session.valid and scenario != self.runner.scenario:
            self.runner.edit(scenario)
            if restart or self.runner.status == "idle":
                self.runner.reset()
        with self.lock:
            self.scene.show_problems(self.session.problem_ids())
            self.problems.show(self.session.problems, applied=self.session.valid)

    def _selected(self, feature_id: str | None) -> None:
        with self.lock:
            self.scene.show_selection(feature_id)
            self.properties.selection_changed(feature_id)
            self.table.selection_changed(feature_id)
            self.profile.follow_selection(feature_id)
            self.editor.refresh()

    def _set_rate(self, hz: float) -> None:
        """Live scene updates per second (the Map panel's choice)."""
        if hasattr(self, "pump"):
            self.pump.period_s = 1.0 / hz

    def _redraw_live(self) -> None:
        with self.lock:
            self.live.refresh()
            self.editor.refresh()

    # ------------------------------------------------------------------ files
    def load_scenario(self, scenario: Scenario) -> None:
        """Replace the scenario (undoable); the run restarts on it. The current terrain stays."""
        dem = scenario.settings.terrain.dem
        kept = replace(scenario, base_dir=None)
        self.session.select(None)
        self.session.apply(kept, "load")
        self.reframe()
        if dem:
            self.notices.show(f"The file names the DEM {dem!r}: upload it (Files → Upload DEM) to use it; "
                              "the current terrain stays meanwhile.")

    def use_terrain(self, terrain: Terrain, name: str) -> None:
        """Switch to an uploaded terrain: a new runner, the scene redrawn, features re-validated there."""
        s = self.session.scenario
        old_terrain = self.session.terrain
        scenario = s.with_settings(replace(s.settings, terrain=replace(s.settings.terrain, dem=name)))
        with self.lock:
            self.scene.set_terrain(terrain)
            self.editor.measure.clear()  # its points are metres on the old terrain
            self.map_panel.refresh()
        self.session.set_terrain(terrain, scenario)
        old = self.runner
        self.runner = self._make_runner(self.session.scenario, terrain)
        self.run_panel.apply_speed()
        self.runner.set_keep_running(self.run_panel.keep_running.value)
        self.pump.attach(self.runner)
        self.run_panel.follow(self.runner)
        old.close()
        self.scenario_panel.offer_relocation(old_terrain, s)

    def reframe(self) -> None:
        """Every tab's camera (and Reset View) on the scenario's features, or on the whole terrain."""
        frame_camera(self.server, self.scene, self.session.scenario, move_tabs=True)

    # ------------------------------------------------------------------ lifetime
    def stop(self) -> None:
        """Stop the stream, the simulation thread and the server (safe to call twice)."""
        self.editor.close()
        self.pump.close()
        self.runner.close()
        self.server.stop()
        if self.autosave is not None:
            self.autosave.end()


def open_scenario_for_viewer(scenario_path: str | None, *, open_default: bool = True) -> tuple[Scenario, Terrain]:
    """The scenario to open (a file, the embedded default, or an empty one) and its terrain."""
    if scenario_path is not None:
        scenario = read_scenario(scenario_path)
        return scenario, load_terrain(scenario)
    if open_default and DEFAULT_SCENARIO.is_file():
        scenario = read_scenario(DEFAULT_SCENARIO)
        return scenario, load_terrain(scenario)
    return Scenario(), default_terrain()


def serve(scenario_path: str | None = None, *, host: str = "127.0.0.1", port: int = 8080,
          open_default: bool = True, token: str | None = None, autosave: Autosaver | None = None,
          restore: bool = False) -> ViewerApp:
    """Start the editor on ``host:port`` (port 0 = any free port) and return at once.

    ``scenario_path`` None opens the embedded default scenario (or an empty one when ``open_default``
    is False). With ``autosave``, a crashed session found there is offered back in the UI, or opened
    at once when ``restore``. Raises ScenarioError when the file or its DEM cannot be read, ColmasError
    when the port is busy.
    """
    crashed = autosave.crashed_session() if autosave is not None else None
    if restore and crashed is None:
        raise ColmasError(f"--restore: no crashed session to restore in {autosave.folder if autosave else '(none)'}")
    if restore and crashed is not None:
        scenario, terrain = crashed.scenario, load_terrain(crashed.scenario)
        crashed = None
    else:
        scenario, terrain = open_scenario_for_viewer(scenario_path, open_default=open_default)
    app = ViewerApp(scenario, terrain, host=host, port=port, token=token, autosave=autosave, crashed=crashed)
    if autosave is not None:
        autosave.begin(scenario.base_dir)
    return app


def serve_forever(scenario_path: str | None = None, *, host: str = "127.0.0.1", port: int = 8080,
                  require_token: bool = False, autosave: Autosaver | None = None, restore: bool = False) -> None:
    """``colmas serve``: start the editor, print its URL, block until Ctrl+C.

    A token is required off loopback (and on loopback with ``require_token``).
    """
    token = make_token() if require_token or not is_loopback(host) else None
    app = serve(scenario_path, host=host, port=port, token=token, autosave=autosave, restore=restore)
    name = Path(scenario_path).name if scenario_path else "the default scenario"
    print(f"COLMAS Studio: open {app.url} ({name}); Ctrl+C stops it.", flush=True)
    if autosave is not None:
        offer = " A crashed session can be restored (Restore panel)." if app.crashed else ""
        print(f"Edits are autosaved to {autosave.folder}.{offer}", flush=True)
    if not is_loopback(host):
        print(f"Listening on {host}: anyone who can reach this address and has the URL above (with its token) "
              "can edit the scenario and run simulations.", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
