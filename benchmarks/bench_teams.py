"""Ablation of the ``teams`` planner and the ``teams_learned`` trials: what each part contributes.

Arms (each flown through the Engine on generated layouts, :mod:`layouts`, several seeds):

* ``cut only``        the prior without search: the global tour cut and UAVs dealt, best group count;
* ``planner``         ``teams``: cut, deal and local search (target moves, re-deal, tours re-solved);
* ``trials only``     ``teams_learned`` over plans cut and dealt (no local search): learning by trial;
* ``planner+trials``  ``teams_learned``: the planner's best three plans tried in flight.

Prints the steady-state objective (last half of the run) of each arm ÷ the ``planner`` arm's, per layout,
mean over seeds, and the wall time of a run.

    python benchmarks/bench_teams.py [--seeds 3] [--horizon 100000] [--objective average] [--layouts a,b]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from layouts import LAYOUTS, layout  # noqa: E402

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.evaluation.objectives import run_objective  # noqa: E402
from colmas_app.policies.base import Policy  # noqa: E402
from colmas_app.policies.team_learner import TeamLearner  # noqa: E402
from colmas_app.policies.team_policy import TeamPolicy  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402

ARMS: dict[str, Callable[[str, dict[str, float]], Policy]] = {
    "cut only": lambda o, p: TeamPolicy(o, p, polish=False),
    "planner": lambda o, p: TeamPolicy(o, p),
    "trials only": lambda o, p: TeamLearner(o, p, polish=False),
    "planner+trials": lambda o, p: TeamLearner(o, p),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--horizon", type=float, default=100_000.0)
    ap.add_argument("--objective", default="average")
    ap.add_argument("--layouts", default=",".join(k for k in LAYOUTS if k != "uniform_200x20"))
    args = ap.parse_args()
    terrain = default_terrain()
    print(f"objective {args.objective}; steady state = last half of {args.horizon:,.0f} s; ratio to 'planner'")
    print("| layout | " + " | ".join(ARMS) + " | wall per run [s] (planner, planner+trials) |")
    print("|---|" + "---:|" * (len(ARMS) + 1))
    for kind in args.layouts.split(","):
        values: dict[str, list[float]] = {a: [] for a in ARMS}
        walls: dict[str, list[float]] = {a: [] for a in ARMS}
        for seed in range(args.seeds):
            sc = layout(kind, seed, objective=args.objective, horizon_s=args.horizon)
            priority = {t.id: t.priority for t in sc.targets}
            for arm, make in ARMS.items():
                t0 = time.perf_counter()
                engine = Engine(build_world(sc, terrain, check=False), make(args.objective, priority), seed=seed)
                engine.run(args.horizon)
                walls[arm].append(time.perf_counter() - t0)
                s = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
                assert s is not None
                values[arm].append(run_objective(s, args.objective, priority))
        ref = np.array(values["planner"])
        cells = [f"{float(np.mean(np.array(values[a]) / ref)):.3f}" for a in ARMS]
        print(f"| {kind} | " + " | ".join(cells) +
              f" | {np.mean(walls['planner']):.1f}, {np.mean(walls['planner+trials']):.1f} |", flush=True)


if __name__ == "__main__":
    main()
