"""Resource limits of COLMAS Studio's server, in one place (what the editor accepts and keeps).

Every limit has a unit in its name and is quoted in the message of the refusal it causes. The
scenario-file limits (features, ranges) live with the scenario's validation; these bound what a
browser can make the server hold.
"""

from __future__ import annotations

__all__ = ["MAX_DEM_CELLS", "MAX_DEM_DECODED_BYTES", "MAX_DEM_UPLOAD_BYTES", "MAX_SCENARIO_UPLOAD_BYTES",
           "MAX_TEXT_INPUT_CHARS", "MAX_UPLOAD_PARTS", "MAX_UPLOADS_IN_FLIGHT", "MAX_LIVE_VISITS_KEPT", "WATCHDOG_DECISIONS"]

MAX_SCENARIO_UPLOAD_BYTES = 20 * 2**20
"""Largest scenario file the editor accepts [bytes] (the default scenario is ~20 KB)."""

MAX_DEM_UPLOAD_BYTES = 200 * 2**20
"""Largest GeoTIFF upload [bytes], refused from the size the browser declares, or as soon as more arrives."""

MAX_DEM_CELLS = 64 * 2**20
"""Most cells (width × height) of an uploaded DEM, read from its header before any pixel is decoded."""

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

WATCHDOG_DECISIONS = 20_000
"""Decisions in a row without simulated time advancing before the live run stops with an error."""
