"""The exported patterns flown as fixed plans keep their timetable: plan_metrics describe the plan flown."""

from __future__ import annotations

import math

import pytest

from colmas_app.engine.engine import Engine
from colmas_app.experiments.headless import run_headless
from colmas_app.experiments.plans import cycle_timing, evaluate_patterns
from colmas_app.policies.registry import make_policy
from colmas_app.scenario.model import LearningSettings
from tests.policies.test_team_plans import space_of

HEXAGON = [(1000.0 * math.cos(math.pi * k / 3), 1000.0 * math.sin(math.pi * k / 3)) for k in range(6)]
"""Six targets 1 000 m apart on a ring: one tour of 6 000 m."""


def test_two_uavs_sharing_a_tour_are_exported_with_their_spacing() -> None:
    # two UAVs at 25 m/s share the 6 000 m ring (a pair of triangles would be 3 732 m each: worse): the lap is
    # 240 s, the team's period 120 s, so the average idleness is 60 s and the worst 120 s. Started on adjacent
    # targets and flown without their timetable they would stay 40 s apart: gaps of 40 s and 200 s, an average
    # of (40² + 200²) / (2 · 240) = 86.7 s and a worst of 200 s
    space = space_of(HEXAGON, [0, 1], [25.0, 25.0])
    run = run_headless(space, make_policy("qlearning", LearningSettings()), strategy="qlearning",
                       sim_time_s=20_000.0, seed=0)
    assert run.online.steady is not None and run.plan is not None and run.plan.steady is not None
    assert run.online.steady.average_idleness_s == pytest.approx(60.0, rel=1e-6)
    assert run.plan.steady.average_idleness_s == pytest.approx(60.0, rel=1e-6)
    assert run.plan.steady.worst_idleness_s == pytest.approx(120.0, rel=1e-6)
    timing = cycle_timing(run.engine, "u-1", run.cycles["u-1"])
    assert timing is not None and timing.period_s == pytest.approx(240.0)
    assert timing.offsets_s == pytest.approx((0.0, 40.0, 80.0, 120.0, 160.0, 200.0))
    untimed = evaluate_patterns(run.engine, run.cycles, cover=False).steady
    assert untimed is not None
    assert untimed.average_idleness_s == pytest.approx(86.7, abs=0.1) and untimed.worst_idleness_s == pytest.approx(200.0)


def test_a_cycle_gets_a_timetable_only_when_its_last_two_periods_agree() -> None:
    # the ring flown in 240 s (6 legs of 40 s): starts at 0, 240, 480 s give it one; starts at 0, 260, 500 s
    # (a reactive learner's cycles vary) or only two starts do not: such a cycle is exported and flown untimed
    from colmas_app.engine.legs import Visit

    cycle = ["t0", "t1", "t2", "t3", "t4", "t5"]
    for starts, expected in (((0.0, 240.0, 480.0), 240.0), ((0.0, 260.0, 500.0), None), ((240.0, 480.0), None)):
        engine = Engine(space_of(HEXAGON, [0], [25.0]), make_policy("cyclic"))
        engine.visits.extend(Visit(t, "u-1", "t0") for t in starts)
        timing = cycle_timing(engine, "u-1", cycle)
        if expected is None:
            assert timing is None, starts
        else:
            assert timing is not None and timing.phase_s == 480.0 and timing.period_s == pytest.approx(expected)
            assert timing.offsets_s == pytest.approx((0.0, 40.0, 80.0, 120.0, 160.0, 200.0))
