"""A bounded ledger (flat memory in headless runs) gives the same summaries as one that keeps everything."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from colmas_app.engine.engine import Engine, drive
from colmas_app.engine.space import EngineSettings
from colmas_app.evaluation.idleness import KEEP_EVENTS, IdlenessLedger, IdlenessSummary
from colmas_app.experiments.headless import run_headless
from colmas_app.policies.qlearning import QLearningPolicy
from colmas_app.world.load import open_scenario

ROOT = Path(__file__).resolve().parents[2]


def assert_same(a: IdlenessSummary, b: IdlenessSummary) -> None:
    """Equal figures: counts exactly, sums up to the order of additions."""
    for f in dataclasses.fields(IdlenessSummary):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "per_target":
            assert x.keys() == y.keys()
            for t in x:
                for g in dataclasses.fields(x[t]):
                    u, v = getattr(x[t], g.name), getattr(y[t], g.name)
                    assert u == v or u == pytest.approx(v, rel=1e-9) or (math.isnan(u) and math.isnan(v)), (t, g.name)
        elif f.name == "steady":
            assert (x is None) == (y is None)
            if x is not None:
                assert_same(x, y)
        elif isinstance(x, float):
            assert x == pytest.approx(y, rel=1e-9) or (math.isnan(x) and math.isnan(y)), f.name
        else:
            assert x == y, f.name


def random_pair(seed: int, steady_s: float, keep: int) -> tuple[IdlenessLedger, IdlenessLedger, float]:
    """The same random history (visits by two UAVs, a target removed, one added, one that comes back) in a
    ledger that keeps everything and in one bounded to ``keep`` events with a window from ``steady_s``."""
    rng = np.random.default_rng(seed)
    full, bounded = IdlenessLedger(["a", "b", "c"]), IdlenessLedger(["a", "b", "c"])
    bounded.bound([steady_s], keep_events=keep)
    present = ["a", "b", "c"]
    edits = {700: ("remove_target", "c"), 1500: ("add_target", "d"), 2200: ("add_target", "c")}
    t = 0.0
    for i in range(3000):
        t += float(rng.choice([0.0, rng.uniform(0.0, 9.0)], p=[0.1, 0.9]))  # some visits at the same time
        if i in edits:
            action, target = edits[i]
            for ledger in (full, bounded):
                getattr(ledger, action)(target, t)
            present = [x for x in present if x != target] if action == "remove_target" else [*present, target]
            continue
        target, uav = str(rng.choice(present)), str(rng.choice(["u", "v"]))
        full.visit(target, t, uav)
        bounded.visit(target, t, uav)
    return full, bounded, t


@pytest.mark.parametrize(("seed", "steady_s", "keep"), [(1, 0.0, 50), (2, 4000.0, 50), (3, 9000.0, 7),
                                                        (4, 13_000.0, 400), (5, 1e9, 50)])
def test_summaries_are_those_of_the_full_history(seed: int, steady_s: float, keep: int) -> None:
    full, bounded, t = random_pair(seed, steady_s, keep)
    end = t + 5.0
    steady = min(steady_s, end)
    if steady != steady_s:  # a window beyond the end: only the whole run can be asked
        assert_same(bounded.summary(end), full.summary(end))
        return
    assert bounded.kept_from_s > 0.5 * t  # the old history is gone
    assert_same(bounded.summary(end, steady_from_s=steady), full.summary(end, steady_from_s=steady))
    for when in np.linspace(bounded.kept_from_s, end, 11):  # the kept history answers exactly
        assert bounded.integral(when) == full.integral(when)
        assert bounded.global_idleness(when) == full.global_idleness(when)


def test_what_was_dropped_is_refused_clearly() -> None:
    _, bounded, t = random_pair(6, 4000.0, 50)
    with pytest.raises(ValueError, match="no longer keeps"):
        bounded.summary(t, steady_from_s=5000.0)  # not a declared window, and its history is gone
    with pytest.raises(ValueError, match="before the history the ledger keeps"):
        bounded.integral(1.0)
    with pytest.raises(ValueError, match="before the kept history"):
        bounded.bound([2.0])


@pytest.mark.parametrize(("name", "fast"), [("paper_25targets_5uavs", True), ("exp3_zone_appears", False)])
def test_a_bounded_engine_run_makes_the_same_visits_and_figures(name: str, fast: bool) -> None:
    """Through the engine (compiled batches, or a timed event on the plain loop): bounding changes nothing."""
    runs = []
    for bound in (False, True):
        scenario, world = open_scenario(ROOT / "scenarios" / f"{name}.geojson")
        e = Engine(world, QLearningPolicy(scenario.settings.learning), seed=3)
        e.fast_forward = fast
        horizon = 1.5e5
        if bound:
            e.ledger.bound([0.5 * horizon], keep_events=300)
        e.run(horizon)
        runs.append(e)
    full, bounded = runs
    assert [tuple(v) for v in bounded.visits] == [tuple(v) for v in full.visits]
    assert bounded.ledger.kept_from_s > 0.5 * 1.5e5
    assert_same(bounded.ledger.summary(1.5e5, steady_from_s=0.75e5), full.ledger.summary(1.5e5, steady_from_s=0.75e5))


def test_windows_declared_anew_at_each_chunk_stay_exact_at_every_stop() -> None:
    """As an ``--until-converged`` run declares them: before chunk k the windows from half of each later chunk's
    end; the run may stop after any chunk, and its summary is the full history's, with the history kept bounded."""
    rng = np.random.default_rng(7)
    targets = ["a", "b", "c", "d"]
    full, bounded = IdlenessLedger(targets), IdlenessLedger(targets)
    times = np.cumsum(rng.choice([0.0, 1.0], size=6000, p=[0.1, 0.9]) * rng.uniform(0.0, 6.0, size=6000))
    ends = [float(x) for x in np.linspace(times[-1] / 30, times[-1], 30)]
    ends[-1] = float(times[-1])
    done = 0
    for k, end in enumerate(ends):
        bounded.bound([0.5 * e for e in ends[k:]], keep_events=60)
        while done < len(times) and times[done] <= end:
            if done == 2500:
                for ledger in (full, bounded):
                    ledger.remove_target("d", float(times[done]))
            elif done == 4000:
                for ledger in (full, bounded):
                    ledger.add_target("d", float(times[done]))
            else:
                target, uav = str(rng.choice(targets[:3] if 2500 < done < 4000 else targets)), str(rng.choice(["u", "v"]))
                full.visit(target, float(times[done]), uav)
                bounded.visit(target, float(times[done]), uav)
            done += 1
        assert_same(bounded.summary(end, steady_from_s=0.5 * end), full.summary(end, steady_from_s=0.5 * end))
        kept = bounded.kept()
        assert kept.events <= 2 * 60 + 1 and kept.segments <= 1 + len(ends) - k
    assert bounded.kept_from_s > 0.9 * ends[-1] and bounded.kept().segments == 2  # t0 and the last stop's window
    with pytest.raises(ValueError, match="no longer keeps"):
        bounded.summary(ends[-1], steady_from_s=0.5 * ends[-2])  # declared once, no more: folded into its neighbour


