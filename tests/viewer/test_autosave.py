"""No edit lost: autosave after each edit (atomic, a few versions), offered back after kill -9."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from colmas_app.errors import ColmasError
from colmas_app.scenario.geojson_io import read_scenario
from colmas_app.scenario.model import Scenario
from colmas_app.viewer.app import serve
from colmas_app.viewer.autosave import AUTOSAVE_ENV, Autosaver, default_autosave_dir
from tests.viewer.conftest import wait_for


def _named(s: Scenario, name: str) -> Scenario:
    return s.with_settings(replace(s.settings, name=name))


def test_the_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv(AUTOSAVE_ENV, str(tmp_path / "mine"))
    assert default_autosave_dir() == tmp_path / "mine"
    monkeypatch.delenv(AUTOSAVE_ENV)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    assert default_autosave_dir() == tmp_path / "state" / "colmas" / "autosave"
    monkeypatch.delenv("XDG_STATE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_autosave_dir() == tmp_path / "home" / ".local" / "state" / "colmas" / "autosave"


def test_versions_are_kept_newest_last_and_only_a_few(scenario: Scenario, tmp_path: Path) -> None:
    saver = Autosaver(tmp_path, keep=3)
    for i in range(5):
        saver.save(_named(scenario, f"v{i}"))
    versions = saver.versions()
    assert [p.name for p in versions] == ["autosave-000003.geojson", "autosave-000004.geojson",
                                          "autosave-000005.geojson"]
    assert [read_scenario(p).settings.name for p in versions] == ["v2", "v3", "v4"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [p.name for p in versions]  # no temporary file left
    assert saver.crashed_session() is None  # no server was using the folder


def test_each_edit_is_autosaved_and_a_clean_stop_offers_nothing(scenario: Scenario, tmp_path: Path) -> None:
    saver = Autosaver(tmp_path)
    app = serve(None, host="127.0.0.1", port=0, autosave=saver)
    try:
        app.session.apply(_named(app.session.scenario, "edited"), "rename")
        assert read_scenario(saver.versions()[-1]).settings.name == "edited"
        assert saver.crashed_session() is not None  # while it runs, the folder is marked in use
    finally:
        app.stop()
    assert saver.crashed_session() is None and saver.versions()


def test_restore_without_a_crash_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ColmasError, match="no crashed session to restore"):
        serve(None, port=0, autosave=Autosaver(tmp_path), restore=True)


SERVER = """
import sys, time
from dataclasses import replace
from colmas_app.viewer.app import serve
from colmas_app.viewer.autosave import Autosaver

app = serve(None, host="127.0.0.1", port=0, autosave=Autosaver(sys.argv[1]))
s = app.session.scenario
app.session.apply(s.with_settings(replace(s.settings, name="edited-before-the-crash")), "rename")
print("EDITED", flush=True)
time.sleep(600)
"""


def test_an_edit_survives_kill_9(tmp_path: Path) -> None:
    folder = tmp_path / "autosave"
    proc = subprocess.Popen([sys.executable, "-c", SERVER, str(folder)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = ""
        deadline = time.monotonic() + 60
        while "EDITED" not in line and time.monotonic() < deadline and proc.poll() is None:
            line = proc.stdout.readline()
        assert "EDITED" in line
        os.kill(proc.pid, signal.SIGKILL)  # right after the edit: no clean stop, nothing flushed on exit
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    crashed = Autosaver(folder).crashed_session()
    assert crashed is not None and crashed.scenario.settings.name == "edited-before-the-crash"
    app = serve(None, port=0, autosave=Autosaver(folder))  # offered in the UI
    try:
        assert app.crashed is not None and app.restore is not None and "did not stop cleanly" in app.restore.content
        assert app.session.scenario.settings.name != "edited-before-the-crash"
        app.restore_crashed()
        assert app.session.scenario.settings.name == "edited-before-the-crash" and app.session.can_undo
        assert app.restore.content == "Restored."
    finally:
        app.stop()


def test_restore_opens_the_crashed_session_at_once(scenario: Scenario, tmp_path: Path) -> None:
    saver = Autosaver(tmp_path)
    saver.begin(None)
    saver.save(_named(scenario, "crashed"))  # a server began, saved, and never ended
    app = serve(None, port=0, autosave=Autosaver(tmp_path), restore=True)
    try:
        assert app.session.scenario.settings.name == "crashed" and app.crashed is None
    finally:
        app.stop()


def test_the_restore_button_brings_the_crashed_session_back(scenario: Scenario, tmp_path: Path,
                                                            open_page: Any) -> None:
    saver = Autosaver(tmp_path)
    saver.begin(None)
    saver.save(_named(scenario, "crashed-in-the-browser"))
    app = serve(None, port=0, autosave=Autosaver(tmp_path))
    try:
        page = open_page(app)
        page.page.get_by_text("did not stop cleanly").wait_for(timeout=20_000)
        page.page.get_by_role("button", name="Restore autosaved session").click()
        wait_for(lambda: app.session.scenario.settings.name == "crashed-in-the-browser", what="the restore")
        page.page.get_by_text("Restored.", exact=True).wait_for(timeout=20_000)
    finally:
        app.stop()
