"""Benchmark-graph importers: hand-made maps in both formats, their errors, and the maps shipped in the package."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from colmas_app.errors import ScenarioError
from colmas_app.graphs import build_graph, load_graph
from colmas_app.graphs.maps import MAPS_DIR, classic_maps, load_map, resolve_map


def simpatrol_xml(nodes: list[str], edges: list[tuple[str, str, str]], *, extra: str = "") -> str:
    body = "".join(f'  <node id="{n}" label="{n}" idleness="0.0"/>\n' for n in nodes)
    body += "".join(
        f'  <edge id="e{k}" source="{u}" target="{v}" directed="false" length="{w}" {extra}/>\n'
        for k, (u, v, w) in enumerate(edges)
    )
    return f'<environment>\n<graph label="test_map">\n{body}</graph>\n</environment>\n'


def graph_text(vertices: list[tuple[int, int, int, list[tuple[int, str, int]]]], res: float = 0.5) -> str:
    lines = [str(len(vertices)), "100", "80", str(res), "1.0", "2.0", ""]
    for vid, x, y, neigh in vertices:
        lines += [str(vid), str(x), str(y), str(len(neigh))]
        for nid, direction, cost in neigh:
            lines += [str(nid), direction, str(cost)]
        lines.append("")
    return "\n".join(lines)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_simpatrol_ring(tmp_path: Path) -> None:
    ring = ["a", "b", "c", "d", "e"]
    edges = [(ring[i], ring[(i + 1) % 5], str(float(i + 1))) for i in range(5)]
    g = load_graph(write(tmp_path, "ring.xml", simpatrol_xml(ring, edges)))
    assert g.name == "test_map" and g.node_ids == tuple(ring)
    assert len(g.edges) == 5 and not g.directed and g.positions is None
    d = g.distance_matrix()
    assert d[0, 1] == 1.0 and d[0, 4] == 5.0 and d[1, 4] == pytest.approx(min(2 + 3 + 4, 1 + 5))
    assert np.allclose(d, d.T)
    assert g.shortest_path("b", "e") == ["b", "a", "e"]
    nxg = g.to_networkx()
    assert nxg.number_of_edges() == 5 and nxg["a"]["b"]["length"] == 1.0
    layout = g.layout()
    assert layout == g.layout()  # deterministic
    drawn = [np.hypot(*np.subtract(layout[u], layout[v])) for u, v, _ in g.edges]
    assert np.mean(drawn) == pytest.approx(np.mean([w for *_, w in g.edges]), rel=0.3)
    with pytest.raises(ValueError, match="no node"):
        g.shortest_path("a", "zz")


def test_simpatrol_one_way_edges_give_asymmetric_distances(tmp_path: Path) -> None:
    text = simpatrol_xml(["a", "b", "c"], [("a", "b", "1"), ("b", "c", "1"), ("c", "a", "1")])
    text = text.replace('directed="false"', 'directed="true"')
    g = load_graph(write(tmp_path, "oneway.xml", text))
    assert g.directed and len(g.arcs) == 3 and not g.edges
    d = g.distance_matrix()
    assert d[0, 1] == 1.0 and d[1, 0] == 2.0
    assert isinstance(g.to_networkx(), nx.DiGraph)


def test_parallel_edges_keep_the_shortest(tmp_path: Path) -> None:
    g = load_graph(write(tmp_path, "par.xml", simpatrol_xml(["a", "b"], [("a", "b", "3"), ("b", "a", "2")])))
    assert g.distance_matrix()[0, 1] == 2.0 and g.to_networkx()["a"]["b"]["length"] == 2.0


def test_patrolling_sim_line(tmp_path: Path) -> None:
    # 0 — 1 — 2 along x, 10 px apart, resolution 0.5 m/px, offset (1, 2) m
    text = graph_text(
        [(0, 10, 20, [(1, "E", 10)]), (1, 20, 20, [(0, "W", 10), (2, "E", 10)]), (2, 30, 20, [(1, "W", 10)])]
    )
    g = load_graph(write(tmp_path, "line.graph", text))
    assert g.name == "line" and g.node_ids == ("0", "1", "2")
    assert len(g.edges) == 2 and not g.arcs
    assert g.positions == {"0": (6.0, 12.0), "1": (11.0, 12.0), "2": (16.0, 12.0)}
    assert g.distance_matrix()[0, 2] == pytest.approx(10.0)
    assert g.layout() == g.positions
    assert g.to_networkx().nodes["2"]["pos"] == (16.0, 12.0)


def test_patrolling_sim_neighbour_listed_one_way_is_an_arc(tmp_path: Path) -> None:
    text = graph_text([(0, 0, 0, [(1, "E", 4)]), (1, 4, 0, [(0, "W", 6)])], res=1.0)
    g = load_graph(write(tmp_path, "asym.graph", text))
    assert sorted(g.arcs) == [("0", "1", 4.0), ("1", "0", 6.0)]
    d = g.distance_matrix()
    assert (d[0, 1], d[1, 0]) == (4.0, 6.0)


@pytest.mark.parametrize("fmt", ["xml", "graph"])
def test_disconnected_graph_names_its_components(tmp_path: Path, fmt: str) -> None:
    if fmt == "xml":
        text = simpatrol_xml(["a", "b", "c", "d", "e"], [("a", "b", "1"), ("b", "c", "1"), ("d", "e", "1")])
    else:
        text = graph_text(
            [
                (0, 0, 0, [(1, "E", 1)]),
                (1, 1, 0, [(0, "W", 1), (2, "E", 1)]),
                (2, 2, 0, [(1, "W", 1)]),
                (3, 9, 0, [(4, "E", 1)]),
                (4, 10, 0, [(3, "W", 1)]),
            ]
        )
    path = write(tmp_path, f"split.{fmt}", text)
    with pytest.raises(ScenarioError) as err:
        load_graph(path)
    message = str(err.value)
    assert "not connected" in message and "2 components" in message
    assert "3 nodes incl." in message and "2 nodes incl." in message
    assert str(path) in message


def test_one_way_dead_end_is_not_strongly_connected(tmp_path: Path) -> None:
    text = simpatrol_xml(["a", "b"], [("a", "b", "1")]).replace('directed="false"', 'oriented="true"')
    with pytest.raises(ScenarioError, match="not strongly connected"):
        load_graph(write(tmp_path, "dead.xml", text))


def test_malformed_graph_line_says_what_was_expected(tmp_path: Path) -> None:
    text = graph_text([(0, 0, 0, [(1, "E", 1)]), (1, 1, 0, [(0, "W", 1)])])
    lines = text.splitlines()
    lines[10] = "x"  # vertex 0's neighbour count (header 6 lines, blank, id, x, y, count)
    with pytest.raises(ScenarioError, match=r"line 11: expected the number of neighbours of vertex 0"):
        load_graph(write(tmp_path, "bad.graph", "\n".join(lines)))
    with pytest.raises(ScenarioError, match=r"line 4: expected the resolution"):
        load_graph(write(tmp_path, "res.graph", text.replace("\n0.5\n", "\n-1\n", 1)))
    with pytest.raises(ScenarioError, match="file ends early: expected the cost"):
        load_graph(write(tmp_path, "short.graph", text.rsplit("W", 1)[0] + "W"))
    with pytest.raises(ScenarioError, match=r"unexpected '7' after the 2 vertices"):
        load_graph(write(tmp_path, "long.graph", text + "\n7\n"))


def test_graph_edge_to_missing_vertex_and_bad_cost(tmp_path: Path) -> None:
    text = graph_text([(0, 0, 0, [(1, "E", 1), (5, "N", 1)]), (1, 1, 0, [(0, "W", 0)])])
    with pytest.raises(ScenarioError) as err:
        load_graph(write(tmp_path, "missing.graph", text))
    assert len(err.value.problems) == 2
    message = str(err.value)
    assert "names node '5', which is not defined" in message
    assert "must be a positive finite length, got 0.0" in message
    assert "line 15" in message  # the id of neighbour 5 of vertex 0


def test_xml_problems_are_all_reported(tmp_path: Path) -> None:
    text = simpatrol_xml(["a", "b"], [("a", "b", "1"), ("a", "zz", "2"), ("b", "a", "-3")])
    with pytest.raises(ScenarioError) as err:
        load_graph(write(tmp_path, "bad.xml", text))
    assert len(err.value.problems) == 2
    assert "edge 'e1'" in str(err.value) and "'zz'" in str(err.value)
    assert "got -3.0" in str(err.value)
    text = simpatrol_xml(["a", "b"], [("a", "b", "long")])
    with pytest.raises(ScenarioError, match="expected a number, found 'long'"):
        load_graph(write(tmp_path, "nan.xml", text))
    text = '<graph>\n<node id="a"/>\n<edge id="e" source="a"/>\n</graph>'
    with pytest.raises(ScenarioError, match="line 3, edge 'e': missing attribute.*target, length"):
        load_graph(write(tmp_path, "attr.xml", text))


def test_unreadable_and_foreign_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load_graph(tmp_path / "nowhere.xml")
    with pytest.raises(ScenarioError, match=r"line 3: not well-formed XML"):
        load_graph(write(tmp_path, "broken.xml", '<graph>\n<node id="a"/>\n<edge\n'))
    with pytest.raises(ScenarioError, match="neither SimPatrol XML"):
        load_graph(write(tmp_path, "notes.txt", "hello"))
    with pytest.raises(ScenarioError, match="empty"):
        load_graph(write(tmp_path, "empty.graph", "  \n"))
    with pytest.raises(ScenarioError, match="has no nodes"):
        load_graph(write(tmp_path, "nodes.xml", "<graph/>"))


def test_build_graph_refuses_duplicates() -> None:
    with pytest.raises(ScenarioError, match="defined twice"):
        build_graph("g", ["a", "a"], [("a", "a", 1.0)])


def test_map_a_loads_with_a_connected_metric_closure() -> None:
    g = load_map("map_a")
    assert g.name == "map_a"
    assert len(g.node_ids) == 50 and len(g.edges) == 106
    d = g.distance_matrix()
    assert d.shape == (50, 50) and np.all(np.isfinite(d)) and np.all(d[~np.eye(50, dtype=bool)] > 0)
    assert np.allclose(d, d.T)
    # metric closure: the triangle inequality holds everywhere
    assert np.all(d[:, None, :] <= d[:, :, None] + d[None, :, :] + 1e-9)


def test_every_shipped_map_loads() -> None:
    files = sorted(p for p in MAPS_DIR.glob("*/*") if p.suffix in (".xml", ".graph"))
    assert len(files) == 13 and sorted(p.stem for p in files) == sorted(classic_maps())
    for path in files:
        g = load_graph(path)
        assert np.all(np.isfinite(g.distance_matrix())), path
        assert (g.positions is not None) == (path.suffix == ".graph")


def test_classic_maps_by_name_and_unknown_names() -> None:
    names = classic_maps()
    assert {"map_a", "map_b", "map_circle", "map_corridor", "map_grid", "map_islands", "1r5", "DIAG_floor1",
            "DIAG_labs", "broughton", "cumberland", "example", "grid"} == set(names)
    assert resolve_map("map_a") == names["map_a"] and resolve_map("MAP_B") == names["map_b"]
    assert load_map("grid").positions is not None  # patrolling_sim, with coordinates
    with pytest.raises(ScenarioError, match="no classic map of that name.*map_a, map_b") as info:
        resolve_map("map_zz")
    assert "map_zz" in str(info.value) and "broughton" in str(info.value)
    with pytest.raises(ScenarioError, match="no such file; give a path"):
        resolve_map("missing/dir/map_a.xml")


def test_an_existing_file_wins_over_a_map_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "map_a").write_text(simpatrol_xml(["a", "b"], [("a", "b", "2")]))
    monkeypatch.chdir(tmp_path)
    assert resolve_map("map_a") == Path("map_a")
    assert len(load_map("map_a").node_ids) == 2
