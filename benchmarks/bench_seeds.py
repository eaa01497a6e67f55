"""Per-seed figures on one generated layout, and the noise floor of a few-seed comparison.

``bench_report`` prints each strategy's mean over its seeds. Where the strategies are equal within the
seeds' luck, that mean does not tell them apart. The moving layout under ``worst`` is such a case: the
steady worst gap of one plan depends on where the targets are when it is boarded. This script runs
each strategy on every seed, the layout's seed and the engine's alike, as ``bench_report`` does, and
prints:

* the steady average and worst idleness per seed, with whether the run converged;
* the means over all seeds;
* for each set of ``--set-size`` consecutive seeds, the first strategy ÷ the best of the others on the
  objective;
* with ``--noise STRATEGY``, that strategy again with the engine seed + ``--noise-offset`` (other motion
  draws on the same layouts), and per set its ratio to itself: what a few-seed comparison reads
  between two equal strategies.

Run::

    python benchmarks/bench_seeds.py --layout moving --objective worst --seeds 31 \\
        --strategies qlearning,partition,partition_time,teams_learned --noise partition_time
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.engine.space import EngineSettings  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402

FIGURE = {"average": "average_idleness_s", "worst": "worst_idleness_s"}
"""The objective's steady figure (``weighted`` is ``bench_report``'s: it needs the priorities in force)."""


def fly(kind: str, seed: int, objective: str, strategy: str, horizon_s: float,
        engine_seed: int) -> tuple[float, float, float, bool]:
    """One run as ``bench_report`` makes it: (average, worst, objective's figure [s], converged)."""
    from layouts import layout

    scenario = layout(kind, seed, objective=objective, horizon_s=horizon_s)
    settings = EngineSettings.from_scenario(scenario)
    engine = Engine(build_world(scenario, default_terrain()), make_policy(strategy, settings.learning),
                    settings=settings, seed=engine_seed)
    engine.run(horizon_s)
    steady = engine.ledger.summary(engine.time_s, steady_from_s=0.5 * engine.time_s).steady
    assert steady is not None
    return (steady.average_idleness_s, steady.worst_idleness_s, float(getattr(steady, FIGURE[objective])),
            engine.converged())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layout", default="moving", help="a benchmarks/layouts.py kind (default moving)")
    p.add_argument("--objective", default="worst", choices=tuple(FIGURE))
    p.add_argument("--seeds", type=int, default=9)
    p.add_argument("--seed-base", type=int, default=0)
    p.add_argument("--strategies", default="qlearning,partition,partition_time,teams_learned",
                   help="comma-separated; the first is held against the best of the others")
    p.add_argument("--set-size", type=int, default=3)
    p.add_argument("--noise", default="", help="a strategy run again on other motion draws, against itself")
    p.add_argument("--noise-offset", type=int, default=1000)
    p.add_argument("--horizon-s", type=float, default=100_000.0)
    a = p.parse_args(argv)
    strategies = [s for s in a.strategies.split(",") if s]
    if len(strategies) < 2:
        p.error("--strategies needs the strategy to judge and at least one other")
    if a.noise and a.noise not in strategies:
        p.error(f"--noise {a.noise}: add it to --strategies too (it is held against its own runs)")
    seeds = list(range(a.seed_base, a.seed_base + a.seeds))
    runs = [(s, s, 0) for s in strategies] + ([(f"{a.noise}@+{a.noise_offset}", a.noise, a.noise_offset)]
                                                if a.noise else [])
    value: dict[str, dict[int, float]] = {}
    start = time.perf_counter()
    print(f"{a.layout} ({a.objective}), seeds {seeds[0]}-{seeds[-1]}, horizon {a.horizon_s:,.0f} s, steady = second half")
    print(f"{'strategy':<24} {'seed':>4} {'average [s]':>12} {'worst [s]':>10}  converged")
    for name, strategy, offset in runs:
        value[name] = {}
        for seed in seeds:
            avg, worst, figure, converged = fly(a.layout, seed, a.objective, strategy, a.horizon_s, seed + offset)
            value[name][seed] = figure
            print(f"{name:<24} {seed:>4} {avg:>12.2f} {worst:>10.1f}  {converged}", flush=True)
    print(f"\nmeans over {len(seeds)} seeds ({a.objective}):")
    for name in value:
        print(f"  {name:<24} {sum(value[name].values()) / len(seeds):10.2f} s")
    judged, others = strategies[0], strategies[1:]
    print(f"\nper set of {a.set_size} seeds: {judged} ÷ the best of {', '.join(others)}"
          + (f"; {a.noise} on other motion draws ÷ itself" if a.noise else ""))
    for k in range(0, len(seeds) - a.set_size + 1, a.set_size):
        group = seeds[k:k + a.set_size]

        def mean(name: str, group: list[int] = group) -> float:
            return sum(value[name][s] for s in group) / len(group)

        best = min(others, key=mean)
        line = f"  seeds {group[0]}-{group[-1]}: {mean(judged) / mean(best):.3f} × {best}"
        if a.noise:
            line += f";  noise {mean(runs[-1][0]) / mean(a.noise):.3f}"
        print(line)
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
