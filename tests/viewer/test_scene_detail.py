"""What the browser has to draw: the terrain detail setting and the target markers' triangle budget."""

from __future__ import annotations

import json
import struct

from colmas_app.viewer.scene import TARGET_TRIANGLES, marker_subdivisions
from colmas_app.viewer.terrain_mesh import DEFAULT_DETAIL, DETAIL_LEVELS, display_indices


def _glb_vertices(glb: bytes) -> int:
    n, _ = struct.unpack_from("<II", glb, 12)
    doc = json.loads(glb[20:20 + n])
    return sum(doc["accessors"][p["attributes"]["POSITION"]]["count"] for m in doc["meshes"] for p in m["primitives"])


def test_marker_detail_keeps_within_the_triangle_budget() -> None:
    # An icosphere of s subdivisions has 20 * 4**s faces: 320, 80, 20.
    assert [marker_subdivisions(n) for n in (1, 10, 62, 63, 250, 251, 500, 5000)] == [2, 2, 2, 1, 1, 0, 0, 0]
    for n in (10, 62, 63, 250, 251, 1000):
        assert 20 * 4 ** marker_subdivisions(n) * n <= TARGET_TRIANGLES


def test_the_detail_setting_resends_a_thinner_terrain(app) -> None:
    scene = app.scene
    assert scene.detail == DETAIL_LEVELS[DEFAULT_DETAIL] == 161
    ny, nx = scene.terrain.shape
    sent: list[tuple[str, int]] = []
    real = scene.scene.add_glb

    def spy(name, glb, **kw):
        sent.append((name, _glb_vertices(glb)))
        return real(name, glb, **kw)

    scene.scene.add_glb = spy
    scene.set_detail(161)  # already drawn so: nothing re-sent
    assert sent == []
    for level in ("low", "high", "medium"):
        scene.set_detail(DETAIL_LEVELS[level])
    assert [name for name, _ in sent] == ["/terrain"] * 3
    low, high, medium = (v for _, v in sent)
    expect = [display_indices(ny, n).size * display_indices(nx, n).size for n in (97, 257, 161)]
    assert [low, high, medium] == expect and low < medium < high <= 257 * 257
