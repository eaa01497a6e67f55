"""Benchmark preference learning: recovery error and wall time on generated 25-target / 5-UAV layouts.

For each profile (idleness-only, danger-averse, priority-heavy) and each fit method, the expert is the
weighted planner's solution under the profile on layout A; weights are learned from it alone, then
planned on A and on two unseen layouts B, C. Prints the learning wall and CPU time (the CPU is shared:
wall time may be inflated, CPU time is not), and per layout the objective gap and the largest feature
error against the profile's own optimum (goal: both ≤ 10 %), the angle between the learned and the
true weight vectors, and whether the default plan ranks no
better than the expert under the learned weights. Finally the paper's 25 / 5 scenario if present.

    python benchmarks/bench_preferences.py [--targets 25] [--uavs 5] [--seeds 4,5,6] [--methods mmp,maxmargin]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from colmas_app.preferences.candidates import PreferenceContext
from colmas_app.preferences.irl import describe
from colmas_app.preferences.layouts import random_layout
from colmas_app.preferences.recovery import PROFILES, profile_weights, recover
from colmas_app.world.load import build_world, open_scenario

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper_25targets_5uavs.geojson"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=25)
    ap.add_argument("--uavs", type=int, default=5)
    ap.add_argument("--seeds", default="4,5,6", help="layout seeds: the first is A (learning), the rest transfer")
    ap.add_argument("--methods", default="mmp,maxmargin")
    ap.add_argument("--profiles", default=",".join(PROFILES))
    args = ap.parse_args()
    t0 = time.perf_counter()
    ctxs = [PreferenceContext(build_world(random_layout(int(s), targets=args.targets, uavs=args.uavs)))
            for s in args.seeds.split(",")]
    print(f"{len(ctxs)} layouts of {args.targets} targets / {args.uavs} UAVs (legs planned) in "
          f"{time.perf_counter() - t0:.1f} s")
    for method in args.methods.split(","):
        worst_gap = worst_feat = 0.0
        for name in args.profiles.split(","):
            w = profile_weights(PROFILES[name])
            c0 = time.process_time()
            result, judged = recover(ctxs[0], ctxs[1:], w, method=method)  # type: ignore[arg-type]
            cpu = time.process_time() - c0
            kept = {k: v for k, v in describe(result.weights).items() if v >= 0.01}
            cosine = float(w @ result.weights / (np.linalg.norm(w) * np.linalg.norm(result.weights)))
            print(f"\n[{method}] {name}: learned in {result.wall_s:.1f} s wall, {result.cpu_s:.1f} s CPU "
                  f"({len(result.candidates)} candidates, {result.iterations} round(s)); learn + judge CPU {cpu:.1f} s; "
                  f"margin {result.margin:+.4f}")
            print(f"  weights: {kept}; angle to the true weights {np.degrees(np.arccos(min(1.0, cosine))):.0f}° "
                  "(weights are identified only up to the set that makes the expert optimal)")
            for j in judged:
                worst_gap, worst_feat = max(worst_gap, j.objective_gap), max(worst_feat, j.feature_error)
                print(f"  {j.scenario:<40} objective gap {100 * j.objective_gap:+6.2f} %   feature error "
                      f"{100 * j.feature_error:5.2f} %   expert ranked ≥ default: {'yes' if j.expert_first else 'no'}")
        print(f"[{method}] worst objective gap {100 * worst_gap:.2f} %, worst feature error {100 * worst_feat:.2f} %")
    if PAPER.is_file():
        _scenario, world = open_scenario(PAPER)
        ctx = PreferenceContext(world)
        w = profile_weights(PROFILES["idleness-only"])
        c0 = time.process_time()
        result, judged = recover(ctx, [], w)
        print(f"\npaper 25 / 5 scenario, idleness-only expert: learned in {result.wall_s:.1f} s wall, "
              f"{result.cpu_s:.1f} s CPU ({time.process_time() - c0:.1f} s with judging); objective gap "
              f"{100 * judged[0].objective_gap:+.2f} %")


if __name__ == "__main__":
    main()
