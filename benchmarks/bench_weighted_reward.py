"""Benchmark the learner under the preferences: does it avoid danger when the preferences say so?

On generated layouts, targets on a ring around a danger zone (shortcuts across the ring enter it,
:func:`colmas_app.preferences.layouts.ring_layout`) or danger zones across a random scatter
(:func:`~colmas_app.preferences.layouts.random_layout`), the ``qlearning`` strategy runs headless twice
per layout seed and run seed (``--runs``), once under the default weights (the ``colmas`` reward) and once under danger-averse
weights (the ``weighted`` reward, chosen because the preferences are not the defaults; the default
``planned`` learner also takes the weighted planner's plan as its prior, ``--learner colmas`` has the
reward alone). Printed per
run, over the run's second half: time inside danger zones per hour (every leg flown between two
visits, its length inside danger zones from the leg table at the UAV's speed) and the average
idleness per target; then the means over all runs. Wall times are on a shared CPU.

    python benchmarks/bench_weighted_reward.py [--layout random|ring] [--danger-weight 4] [--seeds 12,...,17]
                                               [--runs 1] [--targets 12] [--uavs 3] [--sim-s 400000]
                                               [--learner planned|colmas|paper]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from colmas_app.evaluation.features import LegTable, flown_danger_s_per_h
from colmas_app.experiments.headless import run_headless
from colmas_app.policies.registry import make_policy
from colmas_app.preferences.layouts import random_layout, ring_layout
from colmas_app.scenario.model import PreferenceSettings, Scenario
from colmas_app.world.load import build_world


def measure(scenario: Scenario, sim_s: float, seed: int, learner: str) -> tuple[float, float, str, float]:
    """(danger s/h, average idleness per target [s], reward name, wall [s]) of one headless run."""
    world = build_world(scenario)
    t0 = time.perf_counter()
    learning = replace(scenario.settings.learning, learner=learner)
    result = run_headless(world, make_policy("qlearning", learning), strategy="qlearning",
                          sim_time_s=sim_s, seed=seed, evaluate_plan=False)
    wall = time.perf_counter() - t0
    e = result.engine
    danger = flown_danger_s_per_h(e.visits, LegTable(world), e.settings.warmup_fraction * e.time_s, e.time_s)
    return danger, result.online.average_idleness_s, e.settings.reward_name, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="12,13,14,15,16,17", help="layout seeds (each also the run's seed)")
    ap.add_argument("--targets", type=int, default=12)
    ap.add_argument("--uavs", type=int, default=3)
    ap.add_argument("--sim-s", type=float, default=400_000.0)
    ap.add_argument("--runs", type=int, default=1,
                    help="learner runs per layout (run seeds: the layout seed + 1000·k, k = 0 … runs − 1)")
    ap.add_argument("--layout", choices=("ring", "random"), default="random",
                    help="ring: targets around one danger zone; random: danger zones across a random scatter")
    ap.add_argument("--danger-weight", type=float, default=4.0,
                    help="danger_time weight next to average_idleness 1 (4: the recovery tests' danger-averse profile)")
    ap.add_argument("--learner", choices=("planned", "colmas", "paper"), default="planned",
                    help="learning.learner (planned, the default: the weighted planner's plan as the prior)")
    args = ap.parse_args()
    averse = PreferenceSettings(average_idleness=1.0, danger_time=args.danger_weight)
    rows: dict[str, list[tuple[float, float]]] = {"default": [], "danger-averse": []}
    for s in (int(x) for x in args.seeds.split(",")):
        base = (ring_layout(s, targets=args.targets, uavs=args.uavs) if args.layout == "ring"
                else random_layout(s, targets=args.targets, uavs=args.uavs, danger_zones=2))
        for run_seed in (s + 1000 * k for k in range(args.runs)):
            for name, prefs in (("default", PreferenceSettings()), ("danger-averse", averse)):
                scenario = base.with_settings(replace(base.settings, preferences=prefs))
                danger, idle, reward, wall = measure(scenario, args.sim_s, run_seed, args.learner)
                rows[name].append((danger, idle))
                print(f"layout {s:3d} run seed {run_seed:5d}  {name:13s} reward {reward:8s}  danger {danger:8.1f} s/h  "
                      f"average idleness {idle:8.1f} s  ({wall:.1f} s wall)", flush=True)
    for name, r in rows.items():
        a = np.array(r)
        print(f"mean over {len(r)} runs  {name:13s}  danger {a[:, 0].mean():8.1f} s/h  "
              f"average idleness {a[:, 1].mean():8.1f} s")


if __name__ == "__main__":
    main()
