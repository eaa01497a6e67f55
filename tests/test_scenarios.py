"""Every shipped scenario (and the embedded default) runs headless to convergence with a fixed seed."""

from __future__ import annotations

from pathlib import Path

import pytest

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
