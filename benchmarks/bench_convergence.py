"""Wall time to convergence of the learner: the shipped 25 / 5 scenario and generated layouts, per seed.

Runs ``colmas run --until-converged`` as a user would (:func:`colmas_app.experiments.headless.run_headless`
with ``until_converged=True``, capped at the horizon) for the ``qlearning`` strategy with the learner
design of ``--learner`` (default: each scenario's own, ``planned`` unless a file names another), and prints
per run: converged or not, the simulated time it took, the wall time (world built beforehand, not
counted; plan and policy start counted), how many UAVs were stable at the end, and the steady average
idleness. Goals of issue 10 on this 2-core machine: 25 / 5 < 1 s, 200 / 20 < 30 s. On a shared machine
the wall times are upper bounds: the load average is printed.

    python benchmarks/bench_convergence.py [--seeds 3] [--seed-base 0] [--cases paper_25x5,uniform_25x5,uniform_200x20]
                                           [--learner planned|colmas|paper] [--horizon-s 100000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from colmas_app.experiments.headless import run_headless  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.scenario.geojson_io import read_scenario  # noqa: E402
from colmas_app.scenario.model import Scenario  # noqa: E402
from colmas_app.world.load import build_world, load_terrain  # noqa: E402

SHIPPED = {"paper_25x5": ROOT / "scenarios" / "paper_25targets_5uavs.geojson"}
DEFAULT_CASES = "paper_25x5,uniform_25x5,uniform_100x10,uniform_200x20,clusters,mixed,wall"


def scenario_for(case: str, seed: int, horizon_s: float) -> Scenario:
    if case in SHIPPED:
        return read_scenario(SHIPPED[case])
    from layouts import layout

    return layout(case, seed, horizon_s=horizon_s)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--seed-base", type=int, default=0, help="seeds are seed-base .. seed-base + seeds - 1")
    p.add_argument("--cases", default=DEFAULT_CASES, help=f"comma-separated (default {DEFAULT_CASES})")
    p.add_argument("--learner", choices=("planned", "colmas", "paper"), help="learning.learner (default: the file's)")
    p.add_argument("--horizon-s", type=float, default=100_000.0, help="the cap of a generated layout's run")
    args = p.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'case':16s} {'seed':>4s} {'learner':8s} {'converged':9s} {'sim-s':>9s} {'wall [s]':>8s} "
          f"{'stable UAVs':>11s} {'steady avg [s]':>14s}")
    for case in args.cases.split(","):
        for seed in range(args.seed_base, args.seed_base + args.seeds):
            scenario = scenario_for(case, seed, args.horizon_s)
            learning = scenario.settings.learning
            if args.learner:
                learning = replace(learning, learner=args.learner)
            world = build_world(scenario, load_terrain(scenario))
            t0 = time.perf_counter()
            result = run_headless(world, make_policy("qlearning", learning), strategy="qlearning",
                                  until_converged=True, seed=seed, evaluate_plan=False)
            wall = time.perf_counter() - t0
            e = result.engine
            stable = sum(e.tracker.stable(u) for u in e.space.uavs)
            steady = result.online.steady.average_idleness_s if result.online.steady else float("nan")
            print(f"{case:16s} {seed:4d} {learning.learner:8s} {str(result.converged):9s} {e.time_s:9,.0f} "
                  f"{wall:8.2f} {stable:5d} / {len(e.space.uavs):<3d} {steady:14.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
