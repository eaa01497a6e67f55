"""The exact planner (colmas_app.world.planner) against hand-computed cases and a fine grid reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.world.geometry import (
    Circle,
    NoPathError,
    Obstacle,
    Path,
    inside_any,
    segment_blocked,
    segments_blocked,
)
from colmas_app.world.grid_planner import grid_path
from colmas_app.world.planner import Planner
from tests.world.zone_layouts import free_points, grown, layout


def assert_clear(zones: list[Obstacle], path: Path) -> None:
    """No sample every 0.5 m, and no leg, of the path is inside a zone."""
    samples = path.points_at(np.arange(0.0, path.length_m + 0.5, 0.5))
    assert not inside_any(zones, samples).any()
    assert not segments_blocked(zones, path.points[:-1], path.points[1:]).any()


def one_circle_length(r: float, d: float) -> float:
    """Around a circle of radius r centred between two points d apart: two tangents and the arc between."""
    half = d / 2.0
    return 2.0 * math.sqrt(half * half - r * r) + r * (math.pi - 2.0 * math.acos(r / half))


def test_one_circle_matches_the_formula() -> None:
    r, d = 500.0, 4000.0
    # by hand: tangent length sqrt(2000^2 - 500^2) = 1936.49; the tangent points sit acos(1/4) = 75.52 deg from
    # the axis on either side, so the arc spans 180 - 2 * 75.522 = 28.955 deg = 0.50536 rad -> 252.680 m
    assert one_circle_length(r, d) == pytest.approx(2 * 1936.4917 + 252.6803, abs=1e-3)
    for step_deg, rtol in ((2.0, 1e-4), (0.5, 1e-5)):
        path = Planner([Circle(0.0, 0.0, r)], clearance_m=0.0, arc_step_deg=step_deg).path((-d / 2, 0.0), (d / 2, 0.0))
        assert path.length_m == pytest.approx(one_circle_length(r, d), rel=rtol)
        assert path.length_m >= one_circle_length(r, d)
        assert_clear([Circle(0.0, 0.0, r)], path)
    with_clearance = Planner([Circle(0.0, 0.0, r)], clearance_m=10.0).path((-d / 2, 0.0), (d / 2, 0.0))
    assert with_clearance.length_m == pytest.approx(one_circle_length(r + 10.0, d), rel=1e-4)
    assert np.hypot(*with_clearance.points.T).min() >= r + 10.0 - 1e-6


def test_square_polygon_goes_round_two_corners() -> None:
    s, half = 300.0, 2000.0
    square = shapely.Polygon([(-s, -s), (s, -s), (s, s), (-s, s)])
    for clearance in (0.0, 5.0):
        path = Planner([square], clearance_m=clearance).path((-half, 0.0), (half, 0.0))
        e = s + clearance
        assert path.length_m == pytest.approx(2 * math.hypot(half - e, e) + 2 * e, rel=1e-12)
        assert len(path.points) == 4
        assert_clear([square], path)


def test_multipolygon_and_invalid_polygon() -> None:
    pair = shapely.MultiPolygon([shapely.box(-300, -300, -100, 300), shapely.box(100, -300, 300, 300)])
    path = Planner([pair], clearance_m=0.0).path((-1000.0, 0.0), (1000.0, 0.0))
    assert path.length_m == pytest.approx(2 * math.hypot(700.0, 300.0) + 600.0)
    assert_clear([pair], path)
    bowtie = shapely.Polygon([(-200, -200), (200, 200), (200, -200), (-200, 200)])
    path = Planner([bowtie], clearance_m=0.0).path((-1000.0, 0.0), (1000.0, 0.0))
    assert_clear([shapely.make_valid(bowtie)], path)
    assert path.length_m == pytest.approx(2 * math.hypot(800.0, 200.0) + 400.0)


def test_u_polygon_pocket_and_hole() -> None:
    u_shape = shapely.Polygon([(0, 0), (300, 0), (300, 300), (200, 300), (200, 100), (100, 100), (100, 300), (0, 300)])
    planner = Planner([u_shape], clearance_m=0.0)
    path = planner.path((150.0, 150.0), (150.0, -100.0))
    # out of the pocket over an arm: (100, 300), (0, 300), down the outside to (0, 0), then to the goal
    expected = math.hypot(50.0, 150.0) + 100.0 + 300.0 + math.hypot(150.0, 100.0)
    assert path.length_m == pytest.approx(expected)
    assert_clear([u_shape], path)
    ring = shapely.Polygon([(0, 0), (100, 0), (100, 100), (0, 100)], holes=[[(40, 40), (60, 40), (60, 60), (40, 60)]])
    with pytest.raises(NoPathError, match="walled in"):
        Planner([ring]).path((50.0, 50.0), (200.0, 50.0))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), clearance=st.sampled_from([0.0, 1.0, 20.0]))
def test_paths_never_enter_zones_and_are_straight_when_free(seed: int, clearance: float) -> None:
    zones = layout(seed)
    planner = Planner(zones, clearance_m=clearance)
    pts = free_points(zones, seed, 6, margin_m=clearance)
    wide = grown(zones, clearance)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        try:
            path = planner.path(a, b)
        except NoPathError:
            continue
        assert_clear(zones, path)
        np.testing.assert_array_equal(path.points[0], a)
        np.testing.assert_array_equal(path.points[-1], b)
        straight = float(np.hypot(*(b - a)))
        assert path.length_m >= straight - 1e-9
        if not segment_blocked(wide, a, b):
            np.testing.assert_array_equal(path.points, [a, b])
        if clearance > 0:
            assert_clear(grown(zones, clearance * 0.999), path)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_never_longer_than_a_fine_grid_path(seed: int) -> None:
    zones = layout(seed, n_circles=10, n_polygons=2)
    planner = Planner(zones, clearance_m=0.0)
    a, b = free_points(zones, seed, 2)
    reference = grid_path(zones, a, b, cell_m=10.0, bounds=(0.0, 0.0, 2000.0, 2000.0))
    if reference is None:
        return
    assert_clear(zones, reference)
    exact = planner.path(a, b)
    assert exact.length_m <= reference.length_m + 1e-6


def test_overlapping_circles_against_the_grid() -> None:
    zones: list[Obstacle] = [Circle(1000.0, 1000.0, 300.0), Circle(1300.0, 1150.0, 250.0), Circle(1150.0, 700.0, 200.0)]
    a, b = np.array([500.0, 1000.0]), np.array([1800.0, 1000.0])
    exact = Planner(zones, clearance_m=0.0).path(a, b)
    assert_clear(zones, exact)
    reference = grid_path(zones, a, b, cell_m=5.0, bounds=(0.0, 0.0, 2000.0, 2000.0))
    assert reference is not None
    assert exact.length_m <= reference.length_m <= exact.length_m * 1.03


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_cost_matrix_equals_single_paths(seed: int) -> None:
    zones = layout(seed, n_circles=10)
    planner = Planner(zones)
    pts = free_points(zones, seed, 6, margin_m=1.0)
    cost = planner.cost_matrix(pts)
    np.testing.assert_allclose(cost, cost.T, rtol=1e-9)
    assert np.all(np.diag(cost) == 0.0)
    for i in range(len(pts)):
        for j in range(len(pts)):
            if i == j:
                continue
            if math.isinf(cost[i, j]):
                assert not planner.reachable(pts[i], pts[j])
                continue
            single = planner.path(pts[i], pts[j]).length_m
            assert cost[i, j] == pytest.approx(single, rel=1e-9)
            assert planner.path_between(i, j).length_m == pytest.approx(single, rel=1e-9)


def ring(centre: tuple[float, float], n: int = 12, ring_m: float = 1000.0, radius_m: float = 300.0) -> list[Obstacle]:
    cx, cy = centre
    return [Circle(cx + ring_m * math.cos(t), cy + ring_m * math.sin(t), radius_m)
            for t in np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)]


def test_walled_in_target() -> None:
    zones = [*ring((0.0, 0.0)), Circle(5000.0, 0.0, 400.0)]
    names = [f"nfz-{k}" for k in range(len(zones))]
    planner = Planner(zones, names=names)
    inside, outside, far = (0.0, 0.0), (3000.0, 0.0), (7000.0, 500.0)
    with pytest.raises(NoPathError) as err:
        planner.path(outside, inside)
    message = str(err.value)
    assert "goal point (0.0, 0.0)" in message and "walled in" in message
    assert "nfz-0" in message and "nfz-11" in message and "nfz-12" not in message
    assert err.value.zones == tuple(range(12))
    with pytest.raises(NoPathError, match="start point"):
        planner.path(inside, outside)
    assert not planner.reachable(outside, inside)
    cost = planner.cost_matrix([inside, outside, far])
    assert np.isinf(cost[0, 1]) and np.isinf(cost[2, 0]) and cost[0, 0] == 0.0
    assert np.isfinite(cost[1, 2])
    with pytest.raises(NoPathError, match="walled in"):
        planner.path_between(1, 0)


def test_point_inside_a_zone() -> None:
    planner = Planner([Circle(0.0, 0.0, 100.0)], names=["nfz-a"])
    with pytest.raises(NoPathError, match="inside no-flight zone 'nfz-a'"):
        planner.path((0.0, 0.0), (500.0, 0.0))
    cost = planner.cost_matrix([(0.0, 0.0), (500.0, 0.0), (-500.0, 0.0)])
    assert np.isinf(cost[0]).all() and np.isinf(cost[:, 0]).all()
    assert cost[1, 2] == pytest.approx(one_circle_length(101.0, 1000.0), rel=1e-4)


def test_point_within_the_clearance_escapes() -> None:
    zones: list[Obstacle] = [Circle(0.0, 0.0, 100.0), shapely.Polygon([(300, -50), (400, -50), (400, 50), (300, 50)])]
    planner = Planner(zones, clearance_m=10.0)
    a, b = (100.5, 0.0), (299.0, 0.0)
    path = planner.path(a, b)
    assert_clear(zones, path)
    assert path.length_m == pytest.approx(planner.cost_matrix([a, b])[0, 1], rel=1e-9)
    assert path.length_m == pytest.approx(9.5 + 180.0 + 9.0)
    np.testing.assert_allclose(path.points[1], [110.0, 0.0])
    np.testing.assert_allclose(path.points[-2], [290.0, 0.0])


def test_empty_and_degenerate_queries() -> None:
    planner = Planner([])
    assert planner.path((0.0, 0.0), (3.0, 4.0)).length_m == 5.0
    assert planner.path((1.0, 1.0), (1.0, 1.0)).length_m == 0.0
    assert planner.cost_matrix(np.zeros((0, 2))).shape == (0, 0)
    np.testing.assert_allclose(planner.cost_matrix([(0.0, 0.0), (0.0, 0.0), (3.0, 4.0)]),
                               [[0, 0, 5], [0, 0, 5], [5, 5, 0]])
    with pytest.raises(ValueError, match="clearance_m"):
        Planner([], clearance_m=-1.0)
    with pytest.raises(RuntimeError):
        Planner([]).path_between(0, 1)


def test_grid_path_walled_in_and_outside_bounds() -> None:
    zones = ring((1000.0, 1000.0), ring_m=500.0, radius_m=200.0)
    assert grid_path(zones, (1000.0, 1000.0), (100.0, 100.0), cell_m=20.0, bounds=(0, 0, 2000, 2000)) is None
    assert grid_path(zones, (1700.0, 1000.0), (100.0, 100.0), cell_m=20.0, bounds=(0, 0, 2000, 2000),
                     connectivity=8) is not None
    with pytest.raises(ValueError, match="outside bounds"):
        grid_path(zones, (3000.0, 0.0), (0.0, 0.0), cell_m=20.0, bounds=(0, 0, 2000, 2000))


def test_points_all_in_sight_get_straight_lines_without_a_graph() -> None:
    """No zone between any two points (zones elsewhere): the all-pairs answer is the straight lines,
    equal to the single queries exactly, and the tangent graph is never built."""
    planner = Planner([Circle(5000.0, 5000.0, 300.0)], bounds_m=(0.0, 0.0, 10_000.0, 10_000.0))
    pts = np.array([[100.0, 100.0], [900.0, 400.0], [300.0, 2000.0], [2500.0, 700.0]])
    cost = planner.cost_matrix(pts)
    assert "_base" not in vars(planner), "no graph was needed"
    for i in range(len(pts)):
        for j in range(len(pts)):
            assert cost[i, j] == planner.path(pts[i], pts[j]).length_m == math.dist(pts[i], pts[j])
            assert np.array_equal(planner.path_between(i, j).points, [pts[i], pts[j]])
    blocked = np.vstack([pts, [[9000.0, 9000.0]]])  # its legs to (100, 100) and (900, 400) cross the circle
    cost = planner.cost_matrix(blocked)
    assert "_base" in vars(planner)
    assert cost[0, 4] > math.dist(blocked[0], blocked[4])
    assert cost[0, 4] == pytest.approx(planner.path(blocked[0], blocked[4]).length_m, rel=1e-12)
    assert cost[2, 3] == math.dist(blocked[2], blocked[3])
