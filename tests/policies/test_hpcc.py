"""The compiled ``hpcc`` makes exactly the plain reading's decisions (``hpcc_reference.py``): whole runs are
replayed with both on point sets, constraints, the other distance power, and shipped scenarios with
obstacles, clusters, moving targets and a zone that appears mid-run (a world change)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from colmas_app.engine.engine import Engine, Visit
from colmas_app.engine.space import Space
from colmas_app.policies.baselines import HpccPolicy
from colmas_app.world.load import open_scenario
from tests.policies.hpcc_reference import ReferenceHpccPolicy
from tests.policies.test_baselines import HEX, HEX_CONSTRAINTS, euclidean_space

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def visits(space: Space, policy: Any, horizon_s: float, seed: int = 0) -> list[Visit]:
    engine = Engine(space, policy, seed=seed, check_choices=True)
    engine.run(horizon_s)
    return engine.visits


def random_points(n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(np.random.SeedSequence([n, seed]))
    centres = rng.uniform(0.0, 5_000.0, (3, 2))
    return [tuple(float(x) for x in centres[i % 3] + rng.normal(0.0, 300.0, 2)) for i in range(n)]  # type: ignore[misc]


@pytest.mark.parametrize(("n", "uavs", "seed"), [(12, 2, 0), (20, 3, 1), (30, 5, 2)])
@pytest.mark.parametrize("power", [1.0, 2.0])
def test_same_visits_as_the_reference_on_clustered_points(n: int, uavs: int, seed: int, power: float) -> None:
    points = random_points(n, seed)
    starts = list(range(0, n, max(n // uavs, 1)))[:uavs]
    expected = visits(euclidean_space(points, starts), ReferenceHpccPolicy(distance_power=power), 40_000)
    got = visits(euclidean_space(points, starts), HpccPolicy(distance_power=power), 40_000)
    assert len(expected) > 50 * uavs
    assert got == expected


@pytest.mark.parametrize("slack", [0.0, 0.5, 2.0])
def test_same_visits_under_constraints(slack: float) -> None:
    # forbidden target, forbidden link and desired paths: goals the UAV may not fly to next, forced steps
    space = lambda: euclidean_space(HEX, [0, 3], constraints=HEX_CONSTRAINTS)  # noqa: E731
    expected = visits(space(), ReferenceHpccPolicy(slack=slack), 30_000)
    assert visits(space(), HpccPolicy(slack=slack), 30_000) == expected


@pytest.mark.parametrize(("name", "horizon_s"), [
    ("exp3_zone_appears", 4_000.0),  # a no-flight zone appears: world_changed, new costs
    ("exp4_3uavs_10targets_obstacles", 20_000.0),
    ("exp5_4uavs_16targets_clusters", 20_000.0),
    ("moving_targets", 3_000.0),  # decisions away from targets, costs from the UAV's position
    ("paper_25targets_5uavs", 20_000.0),
])
def test_same_visits_on_shipped_scenarios(name: str, horizon_s: float) -> None:
    path = SCENARIOS / f"{name}.geojson"
    expected = visits(open_scenario(path)[1], ReferenceHpccPolicy(), horizon_s, seed=3)
    got = visits(open_scenario(path)[1], HpccPolicy(), horizon_s, seed=3)
    assert len(expected) > 20
    assert got == expected
    assert math.isfinite(got[-1].time_s)


def test_nothing_allowed_is_a_clear_error() -> None:
    space = euclidean_space([(0.0, 0.0), (100.0, 0.0)], [0])
    policy = HpccPolicy()
    engine = Engine(space, policy, seed=0)
    ctx = engine.ctx
    ctx.cost_m = np.full((2, 2), np.inf)
    policy.world_changed(ctx)
    with pytest.raises(ValueError, match="u-1 may not fly to any target from t0"):
        policy.choose("u-1", "t0", ctx)
