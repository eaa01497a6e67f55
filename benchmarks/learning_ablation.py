"""Ablation of the ``planned`` learner: what the prior (a team plan) and the learned part (Q̃) each contribute.

Arms, all :class:`colmas_app.policies.plan_learner.PlanLearner` flown through the Engine (plus the
``colmas`` learner, the design the project had before, for reference):

* ``prior only``     ``learn=False``: the team plan flown as ``teams`` flies it (no trials of other plans either);
* ``learning only``  ``prior_weight=0``: no plan, h + Q̃ over the k nearest targets and a shared tour's next stop
  (h: the ``colmas`` idleness prior);
* ``both``           the default: the plan as prior, Q̃ (and, for unpaced teams, h + Q̃ over the open set)
  deciding where the plan's model does not hold; where fly-overs count (graphs), the plan itself is the best
  of the candidate plans flown and measured (:class:`~colmas_app.policies.team_learner.PlanTrials`);
* ``Q̃ frozen``       ``update=False``: as ``both`` with Q̃ kept at 0 (trials included), so what ``both`` gains beyond
  it is Q̃'s and what it gains over ``prior only`` is the trials';
* ``colmas``         the previous default learner (its own prior heuristic and Q̃, no plan).

Cases: generated layouts (:mod:`layouts`, ``--seeds`` each; ``moving``: targets drive random waypoints), the shipped ``moving_targets`` scenario
(targets move: the plan's tours go stale), the classic graph maps shipped in the package where flying
over a node is a visit (``--no-graphs`` to leave them out), and the changes of :mod:`bench_dynamics` at ``--at`` (a UAV lost, 5 targets added, a zone appears, on
25 / 5): the windowed average idleness at the end and the recovery time as it measures them (500 s windows). Prints each arm's
steady-state average and worst idleness ÷ the ``prior only`` arm's, and how many times the learned part
overrode the plan in the steady half (``skips``); then the changes; then the wall time to convergence on 25 / 5
and 200 / 20.

    python benchmarks/learning_ablation.py [--seeds 2] [--no-graphs] [--cases moving_targets,mixed]
    python benchmarks/bench_learning.py --ablation      (the same)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from layouts import layout  # noqa: E402

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.engine.space import EngineSettings, Space  # noqa: E402
from colmas_app.policies.base import Policy  # noqa: E402
from colmas_app.policies.plan_learner import PlanLearner  # noqa: E402
from colmas_app.policies.qlearning import QLearningPolicy  # noqa: E402
from colmas_app.scenario.model import LearningSettings  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world, open_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARMS: dict[str, Callable[[LearningSettings], Policy]] = {
    "prior only": lambda s: PlanLearner(replace(s, learner="planned"), learn=False),
    "learning only": lambda s: PlanLearner(replace(s, learner="planned"), prior_weight=0.0),
    "both": lambda s: PlanLearner(replace(s, learner="planned")),
    "Q̃ frozen": lambda s: PlanLearner(replace(s, learner="planned"), update=False),
    "colmas": lambda s: QLearningPolicy(replace(s, learner="colmas")),
}
LAYOUT_CASES = ("uniform_25x5", "clusters", "mixed", "wall", "moving")
GRAPH_CASES = (("DIAG_floor1", 4), ("DIAG_floor1", 2), ("map_a", 4), ("DIAG_labs", 4), ("map_islands", 8),
               ("cumberland", 8), ("map_corridor", 8), ("cumberland", 1), ("map_b", 4), ("grid", 4))
"""The classic maps of the ablation: where the closed form ranks plans wrongly (the trials), and where the
fly-over polish or the other objective's plan pays (cumberland ×1, map_b ×4, grid ×4)."""


def fly(space: Space, settings: EngineSettings, arm: str, seed: int, horizon_s: float) -> tuple[float, float, int]:
    """(steady average, steady worst idleness [s], skips in the steady half) of one run."""
    policy = ARMS[arm](settings.learning)
    engine = Engine(space, policy, settings=settings, seed=seed)
    engine.run(horizon_s)
    s = engine.ledger.summary(engine.time_s, steady_from_s=settings.warmup_fraction * engine.time_s).steady
    assert s is not None
    skips = getattr(policy, "skips_s", [])
    return s.average_idleness_s, s.worst_idleness_s, sum(t >= settings.warmup_fraction * horizon_s for t in skips)


def row(name: str, runs: dict[str, list[tuple[float, float, int]]]) -> str:
    base_avg = float(np.mean([r[0] for r in runs["prior only"]]))
    base_worst = float(np.mean([r[1] for r in runs["prior only"]]))
    cells = [f"{np.mean([r[0] for r in v]) / base_avg:.3f} / {np.mean([r[1] for r in v]) / base_worst:.2f}"
             f" ({sum(r[2] for r in v)})" for v in runs.values()]
    return f"| {name} | {base_avg:,.1f} | " + " | ".join(cells) + " |"


