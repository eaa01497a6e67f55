"""Paper's Experiment 3: a no-flight zone appears mid-run; paths re-plan, patterns re-stabilise around it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from colmas_app.engine.engine import Engine
from colmas_app.policies.registry import make_policy
from colmas_app.world.geometry import inside_any
from colmas_app.world.load import open_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "exp3_zone_appears.geojson"


def dense(points: np.ndarray, k: int = 40) -> np.ndarray:
    return np.vstack([np.linspace(a, b, k) for a, b in zip(points[:-1], points[1:], strict=True)])


def test_patterns_restabilise_around_the_new_zone(capsys):
    scenario, world = open_scenario(SCENARIO)
    (event,) = scenario.settings.events
    engine = Engine(world, make_policy("qlearning", scenario.settings.learning), check_choices=True)
    engine.run(event.at_s - 1)
    before = {u: engine.tracker.pattern(u) for u in world.uavs}
    idle_before = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
    assert len(engine.space.no_flight) == 0

    engine.run(scenario.settings.simulation.horizon_s)
    assert len(engine.space.no_flight) == 1
    zone = engine.space.no_flight
    after = {u: engine.tracker.pattern(u) for u in world.uavs}
    idle_after = engine.ledger.summary(engine.time_s, steady_from_s=event.at_s + 0.5 * (engine.time_s - event.at_s)).steady
    assert idle_before is not None and idle_after is not None
    with capsys.disabled():
        print("\nExperiment 3 — before the zone:", {u: c.targets if c else None for u, c in before.items()},
              f"avg idleness {idle_before.average_idleness_s:.0f} s")
        print("Experiment 3 — after the zone: ", {u: c.targets if c else None for u, c in after.items()},
              f"avg idleness {idle_after.average_idleness_s:.0f} s")
    # every target is still patrolled after the zone appeared, and the patterns are stable again
    assert set(idle_after.per_target) == set(world.target_ids)
    assert all(st.visits > 0 for st in idle_after.per_target.values())
    assert all(engine.tracker.stable(u) for u in world.uavs), "patterns did not re-stabilise"
    # the flown legs (and the patterns' paths) avoid the new zone
    for u, c in after.items():
        assert c is not None
        for a, b in zip(c.targets, (*c.targets[1:], c.targets[0]), strict=True):
            if a != b:
                path = engine.space.plan(u, engine.space.target_position(a), b, from_target=a)
                assert not inside_any(zone, dense(path.points)).any()
    # the zone sits on the southern leg: paths there got longer, so idleness can only get worse or equal
    assert idle_after.average_idleness_s >= 0.95 * idle_before.average_idleness_s
