"""The change-and-faults benchmark's measurement: the weighted idleness it reads, by hand, and its priority change."""

from __future__ import annotations

import pytest

from tests.benchmark_modules import benchmark_module

bench = benchmark_module("bench_dynamics")


def test_the_weighted_area_counts_each_stretch_at_the_priorities_then() -> None:
    """a (priority 1) visited at 4 s, b (priority 3) at 10 s; at 10 s b drops to priority 1. Over [0, 10]:
    ∫I_a = 4²/2 + 6²/2 = 26, ∫I_b = 10²/2 = 50, weighted (26 + 3·50) / 4 = 44. Over [10, 20]: ∫I_a = 16²/2 − 6²/2
    = 110, ∫I_b = 50, (110 + 50) / 2 = 80; 124 in all."""
    area = bench.WeightedArea()
    assert area.sample(0.0, {"a": 1.0, "b": 3.0}) == 0.0
    area.visit(4.0, "a")
    area.visit(10.0, "b")
    assert area.sample(10.0, {"a": 1.0, "b": 1.0}) == pytest.approx(44.0)
    assert area.sample(20.0, {"a": 1.0, "b": 1.0}) == pytest.approx(124.0)


def test_unit_weights_give_the_ledgers_average_idleness() -> None:
    """Measured both ways on the same run (a UAV lost, the targets unchanged), window by window."""
    sc = bench.situation("lose a UAV", 0, 3000.0, 6000.0)
    weighted = bench.replace(sc, settings=bench.replace(
        sc.settings, learning=bench.replace(sc.settings.learning, objective="weighted")))
    plain = bench.windowed(bench.run(sc, "cyclic", 0, 6000.0, 100.0, since_s=3000.0).samples, 500.0)
    mine = bench.windowed(bench.run(weighted, "cyclic", 0, 6000.0, 100.0, since_s=3000.0).samples, 500.0)
    assert mine.shape == plain.shape and len(mine) > 40
    assert mine.ravel().tolist() == pytest.approx(plain.ravel().tolist(), abs=1e-9)


def test_the_priority_change_raises_five_neighbours_under_the_weighted_objective() -> None:
    sc = bench.situation("priorities change", 1, 40_000.0, 100_000.0)
    events = sc.settings.events
    assert sc.settings.learning.objective == "weighted" and len(events) == 5
    assert all(ev.at_s == 40_000.0 and ev.add.priority == bench.RAISED for ev in events)
    assert all(t.priority == 1.0 for t in sc.targets)
    changed = bench.changed(sc)
    raised = {t.id for t in changed.targets if t.priority == bench.RAISED}
    assert raised == {ev.add.id for ev in events} and not changed.settings.events
