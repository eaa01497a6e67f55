"""The compiled fast-forward: exactly the slow loop's visits and state, and a fallback whenever it cannot apply."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from colmas_app.engine import fast_forward
from colmas_app.engine.engine import Engine
from colmas_app.engine.space import EngineSettings
from colmas_app.evaluation.idleness import idleness_series
from colmas_app.graphs import build_graph
from colmas_app.graphs.space import graph_settings, graph_space
from colmas_app.policies import exploration
from colmas_app.policies.baselines import HpccPolicy
from colmas_app.policies.qlearning import QLearningPolicy
from colmas_app.policies.registry import make_policy
from colmas_app.world.load import open_scenario

ROOT = Path(__file__).resolve().parents[2]

STATIC = {
    "exp1": ROOT / "scenarios" / "exp1_1uav_4targets.geojson",
    "exp2": ROOT / "scenarios" / "exp2_2uavs_4targets.geojson",
    "exp4": ROOT / "scenarios" / "exp4_3uavs_10targets_obstacles.geojson",
    "exp5": ROOT / "scenarios" / "exp5_4uavs_16targets_clusters.geojson",
    "paper_25x5": ROOT / "scenarios" / "paper_25targets_5uavs.geojson",
    "default": None,
}


def learner_state(pol: QLearningPolicy, e: Engine) -> Any:
    """The learner's state through its public API: its arrays, Q tables and explorers (level, next draws,
    generator)."""
    arrays = pol.to_arrays(e.ctx)
    if arrays is None:
        return None
    fields = ("design", "rule", "params", "ncand", "cand", "travel", "legs_s", "q", "has_q", "mine", "last", "prev",
              "prev_f", "explore")
    tables = {u: (pol.table(u), list(pol.table(u))) for u in e.ctx.uav_ids}
    draws = [(x.level, x.block[x.used:], str(x.rng.bit_generator.state)) for x in arrays.explorers]
    return {f: np.asarray(getattr(arrays, f)).tolist() for f in fields}, tables, draws


def state_of(e: Engine) -> dict[str, Any]:
    """Everything a run leaves behind, read through public API only: visits, the ledger's figures (summary
    with per-target and per-UAV statistics, I(t) and ∫I dt at the visits), tracker, learner (hpcc: its goals
    and budgets), engine."""
    led, tracker, pol = e.ledger, e.tracker, e.policy
    assert isinstance(pol, QLearningPolicy | HpccPolicy)
    tracks = {u: (list(t.history), t.decisions, t.checked_at, t.current, t.since, t.fallback_at, t.fallback)
              for u, t in tracker.tracks.items()}
    legs = {u: (leg.target, leg.depart_s, leg.arrive_s, leg.seq, leg.min_s, leg.path.length_m, tuple(leg.goal_xy))
            for u, leg in e.legs.items()}
    return {
        "visits": [(v.time_s, v.uav, v.target) for v in e.visits],
        "ledger": (led.running(), {t: led.last_visit(t) for t in led.target_ids},
                   led.summary(led.running()[0], steady_from_s=led.running()[0] / 3),
                   idleness_series(led, np.array([v.time_s for v in e.visits], dtype=float)).tolist(),
                   [led.integral(v.time_s) for v in list(e.visits)[::7]]),
        "tracker": (list(tracker.tracks), tracks),
        "learner": learner_state(pol, e) if isinstance(pol, QLearningPolicy) else (pol.goals, pol.budget_m),
        "engine": (e.time_s, e.decisions, e.distance_m, e.danger_crossings, e.last_target, sorted(e.heap), legs),
        "context": (e.ctx.time_s, e.ctx.idleness_integral, e.ctx.last_visit_s.tolist(), e.ctx.heading),
        "rewards": (e.reward_state.seen, e.reward_state.mine, e.reward_state.came_from, e.reward_state.integral_at),
    }


def engine_for(path: Path | None, *, fast: bool, learner: str | None = None, rule: str | None = None,
               policy: Any = None) -> Engine:
    scenario, world = open_scenario(path)
    settings = scenario.settings.learning
    if learner is not None:
        settings = dataclasses.replace(settings, learner=learner)
    if rule is not None:
        settings = dataclasses.replace(settings, exploration=dataclasses.replace(settings.exploration, rule=rule))
    e = Engine(world, policy if policy is not None else QLearningPolicy(settings),
               settings=dataclasses.replace(EngineSettings.from_scenario(scenario), learning=settings))
    e.fast_forward = fast
    return e


def run_both(path: Path | None, horizon_s: float, *, steps: int = 3, **kw: Any) -> tuple[Engine, Engine]:
    """The slow and the fast engine after ``steps`` runs to ``horizon_s``, a convergence query after each."""
    pair = []
    for fast in (False, True):
        e = engine_for(path, fast=fast, **kw)
        for k in range(1, steps + 1):
            e.run(horizon_s * k / steps)
            e.converged()
        pair.append(e)
    return pair[0], pair[1]


def fast_decisions(e: Engine) -> int:
    return e.compiled_decisions


@pytest.mark.parametrize("name", list(STATIC))
def test_same_visits_and_state_as_the_slow_loop(name: str) -> None:
    slow, fast = run_both(STATIC[name], 6e4)
    assert fast_decisions(fast) > 0 and fast_decisions(slow) == 0
    assert len(slow.visits) > 50
    a, b = state_of(slow), state_of(fast)
    assert a["visits"] == b["visits"]
    assert a == b


@pytest.mark.parametrize(("learner", "rule"), [("paper", "softmax"), ("colmas", "epsilon_greedy"),
                                               ("paper", "greedy")])
def test_same_for_the_paper_design_and_every_exploration_rule(learner: str, rule: str) -> None:
    slow, fast = run_both(STATIC["exp5"], 3e4, learner=learner, rule=rule)
    assert fast_decisions(fast) > 0
    assert state_of(slow) == state_of(fast)


def test_same_across_random_blocks_and_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    # small blocks: every UAV refills its draws many times inside one compiled call; small chunks: many calls
    monkeypatch.setattr(exploration, "BLOCK", 64)
    monkeypatch.setattr(fast_forward, "CHUNK", 700)
    slow, fast = run_both(STATIC["paper_25x5"], 3e4, steps=1)
    assert fast.compiled_calls >= 3 and fast_decisions(fast) > 0.9 * fast.decisions
    assert state_of(slow) == state_of(fast)


def test_same_through_a_timed_event_and_a_live_edit() -> None:
    slow, fast = run_both(ROOT / "scenarios" / "exp3_zone_appears.geojson", 1.6e5, steps=2)  # event at 1e5 s
    assert not fast.events and fast_decisions(fast) > 0
    assert state_of(slow) == state_of(fast)
    pair = []
    for flag in (False, True):
        e = engine_for(STATIC["exp5"], fast=flag)
        e.run(1e4)
        e.apply_scenario(e.space.scenario.without(e.space.target_ids[3]))  # its id stays in the histories
        e.run(3e4)
        pair.append(state_of(e))
    assert pair[0] == pair[1]


def test_same_tracks_and_convergence_after_a_uav_is_lost() -> None:
    """A live edit removes a UAV: every track starts anew (``PatternTracker.restart``), and the compiled path
    records the new tracks exactly as the plain loop does, convergence flags included."""
    pair = []
    for flag in (False, True):
        e = engine_for(STATIC["exp2"], fast=flag)
        e.run(3e4)
        lost = list(e.space.uavs)[-1]
        e.apply_scenario(e.space.scenario.without(lost))
        assert e.tracker.uav_ids == ()
        flags = []
        for k in range(1, 7):
            e.run(3e4 + k * 1e4)
            flags.append(e.converged())
        pair.append((state_of(e), flags, fast_decisions(e) > 0))
    assert pair[1][2] and not pair[0][2]
    assert not pair[0][1][0] and pair[0][1][-1]  # the lone UAV's pattern proves itself anew, then holds
    assert pair[0][:2] == pair[1][:2]


def test_a_patrolling_graph_stays_on_the_plain_loop() -> None:
    """Legs on a graph fly over nodes that count as visits, which the compiled loop does not model."""
    ids = [f"n{r}{c}" for r in range(4) for c in range(4)]
    edges = [(f"n{r}{c}", f"n{r}{c + 1}", 1.0 + 0.1 * r) for r in range(4) for c in range(3)]
    edges += [(f"n{r}{c}", f"n{r + 1}{c}", 1.5) for r in range(3) for c in range(4)]
    graph = build_graph("grid", ids, edges, positions={t: (float(t[2]), float(t[1])) for t in ids})
    pair = []
    for flag in (False, True):
        settings = graph_settings(graph, seed=1)
        e = Engine(graph_space(graph, 3, seed=1), QLearningPolicy(settings.learning), settings=settings)
        e.fast_forward = flag
        e.run(settings.horizon_s / 4)
        pair.append((state_of(e), fast_decisions(e)))
    assert pair[1][1] == 0
    assert pair[0][0] == pair[1][0]


def test_falls_back_when_it_cannot_apply() -> None:
    moving = engine_for(ROOT / "scenarios" / "moving_targets.geojson", fast=True)
    moving.run(600)
    assert moving.visits and fast_decisions(moving) == 0
    stopped = engine_for(STATIC["exp2"], fast=True)
    stopped.run(2e4, stop=lambda: False)
    assert fast_decisions(stopped) == 0 and stopped.visits
    watched = engine_for(STATIC["exp2"], fast=True)
    seen: list[Any] = []
    watched.on_visit = seen.append
    watched.run(2e4)
    assert fast_decisions(watched) == 0 and len(seen) == len(watched.visits) > 0
    checked = engine_for(STATIC["exp2"], fast=True)
    checked.check_choices = True
    checked.run(2e4)
    assert fast_decisions(checked) == 0 and checked.visits
    planner = engine_for(STATIC["exp2"], fast=True, policy=make_policy("teams"))  # no array form
    planner.run(2e4)
    assert fast_decisions(planner) == 0 and planner.visits


def test_the_engine_runs_without_numba() -> None:
    reference = engine_for(STATIC["exp2"], fast=False)
    reference.run(3e4)
    code = ("import sys; sys.modules['numba'] = None\n"  # import numba fails
            "from colmas_app.engine import fast_forward\n"
            "from tests.engine.test_fast_forward import STATIC, engine_for\n"
            "e = engine_for(STATIC['exp2'], fast=True)\n"
            "e.run(3e4)\n"
            "assert not fast_forward.available() and e.compiled_decisions == 0\n"
            "print(repr([(v.time_s, v.uav, v.target) for v in e.visits]))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == repr([(v.time_s, v.uav, v.target) for v in reference.visits])


def test_auto_switches_to_the_compiled_path_mid_run_with_the_same_result() -> None:
    """``fast_forward="auto"`` (the default) starts on the plain loop and hands over after AUTO_FAST_AFTER
    decisions, inside one ``run`` call; the run is the plain loop's bit for bit."""
    from colmas_app.engine.engine import AUTO_FAST_AFTER

    plain = engine_for(STATIC["exp5"], fast=False)
    auto = engine_for(STATIC["exp5"], fast=False)
    auto.fast_forward = "auto"
    plain.run(6e5)
    auto.run(6e5)
    assert auto.decisions > AUTO_FAST_AFTER
    assert 0 < fast_decisions(auto) <= auto.decisions - AUTO_FAST_AFTER
    assert state_of(plain) == state_of(auto)
    code = ("import sys\n"
            "from colmas_app.engine.engine import AUTO_FAST_AFTER, Engine\n"
            "from colmas_app.policies.qlearning import QLearningPolicy\n"
            "from colmas_app.world.load import open_scenario\n"
            f"scenario, world = open_scenario({str(STATIC['exp2'])!r})\n"
            "e = Engine(world, QLearningPolicy(scenario.settings.learning))\n"
            "e.run(1e5)\n"
            "assert e.decisions < AUTO_FAST_AFTER and e.compiled_decisions == 0\n"
            "assert 'numba' not in sys.modules and 'colmas_app.engine.fast_kernel' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)  # a short run never loads numba


def test_a_policy_without_an_array_form_never_loads_the_compiled_path() -> None:
    """Past AUTO_FAST_AFTER decisions the engine hands over only to a FastPolicy under a reward the compiled loop
    computes: the ``planned`` learner (no compiled kernel) and the ``colmas`` learner under the ``weighted`` reward
    stay on the plain loop without importing numba; the ``colmas`` learner under its own reward switches."""
    code = ("import dataclasses, sys\n"
            "from colmas_app.engine.engine import AUTO_FAST_AFTER, Engine\n"
            "from colmas_app.engine.space import EngineSettings\n"
            "from colmas_app.policies.registry import make_policy\n"
            "from colmas_app.world.load import open_scenario\n"
            f"scenario, world = open_scenario({str(STATIC['exp2'])!r})\n"
            "learning = dataclasses.replace(scenario.settings.learning, learner=sys.argv[1])\n"
            "settings = dataclasses.replace(EngineSettings.for_space(world), learning=learning,\n"
            "                               reward=sys.argv[2] or None)\n"
            "e = Engine(world, make_policy('qlearning', learning), settings=settings)\n"
            "e.run(3e6)\n"
            "print(e.decisions > AUTO_FAST_AFTER, e.compiled_decisions > 0, 'numba' in sys.modules,\n"
            "      'colmas_app.engine.fast_forward' in sys.modules)\n")
    for learner, reward, expected in (("planned", "", "True False False False"),
                                      ("colmas", "weighted", "True False False False"),
                                      ("colmas", "", "True True True True")):
        out = subprocess.run([sys.executable, "-c", code, learner, reward], cwd=ROOT, capture_output=True, text=True,
                             check=True)
        assert out.stdout.split() == expected.split(), (learner, reward)
