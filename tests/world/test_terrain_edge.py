"""Planned paths stay over the terrain: the outside of the DEM is refused like a no-flight zone."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.errors import ColmasError
from colmas_app.world.geometry import Circle
from colmas_app.world.planner import Planner

BOUNDS = (0.0, 0.0, 2000.0, 2000.0)


def test_the_short_way_round_beyond_the_edge_is_refused() -> None:
    # a circle near the west edge: its west side reaches x = -150, its east side x = 450
    zone = Circle(150.0, 500.0, 300.0)
    a, b = np.array([100.0, 100.0]), np.array([100.0, 900.0])
    free = Planner([zone]).path(a, b)
    assert free.points[:, 0].min() < -100  # unbounded, it flies west of the terrain
    kept = Planner([zone], bounds_m=BOUNDS).path(a, b)
    assert kept.points[:, 0].min() >= 0.0 and kept.points[:, 0].max() > 440
    assert kept.length_m > free.length_m


def test_a_wall_to_the_edge_leaves_no_way_round() -> None:
    # circles from the south edge to the north edge: without the frame there is a way round, with it none
    wall = [Circle(1000.0, y, 130.0) for y in np.arange(0.0, 2001.0, 200.0)]
    a, b = np.array([300.0, 1000.0]), np.array([1700.0, 1000.0])
    assert np.isfinite(Planner(wall).path(a, b).length_m)
    bounded = Planner(wall, bounds_m=BOUNDS)
    assert not bounded.reachable(a, b)
    with pytest.raises(ColmasError):
        bounded.path(a, b)
