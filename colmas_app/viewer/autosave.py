"""No edit lost: the editor's session written to disk after every edit, and offered back after a crash.

The folder (:func:`default_autosave_dir`) is ``$COLMAS_AUTOSAVE_DIR`` if set, else
``$XDG_STATE_HOME/colmas/autosave``, else ``~/.local/state/colmas/autosave``; ``colmas serve
--autosave-dir DIR`` overrides both. It holds:

- ``autosave-NNNNNN.geojson``: the scenario after an edit, the newest :attr:`Autosaver.keep` versions
  (each written to a temporary file in the folder, flushed to disk, then renamed over: a crash
  leaves the previous version or the new one, never half a file);
- ``session.json``: written when a server starts using the folder, removed when it stops cleanly.
  Finding it at start means the previous server did not stop (killed, crashed, power lost): its
  newest autosave is then offered back (:meth:`Autosaver.crashed_session`), in the UI with a Restore
  button, or at once with ``colmas serve --restore``.
"""

from __future__ import annotations

import json
import os
import re
import time
from dataclasses import dataclass, replace
from pathlib import Path

from colmas_app.scenario.atomic import write_text_atomic
from colmas_app.scenario.geojson_io import dumps_scenario, read_scenario
from colmas_app.scenario.model import Scenario

__all__ = ["Autosaver", "CrashedSession", "default_autosave_dir"]

AUTOSAVE_ENV = "COLMAS_AUTOSAVE_DIR"
_VERSION = re.compile(r"^autosave-(\d{6,})\.geojson$")


def _number(path: Path) -> int:
    m = _VERSION.match(path.name)
    return int(m.group(1)) if m else -1


def default_autosave_dir() -> Path:
    """Where autosaves go unless ``--autosave-dir`` says otherwise (see the module docstring)."""
    if os.environ.get(AUTOSAVE_ENV):
        return Path(os.environ[AUTOSAVE_ENV])
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "colmas" / "autosave"


@dataclass(frozen=True)
class CrashedSession:
    """What a server that did not stop left behind."""

    path: Path
    """Its newest autosave."""
    scenario: Scenario
    saved_at: float
    """When it was written [s since the epoch]."""


class Autosaver:
    """Versions of the session in one folder; :meth:`begin` and :meth:`end` bracket a server's use of it."""

    def __init__(self, folder: str | os.PathLike[str] | None = None, *, keep: int = 10) -> None:
        self.folder = Path(folder) if folder is not None else default_autosave_dir()
        self.keep = keep
        self.base_dir: str | None = None
        """The folder of the scenario being edited (its DEM path is relative to it), kept with the session."""

    @property
    def marker(self) -> Path:
        return self.folder / "session.json"

    def versions(self) -> list[Path]:
        """The autosaves, oldest first."""
        if not self.folder.is_dir():
            return []
        return sorted((p for p in self.folder.iterdir() if _VERSION.match(p.name)), key=_number)

    def crashed_session(self) -> CrashedSession | None:
        """The newest autosave of a server that did not stop cleanly, if one is readable."""
        versions = self.versions()
        if not self.marker.exists() or not versions:
            return None
        try:
            info = json.loads(self.marker.read_text(encoding="utf-8"))
            base = info.get("base_dir") if isinstance(info, dict) else None
        except (OSError, ValueError):
            base = None
        for path in reversed(versions):  # the newest readable one
            try:
                scenario = read_scenario(path)
            except Exception:  # an autosave from another version of the program: try an older one
                continue
            return CrashedSession(path, replace(scenario, base_dir=str(base) if base else None),
                                  path.stat().st_mtime)
        return None

    def begin(self, base_dir: str | None) -> None:
        """Mark the folder in use by this server (call after reading :meth:`crashed_session`)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self.base_dir = base_dir
        write_text_atomic(self.marker, json.dumps({"pid": os.getpid(), "started": time.time(),
                                               "base_dir": base_dir}))

    def save(self, scenario: Scenario) -> Path:
        """Write ``scenario`` as the newest version (atomically) and drop versions beyond :attr:`keep`."""
        self.folder.mkdir(parents=True, exist_ok=True)
        versions = self.versions()
        path = self.folder / f"autosave-{(_number(versions[-1]) if versions else 0) + 1:06d}.geojson"
        write_text_atomic(path, dumps_scenario(scenario))
        for old in self.versions()[:-self.keep]:
            old.unlink(missing_ok=True)
        return path

    def end(self) -> None:
        """This server stopped cleanly: its autosaves stay, but are not offered as a crash recovery."""
        self.marker.unlink(missing_ok=True)
