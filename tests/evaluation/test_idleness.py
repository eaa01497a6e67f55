"""Exact idleness ledger: integrals against brute force, periodic visits, dynamic targets, windows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.evaluation.idleness import IdlenessLedger, idleness_series


def brute_integral(visits: dict[str, list[float]], t_end: float, samples: int = 200_001) -> float:
    """Trapezoidal integral of Σ (t − V_m(t)) on a fine grid, V_m found by searchsorted."""
    grid = np.linspace(0.0, t_end, samples)
    total = np.zeros_like(grid)
    for times in visits.values():
        v = np.asarray(sorted(times))
        k = np.searchsorted(v, grid, side="right")
        last = np.where(k > 0, v[np.maximum(k - 1, 0)] if v.size else 0.0, 0.0)
        total += grid - last
    return float(np.trapezoid(total, grid))


schedules = st.lists(
    st.tuples(st.integers(0, 4), st.floats(0.0, 1000.0, allow_nan=False)), min_size=1, max_size=40
)


@settings(max_examples=40, deadline=None)
@given(schedules)
def test_integral_matches_fine_sampling(events: list[tuple[int, float]]) -> None:
    ids = [f"t{i}" for i in range(5)]
    ledger = IdlenessLedger(ids)
    visits: dict[str, list[float]] = {tid: [] for tid in ids}
    for idx, t in sorted(events, key=lambda e: e[1]):
        ledger.visit(ids[idx], t)
        visits[ids[idx]].append(t)
    t_end = 1000.0
    exact = ledger.integral(t_end)
    brute = brute_integral(visits, t_end)
    assert exact == pytest.approx(brute, rel=1e-3, abs=1e-6)
    summary = ledger.summary(t_end)
    assert summary.average_global_idleness_s == pytest.approx(exact / t_end)
    assert sum(s.average_idleness_s * s.exists_s for s in summary.per_target.values()) == pytest.approx(exact)
    # never negative, on a grid and at every event
    grid = np.linspace(0.0, t_end, 501)
    assert np.all(idleness_series(ledger, grid) >= 0.0)
    assert all(ledger.global_idleness(t) >= 0.0 for _, t in events)


def test_periodic_target_has_half_period_average_and_period_interval() -> None:
    period = 40.0
    ledger = IdlenessLedger(["a"])
    for k in range(1, 101):
        ledger.visit("a", k * period, uav_id="u1")
    s = ledger.summary(100 * period)
    assert s.average_idleness_s == pytest.approx(period / 2)
    assert s.average_global_idleness_s == pytest.approx(period / 2)
    assert s.interval_mean_s == pytest.approx(period)
    assert s.interval_max_s == pytest.approx(period)
    assert s.interval_qmean_s == pytest.approx(period)
    assert s.worst_idleness_s == pytest.approx(period)
    assert s.visits == 100
    assert s.visits_by_uav == {"u1": 100}


def test_global_idleness_is_the_sum_and_average_divides_by_targets() -> None:
    ledger = IdlenessLedger(["a", "b", "c"])
    for k in range(1, 51):
        for tid in ("a", "b", "c"):
            ledger.visit(tid, 10.0 * k)
    s = ledger.summary(500.0)
    assert s.average_global_idleness_s == pytest.approx(3 * 5.0)
    assert s.average_idleness_s == pytest.approx(5.0)
    assert s.average_targets == pytest.approx(3.0)
    assert ledger.global_idleness(505.0) == pytest.approx(15.0)


def test_hand_computed_values_and_open_interval() -> None:
    ledger = IdlenessLedger(["a", "b"], t0_s=10.0)
    ledger.visit("a", 14.0)
    assert ledger.idleness("a", 14.0) == 0.0
    assert ledger.idleness("b", 14.0) == 4.0
    assert ledger.global_idleness(16.0) == 2.0 + 6.0
    # a: triangle 4²/2 then 6²/2; b: 10²/2
    assert ledger.integral(20.0) == pytest.approx(8 + 18 + 50)
    s = ledger.summary(20.0)
    assert s.worst_idleness_s == 10.0  # b never visited: the open interval counts
    assert math.isnan(s.per_target["b"].interval_mean_s)
    assert s.per_target["a"].interval_max_s == 4.0  # first interval counts from t0
    assert s.per_target["a"].worst_idleness_s == 6.0


def test_past_queries_are_exact() -> None:
    ledger = IdlenessLedger(["a", "b"])
    ledger.visit("a", 5.0)
    ledger.visit("b", 7.0)
    ledger.visit("a", 9.0)
    assert ledger.global_idleness(6.0) == pytest.approx(1.0 + 6.0)
    assert ledger.integral(5.0) == pytest.approx(2 * 12.5)
    assert ledger.idleness("a", 8.0) == pytest.approx(3.0)
    series = idleness_series(ledger, np.array([[0.0, 5.0], [6.0, 12.0]]))
    assert series.shape == (2, 2)
    assert series.tolist() == [[0.0, 5.0], [7.0, 8.0]]


def test_added_and_removed_targets_count_only_while_they_exist() -> None:
    ledger = IdlenessLedger(["a"])
    ledger.add_target("b", 10.0)
    assert ledger.global_idleness(10.0) == 10.0
    assert ledger.idleness("b", 15.0) == 5.0
    ledger.remove_target("a", 20.0)
    assert ledger.global_idleness(20.0) == 10.0
    assert ledger.target_ids == ("b",)
    assert ledger.idleness("a", 25.0) == 0.0
    # a: ∫0^20 t = 200; b: ∫0^20 over its 10..30 life = 200
    assert ledger.integral(30.0) == pytest.approx(200 + 200)
    s = ledger.summary(30.0)
    assert s.per_target["a"].exists_s == 20.0
    assert s.per_target["b"].exists_s == 20.0
    assert s.average_targets == pytest.approx(40.0 / 30.0)
    assert s.average_idleness_s == pytest.approx(400.0 / 40.0)
    ledger.add_target("a", 40.0)  # an id may come back; it restarts at idleness 0
    assert ledger.idleness("a", 42.0) == 2.0
    assert ledger.summary(42.0).per_target["a"].exists_s == pytest.approx(22.0)
    with pytest.raises(ValueError, match="does not exist"):
        ledger.visit("zz", 43.0)
    with pytest.raises(ValueError, match="already exists"):
        ledger.add_target("b", 43.0)


def test_steady_window_starts_with_the_idleness_left_before_it() -> None:
    ledger = IdlenessLedger(["a"])
    ledger.visit("a", 100.0)  # a long first gap, then period 10
    for k in range(1, 11):
        ledger.visit("a", 100.0 + 10.0 * k)
    s = ledger.summary(200.0, steady_from_s=105.0)
    assert s.steady is not None
    w = s.steady
    assert (w.start_s, w.end_s) == (105.0, 200.0)
    # window opens half-way into an interval: ∫ = 10²/2 − 5²/2 + 9·10²/2
    assert w.average_idleness_s == pytest.approx((50 - 12.5 + 450) / 95.0)
    assert w.interval_max_s == 10.0 and w.visits == 10
    assert w.worst_idleness_s == 10.0
    assert s.worst_idleness_s == 100.0
    assert w.average_global_idleness_s == pytest.approx((ledger.integral(200) - ledger.integral(105)) / 95)


def test_time_must_not_go_back() -> None:
    ledger = IdlenessLedger(["a"])
    ledger.visit("a", 5.0)
    with pytest.raises(ValueError, match="before the previous event"):
        ledger.visit("a", 4.0)
    with pytest.raises(ValueError, match="before the previous event"):
        ledger.visit("a", math.nan)
    with pytest.raises(ValueError, match="t_end_s"):
        ledger.summary(3.0)
    with pytest.raises(ValueError, match="listed twice"):
        IdlenessLedger(["a", "a"])


def test_series_from_visit_mapping() -> None:
    series = idleness_series({"a": [2.0, 4.0], "b": [3.0]}, np.arange(0.0, 6.0))
    assert series.tolist() == [0.0, 2.0, 2.0, 1.0, 1.0, 3.0]


def test_a_batch_of_visits_is_the_same_as_one_by_one() -> None:
    """``extend_visits`` (what the compiled loop hands over) leaves the ledger as ``visit`` does."""
    ids = ["a", "b", "c"]
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.5, 5.0, 40))
    targets = rng.integers(0, 3, 40)
    uavs = rng.integers(0, 2, 40)
    one = IdlenessLedger(ids)
    one.visit("a", 0.25, "u0")
    batch = IdlenessLedger(ids)
    batch.visit("a", 0.25, "u0")
    values, areas = [], []
    for t, m, u in zip(times.tolist(), targets.tolist(), uavs.tolist(), strict=True):
        one.visit(ids[m], t, f"u{u}")
        _now, value, area = one.running()
        values.append(value)
        areas.append(area)
    batch.extend_visits(times, targets, ids, uavs, ["u0", "u1"], np.array(values), np.array(areas))
    end = float(times[-1]) + 3.0
    assert batch.running() == one.running()
    assert batch.summary(end, steady_from_s=end / 2) == one.summary(end, steady_from_s=end / 2)
    assert [batch.last_visit(t) for t in ids] == [one.last_visit(t) for t in ids]
    assert batch.integral(times[10]) == one.integral(times[10])
