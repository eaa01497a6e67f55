"""Helpers of the hostile-file tests: a small valid scenario to break, and the CLI's verdict on a file."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from colmas_app.cli import main
from tests.conftest import point_feature

BASE: dict[str, Any] = {
    "type": "FeatureCollection",
    "colmas": {"schema": 1, "name": "hostile base", "simulation": {"seed": 3, "horizon_s": 2000}},
    "features": [
        point_feature("t-1", "target", -2000, -2000),
        point_feature("t-2", "target", 2000, -2000),
        point_feature("t-3", "target", 2000, 2000),
        point_feature("t-4", "target", -2000, 2000),
        point_feature("u-1", "uav", 0, -500, speed_mps=25),
        point_feature("u-2", "uav", 0, 500, speed_mps=20),
        point_feature("nfz-1", "no_flight_zone", 0, 0, radius_m=300),
        point_feature("dz-1", "danger_zone", 0, -2000, radius_m=400),
    ],
}
"""Two UAVs, four targets at the corners of a 4 km square, a no-flight zone in the middle, a danger zone."""


def base() -> dict[str, Any]:
    return copy.deepcopy(BASE)


def feature(doc: dict[str, Any], fid: str) -> dict[str, Any]:
    return next(f for f in doc["features"] if f["id"] == fid)


def section(doc: dict[str, Any], path: str) -> dict[str, Any]:
    """The settings object at ``path`` under ``colmas`` (created when missing), e.g. ``learning.exploration``."""
    node = doc["colmas"]
    for part in path.split("."):
        node = node.setdefault(part, {})
    return node


def verdict(doc: Any, folder: Path, capsys: pytest.CaptureFixture[str], *, run: bool = True,
            name: str = "s.geojson") -> tuple[int, str, int | None, str]:
    """(validate exit code, its stderr, run exit code, its stderr) of ``colmas`` on ``doc`` written to a file."""
    path = folder / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    code_v = main(["validate", str(path)])
    err_v = capsys.readouterr().err
    if not run:
        return code_v, err_v, None, ""
    out = folder / f"out-{name}"
    code_r = main(["run", str(path), "-o", str(out), "--sim-time", "2000"])
    err_r = capsys.readouterr().err
    assert "Traceback" not in err_v + err_r
    if code_r != 0:
        assert not out.exists(), "a refused run wrote its output"
    return code_v, err_v, code_r, err_r


def refused(doc: Any, folder: Path, capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    """Assert validate and run both exit 2 with the same report containing every needle; return it."""
    code_v, err_v, code_r, err_r = verdict(doc, folder, capsys)
    assert code_v == 2, err_v
    assert code_r == 2, err_r
    assert err_v == err_r
    for n in needles:
        assert n in err_v, err_v
    return err_v
