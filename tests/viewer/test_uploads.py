"""Uploads: limits applied while a file streams, memory let go, DEM size from the header, fuzzed handlers."""

from __future__ import annotations

import asyncio
import json
import os
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import rasterio
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from viser import UploadedFile, _messages

from colmas_app.limits import MAX_DEM_UPLOAD_BYTES, MAX_SCENARIO_UPLOAD_BYTES, MAX_UPLOADS_IN_FLIGHT
from colmas_app.scenario.geojson_io import dumps_scenario, scenario_from_dict
from colmas_app.terrain import default_terrain
from colmas_app.viewer.app import ViewerApp
from colmas_app.viewer.files_panel import dem_header_problem
from tests.viewer.conftest import wait_for
from tests.viewer.raw_client import open_socket, register, send, upload

SCALE = int(os.environ.get("COLMAS_FUZZ_SCALE", "1"))
"""Multiplies the examples of the upload fuzz tests (``benchmarks/bench_upload_fuzz.py`` sets it; CI runs 1)."""

PAYLOADS = ['<img src=x onerror="window.__xss=1">.geojson', '<iframe srcdoc="<script>parent.__xss=2</script>">',
            "[click](javascript:alert(1))", "**bold** `code` # heading", "../../etc/passwd", "a\nb\r\n- item"]


@pytest.fixture(scope="module")
def fuzz_app(small_doc_module: dict[str, Any]) -> Iterator[ViewerApp]:
    """One editor for a whole property test (hypothesis reruns the test body, not function fixtures)."""
    app = ViewerApp(scenario_from_dict(small_doc_module), default_terrain(), host="127.0.0.1", port=0)
    yield app
    app.stop()


@pytest.fixture(scope="module")
def small_doc_module() -> dict[str, Any]:
    from tests.conftest import point_feature

    return {"type": "FeatureCollection", "colmas": {"schema": 1, "name": "fuzz"},
            "features": [point_feature("t-1", "target", -1000, 0), point_feature("t-2", "target", 1000, 0),
                         point_feature("u-1", "uav", 0, 0, speed_mps=20)]}


def _deliver(app: ViewerApp, client_id: int, message: Any) -> None:
    """Hand one client message to viser's dispatcher on its event loop, as the socket reader does."""
    ws = app.server._websock_server
    loop = ws._background_event_loop
    assert loop is not None
    asyncio.run_coroutine_threadsafe(ws._handle_incoming_message(client_id, message), loop).result(timeout=10)


def test_an_upload_declared_too_large_is_refused_before_any_part_is_kept(app: ViewerApp) -> None:
    with open_socket(app, origin=f"http://127.0.0.1:{app.port}") as ws:
        register(ws, app)
        send(ws, "FileTransferStartUpload", source_component_uuid=app.files.dem._impl.uuid, transfer_uuid="big",
             filename="huge.tif", mime_type="image/tiff", part_count=300, size_bytes=300 * 2**20)
        send(ws, "FileTransferPart", source_component_uuid=app.files.dem._impl.uuid, transfer_uuid="big",
             part_index=0, content=b"\0" * 2**20)
        wait_for(lambda: app.uploads.refused, what="the refusal")
    assert "huge.tif: 300.0 MB, more than the 200 MB accepted for a DEM" in app.uploads.refused[0]
    assert app.uploads.transfers == {} and "Upload refused" in app.notices.last


def test_a_client_sending_more_than_it_declared_is_cut_off_and_its_parts_freed(app: ViewerApp) -> None:
    uuid = app.files.load._impl.uuid
    _deliver(app, 7, _messages.FileTransferStartUpload(uuid, "lie", "small.geojson", "", 3, 3000))
    _deliver(app, 7, _messages.FileTransferPart(uuid, "lie", 0, b"x" * 1000))
    assert app.uploads.transfers["lie"]["transferred_bytes"] == 1000
    _deliver(app, 7, _messages.FileTransferPart(uuid, "lie", 1, b"x" * 2**20))
    assert "lie" not in app.uploads.transfers and "more bytes than declared" in app.uploads.refused[-1]