def test_an_until_converged_run_keeps_the_figures_of_the_full_history_and_a_bounded_one() -> None:
    """run_headless(until_converged=True) on a run that never converges (stable_decisions out of reach) past
    twice KEEP_EVENTS visits: the same figures as the same run with every event kept, and flat history."""
    scenario, world = open_scenario(ROOT / "scenarios" / "exp2_2uavs_4targets.geojson")
    learning = dataclasses.replace(scenario.settings.learning, stable_decisions=10_000_000)
    settings = EngineSettings.for_space(world)
    settings = dataclasses.replace(settings, learning=learning)
    horizon = 1e7
    result = run_headless(world, QLearningPolicy(learning), strategy="qlearning", settings=settings,
                          sim_time_s=horizon, until_converged=True, seed=2, evaluate_plan=False)
    assert not result.converged and result.engine.time_s == horizon
    assert result.engine.visit_count > 2 * KEEP_EVENTS
    kept = result.engine.ledger.kept()
    assert kept.events <= 2 * KEEP_EVENTS + 1 and kept.visits <= 2 * KEEP_EVENTS and kept.segments == 2
    full = Engine(world, QLearningPolicy(learning), settings=settings, seed=2)
    for k in range(1, 201):  # the same chunks as run_headless
        drive(full, full.policy, horizon if k == 200 else horizon * k / 200)
    assert [tuple(v) for v in full.visits] == [tuple(v) for v in result.engine.visits]
    assert full.ledger.kept().events > 2 * KEEP_EVENTS  # this one kept everything
    assert_same(result.online, full.ledger.summary(horizon, steady_from_s=settings.warmup_fraction * horizon))
