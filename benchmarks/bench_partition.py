"""Min-max partition on time: the teams planner (one tour per UAV) against OR-Tools routing with a span cost.

OR-Tools has no depot-free closed routes, so each vehicle starts and ends at a dummy depot with free arcs
(open paths, per-vehicle transit = distance / speed, ``SetGlobalSpanCostCoefficient``); the closing leg of
each path is added afterwards. Both answers are scored the same way: the longest closed tour time
max_u L_u / v_u [s] (the ``worst`` objective of :mod:`colmas_app.policies.team_plans`).

    python benchmarks/bench_partition.py [--limit-s 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from colmas_app.policies.team_plans import plan_teams


def layout(kind: str, seed: int) -> tuple[np.ndarray, list[float]]:
    rng = np.random.default_rng(seed)
    if kind == "clusters 8x60":
        c = np.array([[0, 0], [0, 16_000], [16_000, 0], [16_000, 16_000]], dtype=float)
        xy = np.vstack([c[i % 4] + rng.normal(0, 500, 2) for i in range(60)])
        speeds = [25.0] * 8
    elif kind == "uniform 10x100":
        xy, speeds = rng.uniform(0, 10_000, (100, 2)), [25.0] * 10
    else:  # mixed 5x50
        xy, speeds = rng.uniform(0, 10_000, (50, 2)), [15.0, 25.0, 40.0, 25.0, 15.0]
    return np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)), speeds


def closed_time(cost: np.ndarray, tours: list[list[int]], speeds: list[float]) -> float:
    worst = 0.0
    for tour, v in zip(tours, speeds, strict=True):
        if len(tour) > 1:
            worst = max(worst, float(cost[tour, np.roll(tour, -1)].sum()) / v)
    return worst


def ortools_minmax(cost: np.ndarray, speeds: list[float], limit_s: float) -> list[list[int]]:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    m, n = cost.shape[0], len(speeds)
    manager = pywrapcp.RoutingIndexManager(m + 1, n, m)  # node m: the dummy depot
    routing = pywrapcp.RoutingModel(manager)
    callbacks = []
    for v in speeds:
        full = np.zeros((m + 1, m + 1), dtype=np.int64)
        full[:m, :m] = np.round(10.0 * cost / v)  # deciseconds; the depot row and column stay free
        callbacks.append(routing.RegisterTransitMatrix(full.tolist()))
    for k, cb in enumerate(callbacks):
        routing.SetArcCostEvaluatorOfVehicle(cb, k)
    routing.AddDimensionWithVehicleTransits(callbacks, 0, 10**9, True, "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(100)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(limit_s * 1000))
    sol = routing.SolveWithParameters(params)
    tours = []
    for k in range(n):
        i, tour = routing.Start(k), []
        while not routing.IsEnd(i):
            node = manager.IndexToNode(i)
            if node != m:
                tour.append(node)
            i = sol.Value(routing.NextVar(i))
        tours.append(tour)
    return tours


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--limit-s", type=float, default=5.0, help="OR-Tools search time per instance")
    args = p.parse_args()
    print("| layout | seed | teams planner: worst tour time [s] | wall [s] | OR-Tools span | wall [s] | ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for kind in ("clusters 8x60", "uniform 10x100", "mixed 5x50"):
        for seed in range(2):
            cost, speeds = layout(kind, seed)
            uavs = [f"u{k}" for k in range(len(speeds))]
            t0 = time.perf_counter()
            plan = plan_teams(cost, range(cost.shape[0]), uavs, dict(zip(uavs, speeds, strict=True)),
                              objective="worst", group_counts=[len(uavs)])
            ours_s = time.perf_counter() - t0
            by_uav = {u: list(g.order) for g in plan.groups for u in g.uavs}
            ours = closed_time(cost, [by_uav.get(u, []) for u in uavs], speeds)
            t0 = time.perf_counter()
            theirs = closed_time(cost, ortools_minmax(cost, speeds, args.limit_s), speeds)
            or_s = time.perf_counter() - t0
            print(f"| {kind} | {seed} | {ours:,.0f} | {ours_s:.2f} | {theirs:,.0f} | {or_s:.2f} | {ours / theirs:.3f} |")


if __name__ == "__main__":
    main()
