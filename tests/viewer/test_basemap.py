"""Server-side tests of the basemap: template checks, Web-Mercator tile math, the GLB sent, the scene switch."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
import pytest

from colmas_app.errors import ColmasError
from colmas_app.terrain import Terrain, default_terrain
from colmas_app.viewer.basemap import (
    MAX_TILES,
    OSM_TEMPLATE,
    basemap_glb,
    check_attribution,
    check_template,
    choose_zoom,
    lonlat_to_tile,
    tile_range,
    tile_to_lonlat,
)
from colmas_app.viewer.frame import SceneFrame
from colmas_app.world.world import terrain_bounds_lonlat


def _gltf(glb: bytes) -> tuple[dict[str, Any], bytes]:
    magic, version, total = struct.unpack_from("<III", glb, 0)
    assert (magic, version, total) == (0x46546C67, 2, len(glb))
    n, kind = struct.unpack_from("<II", glb, 12)
    assert kind == 0x4E4F534A
    doc = json.loads(glb[20:20 + n])
    m, kind = struct.unpack_from("<II", glb, 20 + n)
    assert kind == 0x004E4942
    return doc, glb[28 + n:28 + n + m]


def _accessor(doc: dict[str, Any], blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5126: np.float32, 5125: np.uint32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[acc["type"]]
    data = np.frombuffer(blob, dtype=dtype, count=acc["count"] * width, offset=view["byteOffset"])
    return data.reshape(acc["count"], width) if width > 1 else data


def test_templates_are_checked_with_the_fix_named() -> None:
    assert check_template(f"  {OSM_TEMPLATE} ") == OSM_TEMPLATE
    assert check_template("http://127.0.0.1:8080/t/{z}/{x}/{y}.png?key=abc") == "http://127.0.0.1:8080/t/{z}/{x}/{y}.png?key=abc"
    bad = {
        "": "type a URL template",
        "javascript:alert(1)//{z}/{x}/{y}": "must start with http:// or https://",
        "file:///etc/{z}/{x}/{y}": "must start with http:// or https://",
        "https:///{z}/{x}/{y}": "name a host",
        "https://a.org/{z}/{x}.png": "{y} missing",
        "https://{s}.tile.org/{z}/{x}/{y}.png": "unknown placeholder {s}",
        "https://a.org/{z}/{x}/{y}.png\"><script>": "no spaces, quotes",
        "https://a.org/{z} /{x}/{y}": "no spaces",
        "https://a.org/{z}/{x}/{y}}": "unbalanced",
        "https://a.org/" + "a" * 600 + "/{z}/{x}/{y}": "at most 500",
    }
    for url, message in bad.items():
        with pytest.raises(ColmasError, match=message.replace("{", r"\{").replace("}", r"\}")):
            check_template(url)
    assert check_attribution("  © OpenStreetMap   contributors ") == "© OpenStreetMap contributors"
    for text, message in {"": "name the tiles' source", "<b>x</b>": "plain text", "x" * 300: "at most 200"}.items():
        with pytest.raises(ColmasError, match=message):
            check_attribution(text)


def test_tile_math_matches_hand_computed_tiles() -> None:
    # Berlin (13.404954 E, 52.520008 N) lies in OpenStreetMap tile 10/550/335 (x = 550.13, y = 335.83 by hand).
    x, y = lonlat_to_tile(13.404954, 52.520008, 10)
    assert (float(x), float(y)) == pytest.approx((550.1296, 335.8260), abs=1e-3)
    assert lonlat_to_tile(0.0, 0.0, 1) == (1.0, 1.0)  # the equator and Greenwich meet at the centre
    lon, lat = tile_to_lonlat(x, y, 10)
    assert (float(lon), float(lat)) == pytest.approx((13.404954, 52.520008), abs=1e-9)
    assert float(tile_to_lonlat(0, 0, 0)[1]) == pytest.approx(85.0511288, abs=1e-6)  # Web Mercator's edge
    bounds = (13.0, 52.0, 14.0, 53.0)
    # By hand at zoom 10: x = (lon + 180) / 360 * 1024 -> 548.98, 551.82; y = (1 - asinh(tan lat) / pi) / 2 * 1024
    # -> 333.57 at 53 N (the north edge: smallest row), 338.24 at 52 N.
    assert tile_range(bounds, 10) == (548, 551, 333, 338)
    z = choose_zoom(bounds, max_tiles=20)
    x0, x1, y0, y1 = tile_range(bounds, z)
    assert (x1 - x0 + 1) * (y1 - y0 + 1) <= 20
    nx0, nx1, ny0, ny1 = tile_range(bounds, z + 1)
    assert (nx1 - nx0 + 1) * (ny1 - ny0 + 1) > 20


def test_the_glb_names_every_tile_by_url_and_drapes_the_whole_terrain() -> None:
    t = default_terrain()
    frame = SceneFrame(t)
    out = basemap_glb(t, frame, "http://127.0.0.1:9/t/{z}/{x}/{y}.png", vertex_budget=100 * 100)
    bounds = terrain_bounds_lonlat(t)
    assert out.zoom == choose_zoom(bounds) and len(out.tiles) <= MAX_TILES
    x0, x1, y0, y1 = tile_range(bounds, out.zoom)
    assert set(out.tiles) == {(x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)}
    doc, blob = _gltf(out.glb)
    # The images are URLs for the browser to fetch: no image bytes travel with the mesh.
    assert [im["uri"] for im in doc["images"]] == [f"http://127.0.0.1:9/t/{out.zoom}/{x}/{y}.png" for x, y in out.tiles]
    assert all("bufferView" not in im for im in doc["images"])
    assert all("KHR_materials_unlit" in m["extensions"] for m in doc["materials"])
    prims = doc["meshes"][0]["primitives"]
    assert len(prims) == len(out.tiles)
    edge: dict[tuple[int, int], np.ndarray] = {}
    lo = np.array([-t.width_m / 2, -t.height_m / 2])
    points, shades = [], []
    for (tx, ty), prim in zip(out.tiles, prims, strict=True):
        pos = _accessor(doc, blob, prim["attributes"]["POSITION"])
        uv = _accessor(doc, blob, prim["attributes"]["TEXCOORD_0"])
        idx = _accessor(doc, blob, prim["indices"])
        assert idx.max() < len(pos) and np.all((uv >= -1e-6) & (uv <= 1 + 1e-6))
        assert np.all(pos[:, :2] >= lo - 1e-3) and np.all(pos[:, :2] <= -lo + 1e-3)  # on the DEM's rectangle
        # Texture coordinates are where each vertex lies in its tile: map them back and compare.
        lon, lat = t.to_lonlat(pos[:, 0] + t.width_m / 2, pos[:, 1] + t.height_m / 2)
        fx, fy = lonlat_to_tile(lon, lat, out.zoom)
        inside = (np.abs(pos[:, 0]) < t.width_m / 2 - 1) & (np.abs(pos[:, 1]) < t.height_m / 2 - 1)
        assert np.allclose(fx[inside] - tx, uv[inside, 0], atol=1e-3) and np.allclose(fy[inside] - ty, uv[inside, 1], atol=1e-3)
        # Heights follow the DEM (z above the lowest cell, unexaggerated).
        z = t.elevation_at(pos[:, 0] + t.width_m / 2, pos[:, 1] + t.height_m / 2) - frame.base_m
        assert np.allclose(pos[:, 2], z, atol=0.1)
        # Relief shading: a grey vertex colour, 1 (the tile's own colour) on flat or sunny ground, darker on
        # slopes facing away from the sun (never below the floor 0.5 / 0.854).
        grey = _accessor(doc, blob, prim["attributes"]["COLOR_0"])
        assert np.all(grey[:, 0] == grey[:, 1]) and np.all(grey[:, 0] == grey[:, 2])
        assert np.all((grey >= 0.5 / (0.5 + 0.5 * np.sqrt(0.5)) - 1e-6) & (grey <= 1.0))
        shades.append(grey[:, 0])
        k = int(round(np.sqrt(len(pos))))
        edge[(tx, ty)] = pos.reshape(k, k, 3)
        points.append(pos)
    # Neighbouring tiles share their edge vertices: no cracks between them.
    for (tx, ty), grid in edge.items():
        right = edge.get((tx + 1, ty))
        if right is not None:
            assert np.array_equal(grid[:, -1], right[:, 0])
    allg = np.concatenate(shades)
    assert np.mean(allg == 1.0) > 0.2 and np.mean(allg < 0.9) > 0.05  # the Jacksboro ridges cast relief
    allp = np.vstack(points)
    assert np.allclose(allp[:, :2].min(axis=0), lo, atol=1.0) and np.allclose(allp[:, :2].max(axis=0), -lo, atol=1.0)


def test_the_scene_swaps_hillshade_and_basemap(app) -> None:
    scene = app.scene
    assert scene.basemap is None and scene._terrain_node.visible
    with pytest.raises(ColmasError, match="must start with http"):
        scene.show_basemap("ftp://x/{z}/{x}/{y}", "x")
    assert scene.basemap is None and scene._terrain_node.visible  # a refused template changes nothing
    out = scene.show_basemap(OSM_TEMPLATE, "© OpenStreetMap contributors")
    assert out is not None and out.urls[0].startswith("https://tile.openstreetmap.org/")
    assert not scene._terrain_node.visible and len(scene._basemap_nodes) == 2
    scene.set_exaggeration(4.0)
    assert tuple(scene._basemap_nodes[0].scale) == (1.0, 1.0, 4.0)
    scene.set_detail(97)  # the hillshade is re-sent hidden, the basemap follows the new vertex budget
    assert not scene._terrain_node.visible and scene.basemap is not None
    assert scene.show_basemap(None) is None
    assert scene._terrain_node.visible and scene._basemap_nodes == []


def test_a_new_terrain_gets_its_own_tiles(app) -> None:
    panel = app.map_panel
    panel.basemap_on.value = True
    panel._basemap()  # what ticking the box runs
    before = app.scene.basemap_sent
    assert before is not None and f"Zoom {before.zoom}: {len(before.tiles)} tiles" in panel.basemap_status.content
    assert "tile.openstreetmap.org" in panel.basemap_status.content and "OpenStreetMap contributors" in panel.basemap_status.content
    small = Terrain(np.full((40, 50), 300.0) + np.arange(50.0), cell_m=100.0, crs=32616,
                    origin_e=200_000.0, origin_n=3_000_000.0, source="small")  # 5 km x 4 km
    app.use_terrain(small, "small.tif")
    after = app.scene.basemap_sent
    assert after is not None and not app.scene._terrain_node.visible
    want = choose_zoom(terrain_bounds_lonlat(small))
    assert after.zoom == want > before.zoom  # a smaller map: closer tiles
    assert f"Zoom {want}: {len(after.tiles)} tiles" in panel.basemap_status.content
    panel.basemap_on.value = False
    panel._basemap()
    assert app.scene.basemap_sent is None and app.scene._terrain_node.visible
    assert panel.basemap_status.content.startswith("Off")
