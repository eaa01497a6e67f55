"""Benchmark the learner on the 25-target / 5-UAV scenario (paper §6): speed, convergence, quality.

Prints, for the paper's learner and the default (``colmas``) learner, each run through the Engine until
its patterns converge (or the horizon), once on the compiled fast-forward path (``+ff``,
:mod:`colmas_app.engine.fast_forward`) and once on the plain loop:
  - engine decisions per second and simulated seconds per wall second (convergence checked every 10⁴ s);
  - wall time (and simulated time) to convergence (``tracker.converged()``);
  - steady-state idleness per target (last half of the run) ÷ the cyclic reference L/(2nv),
    online and for the extracted patterns flown as fixed plans;
then the engine's raw speed on one run over the horizon with and without the fast path (and the time the
first compiled call took in this process: compile, or load from numba's cache; ``--compile`` measures a
compile from an empty cache in a subprocess), the learner's own hot path in a lean event loop over the same cost matrix (decisions per second,
and the policy's share per decision against a trivial "next on the tour" policy in the same loop),
a plain dt = 1 s stepping loop with the default learner (simulated seconds per wall second), a cProfile
of the engine, and with ``--layouts N`` the lean-loop ratio on N seeded random layouts.

    python benchmarks/bench_learning.py [--horizon 1e6] [--layouts 0] [--profile] [--compile] [--speed-only] [--memory]
    python benchmarks/bench_learning.py --ablation [--seeds 2] [--maps DIR]   (prior only / learning only / both)

Uses scenarios/paper_25targets_5uavs.geojson when present, else builds the same kind of scenario on
the default terrain (targets and starts from a seeded RNG in a 10 km square around its centre).
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import heapq
import io
import math
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from colmas_app.engine import fast_forward
from colmas_app.engine.engine import Engine
from colmas_app.experiments.plans import cyclic_reference_s, evaluate_patterns
from colmas_app.policies.base import PatrolContext, Policy, UavConstraints
from colmas_app.policies.qlearning import QLearningPolicy, shared_tour
from colmas_app.scenario.model import LearningSettings, Scenario, Settings, SimulationSettings, Target, Uav
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world, open_scenario
from colmas_app.world.world import World

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_25targets_5uavs.geojson"
SIZE_M = 10_000.0
SPEED_MPS = 25.0


def built_scenario(seed: int, targets: int = 25, uavs: int = 5) -> Scenario:
    t = default_terrain()
    rng = np.random.default_rng(seed)
    x0, y0 = t.width_m / 2 - SIZE_M / 2, t.height_m / 2 - SIZE_M / 2

    def lonlat(p: np.ndarray) -> tuple[float, float]:
        lon, lat = t.to_lonlat(x0 + p[0], y0 + p[1])
        return float(lon), float(lat)

    return Scenario(
        settings=Settings(name=f"{targets}x{uavs}", simulation=SimulationSettings(seed=1, horizon_s=1e6)),
        targets=tuple(Target(f"t-{i + 1}", lonlat(p)) for i, p in enumerate(rng.uniform(0, SIZE_M, (targets, 2)))),
        uavs=tuple(Uav(f"u-{k + 1}", lonlat(p), speed_mps=SPEED_MPS) for k, p in enumerate(rng.uniform(0, SIZE_M, (uavs, 2)))),
    )


def load_world() -> World:
    if SCENARIO.exists():
        return open_scenario(SCENARIO)[1]
    return build_world(built_scenario(2008), default_terrain())


def engine_run(world: World, policy: Policy, horizon_s: float, reference_s: float, *, fast: bool) -> None:
    gc.collect()  # earlier engines are cyclic garbage: do not let this run pay for their collection
    t0 = time.perf_counter()
    engine = Engine(world, policy)
    engine.fast_forward = fast
    converged: tuple[float, float] | None = None
    while engine.time_s < horizon_s:
        engine.run(min(horizon_s, engine.time_s + 1e4))
        if engine.converged():
            converged = (time.perf_counter() - t0, engine.time_s)
            break
    wall = time.perf_counter() - t0
    online = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
    cycles = {u: list(c.targets) for u in world.uavs if (c := engine.tracker.pattern(u)) is not None}
    plan = evaluate_patterns(engine, cycles).steady if cycles else None
    assert online is not None
    conv = f"{converged[0]:5.1f} s ({converged[1]:9,.0f} sim-s)" if converged else "not converged".ljust(23)
    used = engine._fast is not None and engine._fast.decisions > 0
    print(f"  {policy.name + (' +ff' if used else ''):22s} {engine.decisions / wall:9,.0f} "
          f"{engine.time_s / wall:12,.0f}   {conv} "
          f"{online.average_idleness_s / reference_s:7.3f} "
          f"{plan.average_idleness_s / reference_s if plan is not None else math.nan:7.3f}   "
          f"{'/'.join(str(len(c)) for c in cycles.values())}")


def first_fast_call_s(world: World) -> float:
    """Wall time of this process's first compiled call (numba compiles, or loads its on-disk cache)."""
    if not fast_forward.available():
        return math.nan
    engine = Engine(world, QLearningPolicy())
    t0 = time.perf_counter()
    engine.run(1e3)
    return time.perf_counter() - t0


