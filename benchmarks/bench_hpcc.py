"""The ``hpcc`` baseline's speed on 8 UAVs × 60 targets in 4 far clusters (``layouts.py``): whole runs, old and new.

Three runs per seed, in this process on the same freshly built world, one after the other (compiled code warmed
up first): ``reference`` is the plain reading kept in ``tests/policies/hpcc_reference.py`` (masks rebuilt and
filtered per decision, as ``HpccPolicy`` was) on the engine's plain loop; ``plain`` is
:class:`colmas_app.policies.baselines.HpccPolicy` (one compiled call per decision) on the plain loop
(``fast_forward=False``); ``compiled`` is the same policy as a user runs it (the engine's default
``fast_forward="auto"``: the compiled loop ``fast_kernel.run_hpcc`` calls the policy's decision step). Prints
per seed each run's wall and CPU time (engine construction and run), decisions (and how many the compiled
loop made), the policy's own time per decision on the plain runs (inside ``choose``), the whole-run ratios
against the reference, and whether all three made the same visits at the same times.

    python benchmarks/bench_hpcc.py [--seeds 1] [--horizon 200000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

from layouts import layout  # noqa: E402

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.engine.space import EngineSettings  # noqa: E402
from colmas_app.policies.base import PatrolContext  # noqa: E402
from colmas_app.policies.baselines import HpccPolicy  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402
from tests.policies.hpcc_reference import ReferenceHpccPolicy  # noqa: E402


class Timed:
    """A policy whose ``choose`` is timed (the same thin wrapper around both versions)."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.name, self.choose_s = inner, inner.name, 0.0

    def reset(self, ctx: PatrolContext, seed: Any) -> None:
        self.inner.reset(ctx, seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        self.inner.world_changed(ctx)

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        t0 = time.process_time()
        out = self.inner.choose(uav, at, ctx)
        self.choose_s += time.process_time() - t0
        return str(out)


def run(policy: Any, seed: int, horizon_s: float, fast: bool | str) -> tuple[float, float, Timed | None, Engine]:
    world = build_world(layout("clusters", seed, horizon_s=horizon_s), default_terrain(), check=False)
    timed = Timed(policy) if fast is False else None  # the wrapper hides the compiled path's array form
    wall, cpu = time.perf_counter(), time.process_time()
    engine = Engine(world, timed or policy, settings=EngineSettings.for_space(world), seed=seed)
    engine.fast_forward = fast  # type: ignore[assignment]
    engine.run(horizon_s)
    return time.perf_counter() - wall, time.process_time() - cpu, timed, engine


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1, help="layouts 1..N (clusters, 8 UAVs, 60 targets)")
    parser.add_argument("--horizon", type=float, default=200_000.0, help="simulated seconds (default horizon)")
    args = parser.parse_args()
    run(HpccPolicy(), 1, 2_000.0, True)  # compile (or load the cached machine code) before timing
    print(f"{'seed':>4} {'version':<10} {'wall s':>7} {'cpu s':>7} {'decisions':>9} {'compiled':>9} {'choose µs':>9}"
          "  same visits")
    for seed in range(1, args.seeds + 1):
        results = {name: run(policy, seed, args.horizon, fast) for name, policy, fast in (
            ("reference", ReferenceHpccPolicy(), False), ("plain", HpccPolicy(), False),
            ("compiled", HpccPolicy(), "auto"))}
        same = results["reference"][3].visits == results["plain"][3].visits == results["compiled"][3].visits
        for name, (wall, cpu, timed, engine) in results.items():
            per = f"{1e6 * timed.choose_s / max(engine.decisions, 1):9.1f}" if timed is not None else f"{'':>9}"
            print(f"{seed:>4} {name:<10} {wall:>7.2f} {cpu:>7.2f} {engine.decisions:>9} {engine.compiled_decisions:>9}"
                  f" {per}  {same}")
        bw, bc = results["reference"][:2]
        for name in ("plain", "compiled"):
            w, c = results[name][:2]
            print(f"{seed:>4} {'ratio':<10} {bw / w:>7.2f} {bc / c:>7.2f}  (reference ÷ {name}, whole run)")


if __name__ == "__main__":
    main()
