"""Every numeric setting and feature property at 0, a negative, NaN and 1e308: `colmas validate` exits 2
naming the field whenever the value is outside its documented range, and `colmas run` on the same file
exits 2 with the same report, never a traceback. Values inside their range must not be refused for
being out of range (a flight altitude of 0 m is refused for the terrain above it, which is another field)."""

from __future__ import annotations

import dataclasses
import json
from typing import Any, get_type_hints

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colmas_app.cli import main
from colmas_app.scenario.model import Settings
from colmas_app.scenario.validation import PROPERTY_RANGES, SETTING_RANGES
from tests.scenario.hostile import base, feature, section


def numeric_settings(cls: type = Settings, prefix: str = "") -> list[str]:
    """Paths of every int / float field of the settings dataclasses, found from their type hints."""
    out = []
    for f in dataclasses.fields(cls):
        tp = get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(tp):
            out += numeric_settings(tp, f"{prefix}{f.name}.")  # type: ignore[arg-type]
        elif {float, int} & set(getattr(tp, "__args__", (tp,))) and f.name != "schema":
            out.append(f"{prefix}{f.name}")
    return out


SETTINGS = numeric_settings()
PROPERTIES = {"uav.speed_mps": ("u-1", "speed_mps"), "uav.altitude_m": ("u-1", "altitude_m"),
              "uav.perception_radius_m": ("u-2", "perception_radius_m"), "zone.radius_m": ("dz-1", "radius_m")}
VALUES = [0, -3, float("nan"), 1e308]


def test_every_numeric_setting_has_a_documented_range():
    assert sorted(SETTINGS) == sorted(SETTING_RANGES)
    assert set(PROPERTIES) <= set(PROPERTY_RANGES)


def _doc(key: str, value: Any) -> tuple[dict[str, Any], str, str]:
    """The base scenario with ``key`` set to ``value``; (doc, place, field) the report must name."""
    doc = base()
    if key in PROPERTIES:
        fid, prop = PROPERTIES[key]
        feature(doc, fid)["properties"][prop] = value
        return doc, f"feature '{fid}'", f"properties.{prop}"
    path, _, name = key.rpartition(".")
    section(doc, path)[name] = value
    return doc, f"colmas.{path}", name


def _outcome(doc: dict[str, Any], tmp_path, capsys) -> tuple[int, str, int, str]:
    path = tmp_path / "s.geojson"
    path.write_text(json.dumps(doc))
    code_v = main(["validate", str(path)])
    err_v = capsys.readouterr().err
    out = tmp_path / "sol.geojson"
    code_r = main(["run", str(path), "-o", str(out), "--sim-time", "2000"])
    err_r = capsys.readouterr().err
    return code_v, err_v, code_r, err_r


def _judge(key: str, value: Any, tmp_path, capsys) -> None:
    doc, place, field = _doc(key, value)
    code_v, err_v, code_r, err_r = _outcome(doc, tmp_path, capsys)
    assert "Traceback" not in err_v + err_r
    rng = {**SETTING_RANGES, **PROPERTY_RANGES}[key]
    named = f"{place}: {field}:"
    admitted = value == value and rng.admits(value) and (not rng.integer or float(value).is_integer())
    if not admitted:
        assert code_v == 2 and named in err_v, (key, value, err_v)
        assert code_r == 2 and err_r == err_v, (key, value, err_r)
    else:
        assert named not in err_v, (key, value, err_v)
        assert code_r == code_v and (code_v == 0 or err_r == err_v), (key, value, err_v, err_r)
        if code_r == 0:
            assert (tmp_path / "sol.geojson").exists()


@pytest.mark.parametrize("value", VALUES, ids=["zero", "negative", "nan", "1e308"])
@pytest.mark.parametrize("key", [*SETTINGS, *PROPERTIES])
def test_setting_at_the_edges(key, value, tmp_path, capsys):
    _judge(key, value, tmp_path, capsys)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from([*SETTINGS, *PROPERTIES]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=False), st.integers(-(10**12), 10**12)))
def test_setting_at_any_value(key, value, tmp_path_factory, capsys):
    """capsys is read (and so emptied) by every example, which makes sharing it between examples safe."""
    _judge(key, value, tmp_path_factory.mktemp("v"), capsys)
