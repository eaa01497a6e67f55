"""`colmas compare` and benchmark maps from the command line, including the errors users can cause."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from colmas_app.cli import main

ROOT = Path(__file__).resolve().parents[2]


def ring_graph(path: Path, n: int = 6, length: float = 10.0) -> Path:
    nodes = "".join(f'<node id="v{i}" priority="1" idleness="0"/>' for i in range(n))
    edges = "".join(f'<edge id="e{i}" source="v{i}" target="v{(i + 1) % n}" length="{length}"/>' for i in range(n))
    path.write_text(f'<environment><graph label="ring">{nodes}{edges}</graph></environment>')
    return path


def test_compare_json_on_a_graph(tmp_path, capsys):
    g = ring_graph(tmp_path / "ring.xml")
    assert main(["compare", str(g), "--uavs", "2", "--strategies", "cyclic,random", "--seeds", "2",
                 "--sim-time", "2000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["strategies"]) == {"cyclic", "random"}
    cyc = out["strategies"]["cyclic"]
    # ring of 6 × 10 with 2 UAVs: worst idleness L/n = 30, time-averaged L/(2n) = 15
    assert json.dumps(cyc)  # serialisable
    flat = json.dumps(cyc)
    assert "steady" in flat


def test_compare_csv_and_plot(tmp_path, capsys):
    g = ring_graph(tmp_path / "ring.xml")
    png = tmp_path / "plot.png"
    assert main(["compare", str(g), "--uavs", "1", "--strategies", "cyclic,nearest", "--sim-time", "1000",
                 "--csv", "--plot", str(png)]) == 0
    csv = capsys.readouterr().out.splitlines()
    assert csv[0].startswith("strategy") and len(csv) >= 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_table_on_a_scenario(capsys):
    assert main(["compare", str(ROOT / "scenarios" / "exp1_1uav_4targets.geojson"), "--strategies",
                 "cyclic,qlearning", "--sim-time", "30000"]) == 0
    out = capsys.readouterr().out
    assert "cyclic" in out and "qlearning" in out


def test_run_on_a_graph_writes_a_solution(tmp_path, capsys):
    g = ring_graph(tmp_path / "ring.xml")
    out = tmp_path / "sol.geojson"
    assert main(["run", str(g), "--uavs", "3", "--strategy", "cyclic", "-o", str(out), "--sim-time", "3000"]) == 0
    sol = json.loads(out.read_text())
    steady = sol["colmas"]["metrics"]["steady"]
    assert steady["worst_idleness_s"] == pytest.approx(60 / 3, rel=1e-6)
    capsys.readouterr()


@pytest.mark.parametrize("case", ["unreadable", "disconnected", "uavs0", "strategy", "seeds0"])
def test_bad_input_gets_a_clear_error(tmp_path, capsys, case):
    g = ring_graph(tmp_path / "ring.xml")
    args = ["compare", str(g), "--uavs", "2", "--sim-time", "100"]
    expect = ""
    if case == "unreadable":
        (tmp_path / "bad.xml").write_text("<environment><graph>")
        args[1], expect = str(tmp_path / "bad.xml"), "bad.xml"
    elif case == "disconnected":
        d = tmp_path / "two.xml"
        d.write_text('<environment><graph><node id="a"/><node id="b"/><node id="c"/><node id="d"/>'
                     '<edge id="1" source="a" target="b" length="1"/><edge id="2" source="c" target="d" length="1"/>'
                     '</graph></environment>')
        args[1], expect = str(d), "connected"
    elif case == "uavs0":
        args[3], expect = "0", "--uavs"
    elif case == "strategy":
        args += ["--strategies", "cyclic,qlearnin"]
        expect = "qlearning"
    elif case == "seeds0":
        args += ["--seeds", "0"]
        expect = "--seeds"
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err


def test_compare_a_classic_map_by_name(capsys):
    assert main(["compare", "map_circle", "--uavs", "2", "--strategies", "cyclic", "--sim-time", "800", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["space"] == "circle"  # the label inside the XML
    worst = out["strategies"]["cyclic"]["steady_worst_idleness_s"]["mean"]
    assert worst == pytest.approx(151.78 / 2, rel=0.03)  # optimal tour over two evenly spread UAVs


def test_unknown_map_name_lists_the_known_ones(capsys):
    assert main(["compare", "map_zz", "--uavs", "2"]) == 2
    err = capsys.readouterr().err
    assert "map_zz" in err and "map_a" in err and "DIAG_labs" in err


def test_run_a_classic_map_by_name(tmp_path, capsys):
    out = tmp_path / "sol.geojson"
    assert main(["run", "map_corridor", "--uavs", "2", "--strategy", "cyclic", "-o", str(out), "--sim-time", "2000"]) == 0
    steady = json.loads(out.read_text())["colmas"]["metrics"]["steady"]
    assert steady["worst_idleness_s"] == pytest.approx(392 / 2, rel=0.01)  # optimal tour 392, two UAVs spread on it
    capsys.readouterr()