def test_a_tab_streams_at_most_a_few_uploads_at_once(app: ViewerApp) -> None:
    uuid = app.files.load._impl.uuid
    for i in range(MAX_UPLOADS_IN_FLIGHT + 1):
        _deliver(app, 3, _messages.FileTransferStartUpload(uuid, f"x{i}", f"f{i}.geojson", "", 2, 2000))
    assert len(app.uploads.transfers) == MAX_UPLOADS_IN_FLIGHT and "still streaming" in app.uploads.refused[-1]
    _deliver(app, 4, _messages.FileTransferStartUpload(uuid, "other", "g.geojson", "", 2, 2000))
    assert "other" in app.uploads.transfers  # another tab is not blocked


def test_an_accepted_upload_loads_and_the_button_lets_go_of_the_bytes(app: ViewerApp) -> None:
    s = app.session.scenario
    edited = s.with_settings(replace(s.settings, name="uploaded"))
    content = dumps_scenario(edited).encode()
    with open_socket(app, origin=f"http://127.0.0.1:{app.port}") as ws:
        register(ws, app)
        upload(ws, app.files.load, "mine.geojson", content, part_bytes=4096)
        wait_for(lambda: app.session.scenario.settings.name == "uploaded", what="the uploaded scenario")
    wait_for(lambda: app.files.load.value.content == b"", what="the upload released")
    assert app.uploads.transfers == {} and app.uploads.refused == []


def _sparse_tiff(path: Path, side: int) -> None:
    """A GeoTIFF declaring side x side float32 cells, none written (a few KB on disk, GBs decoded)."""
    with rasterio.open(path, "w", driver="GTiff", width=side, height=side, count=1, dtype="float32",
                       crs="EPSG:4326", transform=rasterio.transform.from_origin(-84.3, 36.3, 1e-5, 1e-5),
                       tiled=True, compress="deflate", sparse_ok=True):
        pass


