"""Resource limits on every input, in one place (the CLI, the reader, the DEM loader and the server's uploads use them).

Each limit bounds memory or time that a file could otherwise make unbounded; a file over a limit is
refused with a :class:`~colmas_app.errors.ScenarioError` that names the limit and the fix. The numeric
ranges of settings and feature properties live in :mod:`colmas_app.scenario.validation`; both tables are
summarised in ``docs/limits.md``.

| name | value | bounds |
|---|---|---|
| ``MAX_SCENARIO_BYTES`` | 64 MiB | a scenario file read by ``colmas validate / run`` or uploaded |
| ``MAX_JSON_DEPTH`` | 64 | nesting of arrays/objects in a scenario (RFC 7946 needs 6) |
| ``MAX_FEATURES`` | 20 000 | features in a scenario, events' added features included |
| ``MAX_EVENTS`` | 10 000 | timed events |
| ``MAX_RING_POINTS`` | 100 000 | positions in one polygon ring, loop path or constraint line |
| ``MAX_DEM_CELLS`` | 36 000 000 | cells of a DEM file *after decompression*, read from its header before any pixel |
| ``MAX_CELLS_PER_SIDE`` | 4 000 | cells per side of the reprojected simulation raster |
| ``MAX_DEM_LON_SPAN_DEG`` | 6° | longitude span of a DEM: one UTM zone (the local frame's accuracy) |
| ``MAX_STALLED_DECISIONS`` | 100 000 | decisions in a row without simulated time advancing (the run-loop watchdog) |
| ``MAX_SCENARIO_UPLOAD_BYTES`` | 20 MiB | a scenario file uploaded to the editor |
| ``MAX_IMPORT_BYTES`` | 10 MiB | a CSV / GeoJSON of points imported into the editor |
| ``MAX_DEM_UPLOAD_BYTES`` | 200 MiB | a GeoTIFF uploaded to the editor, refused from its declared size or as soon as more arrives |
| ``MAX_DEM_DECODED_BYTES`` | 512 MiB | bytes an uploaded DEM decompresses to, from its header |
| ``MAX_TEXT_INPUT_CHARS`` | 10 000 | text a browser may type into an input |
| ``MAX_UPLOAD_PARTS`` | 4 096 | parts one upload may announce |
| ``MAX_UPLOADS_IN_FLIGHT`` | 2 | uploads one browser tab may stream at once |
| ``MAX_LIVE_VISITS_KEPT`` | 20 000 | visits the live run keeps (older ones only count) |
"""

from __future__ import annotations

__all__ = [
    "MAX_SCENARIO_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_FEATURES",
    "MAX_EVENTS",
    "MAX_RING_POINTS",
    "MAX_DEM_CELLS",
    "MAX_CELLS_PER_SIDE",
    "MAX_DEM_LON_SPAN_DEG",
    "MAX_STALLED_DECISIONS",
    "MIN_STEP_S",
    "MAX_DEM_DECODED_BYTES",
    "MAX_DEM_UPLOAD_BYTES",
    "MAX_SCENARIO_UPLOAD_BYTES",
    "MAX_IMPORT_BYTES",
    "MAX_TEXT_INPUT_CHARS",
    "MAX_UPLOAD_PARTS",
    "MAX_UPLOADS_IN_FLIGHT",
    "MAX_LIVE_VISITS_KEPT",
]

MAX_SCENARIO_BYTES = 64 * 1024 * 1024
"""Largest scenario file [bytes] (2 000 targets take about 0.4 MB)."""
MAX_JSON_DEPTH = 64
"""Deepest nesting of JSON arrays and objects accepted (a GeoJSON polygon needs 6 levels)."""
MAX_FEATURES = 20_000
"""Most features in one scenario (events' added features included)."""
MAX_EVENTS = 10_000
"""Most timed events in one scenario."""
MAX_RING_POINTS = 100_000
"""Most positions in one ring or line (zone polygon, random-waypoint area, loop path)."""
MAX_DEM_CELLS = 36_000_000
"""Most cells (width × height) of a DEM file, checked from its header before reading: 6000 × 6000 float64
cells take 288 MB, and reprojection holds about three such arrays."""
MAX_CELLS_PER_SIDE = 4_000
"""Most cells per side of the reprojected simulation raster."""
MAX_DEM_LON_SPAN_DEG = 6.0
"""Widest DEM in longitude [deg]: the simulation runs in one UTM zone, 6° wide."""
MAX_STALLED_DECISIONS = 100_000
"""The run-loop watchdog's bound: this many decisions with simulated time advancing by less than
``MIN_STEP_S`` each on average is a stalled run (co-located targets, zero-length legs)."""
MIN_STEP_S = 1e-6
"""Average simulated time [s] per decision below which the watchdog counts a decision as stalled."""
MAX_SCENARIO_UPLOAD_BYTES = 20 * 2**20
"""Largest scenario file the editor accepts [bytes] (the default scenario is ~20 KB)."""
MAX_DEM_UPLOAD_BYTES = 200 * 2**20
"""Largest GeoTIFF upload [bytes], refused from the size the browser declares, or as soon as more arrives."""
MAX_DEM_DECODED_BYTES = 512 * 2**20
"""Most bytes an uploaded DEM may decompress to (cells × bands × bytes per sample), from its header."""
MAX_TEXT_INPUT_CHARS = 10_000
"""Longest text a browser may type into an input (names and the like)."""
MAX_UPLOAD_PARTS = 4096
"""Most parts one upload may announce (the browser sends parts of ~1 MB at most)."""
MAX_UPLOADS_IN_FLIGHT = 2
"""Uploads one browser tab may stream at once; more are refused until one finishes."""
MAX_LIVE_VISITS_KEPT = 20_000
"""Visits the live run keeps (the newest; older ones only count), so memory stays flat in a long run."""

MAX_IMPORT_BYTES = 10 * 1024 * 1024
"""Largest CSV / GeoJSON of points imported into the current scenario [bytes]."""
