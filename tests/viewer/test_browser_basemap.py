"""Browser test of the basemap: ticking it makes the browser (never the server) fetch the tiles and drape them.

Tiles come from a fixture server on 127.0.0.1 (:mod:`tests.viewer.tile_server`); nothing leaves the machine.
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from colmas_app.viewer.basemap import choose_zoom, tile_range
from colmas_app.world.world import terrain_bounds_lonlat
from tests.viewer.conftest import wait_for
from tests.viewer.tile_server import CYAN, MAGENTA, TileServer, serve_tiles

pytestmark = pytest.mark.browser


@pytest.fixture
def tiles() -> Iterator[TileServer]:
    yield from serve_tiles()


@pytest.fixture
def python_connects(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Every address this Python process connects a socket to (the editor runs in it)."""
    seen: list[Any] = []
    real = socket.socket.connect

    def connect(self: socket.socket, address: Any) -> None:
        seen.append(address)
        real(self, address)

    monkeypatch.setattr(socket.socket, "connect", connect)
    return seen


def _share(rgb: np.ndarray, colour: tuple[int, int, int]) -> float:
    """Fraction of pixels of the tile colour's kind: strong in the same channels, weak in the other.

    The renderer's colour pipeline lifts the darker channel (cyan 20, 210, 210 shows as 110, 210, 209),
    so the match is by which channels dominate, a pattern the hillshade's greens, browns and white lack.
    """
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    magenta = (r > 180) & (b > 170) & (g < 90)
    mask = magenta if colour == MAGENTA else (g > 170) & (b > 170) & (r < g - 60)
    return float(np.mean(mask))


def test_basemap_tiles_are_fetched_by_the_browser_and_draped(app, open_page, tiles, python_connects) -> None:
    page = open_page(app)
    page.tab("Map")
    page.page.get_by_text("Basemap", exact=True).click()
    before = page.canvas_rgb()
    assert _share(before, MAGENTA) + _share(before, CYAN) < 0.005  # the hillshade by default, nothing fetched
    assert tiles.requests == [] and app.scene.basemap is None
    # A bad template is refused with the fix named, and nothing is drawn.
    url = page.page.locator("xpath=//*[normalize-space(text())='Tile URL']/following::input[1]")
    url.fill("javascript:alert(1)//{z}/{x}/{y}")
    url.press("Enter")
    page.page.get_by_role("checkbox", name="Basemap tiles").click()  # the server unticks it again at once
    wait_for(lambda: "must start with http:// or https://" in app.notices.last, what="the refusal")
    wait_for(lambda: not page.page.get_by_role("checkbox", name="Basemap tiles").is_checked(), what="the box unticked")
    assert app.scene.basemap is None
    url.fill(tiles.template)
    url.press("Enter")
    attribution = page.page.locator("xpath=//*[normalize-space(text())='Tile attribution']/following::input[1]")
    attribution.fill("Tiles © fixture server")
    attribution.press("Enter")
    page.page.get_by_role("checkbox", name="Basemap tiles").check()

    bounds = terrain_bounds_lonlat(app.scene.terrain)
    zoom = choose_zoom(bounds)
    x0, x1, y0, y1 = tile_range(bounds, zoom)
    want = {(zoom, x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)}
    wait_for(lambda: tiles.tiles() == want, timeout_s=30.0, what=f"the browser requesting the {len(want)} tiles")
    assert all("Chrome" in r.user_agent for r in tiles.requests)  # the browser asked, not Python
    assert {r.origin for r in tiles.requests} == {f"http://127.0.0.1:{app.port}"}  # cross-origin fetches
    assert not any(isinstance(a, tuple) and a[1] == tiles.port for a in python_connects)
    assert app.scene.basemap == (tiles.template, "Tiles © fixture server")
    page.page.get_by_text("Tiles © fixture server").first.wait_for(timeout=20_000)  # panel and map label

    # The terrain takes the tiles' colours (both squares of the checkerboard).
    def draped() -> bool:
        rgb = page.canvas_rgb()
        return _share(rgb, MAGENTA) > 0.15 and _share(rgb, CYAN) > 0.15  # the terrain fills most of the start view

    wait_for(draped, timeout_s=30.0, what="the terrain drawn in the tile colours")
    # Unticking returns to the hillshade.
    page.page.get_by_role("checkbox", name="Basemap tiles").uncheck()
    wait_for(lambda: app.scene.basemap is None, what="the basemap off")

    def hillshade() -> bool:
        rgb = page.canvas_rgb()
        return _share(rgb, MAGENTA) + _share(rgb, CYAN) < 0.005

    wait_for(hillshade, timeout_s=20.0, what="the hillshade back")
    assert not any(isinstance(a, tuple) and a[1] == tiles.port for a in python_connects)
