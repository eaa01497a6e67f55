"""Fuzz the editor's upload handlers far beyond CI: the three hypothesis tests of tests/viewer/test_uploads.py
(scenario uploads, DEM uploads, raw transfer messages) with their examples multiplied.

    python benchmarks/bench_upload_fuzz.py [--scale 40]      # 40 x (150 + 60 + 300) = 20 400 cases

Prints the cases run, the wall time and pytest's verdict (every case must be a clean refusal or an acceptance).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TESTS = [f"tests/viewer/test_uploads.py::{name}" for name in (
    "test_fuzzed_scenario_uploads_are_loaded_or_refused_cleanly",
    "test_fuzzed_dem_uploads_are_used_or_refused_cleanly",
    "test_fuzzed_transfer_messages_never_buffer_beyond_the_limits")]
PER_SCALE = 150 + 60 + 300


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=int, default=40, help="multiplier of the CI example counts (default 40)")
    args = ap.parse_args()
    os.environ["COLMAS_FUZZ_SCALE"] = str(args.scale)
    os.chdir(ROOT)
    sys.path.insert(0, str(ROOT))
    t0 = time.perf_counter()
    code = pytest.main(["-q", "-p", "no:cacheprovider", "--timeout", "0", *TESTS])
    wall = time.perf_counter() - t0
    print(f"{PER_SCALE * args.scale:,} fuzzed upload cases (scale {args.scale}) in {wall:,.0f} s: "
          f"{'all answered cleanly' if code == 0 else f'FAILED (pytest exit {code})'}")
    return int(code)


if __name__ == "__main__":
    raise SystemExit(main())