def test_a_dem_too_large_once_decompressed_is_refused_from_its_header(app: ViewerApp, tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    _sparse_tiff(tmp_path / "bomb.tif", 16000)
    assert (tmp_path / "bomb.tif").stat().st_size < 2**20
    problem = dem_header_problem(tmp_path / "bomb.tif", "bomb.tif")
    assert problem is not None and "16000 x 16000 cells" in problem.message and "977 MB" in problem.message
    _sparse_tiff(tmp_path / "ok.tif", 500)
    assert dem_header_problem(tmp_path / "ok.tif", "ok.tif") is None

    def never(*_: Any, **__: Any) -> Any:
        raise AssertionError("load_dem read a DEM its header had refused")

    monkeypatch.setattr("colmas_app.viewer.files_panel.load_dem", never)
    old = app.session.terrain
    _hand(app, app.files.dem, "bomb.tif", (tmp_path / "bomb.tif").read_bytes())
    app.files._dem(_event())
    assert "bomb.tif was not used" in app.files.report.content and "decompress to" in app.files.report.content
    assert app.session.terrain is old


def _hill_tiff(path: Path) -> bytes:
    """A small valid DEM near the default terrain (60 x 50 cells of ~100 m)."""
    import numpy as np

    y, x = np.mgrid[0:50, 0:60]
    z = (500 + 300 * np.exp(-((x - 30) ** 2 + (y - 25) ** 2) / 200.0)).astype("float32")
    with rasterio.open(path, "w", driver="GTiff", width=60, height=50, count=1, dtype="float32", crs="EPSG:4326",
                       transform=rasterio.transform.from_origin(-84.30, 36.32, 0.001, 0.001)) as dst:
        dst.write(z[None])
    return path.read_bytes()


def _event() -> Any:
    return SimpleNamespace(client=None, client_id=0)


def _hand(app: ViewerApp, button: Any, name: str, content: bytes) -> None:
    """What viser does when an upload completes: the file becomes the button's value."""
    button._impl.value = UploadedFile(name=name, content=content)


def _variants(doc: dict[str, Any]) -> st.SearchStrategy[bytes]:
    """Valid scenario bytes, then mutated: a property replaced by a hostile value, truncated, re-encoded."""
    hostile = st.one_of(st.sampled_from(PAYLOADS), st.floats(allow_nan=True, allow_infinity=True),
                        st.integers(min_value=-2**70, max_value=2**70), st.none(), st.booleans(),
                        st.lists(st.integers(), max_size=3), st.text(max_size=20))

    @st.composite
    def mutated(draw: st.DrawFn) -> bytes:
        d = json.loads(json.dumps(doc))
        feature = draw(st.sampled_from(d["features"]))
        key = draw(st.sampled_from([*feature["properties"], "kind", "id", "geometry"]))
        target = feature if key in ("id", "geometry") else feature["properties"]
        target[key] = draw(hostile)
        text = json.dumps(d, allow_nan=True)
        cut = draw(st.integers(min_value=0, max_value=len(text)))
        if draw(st.booleans()):
            text = text[:cut]
        encoding = draw(st.sampled_from(["utf-8", "utf-16", "latin-1"]))
        return text.encode(encoding, errors="replace")

    return st.one_of(mutated(), st.binary(max_size=4000))


def test_fuzzed_scenario_uploads_are_loaded_or_refused_cleanly(app: ViewerApp, small_doc: dict[str, Any]) -> None:
    outcomes: set[bool] = set()

    @settings(max_examples=150 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(name=st.one_of(st.sampled_from(PAYLOADS), st.text(max_size=80)), content=_variants(small_doc))
    def check(name: str, content: bytes) -> None:
        _hand(app, app.files.load, name, content)
        app.files._load(_event())  # unguarded: any exception fails the test
        status = app.notices.status.content
        refused = status.startswith("**Error:**")
        assert refused or app.notices.last.startswith("Loaded "), status
        outcomes.add(refused)
        assert app.files.load.value.content == b""
        for shown in (status, app.files.report.content):
            assert "<" not in shown and "](" not in shown, shown

    check()
    assert outcomes == {True, False}  # both clean answers were exercised


def test_fuzzed_dem_uploads_are_used_or_refused_cleanly(app: ViewerApp, tmp_path: Path) -> None:
    valid = _hill_tiff(tmp_path / "hill.tif")
    outcomes: set[bool] = set()

    @settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(name=st.one_of(st.sampled_from(PAYLOADS), st.text(max_size=40)),
           content=st.one_of(st.binary(max_size=2000), st.integers(0, len(valid)).map(lambda n: valid[:n]),
                             st.tuples(st.integers(0, len(valid) - 1), st.binary(min_size=1, max_size=8)).map(
                                 lambda p: valid[:p[0]] + p[1] + valid[p[0] + len(p[1]):])))
    def check(name: str, content: bytes) -> None:
        _hand(app, app.files.dem, name, content)
        app.files._dem(_event())
        status = app.notices.status.content
        assert status.startswith("**Error:**") or status.startswith("Terrain "), status
        assert "<" not in status and "<" not in app.files.report.content
        outcomes.add(status.startswith("Terrain "))

    check()
    assert outcomes == {True, False}


@settings(max_examples=300 * SCALE, deadline=None)
@given(events=st.lists(st.tuples(st.sampled_from(["start", "part"]), st.integers(0, 3), st.integers(-2, 6),
                                 st.integers(-5, 2**31), st.integers(0, 3 * 2**20)), max_size=12))
def test_fuzzed_transfer_messages_never_buffer_beyond_the_limits(events: list[tuple[str, int, int, int, int]],
                                                                 fuzz_app: ViewerApp) -> None:
    app = fuzz_app
    buttons = [app.files.load, app.files.dem]
    limits = {app.files.load._impl.uuid: MAX_SCENARIO_UPLOAD_BYTES, app.files.dem._impl.uuid: MAX_DEM_UPLOAD_BYTES}
    for kind, transfer, index, size, nbytes in events:
        button = buttons[transfer % 2]
        if kind == "start":
            msg: Any = _messages.FileTransferStartUpload(button._impl.uuid, f"f{transfer}", "x.geojson", "",
                                                         index, size)
        else:
            msg = _messages.FileTransferPart(button._impl.uuid, f"f{transfer}", index, b"\0" * (nbytes % 4096))
        _deliver(app, transfer % 2, msg)
        for state in app.uploads.transfers.values():
            assert 0 <= state["transferred_bytes"] <= state["total_bytes"] <= max(limits.values())
            assert sum(len(p) for p in state["parts"].values()) == state["transferred_bytes"]
    app.uploads.transfers.clear()
