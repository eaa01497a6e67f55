"""The ``weighted`` reward's values computed by hand on tiny cases, and when the engine chooses it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from colmas_app.engine.engine import Engine
from colmas_app.engine.rewards import ColmasReward, Transition, WeightedReward, make_reward
from colmas_app.engine.space import EngineSettings
from colmas_app.evaluation.features import LegTable, flown_danger_s_per_h
from colmas_app.experiments.headless import run_headless
from colmas_app.policies.base import PatrolContext
from colmas_app.policies.registry import make_policy
from colmas_app.preferences.layouts import random_layout
from colmas_app.scenario.model import (
    LearningSettings,
    PreferenceSettings,
    Scenario,
    SimulationSettings,
    Target,
    Uav,
    Zone,
)
from colmas_app.scenario.model import Settings as ScenarioSettings
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world

# t-1 (0, 0), t-2 (2000, 0), t-3 (2000, 1500) m: legs 2000, 1500, 2500 m, mean 2000 m; one UAV at 20 m/s
# → mean leg 100 s, S = M·leg/n = 300 s, κ = 1.2·M/n = 3.6.
XY = {"t-1": (0.0, 0.0), "t-2": (2000.0, 0.0), "t-3": (2000.0, 1500.0)}
S, KAPPA = 300.0, 3.6


def _ctx(priority: dict[str, float] | None = None) -> PatrolContext:
    ids = list(XY)
    p = np.array([XY[t] for t in ids])
    cost = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    return PatrolContext(0.0, ids, cost, np.zeros(3), ["u-1"], {"u-1": 20.0}, {"u-1": None}, {},
                         priority=priority or {})


def _leg(found_s: float = 500.0, *, own: bool = False) -> Transition:
    return Transition("u-1", 0, 1, 1000.0, found_s, own, 100.0, 0.0)  # t-1 → t-2, a 100 s leg


def _reward(ctx: PatrolContext, **weights: float) -> WeightedReward:
    r = WeightedReward(weights=PreferenceSettings(**weights))
    r.reset(ctx)
    return r


def test_default_weights_give_the_colmas_reward() -> None:
    ctx = _ctx()
    colmas = ColmasReward()
    colmas.reset(ctx)
    mine = _reward(ctx)
    for own in (False, True):
        # (g − leg) − κ·leg = 400 − 360; own: 2.5·400 − 360
        expected = ((2.5 if own else 1.0) * 400.0 - KAPPA * 100.0) / S
        assert mine(_leg(own=own), ctx) == pytest.approx(expected)
        assert colmas(_leg(own=own), ctx) == pytest.approx(expected)


def test_priority_worst_and_overlap_terms_by_hand() -> None:
    ctx = _ctx({"t-2": 4.0})  # priorities 1, 4, 1: p̄ = 2, so t-2 counts p/p̄ = 2
    assert _reward(ctx, average_idleness=0.0, weighted_idleness=1.0)(_leg(), ctx) == pytest.approx(
        (2.0 * 400.0 - 360.0) / S)
    # worst alone: m = g/S = 500/300; capped at 4 for g = 3000 s (g/S = 10)
    assert _reward(ctx, average_idleness=0.0, worst_idleness=1.0)(_leg(), ctx) == pytest.approx(
        (500.0 / 300.0 * 400.0 - 360.0) / S)
    assert _reward(ctx, average_idleness=0.0, worst_idleness=1.0)(_leg(3000.0), ctx) == pytest.approx(
        (4.0 * 2900.0 - 360.0) / S)
    # average 1 + weighted 1: W = 2, m = (1 + 2)/2; overlap 1 next to W = 1 doubles b: own counts 1 + 3
    assert _reward(ctx, weighted_idleness=1.0)(_leg(), ctx) == pytest.approx((1.5 * 400.0 - 360.0) / S)
    assert _reward(ctx, overlap=1.0)(_leg(own=True), ctx) == pytest.approx((4.0 * 400.0 - 360.0) / S)


def _danger_world() -> tuple[Scenario, float]:
    """Three targets as in XY around the default terrain's centre, a 300 m danger circle on the t-1 → t-2 leg."""
    t = default_terrain()
    cx, cy = t.width_m / 2.0 - 1000.0, t.height_m / 2.0

    def at(x: float, y: float) -> tuple[float, float]:
        lon, lat = t.to_lonlat(cx + x, cy + y)
        return float(lon), float(lat)

    zone = Zone(id="dz-1", kind="danger_zone", centre=at(1000.0, 0.0), radius_m=300.0)
    scenario = Scenario(settings=ScenarioSettings(simulation=SimulationSettings(seed=1)),
                        targets=tuple(Target(id=k, position=at(*xy)) for k, xy in XY.items()),
                        uavs=(Uav(id="u-1", position=at(0.0, -500.0), speed_mps=20.0),), zones=(zone,))
    return scenario, 600.0  # the leg crosses the circle through its centre: 2 r inside


