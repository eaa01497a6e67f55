"""Throughput of ``colmas sweep``: cells per minute serially, on a LocalCluster of 1 and of 2 workers.

The study (written to a temporary folder): two shipped patrolling_sim maps and two random maps made
here (20 nodes in a 100 m square, 3 nearest neighbours + a spanning tree, SimPatrol XML, seeded), x
cyclic / partition / qlearning x team sizes 2 and 4 x ``--seeds`` seeds (default 2: 48 cells). Each
mode starts from an empty results folder, and its wall time includes starting the cluster and the
workers' imports, as a user would see it. The speed-up goal is >= 1.8 x at 2 workers on 2 cores.

    python benchmarks/bench_sweep.py [--seeds 2] [--horizon 8000] [--modes serial,1,2]

"overall" counts from the call to the last row (cluster start included); "first-to-last row" is the
rate once the workers run. "CPU cores" is the cells' CPU time over the first-to-last span: on an idle
machine it approaches the worker count; far below it, the speed-up is limited by other load, not by dask.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import distance_matrix

from colmas_app.experiments.study import read_study
from colmas_app.experiments.sweep import ResultStore, run_study


def random_map(path: Path, n: int, seed: int) -> None:
    """A connected random planar-ish patrol graph as SimPatrol XML."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 100.0, size=(n, 2))
    d = distance_matrix(xy, xy)
    pairs = {tuple(sorted((i, int(j)))) for i in range(n) for j in np.argsort(d[i])[1:4]}
    tree = minimum_spanning_tree(d).tocoo()
    pairs |= {tuple(sorted((int(i), int(j)))) for i, j in zip(tree.row, tree.col, strict=True)}
    nodes = "".join(f'  <node id="v{i}" label="v{i}"/>\n' for i in range(n))
    edges = "".join(f'  <edge id="e{k}" source="v{i}" target="v{j}" oriented="false" length="{d[i, j]:.3f}"/>\n'
                    for k, (i, j) in enumerate(sorted(pairs)))
    path.write_text(f'<graph label="{path.stem}">\n{nodes}{edges}</graph>\n')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--horizon", type=float, default=8000.0, help="simulated seconds per cell")
    ap.add_argument("--modes", default="serial,1,2", help="comma-separated: serial and/or worker counts")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        root = Path(tmp)
        for k in range(2):
            random_map(root / f"random_{k}.xml", 20, seed=100 + k)
        (root / "study.toml").write_text(
            'name = "bench"\nscenarios = ["1r5", "grid", "random_*.xml"]\n'
            'strategies = ["cyclic", "partition", "qlearning"]\n'
            f"seeds = {args.seeds}\nuavs = [2, 4]\nhorizon_s = {args.horizon}\n")
        study = read_study(root / "study.toml")
        print(f"study: {len(study.cells)} cells (4 maps x 3 strategies x 2 team sizes x {args.seeds} seeds), "
              f"horizon {args.horizon:g} s; {os.cpu_count()} CPU(s), load average "
              f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} (the CPU is shared: figures may be depressed)")
        rates: dict[str, float] = {}
        steady_rates: dict[str, float] = {}
        for mode in args.modes.split(","):
            workers = 0 if mode == "serial" else int(mode)
            out = root / f"results_{mode}"
            stamps: list[float] = []
            t0 = time.perf_counter()
            summary = run_study(study, out, workers=workers, on_row=lambda _row, s=stamps: s.append(time.perf_counter()))
            wall = time.perf_counter() - t0
            steady = 60.0 * (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else float("nan")
            span = stamps[-1] - stamps[0] if len(stamps) > 1 else float("nan")
            start = stamps[0] - t0 if stamps else float("nan")
            done = ResultStore(out).rows()
            cell_s = [r["cell_wall_s"] for r in done]
            cpu_s = [r["cell_cpu_s"] for r in done]
            rates[mode] = 60.0 * summary.ok / wall
            steady_rates[mode] = steady
            label = "serial (no dask)" if workers == 0 else f"LocalCluster, {workers} worker(s)"
            print(f"{label:<26} {summary.ok:3d} ok {summary.failed:2d} failed  {wall:7.1f} s wall  "
                  f"{rates[mode]:7.1f} cells/min overall, {steady:7.1f} first-to-last row "
                  f"(first row after {start:.1f} s; median cell {statistics.median(cell_s):.2f} s wall, "
                  f"{statistics.median(cpu_s):.2f} s CPU; the cells got {sum(cpu_s) / span:.2f} CPU cores on average)")
        for name, table in (("overall", rates), ("first-to-last row", steady_rates)):
            if "2" in table and ("1" in table or "serial" in table):
                ref = "1" if "1" in table else "serial"
                print(f"speed-up at 2 workers, {name}: {table['2'] / table[ref]:.2f} x over "
                      f"{'1 worker' if ref == '1' else 'serial'} (goal >= 1.8 x)"
                      + (f", {table['2'] / table['serial']:.2f} x over serial" if ref == "1" and "serial" in table
                         else ""))
        print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