def raw_speed(world: World, horizon_s: float, load_s: float, repeats: int = 3) -> None:
    """Decisions per second of one ``run`` over the horizon with the default learner, both paths (median of
    ``repeats`` fast runs; the cyclic garbage collector's passes over the visits count, as in real runs)."""
    print(f"engine speed, default learner, one run over {horizon_s:,.0f} s (no convergence checks):")
    if not fast_forward.available():
        print("  fast path unavailable: numba is not installed")
    for fast in (True, False):
        if fast and not fast_forward.available():
            continue
        rates, walls, cpus = [], [], []
        for _ in range(repeats if fast else 1):
            gc.collect()
            engine = Engine(world, QLearningPolicy())
            engine.fast_forward = fast
            t0, c0 = time.perf_counter(), time.process_time()
            engine.run(horizon_s)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            rates.append(engine.decisions / cpus[-1])
        print(f"  {'fast path' if fast else 'plain loop':10s} {float(np.median(rates)):11,.0f} dec per CPU s "
              f"({engine.decisions:,} decisions in {float(np.median(cpus)):.2f} CPU s, "
              f"{float(np.median(walls)):.2f} s wall"
              f"{f'; {len(rates)} runs: ' + ' '.join(f'{r:,.0f}' for r in rates) if len(rates) > 1 else ''})")
    print(f"  first compiled call in this process (compile or cache load): {load_s:.2f} s")


MEMORY_CODE = """
import resource, sys
from benchmarks.bench_learning import load_world
from colmas_app.engine.engine import Engine
from colmas_app.policies.qlearning import QLearningPolicy
h = float(sys.argv[1])
e = Engine(load_world(), QLearningPolicy())
e.fast_forward = True
e.ledger.bound([0.5 * h])  # as a headless run of a known length does
e.run(h)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def memory(short_s: float = 2e5, long_s: float = 2e7) -> None:
    """Peak memory of a fresh process running the compiled path for ``short_s`` and for ``long_s`` (both
    load numba, so the ratio is what the run's own history costs)."""
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    rss = [int(subprocess.run([sys.executable, "-c", MEMORY_CODE, str(h)], capture_output=True, text=True, env=env,
                              cwd=root, check=True).stdout.split()[-1]) / 1024 for h in (short_s, long_s)]
    print(f"peak memory, compiled path, bounded ledger: {rss[0]:.0f} MB at {short_s:.0e} s, {rss[1]:.0f} MB at "
          f"{long_s:.0e} s: ratio {rss[1] / rss[0]:.2f}")


def compile_s() -> float:
    """Seconds a fresh process needs for its first compiled call with an empty numba cache."""
    code = ("import time; from benchmarks.bench_learning import load_world, first_fast_call_s; w = load_world(); "
            "print(first_fast_call_s(w))")
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1], check=True,
                             capture_output=True, text=True, env={**os.environ, "NUMBA_CACHE_DIR": cache})
    return float(out.stdout.strip().splitlines()[-1])


def lean_context(cost: np.ndarray, start_cost: dict[str, np.ndarray], speeds: dict[str, float]) -> PatrolContext:
    ids = [f"t{i}" for i in range(cost.shape[0])]
    uavs = list(start_cost)
    ctx = PatrolContext(time_s=0.0, target_ids=ids, cost_m=cost, last_visit_s=np.zeros(len(ids)), uav_ids=uavs,
                        speed_mps=dict(speeds), heading={u: None for u in uavs},
                        constraints={u: UavConstraints() for u in uavs}, horizon_s=1e6)
    ctx.start_cost_m = dict(start_cost)
    return ctx


