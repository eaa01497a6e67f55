"""Pattern extraction on constructed histories, the stability tracker, schedules and cyclic plans."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.evaluation.patterns import (
    CyclicPlan,
    PatternTracker,
    canonical_cycle,
    cycle_schedule,
    evaluate_cyclic_plans,
    extract_cycle,
)


def test_clean_cycle_is_found_in_canonical_rotation() -> None:
    history = list("CDEAB") * 20
    cycle = extract_cycle(history)
    assert cycle is not None
    assert cycle.targets == ("A", "B", "C", "D", "E")
    assert cycle.support == 1.0 and cycle.kind == "periodic"


def test_noisy_cycle_survives_five_percent_deviations() -> None:
    base = [f"t{i}" for i in range(7)]
    for seed in range(20):
        rng = np.random.default_rng(np.random.SeedSequence(seed))
        history = base * 15
        for i in rng.choice(len(history), size=len(history) // 20, replace=False):
            history[i] = f"x{rng.integers(0, 30)}"
        cycle = extract_cycle(history)
        assert cycle is not None, seed
        assert cycle.targets == tuple(base), seed
        assert 0.9 <= cycle.support < 1.0


def test_interleaved_cycles_give_the_combined_period() -> None:
    cycle = extract_cycle(list("BACA") * 25)
    assert cycle is not None
    assert cycle.targets == ("A", "B", "A", "C")


def test_ping_pong() -> None:
    cycle = extract_cycle(["B", "A"] * 50)
    assert cycle is not None and cycle.targets == ("A", "B")


def test_only_the_window_counts() -> None:
    history = list("ABC") * 100 + list("XY") * 50
    cycle = extract_cycle(history, window=100)
    assert cycle is not None and cycle.targets == ("X", "Y")
    mixed = extract_cycle(history, window=150)  # one third old pattern: not periodic
    assert mixed is None or mixed.kind == "frequent"


def test_non_periodic_history_falls_back_or_gives_none() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(3))
    walk = [f"t{i}" for i in rng.integers(0, 25, size=100)]
    found = extract_cycle(walk)
    assert found is not None and found.kind == "frequent" and found.support < 0.9
    assert walk_is_closed_loop_in(found.targets, walk)
    assert extract_cycle([f"t{i}" for i in range(100)]) is None  # nothing ever recurs
    assert extract_cycle(["a"]) is None


def walk_is_closed_loop_in(loop: tuple[str, ...], walk: list[str]) -> bool:
    """The loop occurs as a segment from one target to its next occurrence, in some rotation."""
    n = len(loop)
    return any(
        canonical_cycle(walk[i : i + n]) == loop and i + n < len(walk) and walk[i + n] == walk[i]
        for i in range(len(walk) - n)
    )


def test_frequent_loop_prefers_the_loop_covering_most_history() -> None:
    # a tour A..E interrupted by irregular detours: not periodic, but the tour recurs
    history: list[str] = []
    for k in range(12):
        history += list("ABCDE") * (1 + k % 3) + [f"x{j}" for j in range(k % 4 + 1)]
    found = extract_cycle(history)
    assert found is not None and found.kind == "frequent"
    assert found.targets == ("A", "B", "C", "D", "E")


def test_tracker_goes_unstable_on_change_then_stable_again() -> None:
    tracker = PatternTracker(window=100, stable_decisions=200, check_every=10)
    old, new = list("ABCD"), list("AEF")
    for i in range(400):
        tracker.record("u1", old[i % 4])
    assert tracker.stable("u1") and tracker.converged()
    assert tracker.pattern("u1") is not None
    for i in range(30):
        tracker.record("u1", new[i % 3])
    assert not tracker.stable("u1")
    steps = 30
    while not tracker.stable("u1"):
        tracker.record("u1", new[steps % 3])
        steps += 1
        assert steps < 1000
    pattern = tracker.pattern("u1")
    assert pattern is not None and pattern.targets == ("A", "E", "F")
    # ≥ 90 of the last 100 actions must follow the new cycle, then 200 more decisions
    assert 200 + 90 - 10 <= steps <= 200 + 100 + 10
    assert tracker.decisions("u1") == 400 + steps
    assert tracker.history("u1")[-3:] == tuple(new[(steps - 3 + k) % 3] for k in range(3))


def test_converged_needs_every_uav() -> None:
    tracker = PatternTracker(stable_decisions=50)
    assert not tracker.converged()
    for i in range(200):
        tracker.record("u1", "AB"[i % 2])
    for i in range(40):
        tracker.record("u2", "CDE"[i % 3])
    assert tracker.stable("u1") and not tracker.stable("u2") and not tracker.converged()
    for i in range(40, 200):
        tracker.record("u2", "CDE"[i % 3])
    assert tracker.converged()
    assert tracker.uav_ids == ("u1", "u2")
    assert tracker.pattern("nobody") is None and tracker.decisions("nobody") == 0


def test_cycle_schedule_with_asymmetric_times() -> None:
    times = {("a", "b"): 3.0, ("b", "a"): 5.0, ("b", "c"): 2.0, ("c", "a"): 7.0}
    period, offsets = cycle_schedule(["a", "b", "c"], lambda u, v: times[(u, v)])
    assert period == 12.0 and offsets == (0.0, 3.0, 5.0)
    assert cycle_schedule(["a", "b"], lambda u, v: times[(u, v)]) == (8.0, (0.0, 3.0))
    with pytest.raises(ValueError, match="unreachable"):
        cycle_schedule(["a", "b"], lambda u, v: float("inf"))
    with pytest.raises(ValueError):
        cycle_schedule([], lambda u, v: 1.0)


def test_two_uavs_spread_on_a_ring() -> None:
    ring = ["a", "b", "c", "d"]
    period, offsets = cycle_schedule(ring, lambda u, v: 10.0)
    plans = [
        CyclicPlan("u1", tuple(ring), period, offsets, start_s=0.0),
        CyclicPlan("u2", tuple(ring), period, offsets, start_s=20.0),
    ]
    s = evaluate_cyclic_plans(plans, ring + ["lonely"], end_s=4000.0, steady_from_s=1000.0)
    assert s.steady is not None
    per = s.steady.per_target
    for tid in ring:
        assert per[tid].interval_mean_s == pytest.approx(20.0)
        assert per[tid].average_idleness_s == pytest.approx(10.0)
    assert per["lonely"].worst_idleness_s == pytest.approx(4000.0)
    assert s.visits_by_uav["u1"] == pytest.approx(s.visits_by_uav["u2"], abs=3)
    with pytest.raises(ValueError, match="unknown targets"):
        evaluate_cyclic_plans(plans, ["a"], end_s=10.0)


def test_the_array_form_gives_back_the_same_tracks() -> None:
    """to_arrays then from_arrays leaves every track as it was (ids outside the current targets included)."""
    rng = np.random.default_rng(4)
    tracker = PatternTracker(window=12, stable_decisions=6, check_every=3)
    for k in range(80):
        tracker.record("u2" if k % 3 else "u1", str(rng.choice(["a", "b", "c", "gone"])) if k < 40 else "abc"[k % 3])
    before = {u: (list(t.history), t.decisions, t.checked_at, t.current, t.since) for u, t in tracker.tracks.items()}
    arrays = tracker.to_arrays(["u1", "u2", "u3"], ["c", "a", "b"])
    assert arrays.names[:3] == ["c", "a", "b"] and arrays.counts[2, 2] == -1  # u3 has no track
    tracker.tracks.clear()
    tracker.from_arrays(arrays, ["u1", "u2", "u3"], [1, 0])
    after = {u: (list(t.history), t.decisions, t.checked_at, t.current, t.since) for u, t in tracker.tracks.items()}
    assert after == before and list(tracker.tracks) == ["u2", "u1"]


def test_after_a_restart_the_new_cycle_is_found_on_the_actions_since() -> None:
    """The same change as above, with a restart at it: every track is forgotten (u2, which records nothing
    after it, is gone), and the new cycle A E F is found at u1's 6th action (two laps) instead of after ≥ 90
    of them, then is stable 200 actions later, at its 206th, as in a tracker that starts with it."""
    tracker = PatternTracker(window=100, stable_decisions=200, check_every=10)
    old, new = list("ABCD"), list("AEF")
    for i in range(400):
        tracker.record("u1", old[i % 4])
        tracker.record("u2", old[i % 4])
    assert tracker.converged()
    tracker.restart()
    assert tracker.uav_ids == () and tracker.decisions("u1") == 0 and not tracker.converged()
    for i in range(5):
        tracker.record("u1", new[i % 3])
        assert not tracker.stable("u1") and tracker.tracks["u1"].current is None  # under two laps: no cycle yet
    tracker.record("u1", new[5 % 3])
    pattern = tracker.pattern("u1")
    assert pattern is not None and pattern.targets == ("A", "E", "F") and pattern.kind == "periodic"
    for i in range(6, 6 + 199):
        tracker.record("u1", new[i % 3])
        assert not tracker.stable("u1")
    tracker.record("u1", new[205 % 3])
    assert tracker.stable("u1") and tracker.converged() and tracker.decisions("u1") == 206
    assert tracker.uav_ids == ("u1",) and tracker.history("u1") == tuple(new[i % 3] for i in range(206))[-100:]