def static_cases(seeds: int, graphs: bool) -> list[tuple[str, list[Callable[[], tuple[Space, EngineSettings]]], float]]:
    """(name, one space maker per seed, horizon [s]) of every static case."""
    terrain = default_terrain()
    out = []
    for kind in LAYOUT_CASES:
        horizon_s = 6e4 if kind == "moving" else 1e5  # moving targets are stepped every dt_s
        makers = [lambda k=kind, s=s, h=horizon_s: _scenario_space(build_world(layout(k, s, horizon_s=h), terrain,
                                                                             check=False))
                  for s in range(seeds)]
        out.append((kind, makers, horizon_s))
    moving = ROOT / "scenarios" / "moving_targets.geojson"
    sc, _ = open_scenario(moving)
    out.append(("moving_targets", [lambda: _scenario_space(open_scenario(moving)[1])] * seeds,
                sc.settings.simulation.horizon_s))
    if graphs:
        from colmas_app.graphs.maps import load_map
        from colmas_app.graphs.space import graph_settings, graph_space

        for ref, n in GRAPH_CASES:
            graph = load_map(ref)
            gs = graph_settings(graph)
            out.append((f"{ref} ×{n}", [lambda g=graph, n=n, gs=gs: (graph_space(g, n, seed=0), gs)] * seeds,
                        gs.horizon_s))
    return out


def _scenario_space(space: Space) -> tuple[Space, EngineSettings]:
    return space, EngineSettings.for_space(space)


def changes(seeds: int, at_s: float, horizon_s: float, window_s: float) -> None:
    """The three changes of :mod:`bench_dynamics` (a UAV lost, 5 targets added, a zone appears; 25 / 5), measured
    as it measures them (windows of ``window_s`` centred on their time, sampled every 50 s)."""
    from bench_dynamics import recovery_s, situation, windowed

    terrain = default_terrain()
    print(f"\nA change at {at_s:,.0f} s (25 targets, 5 UAVs): windowed average idleness over the last quarter [s], "
          f"and recovery [s] (until the {window_s:,.0f} s centred window stays within 5 % of the best arm's figure)")
    print("| change | seed | " + " | ".join(ARMS) + " |\n|---|---:|" + "---:|" * len(ARMS))
    for name in ("lose a UAV", "add 5 targets", "zone appears"):
        for seed in range(seeds):
            sc = situation(name, seed, at_s, horizon_s)
            series = {}
            for arm in ARMS:
                space = build_world(sc, terrain, check=False)
                settings = EngineSettings.for_space(space)
                engine = Engine(space, ARMS[arm](settings.learning), settings=settings, seed=seed)
                samples = []
                for t in np.arange(50.0, horizon_s + 25.0, 50.0):
                    engine.run(float(t))
                    samples.append((float(t), engine.ledger.integral(float(t)), len(engine.space.target_ids)))
                series[arm] = windowed(samples, window_s, centred=True)
            after = {arm: float(v[v[:, 0] >= at_s + 0.75 * (horizon_s - at_s), 1].mean()) for arm, v in series.items()}
            best = min(after.values())
            cells = []
            for arm, v in series.items():
                rec = recovery_s(v, at_s, best)
                cells.append(f"{after[arm]:,.1f} ({'never' if not np.isfinite(rec) else f'{rec:,.0f}'})")
            print(f"| {name} | {seed} | " + " | ".join(cells) + " |", flush=True)


def convergence(horizon_s: float) -> None:
    """Wall time to convergence (``tracker.converged()``, checked every 1/200 of the horizon) of the
    default ``planned`` learner and of ``colmas`` on the shipped 25 / 5 scenario and on 200 targets / 20 UAVs."""
    from colmas_app.experiments.headless import run_headless

    terrain = default_terrain()
    cases: list[tuple[str, Callable[[], Space], float]] = [
        ("uniform 200 × 20", lambda: build_world(layout("uniform_200x20", 0, horizon_s=horizon_s), terrain,
                                                 check=False), horizon_s)]
    paper = ROOT / "scenarios" / "paper_25targets_5uavs.geojson"
    if paper.exists():
        sc, _ = open_scenario(paper)
        cases.insert(0, ("paper 25 / 5", lambda: open_scenario(paper)[1], sc.settings.simulation.horizon_s))
    print("\nWall time to convergence (simulated time in brackets; 'no' = not converged within the horizon)")
    print("| case | planned | colmas |\n|---|---:|---:|")
    for name, make, horizon in cases:
        cells = []
        for arm in ("both", "colmas"):
            space = make()
            settings = EngineSettings.for_space(space)
            r = run_headless(space, ARMS[arm](settings.learning), strategy=arm, settings=settings,
                             sim_time_s=horizon, until_converged=True, seed=0, evaluate_plan=False)
            cells.append(f"{r.wall_s:.2f} s ({r.engine.time_s:,.0f} s){'' if r.converged else ' no'}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--no-graphs", action="store_true")
    ap.add_argument("--cases", default="", help="comma-separated case names to run (default: all)")
    ap.add_argument("--no-dynamics", action="store_true", help="leave out the changes and the convergence times")
    ap.add_argument("--at", type=float, default=40_000.0)
    ap.add_argument("--horizon", type=float, default=120_000.0)
    ap.add_argument("--window", type=float, default=500.0)
    args = ap.parse_args(argv)
    print("Each cell: steady average ÷ prior only / steady worst ÷ prior only (skips of the plan in the steady half)")
    print("| case | prior only avg [s] | " + " | ".join(ARMS) + " |\n|---|---:|" + "---:|" * len(ARMS))
    chosen = set(filter(None, args.cases.split(",")))
    for name, makers, horizon in static_cases(args.seeds, not args.no_graphs):
        if chosen and name not in chosen:
            continue
        runs: dict[str, list[tuple[float, float, int]]] = {arm: [] for arm in ARMS}
        for seed, make in enumerate(makers):
            for arm in ARMS:
                space, settings = make()
                runs[arm].append(fly(space, settings, arm, seed, horizon))
        print(row(name, runs), flush=True)
    if not args.no_dynamics:
        changes(args.seeds, args.at, args.horizon, args.window)
        convergence(1e5)


if __name__ == "__main__":
    main()
