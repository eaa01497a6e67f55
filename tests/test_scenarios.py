"""Every shipped scenario (and the embedded default) runs headless to convergence with a fixed seed."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from colmas_app.engine.engine import Engine
from colmas_app.experiments.headless import run_headless
from colmas_app.policies.registry import make_policy
from colmas_app.world.load import DEFAULT_SCENARIO, open_scenario

ROOT = Path(__file__).resolve().parents[1]
FILES = [*sorted((ROOT / "scenarios").glob("*.geojson")), DEFAULT_SCENARIO]


def test_the_paper_experiments_are_shipped():
    names = {f.stem for f in FILES}
    for stem in ("exp1_1uav_4targets", "exp2_2uavs_4targets", "exp3_zone_appears", "exp4_3uavs_10targets_obstacles",
                 "exp5_4uavs_16targets_clusters", "paper_25targets_5uavs", "moving_targets"):
        assert stem in names


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_runs_to_convergence(path: Path):
    scenario, world = open_scenario(path)
    assert scenario.settings.description, "each scenario documents what it shows"
    result = run_headless(world, make_policy("qlearning", scenario.settings.learning), strategy="qlearning",
                          until_converged=True, seed=scenario.settings.simulation.seed)
    assert result.converged, f"{path.name} did not converge within {scenario.settings.simulation.horizon_s} s"
    assert not result.engine.events, "converged before every timed event happened"
    steady = result.online.steady
    assert steady is not None
    # every target is patrolled in the steady state, by the learner and by its extracted plan
    assert all(s.visits > 0 for s in steady.per_target.values())
    assert result.plan is not None and result.plan.steady is not None
    assert all(s.visits > 0 for s in result.plan.steady.per_target.values())
    assert set(result.cycles) == set(world.uavs)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_the_planned_learner_converges_on_every_scenario(path: Path):
    """The ``planned`` learner (the default; the files name it) converges on each shipped file, at no more
    than the ``teams`` plan (it may skip a stop, never fly worse on average). On moving_targets it asks the
    planner for one tour per UAV: ``teams`` flies one shared tour there, which goes stale as the targets
    drift, its members bunching up; the learner must fly at least 10 % better than it."""
    scenario, world = open_scenario(path)
    learning = replace(scenario.settings.learning, learner="planned")
    result = run_headless(world, make_policy("qlearning", learning), strategy="qlearning", until_converged=True,
                          seed=scenario.settings.simulation.seed)
    moving = path.stem == "moving_targets"
    assert result.converged, f"{path.name} did not converge within {scenario.settings.simulation.horizon_s} s"
    steady = result.online.steady
    assert steady is not None and all(s.visits > 0 for s in steady.per_target.values())
    # the plan alone, stopped at the same times (moving targets are stepped up to each stop)
    _, again = open_scenario(path)
    engine = Engine(again, make_policy("teams", learning), seed=scenario.settings.simulation.seed)
    horizon_s = scenario.settings.simulation.horizon_s
    for k in range(1, 201):
        if horizon_s * k / 200 > result.engine.time_s + 1e-9:
            break
        engine.run(horizon_s * k / 200)
    plan = engine.ledger.summary(engine.time_s, steady_from_s=scenario.settings.simulation.warmup_fraction
                                 * engine.time_s).steady
    assert engine.time_s == result.engine.time_s
    assert plan is not None and steady.average_idleness_s <= plan.average_idleness_s * (0.9 if moving else 1 + 1e-9)
