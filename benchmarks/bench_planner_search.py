"""The team planner's search, part by part: one pass, the best plan refined again, and the kicks (closed form).

For each generated layout (:mod:`layouts`) and seed, the planner's best plan (``team_plans.candidate_plans``, the
context the learner plans in) under three settings:

* ``one pass``   cut, deal, single-target moves, re-deal, tours re-solved (``_REPEATS = 0``, ``_KICKS = 0``);
* ``refined``    and the best plan refined again from its solved tours while that improves it (``_KICKS = 0``);
* ``kicked``     and each refined plan kicked ``_KICKS`` times (the default: an iterated local search).

Prints the closed-form objective [s] of each, the ratio to ``one pass``, and the planner's wall time.

    python benchmarks/bench_planner_search.py [--layouts mixed,wall,priority,uniform_25x5,clusters] [--seeds 9]
        [--objective average]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
from layouts import LAYOUTS, layout  # noqa: E402

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.engine.space import EngineSettings  # noqa: E402
from colmas_app.policies import team_plans  # noqa: E402
from colmas_app.policies.plan_learner import PlanLearner  # noqa: E402
from colmas_app.policies.tours import planning_targets  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402

ARMS = {"one pass": (0, 0), "refined": (team_plans._REPEATS, 0), "kicked": (team_plans._REPEATS, team_plans._KICKS)}
"""Arm → (``_REPEATS``, ``_KICKS``)."""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", default="mixed,wall,priority,uniform_25x5,clusters")
    ap.add_argument("--seeds", type=int, default=9)
    ap.add_argument("--objective", default="average", choices=("average", "worst", "weighted"))
    args = ap.parse_args(argv)
    terrain = default_terrain()
    print(f"{'layout':<14} {'seed':>4}  " + "  ".join(f"{a:>22}" for a in ARMS))
    for kind in filter(None, args.layouts.split(",")):
        if kind not in LAYOUTS:
            raise SystemExit(f"--layouts: unknown layout {kind!r}; choose from {', '.join(LAYOUTS)}")
        ratios: dict[str, list[float]] = {a: [] for a in ARMS}
        for seed in range(args.seeds):
            scenario = layout(kind, seed, objective=args.objective, horizon_s=100_000.0)
            learner = PlanLearner(scenario.settings.learning)
            engine = Engine(build_world(scenario, terrain, check=False), learner,
                            settings=EngineSettings.from_scenario(scenario), seed=seed)
            ctx = engine.ctx
            nodes, banned = planning_targets(ctx)
            weights = learner.weights(ctx)
            cells, base = [], 0.0
            for arm, (repeats, kicks) in ARMS.items():
                team_plans._REPEATS, team_plans._KICKS = repeats, kicks
                t0 = time.perf_counter()
                plan = team_plans.candidate_plans(ctx.cost_m, nodes, list(ctx.uav_ids), ctx.speed_mps, weights=weights,
                                                  objective=args.objective, banned=banned, seed=seed)[0]
                wall = time.perf_counter() - t0
                value = team_plans.plan_value(plan, weights, args.objective)[0]
                base = base or value
                ratios[arm].append(value / base)
                cells.append(f"{value:9.1f} {value / base:5.3f} {wall:5.2f}s")
            print(f"{kind:<14} {seed:>4}  " + "  ".join(f"{c:>22}" for c in cells), flush=True)
        better = {a: sum(r < 1 - 1e-9 for r in v) for a, v in ratios.items()}
        print(f"{kind:<14} mean  " + "  ".join(f"{np.mean(v):>16.3f} ({better[a]}/{len(v)})" for a, v in ratios.items()),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