def lean_loop(policy: Policy, ctx: PatrolContext, horizon_s: float, seed: int = 1) -> tuple[int, float, float]:
    """Event-driven loop with exact idleness; returns (decisions, wall s, steady idleness per target)."""
    policy.reset(ctx, np.random.SeedSequence(seed))
    m = len(ctx.target_ids)
    uavs = ctx.uav_ids
    cost = ctx.cost_m.tolist()
    index = ctx.index
    last = ctx.last_visit_s
    heap: list[tuple[float, int, str]] = []
    for k, u in enumerate(uavs):
        target = policy.choose(u, None, ctx)
        ctx.heading[u] = target
        heapq.heappush(heap, (ctx.start_cost_m[u][index[target]] / ctx.speed_mps[u], k, target))
    steady_from = 0.5 * horizon_s
    sum_last, area, now, steady_area, decisions = 0.0, 0.0, 0.0, 0.0, 0
    t0 = time.perf_counter()
    while heap[0][0] <= horizon_s:
        t, k, target = heapq.heappop(heap)
        i = index[target]
        value = m * now - sum_last
        step = value * (t - now) + 0.5 * m * (t - now) ** 2
        area += step
        if t > steady_from:
            lo = max(now, steady_from)
            steady_area += (value + m * (lo - now)) * (t - lo) + 0.5 * m * (t - lo) ** 2
        now = ctx.time_s = t
        sum_last += t - last[i]
        last[i] = t
        ctx.idleness_integral = area
        u = uavs[k]
        ctx.heading[u] = None
        nxt = policy.choose(u, target, ctx)
        ctx.heading[u] = nxt
        decisions += 1
        heapq.heappush(heap, (t + cost[i][index[nxt]] / ctx.speed_mps[u], k, nxt))
    wall = time.perf_counter() - t0
    return decisions, wall, steady_area / (m * (now - steady_from)) if now > steady_from else math.nan


class TourNext:
    """A trivial policy (next target on one shared tour) to price the loop around the learner."""

    name = "tour_next"

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        tour = shared_tour(ctx.cost_m)
        self.next = {ctx.target_ids[a]: ctx.target_ids[b] for a, b in zip(tour, [*tour[1:], tour[0]], strict=True)}
        self.first = ctx.target_ids[tour[0]]

    def world_changed(self, ctx: PatrolContext) -> None:
        self.reset(ctx, np.random.SeedSequence(0))

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        return self.first if at is None else self.next[at]


