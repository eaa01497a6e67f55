"""Browser tests of picking: a click on a UAV glyph, a zone's top or a constraint arrow selects it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def test_clicking_drawn_shapes_selects_them(app, open_page) -> None:
    page = open_page(app)
    scene = app.scene
    # The UAV glyph flies far above the ground: click the glyph itself.
    ids, pts, _ = scene.uav_markers
    page.click_scene(pts[ids.index("u-1")])
    wait_for(lambda: app.session.selected == "u-1", what="u-1 selected by its glyph")
    # The danger zone's top (north of the arrow c-1 that crosses it at ground level).
    top = scene.pick_shapes().cylinders
    dz = next(c for c in top if c[0] == "dz-1")
    _, axis, radius, _, z_top = dz
    page.click_scene(np.array([axis[0] + 0.5 * radius, axis[1] + 0.4 * radius, z_top]))
    wait_for(lambda: app.session.selected == "dz-1", what="dz-1 selected by its top")
    # The desired-path arrow c-1 (t-1 -> t-2), at a third of its length.
    a, b = next((a, b) for fid, a, b, _ in scene.pick_shapes().capsules if fid == "c-1")
    page.click_scene(a + (b - a) / 3.0)
    wait_for(lambda: app.session.selected == "c-1", what="c-1 selected by its arrow")
    # Bare terrain far from everything: the selection clears.
    t = scene.terrain
    page.click_scene(scene.frame.ground(t.width_m / 2 + 6000.0, t.height_m / 2 + 6000.0))
    wait_for(lambda: app.session.selected is None, what="the selection cleared by a click on bare terrain")
