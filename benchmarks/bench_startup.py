"""Start-up and memory of the ``colmas`` command, measured as a user runs it (fresh processes).

For ``colmas --help``, ``colmas validate`` and ``colmas run`` on the 5-UAV / 25-target scenario for
2·10⁵ simulated s it prints the wall time and the CPU time (user + system) of the process (medians of
``--repeat`` runs) and the share of the wall time spent importing modules (``python -X importtime``,
top-level imports summed). On a loaded machine the CPU time is the steadier figure. The children
run as a user's Python does, with bytecode caching on (``PYTHONDONTWRITEBYTECODE`` is dropped for
them, and one warm-up run writes the caches first): without it every start compiles every module.
``--learner`` runs the scenario with that learner (default: its ``learning.learner`` as shipped).

Then, for each of the two learners (``planned``: pure Python; ``colmas``: the engine's compiled numba path
takes over after ``AUTO_FAST_AFTER`` decisions), it prints the peak memory (max RSS) of the same run for
2·10⁵ s and for 2·10⁷ s, and their ratio. The long ``colmas`` run loads numba and LLVM, which the short
one never does: that fixed cost (~125 MB, broken down in ``docs/memory.md``) is most of its ratio.

Goals on a 2-core machine: ``--help`` ≤ 0.3 s, the 2·10⁵ s run ≤ 1.0 s in all, memory at 2·10⁷ s ≤ 1.2 ×
memory at 2·10⁵ s. On a shared machine the wall times are upper bounds: the load average is printed.

    python benchmarks/bench_startup.py [--repeat 3] [--long-s 2e7] [--learner planned|colmas]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_25targets_5uavs.geojson"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "colmas_app.cli", *args]


def run_once(argv: list[str], *, importtime: bool = False) -> tuple[float, float, int, float]:
    """(wall [s], import time [s], peak RSS [KB], CPU time [s]) of one fresh process (run outside the source tree, so
    ``PYTHONPATH`` decides which checkout is measured)."""
    cmd = [argv[0], "-X", "importtime", *argv[1:]] if importtime else argv
    t0 = time.perf_counter()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            cwd=tempfile.gettempdir(), env=env)
    _stderr = proc.stderr.read() if proc.stderr is not None else ""
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}):\n{_stderr}")
    imports_us = 0
    for line in _stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| ( *)(\S+)", line)
        if m and not m.group(2):  # a top-level import: its cumulative time holds its children
            imports_us += int(m.group(1))
    return wall, imports_us / 1e6, int(usage.ru_maxrss), usage.ru_utime + usage.ru_stime


def with_learner(tmp: str, learner: str | None) -> Path:
    """The scenario as shipped (None), or a copy of it in ``tmp`` run with ``learner``."""
    if learner is None:
        return SCENARIO
    data = json.loads(SCENARIO.read_text())
    data["colmas"]["learning"]["learner"] = learner
    path = Path(tmp) / f"{SCENARIO.stem}_{learner}.geojson"
    path.write_text(json.dumps(data))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--short-s", type=float, default=2e5)
    ap.add_argument("--long-s", type=float, default=2e7)
    ap.add_argument("--learner", choices=("planned", "colmas"),
                    help="the learner of the timed run (default: the scenario's as shipped)")
    args = ap.parse_args()
    shipped = json.loads(SCENARIO.read_text())["colmas"]["learning"]["learner"]
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "solution.geojson")

        def run(scenario: Path, sim_s: float) -> list[str]:
            return _cli("run", str(scenario), "-o", out, "--sim-time", str(sim_s), "--json")

        scenario = with_learner(tmp, args.learner)
        commands = {
            "colmas --help": _cli("--help"),
            "colmas validate (5×25)": _cli("validate", str(scenario)),
            f"colmas run (5×25, {args.short_s:.0e} s)": run(scenario, args.short_s),
        }
        import colmas_app

        print(f"measuring {Path(colmas_app.__file__).parent}; learner {args.learner or shipped}"
              f"{'' if args.learner else ' (as shipped)'}")
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (figures are upper bounds when loaded)")
        print(f"{'command':34s} {'wall s':>8s} {'cpu s':>7s} {'imports s':>10s} {'import share':>13s}")
        for name, argv in commands.items():
            run_once(argv)  # warm-up: bytecode caches written, files in the page cache
            runs = [run_once(argv) for _ in range(args.repeat)]
            imports = run_once(argv, importtime=True)[1]
            wall = statistics.median(r[0] for r in runs)
            cpu = statistics.median(r[3] for r in runs)
            print(f"{name:34s} {wall:8.2f} {cpu:7.2f} {imports:10.2f} {min(1.0, imports / wall):12.0%}")
        for learner in ("planned", "colmas"):
            scenario = with_learner(tmp, learner)
            short = run_once(run(scenario, args.short_s))
            long = run_once(run(scenario, args.long_s))
            print(f"peak memory, {learner:7s}{' (shipped)' if learner == shipped else '':10s}: {short[2] / 1024:.0f} MB "
                  f"at {args.short_s:.0e} s, {long[2] / 1024:.0f} MB at {args.long_s:.0e} s ({long[0]:.1f} s wall): "
                  f"ratio {long[2] / short[2]:.2f} (goal ≤ 1.2)")


if __name__ == "__main__":
    main()
