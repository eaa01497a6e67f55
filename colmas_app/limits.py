"""Resource limits on every input, in one place (the CLI, the reader, the DEM loader and the server's uploads use them).

Each limit bounds memory or time that a file could otherwise make unbounded; a file over a limit is
refused with a :class:`~colmas_app.errors.ScenarioError` that names the limit and the fix. The numeric
ranges of settings and feature properties live in :mod:`colmas_app.scenario.validation`; both tables are
summarised in ``docs/limits.md``.

| name | value | bounds |
|---|---|---|
| ``MAX_SCENARIO_BYTES`` | 64 MiB | a scenario file read by ``colmas validate / run`` or uploaded |
| ``MAX_UPLOAD_BYTES`` | 256 MiB | one uploaded file (scenario or DEM), refused while streaming |
| ``MAX_JSON_DEPTH`` | 64 | nesting of arrays/objects in a scenario (RFC 7946 needs 6) |
| ``MAX_FEATURES`` | 20 000 | features in a scenario, events' added features included |
| ``MAX_EVENTS`` | 10 000 | timed events |
| ``MAX_RING_POINTS`` | 100 000 | positions in one polygon ring, loop path or constraint line |
| ``MAX_DEM_CELLS`` | 36 000 000 | cells of a DEM file *after decompression*, read from its header before any pixel |
| ``MAX_CELLS_PER_SIDE`` | 4 000 | cells per side of the reprojected simulation raster |
| ``MAX_DEM_LON_SPAN_DEG`` | 6° | longitude span of a DEM: one UTM zone (the local frame's accuracy) |
| ``MAX_STALLED_DECISIONS`` | 100 000 | decisions in a row without simulated time advancing (the run-loop watchdog) |
"""

from __future__ import annotations

__all__ = [
    "MAX_SCENARIO_BYTES",
    "MAX_UPLOAD_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_FEATURES",
    "MAX_EVENTS",
    "MAX_RING_POINTS",
    "MAX_DEM_CELLS",
    "MAX_CELLS_PER_SIDE",
    "MAX_DEM_LON_SPAN_DEG",
    "MAX_STALLED_DECISIONS",
    "MIN_STEP_S",
]

MAX_SCENARIO_BYTES = 64 * 1024 * 1024
"""Largest scenario file [bytes] (2 000 targets take about 0.4 MB)."""
MAX_UPLOAD_BYTES = 256 * 1024 * 1024
"""Largest single upload [bytes] (scenario or DEM GeoTIFF), refused while it streams."""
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
