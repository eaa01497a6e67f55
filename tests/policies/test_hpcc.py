"""The compiled ``hpcc`` makes exactly the plain reading's decisions (``hpcc_reference.py``): whole runs are
replayed with both on point sets, constraints, the other distance power, and shipped scenarios with
obstacles, clusters, moving targets and a zone that appears mid-run (a world change). And the engine's
compiled loop driving hpcc (``fast_kernel.run_hpcc``) leaves exactly the plain loop's visits and state, on
generated layouts with danger zones and constraints, through a timed event and a live edit."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from colmas_app.engine.engine import Engine, Visit
from colmas_app.engine.space import EngineSettings, Space
from colmas_app.policies import baselines
from colmas_app.policies.baselines import HpccPolicy
from colmas_app.preferences.layouts import random_layout
from colmas_app.scenario.model import Constraint, Scenario
from colmas_app.world.load import build_world, open_scenario
from tests.engine.test_fast_forward import state_of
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


def constrained(seed: int) -> Scenario:
    """A generated layout with danger zones, a forbidden target, forbidden links and desired paths."""
    base = random_layout(seed, targets=24, uavs=4, danger_zones=3)
    t = [x.id for x in base.targets]
    u = [x.id for x in base.uavs]
    return dataclasses.replace(base, constraints=(
        Constraint("c-1", "no_flight_target", u[0], target=t[3]),
        Constraint("c-2", "no_flight_path", u[1], from_target=t[0], to_target=t[1]),
        Constraint("c-3", "no_flight_path", u[1], from_target=t[2], to_target=t[5]),
        Constraint("c-4", "desired_path", u[2], from_target=t[1], to_target=t[4]),
        Constraint("c-5", "desired_path", u[2], from_target=t[1], to_target=t[7]),
    ))


def compiled_and_plain(scenario: Callable[[], tuple[Scenario, Space]], horizon_s: float, *, steps: int = 2,
                       fast: bool | str = True, edit: Callable[[Engine], None] | None = None) -> tuple[Engine, Engine]:
    """The plain loop's and the compiled path's engine (hpcc) after ``steps`` runs to ``horizon_s`` (``edit``
    applied after the first)."""
    pair = []
    for flag in (False, fast):
        scn, world = scenario()
        e = Engine(world, HpccPolicy(), settings=EngineSettings.from_scenario(scn))
        e.fast_forward = flag  # type: ignore[assignment]
        for k in range(1, steps + 1):
            e.run(horizon_s * k / steps)
            if k == 1 and edit is not None:
                edit(e)
        pair.append(e)
    return pair[0], pair[1]


def generated(seed: int, constraints: bool = False) -> Callable[[], tuple[Scenario, Space]]:
    def make() -> tuple[Scenario, Space]:
        scn = constrained(seed) if constraints else random_layout(seed, targets=30, uavs=5, danger_zones=2)
        return scn, build_world(scn)
    return make


def shipped(name: str) -> Callable[[], tuple[Scenario, Space]]:
    return lambda: open_scenario(SCENARIOS / f"{name}.geojson")  # type: ignore[return-value]


@pytest.mark.parametrize(("make", "horizon_s"), [
    (generated(5), 60_000.0),
    (generated(11), 40_000.0),
    (generated(7, constraints=True), 60_000.0),
    (shipped("exp4_3uavs_10targets_obstacles"), 60_000.0),
    (shipped("paper_25targets_5uavs"), 60_000.0),
    (shipped("exp3_zone_appears"), 1.6e5),  # a timed event (a zone appears at 1e5 s): new costs mid-run
], ids=["layout-5", "layout-11", "constraints-7", "obstacles", "paper_25x5", "timed-event"])
def test_the_compiled_loop_drives_hpcc_with_the_plain_loops_visits_and_state(
        make: Callable[[], tuple[Scenario, Space]], horizon_s: float) -> None:
    plain, fast = compiled_and_plain(make, horizon_s)
    assert plain.compiled_decisions == 0 and fast.compiled_decisions > 0.9 * fast.decisions
    assert fast.visit_count > 300
    assert state_of(plain) == state_of(fast)
    if fast.settings.events:
        assert not fast.events and fast.compiled_calls >= 2


def test_compiled_hpcc_through_a_live_edit_and_from_the_start_in_auto_mode() -> None:
    def drop(e: Engine) -> None:
        assert e.space.scenario is not None
        e.apply_scenario(e.space.scenario.without(e.space.target_ids[3]))

    plain, fast = compiled_and_plain(generated(7, constraints=True), 40_000.0, edit=drop)
    assert fast.compiled_calls >= 2 and state_of(plain) == state_of(fast)
    plain, auto = compiled_and_plain(generated(3), 6e4, steps=1, fast="auto")  # hpcc: compiled from the start
    assert auto.compiled_decisions > 0.9 * auto.decisions and state_of(plain) == state_of(auto)


def test_too_many_pairs_for_the_compiled_loop_stay_on_the_plain_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(baselines, "HPCC_MAX_PAIRS", 5 * 30 * 30 - 1)  # this layout's U·M·M is one more
    plain, fast = compiled_and_plain(generated(5), 20_000.0, steps=1)
    assert fast.compiled_decisions == 0 and fast.visit_count > 300
    assert state_of(plain) == state_of(fast)
