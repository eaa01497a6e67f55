"""The Files panel: save and load the scenario, upload a DEM, export the current solution.

Uploads are checked before anything changes: their size while they stream (an :class:`UploadGuard`
with the limits of :mod:`colmas_app.limits`), then a scenario goes through ``parse_scenario`` (every
problem listed on failure, the current scenario untouched), a DEM first through its header (cells and
decoded bytes, before any pixel is read), then ``load_dem`` on a temporary file (CRS, size and format
checks; the current terrain kept on failure). The uploaded bytes are released once handled. Downloads
go to the tab that asked (``client.send_file_download``).
"""

from __future__ import annotations

import json
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
import viser
from rasterio.errors import RasterioError

from colmas_app.engine.runner import SimulationRunner
from colmas_app.errors import Problem, ScenarioError
from colmas_app.limits import (
    MAX_DEM_CELLS,
    MAX_DEM_DECODED_BYTES,
    MAX_DEM_UPLOAD_BYTES,
    MAX_SCENARIO_UPLOAD_BYTES,
)
from colmas_app.scenario.geojson_io import dumps_scenario, parse_scenario
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain, load_dem
from colmas_app.viewer.messages import Notices, escape_md, problems_markdown
from colmas_app.viewer.security import UploadGuard
from colmas_app.viewer.session import EditSession

__all__ = ["FilesPanel", "dem_header_problem", "safe_filename"]


def dem_header_problem(path: Path, name: str) -> Problem | None:
    """Why a GeoTIFF is too large to decode, read from its header alone (no pixel is decompressed)."""
    try:
        with rasterio.open(path) as src:
            width, height, bands = src.width, src.height, src.count
            sample_bytes = max(np.dtype(d).itemsize for d in src.dtypes) if src.dtypes else 1
    except RasterioError:
        return None  # not a readable raster: load_dem says why
    cells = width * height
    decoded = cells * max(1, bands) * sample_bytes
    if cells > MAX_DEM_CELLS or decoded > MAX_DEM_DECODED_BYTES:
        return Problem(name, "size", f"{width} x {height} cells x {bands} band(s) decompress to "
                                     f"{decoded / 2**20:,.0f} MB, more than the {MAX_DEM_CELLS / 2**20:.0f} M cells / "
                                     f"{MAX_DEM_DECODED_BYTES / 2**20:.0f} MB accepted: crop or coarsen it "
                                     "(e.g. gdal_translate -outsize 25% 25%)")
    return None


