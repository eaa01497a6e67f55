"""The benchmarks' random classic-style maps: files the graph reader accepts, connected, the same under a seed."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest

from colmas_app.graphs import load_graph
from tests.benchmark_modules import benchmark_module

random_maps = benchmark_module("random_maps")

NODES = {"rand_geo40": 40, "rand_clusters36": 36, "rand_tree30": 30, "rand_holes39": 39}


def test_every_kind_is_a_connected_map_the_reader_accepts(tmp_path: Path) -> None:
    paths = random_maps.write_maps(tmp_path, seed=5)
    assert [p.stem for p in paths] == list(random_maps.KINDS)
    for path in paths:
        graph = load_graph(path).to_networkx()
        assert graph.number_of_nodes() == NODES[path.stem] and nx.is_connected(graph), path.stem
    tree = load_graph(tmp_path / "patrolling_sim" / "rand_tree30.graph").to_networkx()
    assert tree.number_of_edges() == 29  # a tree: every tour doubles back


def test_the_same_seed_writes_the_same_files_and_another_seed_other_ones(tmp_path: Path) -> None:
    a = [p.read_bytes() for p in random_maps.write_maps(tmp_path / "a", seed=1)]
    b = [p.read_bytes() for p in random_maps.write_maps(tmp_path / "b", seed=1)]
    c = [p.read_bytes() for p in random_maps.write_maps(tmp_path / "c", seed=2)]
    assert a == b and all(x != y for x, y in zip(a, c, strict=True))


def test_an_unknown_kind_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match="rand_geo40"):
        random_maps.random_map("rand_spiral", 0)
