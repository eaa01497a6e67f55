"""TSP tours: hand-checked instances, the solvers against each other, determinism under CPU load,
asymmetric and unreachable costs."""

from __future__ import annotations

import itertools
import multiprocessing
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colmas_app.policies import tsp
from colmas_app.policies.tsp import solve_tour, tour_length


def euclid(points: np.ndarray) -> np.ndarray:
    return np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))


def random_points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(np.random.SeedSequence(seed)).random((n, 2)) * 1000.0


def brute_force(c: np.ndarray) -> float:
    n = len(c)
    return min(
        sum(c[a, b] for a, b in zip((0, *p), (*p, 0), strict=True))
        for p in itertools.permutations(range(1, n))
    )


@pytest.mark.parametrize("method", ["auto", "lkh", "fast_tsp", "local"])
def test_square_tour_is_the_perimeter(method: tsp.Method) -> None:
    square = euclid(np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]))
    tour = solve_tour(square, method=method)
    assert tour[0] == 0 and sorted(tour) == [0, 1, 2, 3]
    assert tour_length(square, tour) == pytest.approx(4.0)


@pytest.mark.parametrize("method", ["auto", "lkh", "fast_tsp", "local"])
def test_points_on_a_line_cost_twice_the_span(method: tsp.Method) -> None:
    xs = np.random.default_rng(np.random.SeedSequence(1)).permutation(np.linspace(0.0, 70.0, 15))
    c = np.abs(xs[:, None] - xs[None, :])
    assert tour_length(c, solve_tour(c, method=method)) == pytest.approx(140.0)


def test_the_methods_agree_on_random_30_points() -> None:
    c = euclid(random_points(30, 7))
    lkh = tour_length(c, solve_tour(c, method="lkh"))
    fast = tour_length(c, solve_tour(c, method="fast_tsp"))
    local = tour_length(c, solve_tour(c, method="local"))
    assert abs(fast - local) <= 0.05 * local
    assert fast <= local * (1 + 1e-3)  # fast-tsp prices rounded costs: allow that rounding
    assert lkh == pytest.approx(fast, rel=1e-6)  # both reach the optimum of this small instance


def _spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def test_lkh_tour_is_the_same_under_cpu_load() -> None:
    # a 200-point tour depends only on the matrix: not on the clock, so not on what else runs
    c = euclid(random_points(200, 21))
    quiet = solve_tour(c)
    busy_thread = threading.Thread(target=_spin, args=(3.0,), daemon=True)
    busy_procs = [multiprocessing.get_context("spawn").Process(target=_spin, args=(3.0,)) for _ in range(2)]
    busy_thread.start()
    for proc in busy_procs:
        proc.start()
    try:
        loaded = []
        for _ in range(2):
            tsp._LKH_MEMO.clear()  # LKH itself, not its remembered tour
            loaded.append(solve_tour(c))
    finally:
        busy_thread.join()
        for proc in busy_procs:
            proc.join()
    assert loaded == [quiet, quiet]
    assert solve_tour(c, method="lkh") == quiet  # auto picked LKH
    fast = tour_length(c, solve_tour(c, method="fast_tsp", time_limit_s=0.1))
    assert tour_length(c, quiet) <= fast * 1.005


