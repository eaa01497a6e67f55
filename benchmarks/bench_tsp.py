"""Benchmark the TSP solvers: time and tour length on random points and on the classic patrol maps.

Prints, for 25 / 100 / 500 uniform random points in a 1 km square (median over seeds), the wall and
CPU time, the percentage above the best tour found by any method and how many seeds gave the same tour when
solved a second time, for LKH (elkai, the default), fast-tsp (0.1 s budget), the numpy local search,
and networkx's Christofides for reference; then each SimPatrol map's tour length on its metric
closure next to the best known value.

    python benchmarks/bench_tsp.py [--seeds 3] [--no-christofides]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import networkx as nx
import numpy as np

from colmas_app.graphs import load_graph
from colmas_app.graphs.maps import MAPS_DIR
from colmas_app.policies.tsp import solve_tour, tour_length

MAPS = MAPS_DIR / "simpatrol"
BEST_KNOWN = {"map_a": 304.27, "map_b": 435.30, "map_circle": 151.78, "map_corridor": 392.0}


def christofides(cost: np.ndarray) -> list[int]:
    graph = nx.from_numpy_array(cost)
    cycle = nx.approximation.christofides(graph, weight="weight")
    return [int(v) for v in cycle[:-1]]


def timed(solver: Callable[[np.ndarray], list[int]], cost: np.ndarray) -> tuple[float, float, float, bool]:
    """(wall time, CPU time, tour length, whether a second solve gave the same tour)."""
    start, cpu = time.perf_counter(), time.process_time()
    tour = solver(cost)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    return elapsed, cpu, tour_length(cost, tour), solver(cost) == tour


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--no-christofides", action="store_true", help="skip networkx (slow at 500)")
    args = parser.parse_args()
    solvers: dict[str, Callable[[np.ndarray], list[int]]] = {
        "LKH (elkai), default": lambda c: solve_tour(c, method="lkh"),
        "fast_tsp 0.1 s": lambda c: solve_tour(c, method="fast_tsp", time_limit_s=0.1),
        "numpy 2-opt+Or-opt": lambda c: solve_tour(c, method="local"),
    }
    if not args.no_christofides:
        solvers["networkx christofides"] = christofides
    print(f"{'points':>6}  {'method':<22} {'time s':>8} {'cpu s':>7} {'% above best':>13} {'same tour twice':>16}"
          f"  (median of {args.seeds} seeds)")
    for n in (25, 100, 500):
        times: dict[str, list[float]] = {name: [] for name in solvers}
        cpus: dict[str, list[float]] = {name: [] for name in solvers}
        gaps: dict[str, list[float]] = {name: [] for name in solvers}
        repeats: dict[str, int] = {name: 0 for name in solvers}
        for seed in range(args.seeds):
            pts = np.random.default_rng(np.random.SeedSequence([n, seed])).random((n, 2)) * 1000.0
            cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
            results = {name: timed(solver, cost) for name, solver in solvers.items()}
            best = min(length for _, _, length, _ in results.values())
            for name, (elapsed, cpu, length, same) in results.items():
                times[name].append(elapsed)
                cpus[name].append(cpu)
                gaps[name].append(100.0 * (length / best - 1.0))
                repeats[name] += same
        for name in solvers:
            print(
                f"{n:>6}  {name:<22} {statistics.median(times[name]):>8.3f} {statistics.median(cpus[name]):>7.3f} "
                f"{statistics.median(gaps[name]):>13.2f} {f'{repeats[name]} of {args.seeds}':>16}"
            )
    if not MAPS.is_dir():
        print(f"\n(no benchmark maps at {MAPS})")
        return
    print(f"\n{'map':<14} {'nodes':>5} {'LKH':>9} {'fast_tsp':>9} {'local':>9} {'best known':>11}")
    for path in sorted(MAPS.glob("*.xml")):
        closure = load_graph(path).distance_matrix()
        lkh = tour_length(closure, solve_tour(closure, method="lkh"))
        fast = tour_length(closure, solve_tour(closure, method="fast_tsp"))
        local = tour_length(closure, solve_tour(closure, method="local"))
        known = BEST_KNOWN.get(path.stem)
        print(
            f"{path.stem:<14} {len(closure):>5} {lkh:>9.2f} {fast:>9.2f} {local:>9.2f} "
            f"{known if known is not None else '-':>11}"
        )


if __name__ == "__main__":
    main()
