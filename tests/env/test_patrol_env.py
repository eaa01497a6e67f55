"""The PettingZoo environment: PettingZoo's own API, seed and parallel tests, masks, rewards, rendering."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, seed_test

from colmas_app.env import PatrolEnv, PolicyAgent, parallel_env
from colmas_app.experiments.spaces import open_space
from colmas_app.graphs import build_graph
from colmas_app.graphs.space import graph_settings, graph_space
from colmas_app.policies.qlearning import QLearningPolicy
from colmas_app.scenario.model import Constraint

ROOT = Path(__file__).resolve().parents[2]
EXP5 = str(ROOT / "scenarios" / "exp5_4uavs_16targets_clusters.geojson")
EXP4 = str(ROOT / "scenarios" / "exp4_3uavs_10targets_obstacles.geojson")


def grid_env() -> PatrolEnv:
    """3 UAVs on a 4x4 grid graph whose node (0, 0) UAV u-1 may never visit (a mask with holes)."""
    ids = [f"n{r}{c}" for r in range(4) for c in range(4)]
    edges = [(f"n{r}{c}", f"n{r}{c + 1}", 1.0 + 0.1 * r) for r in range(4) for c in range(3)]
    edges += [(f"n{r}{c}", f"n{r + 1}{c}", 1.5) for r in range(3) for c in range(4)]
    graph = build_graph("grid", ids, edges, positions={t: (float(t[2]), float(t[1])) for t in ids})
    space = graph_space(graph, 3, seed=1)
    space.constraints = (Constraint("c-1", "no_flight_target", "u-1", target="n00"),)
    env = PatrolEnv(space, graph_settings(graph), horizon_s=200.0)
    env.reset(seed=0)
    assert env.engine.ctx.allowed_next("u-1", None)[env.target_ids.index("n00")] == 0
    return env


def test_pettingzoo_api_on_a_scenario_and_a_graph() -> None:
    api_test(PatrolEnv.from_file(EXP4, horizon_s=20_000.0), num_cycles=200)
    api_test(grid_env(), num_cycles=200)


def test_pettingzoo_seed_test() -> None:
    seed_test(lambda: PatrolEnv.from_file(EXP5, horizon_s=30_000.0), num_cycles=100)


def test_pettingzoo_parallel_api() -> None:
    parallel_api_test(parallel_env(PatrolEnv.from_file(EXP4, horizon_s=20_000.0)), num_cycles=300)
    parallel_api_test(parallel_env(grid_env()), num_cycles=300)


def test_selected_agent_is_the_uav_that_arrived_and_masks_hold() -> None:
    env = PatrolEnv.from_file(EXP4, horizon_s=5_000.0)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    steps = 0
    for agent in env.agent_iter():
        obs, reward, term, trunc, _info = env.last()
        if trunc:
            env.step(None)
            continue
        d = env.decision
        assert d is not None and d.uav == agent
        assert obs["action_mask"].tolist() == d.mask.astype(int).tolist()
        if d.at is not None:
            assert d.at in env.target_ids and obs["action_mask"][env.target_ids.index(d.at)] == 0
            assert np.isclose(env.engine.time_s, env.engine.legs[agent].arrive_s)
        assert (obs["observation"][0] >= 0).all()
        allowed = np.flatnonzero(obs["action_mask"])
        bad = np.flatnonzero(obs["action_mask"] == 0)
        if bad.size and steps == 5:
            with pytest.raises(ValueError, match="action_mask"):
                env.step(int(bad[0]))
        env.step(int(rng.choice(allowed)))
        steps += 1
    assert steps > 20 and env.engine.time_s == pytest.approx(5_000.0)


def test_the_learner_through_the_env_makes_the_engine_run() -> None:
    """The project's learner acting in the env chooses exactly as it does inside the engine."""
    space, settings, _terrain = open_space(EXP4, uavs=None, seed=None, sim_time_s=None)
    env = PatrolEnv(space, settings, horizon_s=30_000.0)
    env.reset(seed=5)
    agent = PolicyAgent(QLearningPolicy(settings.learning))
    agent.reset(env)  # the engine's own policy seed for the env's seed, 5
    for name in env.agent_iter():
        if env.truncations[name]:
            env.step(None)
            continue
        env.step(agent.act(env))
    from colmas_app.engine.engine import Engine

    inside = Engine(space, QLearningPolicy(settings.learning), settings=settings, seed=5)
    inside.fast_forward = False
    inside.run(30_000.0)
    assert [tuple(v) for v in env.engine.visits] == [tuple(v) for v in inside.visits]


def test_rewards_are_the_engine_reward_objects() -> None:
    env = PatrolEnv.from_file(EXP4, horizon_s=10_000.0)
    env.reset(seed=1)
    got = []
    for name in env.agent_iter():
        _obs, reward, _term, trunc, _info = env.last()
        if trunc:
            env.step(None)
            continue
        d = env.decision
        assert d is not None
        got.append((reward, d.reward))
        env.step(int(np.flatnonzero(env.observe(name)["action_mask"])[0]))
    given = [r for r, native in got if native is not None]
    assert given and all(r == native for r, native in got if native is not None)
    assert any(r != 0.0 for r in given)


def test_render_draws_the_top_view() -> None:
    env = PatrolEnv.from_file(EXP4, horizon_s=2_000.0, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert isinstance(image, np.ndarray) and image.shape == (640, 640, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50  # terrain, zones, markers, not a blank canvas
    assert PatrolEnv.from_file(EXP4).render() is None
    with pytest.raises(ValueError, match="render_mode"):
        PatrolEnv.from_file(EXP4, render_mode="human")