def test_lkh_is_asked_once_per_distinct_matrix_and_remembers_a_bounded_number(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # the team planner asks again for tours it solved before (broughton ×8: 279 calls, 180 distinct)
    assert tsp._ELKAI is not None
    calls: list[int] = []
    solve = tsp._ELKAI.solve_problem

    def counted(params: str, problem: str) -> list[int]:
        calls.append(1)
        return solve(params, problem)

    monkeypatch.setattr(tsp._ELKAI, "solve_problem", counted)
    monkeypatch.setattr(tsp, "_LKH_MEMO_SIZE", 2)
    tsp._LKH_MEMO.clear()
    a, b, c = (euclid(random_points(40, k)) for k in (31, 32, 33))
    first = solve_tour(a, method="lkh")
    assert solve_tour(a.copy(), method="lkh") == first and len(calls) == 1  # the same matrix: remembered
    assert solve_tour(a * 2.0, method="lkh") == first and len(calls) == 1  # LKH sees costs scaled to its range
    solve_tour(b, method="lkh")
    solve_tour(c, method="lkh")
    assert len(calls) == 3 and len(tsp._LKH_MEMO) == 2  # a is forgotten: the latest two are kept
    assert solve_tour(a, method="lkh") == first and len(calls) == 4
    tsp._LKH_MEMO.clear()


def test_deterministic_under_seed() -> None:
    c = euclid(random_points(60, 3))
    first = solve_tour(c, method="local", seed=5)
    assert solve_tour(c, method="local", seed=5) == first
    other = solve_tour(c, method="local", seed=6)
    assert tour_length(c, other) == pytest.approx(tour_length(c, first), rel=0.05)
    small = euclid(random_points(18, 4))  # fast-tsp is exact up to 20 nodes
    assert solve_tour(small, method="fast_tsp") == solve_tour(small, method="fast_tsp")


def test_tiny_instances() -> None:
    assert solve_tour([[0.0]]) == [0]
    assert solve_tour([[0, 3], [4, 0]]) == [0, 1]
    three = np.array([[0, 1, 9], [9, 0, 1], [1, 9, 0]], dtype=float)  # 0→1→2→0 costs 3
    assert solve_tour(three) == [0, 1, 2]
    assert solve_tour(three.T) == [0, 2, 1]


@settings(max_examples=15, deadline=None)
@given(st.integers(4, 8), st.integers(0, 10_000))
def test_small_asymmetric_instances_are_exact(n: int, seed: int) -> None:
    c = np.random.default_rng(np.random.SeedSequence(seed)).random((n, n)) * 100
    tour = solve_tour(c)
    assert tour[0] == 0 and sorted(tour) == list(range(n))
    assert tour_length(c, tour) == pytest.approx(brute_force(c))


def test_asymmetric_local_search_finds_the_one_way_ring() -> None:
    n = 25
    rng = np.random.default_rng(np.random.SeedSequence(2))
    order = rng.permutation(n)
    c = 50.0 + rng.random((n, n)) * 10
    c[order, np.roll(order, -1)] = 1.0  # cheap only in one direction around the ring
    tour = solve_tour(c)  # asymmetric: auto picks the local search
    assert tour_length(c, tour) == pytest.approx(n)
    for method in ("fast_tsp", "lkh"):
        with pytest.raises(ValueError, match="symmetric"):
            solve_tour(c, method=method)  # type: ignore[arg-type]


def test_local_search_quality_on_100_points() -> None:
    c = euclid(random_points(100, 11))
    local = tour_length(c, solve_tour(c, method="local"))
    fast = tour_length(c, solve_tour(c, method="fast_tsp", time_limit_s=0.2))
    assert local <= fast * 1.04


def test_unreachable_node_is_named() -> None:
    c = euclid(random_points(6, 0))
    c[:, 4] = np.inf  # nobody can reach node 4
    with pytest.raises(ValueError, match="node 4 cannot be reached from node 0"):
        solve_tour(c)
    d = euclid(random_points(6, 0))
    d[4, :] = np.inf  # node 4 cannot leave
    with pytest.raises(ValueError, match=r"cannot be reached from node 4"):
        solve_tour(d)


def test_sparse_costs_with_a_finite_tour_are_solved() -> None:
    n = 12
    c = np.full((n, n), np.inf)
    for i in range(n):
        c[i, (i + 1) % n] = c[(i + 1) % n, i] = 2.0
    assert tour_length(c, solve_tour(c)) == pytest.approx(2.0 * n)
    with pytest.raises(ValueError, match="infinite"):
        solve_tour(c, method="fast_tsp")
    line = np.full((n, n), np.inf)  # a path: strongly connected, but no Hamiltonian cycle
    for i in range(n - 1):
        line[i, i + 1] = line[i + 1, i] = 1.0
    with pytest.raises(ValueError, match="unreachable leg .* metric closure"):
        solve_tour(line)


def test_without_the_packages_auto_falls_back(monkeypatch: pytest.MonkeyPatch) -> None:
    c = euclid(random_points(30, 9))
    monkeypatch.setattr(tsp, "_FAST_TSP", None)
    with pytest.raises(ValueError, match="needs the fast-tsp package"):
        solve_tour(c, method="fast_tsp")
    monkeypatch.setattr(tsp, "_ELKAI", None)
    assert solve_tour(c) == solve_tour(c, method="local")
    with pytest.raises(ValueError, match="needs the elkai package"):
        solve_tour(c, method="lkh")


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="square"):
        solve_tour(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        solve_tour(np.array([[0.0, np.nan], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="negative"):
        solve_tour([[0, -1], [1, 0]])
    with pytest.raises(ValueError, match="method must be"):
        solve_tour(np.ones((5, 5)), method="christofides")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="exactly once"):
        tour_length(np.ones((3, 3)), [0, 1, 1])


@pytest.fixture(scope="module")
def map_a_closure() -> np.ndarray:
    from colmas_app.graphs.maps import load_map

    return load_map("map_a").distance_matrix()


@pytest.mark.parametrize("method", ["lkh", "fast_tsp", "local"])
def test_map_a_tour_is_near_best_known(map_a_closure: np.ndarray, method: tsp.Method) -> None:
    length = tour_length(map_a_closure, solve_tour(map_a_closure, method=method))
    assert 299.49 <= length <= 304.27 * 1.02  # Held–Karp bound ≤ L ≤ best known + 2 %