def stepping_loop(policy: Policy, ctx: PatrolContext, xy: np.ndarray, starts: dict[str, np.ndarray],
                  horizon_s: float, dt_s: float = 1.0) -> float:
    """A plain fixed-step loop (per UAV, straight flight, arrival when the step would pass the target);
    returns simulated seconds per wall second."""
    policy.reset(ctx, np.random.SeedSequence(1))
    index = ctx.index
    pos = {u: np.array(p, dtype=float) for u, p in starts.items()}
    goal = {}
    for u in ctx.uav_ids:
        goal[u] = policy.choose(u, None, ctx)
        ctx.heading[u] = goal[u]
    t0 = time.perf_counter()
    t = 0.0
    while t < horizon_s:
        t += dt_s
        ctx.time_s = t
        for u in ctx.uav_ids:
            target = goal[u]
            d = xy[index[target]] - pos[u]
            dist = math.hypot(d[0], d[1])
            step = ctx.speed_mps[u] * dt_s
            if dist > step:
                pos[u] += d * (step / dist)
                continue
            pos[u] = xy[index[target]].copy()
            ctx.last_visit_s[index[target]] = t
            ctx.heading[u] = None
            goal[u] = policy.choose(u, target, ctx)
            ctx.heading[u] = goal[u]
    return horizon_s / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=1e6, help="simulated seconds per run (cap) [s]")
    ap.add_argument("--layouts", type=int, default=0, help="also the lean-loop ratio on this many random layouts")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one engine run (each path)")
    ap.add_argument("--speed-only", action="store_true",
                    help="only the engine's raw speed (decisions per CPU second, both paths)")
    ap.add_argument("--memory", action="store_true",
                    help="also the peak memory of compiled runs of 2e5 s and 2e7 s (fresh processes)")
    ap.add_argument("--compile", action="store_true",
                    help="also time a compile of the fast path from an empty numba cache (subprocess)")
    ap.add_argument("--ablation", nargs=argparse.REMAINDER,
                    help="run the planned learner's ablation instead (benchmarks/learning_ablation.py; its options follow)")
    args = ap.parse_args()
    if args.ablation is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from learning_ablation import main as ablation

        ablation(args.ablation)
        return

    world = load_world()
    cost = world.cost_matrix()
    n = len(world.uavs)
    speed = float(np.mean([u.speed_mps for u in world.uavs.values()]))
    reference = cyclic_reference_s(cost, n, speed)
    print(f"{world.scenario.settings.name or 'scenario'}: {len(world.target_ids)} targets, {n} UAVs at {speed:g} m/s; "
          f"cyclic reference L/(2nv) = {reference:.1f} s")
    load_s = first_fast_call_s(world)
    if args.speed_only:
        raw_speed(world, args.horizon, load_s)
        if args.memory:
            memory()
        return
    print(f"  {'strategy':22s} {'dec/s':>9s} {'sim-s/wall-s':>12s}   {'to convergence':23s} {'online':>7s} "
          f"{'plan':>7s}   pattern sizes")
    runs: list[tuple[Policy, bool]] = [(QLearningPolicy(LearningSettings(learner="paper")), True),
                                       (QLearningPolicy(LearningSettings(learner="paper")), False),
                                       (QLearningPolicy(), True), (QLearningPolicy(), False)]
    for policy, fast in runs:
        engine_run(world, policy, args.horizon, reference, fast=fast)
    raw_speed(world, args.horizon, load_s)
    if args.memory:
        memory()
    if args.compile:
        print(f"  compile from an empty numba cache (subprocess): {compile_s():.1f} s")

    starts = {u: np.array(s.start_xy) for u, s in world.uavs.items()}
    start_cost = {u: world.costs_from(u, p) for u, p in starts.items()}
    speeds = {u: s.speed_mps for u, s in world.uavs.items()}
    print("lean event loop over the same costs (no paths, no ledger, no tracker):")
    base_dec, base_wall, _ = lean_loop(TourNext(), lean_context(cost, start_cost, speeds), args.horizon)
    for policy in (QLearningPolicy(), QLearningPolicy(LearningSettings(learner="paper"))):
        dec, wall, idle = lean_loop(policy, lean_context(cost, start_cost, speeds), args.horizon)
        share = (wall / dec - base_wall / base_dec) * 1e6
        print(f"  {policy.name:22s} {dec / wall:9,.0f} dec/s, {args.horizon / wall:11,.0f} sim-s/wall-s, "
              f"policy ≈ {share:4.1f} µs/decision, ratio {idle / reference:.3f}")
    print(f"  {'tour_next (loop only)':22s} {base_dec / base_wall:9,.0f} dec/s")
    xy = world.targets_array()
    step_h = min(args.horizon, 2e5)
    rate = stepping_loop(QLearningPolicy(), lean_context(cost, start_cost, speeds), xy, starts, step_h)
    print(f"plain dt = 1 s stepping loop, default learner: {rate:,.0f} sim-s/wall-s ({step_h:,.0f} s simulated)")

    if args.profile:
        for fast in (False, True):
            engine = Engine(world, QLearningPolicy())
            engine.fast_forward = fast
            prof = cProfile.Profile()
            prof.runcall(engine.run, min(args.horizon, 2e5) * (5 if fast else 1))
            out = io.StringIO()
            pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(14)
            print(f"cProfile of the engine with the default learner, {'fast path' if fast else 'plain loop'} "
                  "(by own time):")
            print("\n".join(line for line in out.getvalue().splitlines() if line.strip())[:4000])

    if args.layouts:
        print(f"lean loop on {args.layouts} random layouts (straight flight), ratio to cyclic:")
        for policy_of in (lambda: QLearningPolicy(),):
            ratios = []
            for seed in range(args.layouts):
                rng = np.random.default_rng(seed)
                pts = rng.uniform(0, SIZE_M, (25, 2))
                st = rng.uniform(0, SIZE_M, (5, 2))
                c = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
                sc = {f"u{k}": np.hypot(*(pts - st[k]).T) for k in range(5)}
                ctx = lean_context(c, sc, {u: SPEED_MPS for u in sc})
                ratios.append(lean_loop(policy_of(), ctx, args.horizon)[2] / cyclic_reference_s(c, 5, SPEED_MPS))
            name = policy_of().name
            print(f"  {name:22s} median {np.median(ratios):.3f}  max {max(ratios):.3f}  "
                  f"[{' '.join(f'{r:.2f}' for r in ratios)}]")


if __name__ == "__main__":
    main()