def safe_filename(name: str, default: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")[:60]
    return stem or default


class FilesPanel:
    """Save / load / DEM / export."""

    def __init__(self, server: viser.ViserServer, session: EditSession, runner: Callable[[], SimulationRunner],
                 notices: Notices, *, load_scenario: Callable[[Scenario], None],
                 use_terrain: Callable[[Terrain, str], None], uploads: UploadGuard | None = None) -> None:
        self.server = server
        self.session = session
        self.runner = runner
        self.notices = notices
        self.load_scenario = load_scenario
        self.use_terrain = use_terrain
        gui = server.gui
        self.save = gui.add_button("Save scenario", icon=viser.Icon.DEVICE_FLOPPY,
                                   hint="Download the scenario as GeoJSON")
        self.load = gui.add_upload_button("Load scenario", icon=viser.Icon.UPLOAD,
                                          mime_type=".geojson,.json,application/geo+json,application/json")
        self.dem = gui.add_upload_button("Upload DEM (GeoTIFF)", icon=viser.Icon.MAP,
                                         mime_type=".tif,.tiff,image/tiff")
        self.export = gui.add_button("Export solution", icon=viser.Icon.DOWNLOAD,
                                     hint="Download the current patterns and metrics as GeoJSON")
        self.report = gui.add_markdown("")
        self.downloads: list[tuple[str, bytes]] = []
        """Every file sent (name, content), newest last."""
        if uploads is not None:
            uploads.limit(self.load, MAX_SCENARIO_UPLOAD_BYTES, "scenario")
            uploads.limit(self.dem, MAX_DEM_UPLOAD_BYTES, "DEM")
        g = notices.guard
        self.save.on_click(g(self._save))
        self.export.on_click(g(self._export))
        self.load.on_upload(g(self._load))
        self.dem.on_upload(g(self._dem))

    def _send(self, client: viser.ClientHandle | None, name: str, content: bytes) -> None:
        self.downloads.append((name, content))
        if client is not None:
            client.send_file_download(name, content, save_immediately=True)

    def _save(self, event: viser.GuiEvent[Any]) -> None:
        s = self.session.scenario
        name = safe_filename(s.settings.name, "scenario") + ".geojson"
        self._send(event.client, name, dumps_scenario(s).encode("utf-8"))
        self.notices.show(f"Saved {name}.")

    def _export(self, event: viser.GuiEvent[Any]) -> None:
        solution = self.runner().solution()
        self._send(event.client, "solution.geojson", json.dumps(solution, indent=1).encode("utf-8"))
        self.notices.show("Exported solution.geojson.")

    def _load(self, event: viser.GuiEvent[Any]) -> None:
        uploaded = _take(self.load)
        if len(uploaded.content) > MAX_SCENARIO_UPLOAD_BYTES:
            self._refuse(event, f"{uploaded.name}: larger than {MAX_SCENARIO_UPLOAD_BYTES // 2**20} MB; "
                                "not a scenario?")
            return
        if uploaded.content[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
            self._refuse(event, f"{uploaded.name} is a GeoTIFF (a DEM), not a scenario: use Upload DEM (GeoTIFF).")
            return
        try:
            scenario = parse_scenario(uploaded.content, source=uploaded.name)
        except ScenarioError as exc:
            self.report.content = f"**{escape_md(uploaded.name)} was not loaded** (the scenario is unchanged):\n\n" \
                                  + problems_markdown(exc.problems)
            self._refuse(event, f"{uploaded.name}: {len(exc.problems)} problem(s); the scenario is unchanged.")
            return
        self.report.content = ""
        self.load_scenario(scenario)
        self.notices.show(f"Loaded {uploaded.name}: {len(scenario.targets)} targets, {len(scenario.uavs)} UAVs.")

    def _dem(self, event: viser.GuiEvent[Any]) -> None:
        uploaded = _take(self.dem)
        if len(uploaded.content) > MAX_DEM_UPLOAD_BYTES:
            self._refuse(event, f"{uploaded.name}: larger than {MAX_DEM_UPLOAD_BYTES // 2**20} MB; "
                                "crop or coarsen the DEM.")
            return
        name = Path(uploaded.name).name or "dem.tif"
        with tempfile.TemporaryDirectory(prefix="colmas-dem-") as tmp:
            path = Path(tmp) / safe_filename(name, "dem.tif")
            path.write_bytes(uploaded.content)
            del uploaded
            try:
                too_large = dem_header_problem(path, name)
                if too_large is not None:
                    raise ScenarioError(too_large)
                terrain = load_dem(path)
            except ScenarioError as exc:
                problems = [Problem(name, p.field, p.message.replace(str(path), name)) for p in exc.problems]
                self.report.content = f"**{escape_md(name)} was not used** (the terrain is unchanged):\n\n" \
                                      + problems_markdown(problems)
                self._refuse(event, f"{name}: {problems[0].message}")
                return
        self.report.content = ""
        self.use_terrain(terrain, name)
        self.notices.show(f"Terrain {name}: {terrain.width_m / 1000:.1f} × {terrain.height_m / 1000:.1f} km, "
                          f"{terrain.min_elevation_m:.0f}–{terrain.max_elevation_m:.0f} m. Save the scenario next "
                          f"to {name} to keep it.")

    def _refuse(self, event: viser.GuiEvent[Any], text: str) -> None:
        self.notices.show(text, client=event.client, error=True)


def _take(button: viser.GuiUploadButtonHandle) -> viser.UploadedFile:
    """The file just uploaded through ``button``, which then lets go of it (viser would hold it until the next)."""
    uploaded = button.value
    button._impl.value = viser.UploadedFile(name=uploaded.name, content=b"")
    return uploaded
