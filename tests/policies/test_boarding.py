"""Re-boarding a paced team after a change (``teams`` and the ``planned`` learner), on hand-checkable rings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.engine.legs import Visit
from colmas_app.policies.registry import make_policy
from colmas_app.policies.team_policy import Boarder, joint_boarding, tour_rotation
from colmas_app.policies.tours import Tour
from colmas_app.scenario.model import (
    Event,
    LearningSettings,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    Uav,
    Zone,
)
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world
from colmas_app.world.world import World

PLANNED = LearningSettings(learner="planned")
SPEED_MPS = 25.0  # the scenario default


def _lonlat(x: float, y: float) -> tuple[float, float]:
    terrain = default_terrain()
    lon, lat = terrain.to_lonlat(terrain.width_m / 2 + x, terrain.height_m / 2 + y)
    return float(lon), float(lat)


def ring(n: int, radius_m: float, uavs: int, event: Event) -> World:
    """``n`` targets on a regular n-gon of ``radius_m`` on the default terrain, ``uavs`` UAVs starting evenly
    spaced on it (at targets 0, n/uavs, …), and one timed ``event``."""
    pts = [(radius_m * math.cos(2 * math.pi * k / n), radius_m * math.sin(2 * math.pi * k / n)) for k in range(n)]
    scenario = Scenario(settings=Settings(simulation=SimulationSettings(horizon_s=1e5), learning=PLANNED,
                                          events=(event,)),
                        targets=tuple(Target(f"t{i}", _lonlat(*p)) for i, p in enumerate(pts)),
                        uavs=tuple(Uav(f"u-{k + 1}", _lonlat(*pts[k * (n // uavs)])) for k in range(uavs)))
    return build_world(scenario, default_terrain())


def window_average(engine: Engine, from_s: float, length_s: float) -> float:
    """Average idleness per target over [from_s, from_s + length_s] (the engine must have run past it)."""
    area = engine.ledger.integral(from_s + length_s) - engine.ledger.integral(from_s)
    return area / (length_s * len(engine.space.target_ids))


def test_a_team_boards_at_once_the_member_behind_the_gap_holding() -> None:
    # 12 stops 100 m apart on a ring (distances along it), paced at 10 m/s: a lap is 120 s, two members are
    # due P = 60 s apart. A stands at stop 0, B at stop 4 (40 s ahead of A), both deciding now (t = 0); the
    # third member, 40 s behind A, is gone. Even spacing without skipping (it saves nothing along a ring): A
    # loses 20 s (B is then 60 s ahead), by holding or by flying back to stop 11 and on (refreshing 11 and 0),
    # or B loses 100 s. A decides first, so boarding A alone on the schedule (as before the joint boarding)
    # would anchor it on time and leave B the 100 s.
    k = np.arange(12)
    cost = 100.0 * np.minimum(np.abs(k[:, None] - k[None]), 12 - np.abs(k[:, None] - k[None]))
    tour = Tour.of(list(range(12)), cost)
    away = ~np.eye(12, dtype=bool)  # a UAV at a target may fly to any other
    # each stop was last visited by the member then nearest ahead of it (3 members 4 stops apart)
    last = np.array([-10.0 * ((s - j) % 12) for j in range(12) for s in [min((0, 4, 8), key=lambda s: (s - j) % 12)]])
    a, b = Boarder(cost[0], 0.0, 10.0, away[0], 0), Boarder(cost[4], 0.0, 10.0, away[4], 4)
    board = joint_boarding(tour, 10.0, 60.0, 2, [a, b], last, 0.0)
    assert board is not None
    tau, slots, stop, due_s = board

    def due_at(stop: int, slot: int) -> float:  # the slot's time at the stop, in [0, 120) s
        return (tau + tour.arc_m[tour.position[stop]] / 10.0 + 60.0 * slot) % 120.0

    assert sorted(slots) == [0, 1]
    assert due_at(1, slots[0]) == pytest.approx(30.0) and due_at(5, slots[1]) == pytest.approx(10.0)
    assert (stop, due_s) in [(1, pytest.approx(30.0)), (11, pytest.approx(10.0))]  # a 20 s hold, or back to 11
    # seen from B: it goes on at once to stop 5, due when it gets there
    board = joint_boarding(tour, 10.0, 60.0, 2, [b, a], last, 0.0)
    assert board is not None and board[2] == 5 and board[3] == pytest.approx(10.0)


@pytest.mark.parametrize("at_s", [5000.0, 5063.0])
def test_after_losing_a_uav_the_planned_learner_is_on_the_new_optimum_within_a_period(at_s: float) -> None:
    # 12 targets on a ring of radius 1 km (tour L = 24 sin 15° km = 6211.7 m), 3 UAVs, u-3 lost at at_s:
    # the best plan for two is one shared tour, every target every P = L / (2 v) = 124.2 s, average P / 2.
    # Re-spacing takes one member holding L / (6 v) = 41 s; a period and a quarter after the change the
    # idleness averaged over a period is within 5 % of P / 2 (it was 10 % above, boarding one member at a time
    # at these times), and from two periods on it is P / 2 exactly.
    engine = Engine(ring(12, 1000.0, 3, Event(at_s=at_s, remove="u-3")), make_policy("qlearning", PLANNED),
                    check_choices=True)
    engine.run(at_s + 3000)
    length = 24_000 * math.sin(math.pi / 12)
    period = length / (2 * SPEED_MPS)
    assert len(engine.policy.plan.groups) == 1 and engine.policy.plan.groups[0].length_m == pytest.approx(length)
    assert window_average(engine, at_s + 1.25 * period, period) <= 1.05 * period / 2
    for k in range(8):
        assert window_average(engine, at_s + (2 + k) * period, period) == pytest.approx(period / 2, rel=1e-9)


def test_a_change_that_leaves_the_tour_as_it_was_keeps_the_schedule() -> None:
    # two UAVs on a 12-gon of radius 1 km, every target every L / (2 v) = 124.2 s; a no-flight zone appears
    # 5 km away at 5000 s, on no leg: the team flies on as before, no gap longer than the period, no re-boarding
    gaps: dict[str, list[float]] = {}
    seen: dict[str, float] = {}

    def log(v: Visit) -> None:
        if v.target in seen and v.time_s > 2000:
            gaps.setdefault(v.target, []).append(v.time_s - seen[v.target])
        seen[v.target] = v.time_s

    zone = Event(at_s=5000.0, add=Zone("nfz-far", "no_flight_zone", centre=_lonlat(0, 5000), radius_m=500.0))
    learner = make_policy("qlearning", PLANNED)
    engine = Engine(ring(12, 1000.0, 2, zone), learner, check_choices=True, on_visit=log)
    engine.run(4900)
    before = (dict(learner.slot), dict(learner.anchor_s))
    engine.run(10_000)
    assert (learner.slot, learner.anchor_s) == before and not learner.reserved
    period = 24_000 * math.sin(math.pi / 12) / (2 * SPEED_MPS)
    assert all(g == pytest.approx(period, rel=1e-9) for target in gaps.values() for g in target)
    assert sum(len(g) for g in gaps.values()) > 12 * 30



def test_a_tour_is_recognised_rotated_and_in_new_indices_but_not_with_other_legs() -> None:
    # a 300 × 400 m rectangle a → b → c → d; after a change the targets are indexed anew and the tour starts at b
    old_ids, new_ids = ["a", "b", "c", "d"], ["x", "d", "c", "b", "a"]
    old_xy = np.array([(0, 0), (300, 0), (300, 400), (0, 400)], dtype=float)
    new_xy = np.array([(5000, 5000), (0, 400), (300, 400), (300, 0), (0, 0)], dtype=float)

    def cost(xy: np.ndarray) -> np.ndarray:
        return np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))

    old = Tour.of([0, 1, 2, 3], cost(old_xy))
    assert tour_rotation(old, old_ids, Tour.of([3, 2, 1, 4], cost(new_xy)), new_ids) == 1  # b c d a: b is old place 1
    assert old.arc_m[1] == pytest.approx(300.0)  # so the schedule's anchor moves by 300 m / pace
    assert tour_rotation(old, old_ids, Tour.of([3, 1, 2, 4], cost(new_xy)), new_ids) is None  # b d c a: another order
    moved = new_xy.copy()
    moved[2] = (300, 500)  # c moved: same order, other legs
    assert tour_rotation(old, old_ids, Tour.of([3, 2, 1, 4], cost(moved)), new_ids) is None
