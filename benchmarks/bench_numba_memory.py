"""What the compiled path's fixed memory is made of: numba, LLVM and the kernels, step by step (fresh processes).

The engine's compiled path (``engine/fast_forward.py`` + ``engine/fast_kernel.py``) is loaded only once a
run of the Q-learner (or ``hpcc``) makes ``AUTO_FAST_AFTER`` decisions, so a long run pays this cost and a
short one does not. Each child process measures its resident set (``/proc/self/statm``) after each step:

1. the engine and a world (what every run has);
2. ``import llvmlite.binding`` (the LLVM shared library) and 3. ``import numba``;
4. numba's typing and target contexts, which loading any compiled function needs, cached or not (numba
   refreshes the target context before it reads its disk cache: its lowering registries, ~300 modules);
5. the kernel modules (dispatchers only);
6. a ``colmas`` run on the plain loop (the policy's own modules, which every run of it loads);
7. the Q-learner's entry points (``run_kernel``, ``periodic_cycle``), by the same run compiled;
8. ``hpcc``'s (``hpcc_kernel.step``, ``run_hpcc``), by a compiled ``hpcc`` run.

It runs three ways: loading the on-disk cache (``cache=True``, as users run after the first time), compiling
into an empty cache, and compiling with ``NUMBA_OPT=0``.

    python benchmarks/bench_numba_memory.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_25targets_5uavs.geojson"

CHILD = r"""
import os, sys, time
def rss_mb():
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') / 2**20
prev = [rss_mb(), time.perf_counter()]
def mark(name):
    now, t = rss_mb(), time.perf_counter()
    print(f"{name}\t{now:.1f}\t{now - prev[0]:.1f}\t{t - prev[1]:.2f}\t{len(sys.modules)}")
    prev[:] = [now, t]
from colmas_app.engine.engine import Engine
from colmas_app.policies.qlearning import QLearningPolicy
from colmas_app.world.load import open_scenario
scenario, world = open_scenario(sys.argv[1])
mark("engine + world")
import llvmlite.binding
mark("import llvmlite.binding (LLVM)")
import numba
mark("import numba")
from numba.core.registry import cpu_target
cpu_target.typing_context.refresh()
cpu_target.target_context.refresh()
mark("typing + target contexts")
from colmas_app.engine import fast_kernel
mark("kernel modules (dispatchers)")
e = Engine(world, QLearningPolicy(scenario.settings.learning), seed=1)
e.fast_forward = False
e.run(2e3)
mark("a plain colmas run (the policy's modules)")
e.fast_forward = True
e.run(5e4)
assert e.compiled_decisions > 0
mark("Q-learner entry points (compiled run)")
from colmas_app.policies.baselines import HpccPolicy
h = Engine(world, HpccPolicy(), seed=1)
h.fast_forward = True
h.run(5e4)
assert h.compiled_decisions > 0
mark("hpcc entry points (hpcc run)")
"""


def measure(env: dict[str, str]) -> list[list[str]]:
    out = subprocess.run([sys.executable, "-c", CHILD, str(SCENARIO)], capture_output=True, text=True, env=env,
                         cwd=tempfile.gettempdir(), check=True)
    return [line.split("\t") for line in out.stdout.splitlines()]


def main() -> None:
    base = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (times are upper bounds when loaded)")
    with tempfile.TemporaryDirectory() as empty, tempfile.TemporaryDirectory() as empty_opt0:
        ways = {"cache loaded": base, "compiled": {**base, "NUMBA_CACHE_DIR": empty},
                "compiled, NUMBA_OPT=0": {**base, "NUMBA_CACHE_DIR": empty_opt0, "NUMBA_OPT": "0"}}
        measure({**base})  # warm: the on-disk cache is written if it was stale
        for way, env in ways.items():
            print(f"\n{way}:\n{'step':42s} {'RSS MB':>8s} {'+ MB':>7s} {'s':>6s} {'modules':>8s}")
            for name, rss, delta, secs, modules in measure(env):
                print(f"{name:42s} {float(rss):8.1f} {float(delta):+7.1f} {float(secs):6.2f} {modules:>8s}")


if __name__ == "__main__":
    main()