def test_danger_terms_by_hand_on_a_real_world() -> None:
    scenario, inside_m = _danger_world()
    world = build_world(scenario)
    ctx = _ctx()
    ctx.cost_m = np.asarray(world.cost_matrix(), dtype=float)
    assert ctx.cost_m[0, 1] == pytest.approx(2000.0, rel=2e-3)  # straight: the hand figures hold
    settings = EngineSettings(preferences=PreferenceSettings(average_idleness=1.0, danger_time=2.0,
                                                             danger_length=1.0))
    r = make_reward(settings.reward_name, space=world, settings=settings)
    assert isinstance(r, WeightedReward)
    r.reset(ctx)
    assert r.danger_m["u-1"][0][1] == pytest.approx(inside_m, rel=5e-3)
    assert r.danger_m["u-1"][1][2] == 0.0
    terms = r.terms(_leg())
    # 30 s inside at 20 m/s: danger time −κ·2·30, danger length −κ·1·600/20 (one UAV: v̄ = v)
    assert terms["danger_time"] == pytest.approx(-KAPPA * 2.0 * 30.0, rel=5e-3)
    assert terms["danger_length"] == pytest.approx(-KAPPA * 30.0, rel=5e-3)
    assert r(_leg(), ctx) == pytest.approx((400.0 - 360.0 - KAPPA * 90.0) / S, rel=5e-3)
    clean = Transition("u-1", 1, 2, 1000.0, 500.0, False, 75.0, 0.0)  # t-2 → t-3 stays outside
    assert r(clean, ctx) == pytest.approx((425.0 - KAPPA * 75.0) / S, rel=2e-3)


def test_the_engine_uses_the_weighted_reward_when_the_preferences_are_not_the_defaults() -> None:
    scenario, _ = _danger_world()
    assert EngineSettings.from_scenario(scenario).reward_name == "colmas"
    averse = scenario.with_settings(
        type(scenario.settings)(simulation=scenario.settings.simulation,
                                preferences=PreferenceSettings(average_idleness=1.0, danger_time=4.0)))
    settings = EngineSettings.from_scenario(averse)
    assert settings.reward_name == "weighted"
    engine = Engine(build_world(averse), None, settings=settings)
    assert isinstance(engine.reward, WeightedReward) and engine.reward.w["danger_time"] == 4.0
    assert EngineSettings(preferences=PreferenceSettings(danger_time=1.0), reward="team").reward_name == "team"


@pytest.mark.parametrize("learner", ["planned", "colmas"])
def test_danger_averse_weights_keep_the_learner_out_of_danger(learner: str) -> None:
    """The default learner (``planned``: the weighted planner's plan as its prior, the weighted reward for its
    learned part) and the plan-free ``colmas`` one (the weighted reward alone), on a layout and seed of
    benchmarks/bench_weighted_reward.py."""
    base = random_layout(17, targets=12, uavs=3, danger_zones=2)
    runs = {}
    for name, prefs in (("default", PreferenceSettings()), ("averse", PreferenceSettings(danger_time=20.0))):
        world = build_world(base.with_settings(replace(base.settings, preferences=prefs)))
        policy = make_policy("qlearning", LearningSettings(learner=learner))  # type: ignore[arg-type]
        result = run_headless(world, policy, strategy="qlearning", sim_time_s=400_000.0, seed=17,
                              evaluate_plan=False)
        e = result.engine
        assert isinstance(e.reward, WeightedReward if name == "averse" else ColmasReward)
        danger = flown_danger_s_per_h(e.visits, LegTable(world), 0.5 * e.time_s, e.time_s)
        runs[name] = (danger, result.online.average_idleness_s)
    assert runs["default"][0] > 100.0  # the default learner crosses a danger zone on this layout
    assert runs["averse"][0] < 0.5 * runs["default"][0]
    assert runs["averse"][1] < 1.25 * runs["default"][1]  # at a bounded idleness cost
