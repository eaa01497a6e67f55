"""Shared fixtures: small scenarios on the default terrain, built in code."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

from colmas_app.terrain import default_terrain

# Property tests draw the same examples on every run, so CI's verdict does not depend on luck.
settings.register_profile("colmas", derandomize=True, print_blob=True)
settings.load_profile("colmas")

ROOT = Path(__file__).resolve().parents[1]


def lonlat(dx_m: float, dy_m: float) -> list[float]:
    """A position offset from the default terrain's centre [m], as [lon, lat]."""
    t = default_terrain()
    lon, lat = t.to_lonlat(t.width_m / 2 + dx_m, t.height_m / 2 + dy_m)
    return [float(lon), float(lat)]


def point_feature(fid: str, kind: str, dx: float, dy: float, **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "id": fid, "geometry": {"type": "Point", "coordinates": lonlat(dx, dy)},
            "properties": {"kind": kind, **props}}


@pytest.fixture
def small_doc() -> dict[str, Any]:
    """Two UAVs, four targets, one no-flight zone, one danger zone and one constraint of each kind."""
    feats = [
        point_feature("t-1", "target", -2000, -2000),
        point_feature("t-2", "target", 2000, -2000),
        point_feature("t-3", "target", 2000, 2000),
        point_feature("t-4", "target", -2000, 2000),
        point_feature("u-1", "uav", 0, -500, speed_mps=25, colour="#e6194b"),
        point_feature("u-2", "uav", 0, 500, speed_mps=20),
        point_feature("nfz-1", "no_flight_zone", 0, 0, radius_m=300),
        point_feature("dz-1", "danger_zone", 0, -2000, radius_m=400),
        {"type": "Feature", "id": "c-1", "geometry": None,
         "properties": {"kind": "desired_path", "uav": "u-1", "from": "t-1", "to": "t-2"}},
        {"type": "Feature", "id": "c-2", "geometry": None,
         "properties": {"kind": "no_flight_path", "uav": "u-2", "from": "t-3", "to": "t-4"}},
        {"type": "Feature", "id": "c-3", "geometry": None,
         "properties": {"kind": "no_flight_target", "uav": "u-2", "target": "t-1"}},
    ]
    return {"type": "FeatureCollection",
            "colmas": {"schema": 1, "name": "small", "simulation": {"seed": 3, "horizon_s": 20000}},
            "features": feats}


@pytest.fixture
def write_doc(tmp_path: Path):  # type: ignore[no-untyped-def]
    def write(doc: Any, name: str = "scenario.geojson") -> Path:
        p = tmp_path / name
        p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
        return p

    return write


def edited(doc: dict[str, Any]) -> dict[str, Any]:
    return copy.deepcopy(doc)
