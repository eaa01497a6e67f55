"""Validation judges reachability by faces of the free space (linear memory); it must agree with the planner."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.scenario import scenario_from_dict
from colmas_app.terrain import default_terrain
from colmas_app.world.checks import free_space_faces
from colmas_app.world.geometry import inside_any
from colmas_app.world.world import World
from tests.conftest import point_feature

T = default_terrain()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n_zones=st.integers(3, 25))
def test_faces_agree_with_planner_costs(seed: int, n_zones: int) -> None:
    rng = np.random.default_rng(seed)
    zones = [point_feature(f"z{k}", "no_flight_zone", *rng.uniform(-3000, 3000, 2), radius_m=float(rng.uniform(200, 900)))
             for k in range(n_zones)]
    # a ring of zones around the centre, so some points are walled in
    zones += [point_feature(f"w{k}", "no_flight_zone", 1500 * np.cos(a), 1500 * np.sin(a), radius_m=450)
              for k, a in enumerate(np.linspace(0, 2 * np.pi, 12, endpoint=False))]
    world = World(scenario_from_dict({"type": "FeatureCollection", "features": zones}), T)
    pts = np.array(T.to_xy(*np.array([point_feature("p", "target", *rng.uniform(-4000, 4000, 2))["geometry"]
                                     ["coordinates"] for _ in range(40)]).T)).T
    obstacles = world.obstacles(world.altitude_m)
    clear = ~inside_any(obstacles, pts)
    # keep points well away from every zone edge (the planner's clearance band treats those specially)
    far = np.array([all(np.hypot(*(p - [ob.x, ob.y])) > ob.radius_m + 10 for ob in obstacles if hasattr(ob, "x"))
                    for p in pts])
    pts = pts[clear & far]
    faces = free_space_faces(world, world.altitude_m, pts)
    cost = world.planner().cost_matrix(pts)
    same_face = faces[:, None] == faces[None, :]
    assert np.array_equal(same_face, np.isfinite(cost))
