"""Random classic-style patrol maps the project never saw, written as patrolling_sim ``.graph`` files.

Four kinds, one map each per seed (deterministic under it), node positions and edge lengths in metres:

* ``rand_geo40``       40 random points, each joined to its 3 nearest, plus a minimum spanning tree (connected);
* ``rand_clusters36``  four far clusters of 9 points (σ = 50 m, ~800 m apart), 2 nearest each plus the spanning
  tree: long bridges between dense patches;
* ``rand_tree30``      a random tree on 30 points (the minimum spanning tree alone: every tour doubles back);
* ``rand_holes39``     a 7 × 7 grid (100 m spacing) with 10 nodes removed at random, kept connected.

    python benchmarks/random_maps.py DIR [--seed 2026]
    python benchmarks/bench_report.py --seeds 3 --no-layouts --no-scenarios --maps DIR

The files go to ``DIR/patrolling_sim/`` (the folder layout ``bench_report --maps`` reads).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import networkx as nx
import numpy as np

__all__ = ["KINDS", "random_map", "write_graph", "write_maps"]

KINDS = ("rand_geo40", "rand_clusters36", "rand_tree30", "rand_holes39")


def _distances(pos: np.ndarray) -> np.ndarray:
    return np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))


def _spanning(pos: np.ndarray) -> list[tuple[int, int]]:
    d = _distances(pos)
    full = nx.Graph()
    full.add_weighted_edges_from((i, j, d[i, j]) for i in range(len(pos)) for j in range(i + 1, len(pos)))
    return [(int(a), int(b)) for a, b in nx.minimum_spanning_edges(full, data=False)]


def _nearest(pos: np.ndarray, k: int) -> list[tuple[int, int]]:
    d = _distances(pos)
    edges = {tuple(sorted((i, int(j)))) for i in range(len(pos)) for j in np.argsort(d[i])[1:k + 1]}
    edges |= {tuple(sorted(e)) for e in _spanning(pos)}
    return sorted((int(a), int(b)) for a, b in edges)


def random_map(kind: str, seed: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(node positions (N, 2) [m], undirected edges) of one map; the graph is connected."""
    rng = np.random.default_rng([seed, KINDS.index(kind)] if kind in KINDS else seed)
    if kind == "rand_geo40":
        pos = rng.uniform(0, 600, (40, 2))
        return pos, _nearest(pos, 3)
    if kind == "rand_clusters36":
        centres = np.array([[100, 100], [900, 150], [150, 850], [850, 900]], dtype=float)
        pos = np.clip(np.concatenate([c + rng.normal(0, 50, (9, 2)) for c in centres]), 0, 999)
        return pos, _nearest(pos, 2)
    if kind == "rand_tree30":
        pos = rng.uniform(0, 800, (30, 2))
        return pos, _spanning(pos)
    if kind == "rand_holes39":
        side = 7
        grid = nx.grid_2d_graph(side, side)
        while grid.number_of_nodes() > side * side - 10:
            nodes = sorted(grid.nodes())
            v = nodes[int(rng.integers(len(nodes)))]
            rest = grid.copy()
            rest.remove_node(v)
            if nx.is_connected(rest):
                grid = rest
        nodes = sorted(grid.nodes())
        index = {v: i for i, v in enumerate(nodes)}
        pos = np.array([[100.0 * a + 50.0, 100.0 * b + 50.0] for a, b in nodes])
        return pos, sorted((min(index[a], index[b]), max(index[a], index[b])) for a, b in grid.edges())
    raise ValueError(f"unknown map kind {kind!r}: choose one of {', '.join(KINDS)}")


def write_graph(path: Path, pos: np.ndarray, edges: list[tuple[int, int]]) -> None:
    """A patrolling_sim ``.graph`` file: resolution 1 m / pixel, each edge both ways at its rounded length [m]."""
    adjacent: dict[int, list[tuple[int, int]]] = {i: [] for i in range(len(pos))}
    for a, b in edges:
        cost = max(1, int(round(float(np.hypot(*(pos[a] - pos[b]))))))
        adjacent[a].append((b, cost))
        adjacent[b].append((a, cost))
    lines = [str(len(pos)), "1000", "1000", "1.0", "0", "0", ""]
    for i, (x, y) in enumerate(pos):
        lines += [str(i), str(int(x)), str(int(y)), str(len(adjacent[i]))]
        for j, cost in adjacent[i]:
            lines += [str(j), "N", str(cost)]
        lines.append("")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_maps(folder: Path, seed: int = 2026) -> list[Path]:
    """Every kind for ``seed`` under ``folder/patrolling_sim/``; returns the files written."""
    out = folder / "patrolling_sim"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind in KINDS:
        path = out / f"{kind}.graph"
        write_graph(path, *random_map(kind, seed))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args(argv)
    for path in write_maps(args.folder, args.seed):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
