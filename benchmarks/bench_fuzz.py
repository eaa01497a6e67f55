"""Fuzz the reader, validation and a short run with many mutated scenarios; print counts by outcome.

Draws mutants from the strategy of ``tests/scenario/fuzzing.py`` (the one the test suite runs 2 000 of,
derandomized) with a seeded random source, so a run is reproducible, and applies its oracle: each mutant
must be refused with ScenarioError or validate, run a short while and serialise. Any other
exception is counted by type with the first examples shown (and the mutant saved with ``--keep``).

    python benchmarks/bench_fuzz.py [--cases 20000] [--seed 0] [--run-s 400] [--keep DIR]

``--run-s`` is the simulated time of each accepted mutant's run: 400 s (the test suite's, which passes both
timed events) keeps 20 000 cases near a quarter of an hour on a shared machine; 2 000 s is 4-5x slower.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    from hypothesis.errors import HypothesisException

    from tests.scenario.fuzzing import check, mutants

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--run-s", type=float, default=400.0, help="simulated seconds of each accepted mutant's run")
    ap.add_argument("--keep", help="folder to save mutants that failed the oracle")
    args = ap.parse_args()
    rnd = random.Random(args.seed)
    outcomes: Counter[str] = Counter()
    examples: dict[str, str] = {}
    slowest = (0.0, b"")
    t0 = time.perf_counter()
    strategy = mutants()
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.cases):
            try:
                data = _draw(strategy, rnd)
            except HypothesisException:
                outcomes["(draw failed)"] += 1
                continue
            t = time.perf_counter()
            try:
                outcomes[check(data, folder, run_s=args.run_s)] += 1
            except Exception as exc:  # noqa: BLE001 - counting every kind of failure is the point
                name = f"BUG {type(exc).__name__}"
                outcomes[name] += 1
                examples.setdefault(name, "".join(traceback.format_exception(exc)[-3:]).strip())
                if args.keep:
                    Path(args.keep).mkdir(parents=True, exist_ok=True)
                    (Path(args.keep) / f"{k}.geojson").write_bytes(data)
            dt = time.perf_counter() - t
            slowest = max(slowest, (dt, data))
            if (k + 1) % 2000 == 0:
                print(f"  {k + 1:,} cases, {time.perf_counter() - t0:,.0f} s: {dict(outcomes)}", file=sys.stderr,
                      flush=True)
    wall = time.perf_counter() - t0
    print(f"{args.cases:,} mutants in {wall:,.1f} s ({wall / args.cases * 1000:.1f} ms each; slowest "
          f"{slowest[0]:.2f} s), seed {args.seed}, runs of {args.run_s:g} simulated s")
    for name, n in outcomes.most_common():
        print(f"  {name:<28} {n:>7,}  {100 * n / args.cases:5.1f} %")
    for name, text in examples.items():
        print(f"\n{name}, first example:\n{text}")


def _draw(strategy, rnd: random.Random) -> bytes:  # type: ignore[no-untyped-def]
    """One example from a hypothesis strategy, driven by ``rnd`` (hypothesis' own ``example()`` is for
    interactive use only and not seedable)."""
    from hypothesis.internal.conjecture.data import ConjectureData

    data = ConjectureData(prefix=b"", random=rnd, max_choices=10_000)
    return data.draw(strategy)


if __name__ == "__main__":
    main()
