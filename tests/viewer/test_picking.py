"""Picking by ray against the drawn shapes: hand-built rays with known answers, then the app's own scene."""

from __future__ import annotations

import numpy as np

from colmas_app.viewer.app import ViewerApp
from colmas_app.viewer.picking import Shapes, pick_ray, ray_capsule, ray_cylinder, ray_prism, ray_sphere

DOWN = np.array([0.0, 0.0, -1.0])


def test_ray_primitives_hit_where_expected() -> None:
    o = np.array([0.0, 0.0, 100.0])
    assert ray_sphere(o, DOWN, np.array([0.0, 0.0, 10.0]), 5.0) == 85.0
    assert ray_sphere(o, DOWN, np.array([6.0, 0.0, 10.0]), 5.0) is None
    assert ray_cylinder(o, DOWN, np.array([3.0, 0.0]), 4.0, 0.0, 40.0) == 60.0  # the top cap
    side = np.array([-100.0, 0.0, 20.0])
    assert ray_cylinder(side, np.array([1.0, 0.0, 0.0]), np.zeros(2), 4.0, 0.0, 40.0) == 96.0  # the wall
    square = np.array([[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]])
    assert ray_prism(o, DOWN, square, 0.0, 30.0) == 70.0
    assert ray_prism(side, np.array([1.0, 0.0, 0.0]), square, 0.0, 30.0) == 95.0
    assert ray_prism(o + [20.0, 0, 0], DOWN, square, 0.0, 30.0) is None
    t = ray_capsule(o, DOWN, np.array([-10.0, 1.0, 50.0]), np.array([10.0, 1.0, 50.0]), 2.0)
    assert t is not None and abs(t - 50.0) < 1e-9
    assert ray_capsule(o, DOWN, np.array([-10.0, 3.0, 50.0]), np.array([10.0, 3.0, 50.0]), 2.0) is None


def _shapes(**kw: list) -> Shapes:
    parts: dict[str, list] = {"spheres": [], "rings": [], "capsules": [], "cylinders": [], "prisms": []}
    parts.update(kw)
    return Shapes(**parts)


def test_the_nearest_zone_along_the_ray_wins() -> None:
    # Seen from the south at 45 degrees: the danger zone's disc is in front of the no-flight zone behind it.
    d = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)
    o = np.array([0.0, -200.0, 230.0])
    shapes = _shapes(cylinders=[("nfz-1", np.array([0.0, 60.0]), 40.0, 0.0, 30.0),
                                ("dz-1", np.array([0.0, 0.0]), 40.0, 0.0, 30.0)])
    assert pick_ray(shapes, o, d) == "dz-1"
    # A target inside the translucent danger zone is opaque: it wins over the volume around it.
    shapes.spheres.append(("t-1", np.array([0.0, 20.0, 10.0]), 3.0))
    assert pick_ray(shapes, o, d) == "t-1"
    # ...unless a hill hides it (the terrain meets the ray first).
    assert pick_ray(shapes, o, d, terrain_t=100.0) is None
    # Slack widens markers by an angle: 0.02 rad at ~297 m is ~6 m, enough to reach a sphere 7 m aside.
    aside = _shapes(spheres=[("u-1", np.array([7.0, 10.0, 20.0]), 2.0)])
    assert pick_ray(aside, o, d) is None and pick_ray(aside, o, d, slack_rad=0.02) == "u-1"


def test_the_app_picks_a_uav_glyph_above_the_ground(app: ViewerApp) -> None:
    ids, pts, radius = app.scene.uav_markers
    assert ids == ("u-1", "u-2") and radius > 0
    eye = pts[0] + np.array([0.0, -3000.0, 3000.0])
    hit = pick_ray(app.scene.pick_shapes(), eye, pts[0] - eye)
    assert hit == "u-1"
    # The point on the ground right under the glyph is not where the glyph is drawn.
    ground = app.scene.anchor_point("u-1")
    assert ground is not None and pts[0][2] - ground[2] > 2 * radius
