"""compare(): figures per strategy and seed, their conventions, JSON/CSV/table/plot, and its errors."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from colmas_app.engine.space import EngineSettings
from colmas_app.errors import ColmasError
from colmas_app.experiments.compare import (
    FIGURES,
    CompareResult,
    compare,
    format_table,
    plot,
    to_csv,
    to_json,
)
from colmas_app.graphs import build_graph
from colmas_app.graphs.space import GraphSpace, graph_space

M = 8
HORIZON = 800.0  # 100 laps of the 8-ring


def ring_space() -> GraphSpace:
    ids = [f"n{i}" for i in range(M)]
    graph = build_graph("ring8", ids, [(ids[i], ids[(i + 1) % M], 1.0) for i in range(M)])
    return graph_space(graph, 2, seed=0)


@pytest.fixture(scope="module")
def result() -> CompareResult:
    return compare(ring_space, ["cyclic", "nearest", "random"], seeds=[0, 1], horizon_s=HORIZON,
                   settings=EngineSettings(name="ring", horizon_s=HORIZON))


def test_figures_follow_their_conventions(result: CompareResult) -> None:
    cyc = result.strategies["cyclic"]
    assert len(cyc.runs) == 2 and result.seeds == [0, 1]
    # 2 UAVs on a ring of 8 unit edges: each node every 4 s
    assert cyc.mean("steady_worst_idleness_s") == pytest.approx(4.0)
    assert cyc.mean("steady_interval_mean_s") == pytest.approx(4.0)  # interval: P
    assert cyc.mean("steady_average_idleness_s") == pytest.approx(2.0)  # per target, time-averaged: P/2
    assert cyc.mean("steady_average_global_idleness_s") == pytest.approx(2.0 * M)  # the paper's sum
    assert cyc.spread("steady_worst_idleness_s") == 0.0
    assert cyc.mean("distance_m") == pytest.approx(2 * HORIZON)
    assert cyc.mean("danger_crossings") == 0.0
    assert all(r.wall_s > 0 for r in cyc.runs)
    nearest = result.strategies["nearest"]
    assert nearest.mean("steady_average_idleness_s") > 10 * cyc.mean("steady_average_idleness_s")
    assert result.strategies["random"].spread("steady_average_idleness_s") > 0
    assert result.best() == "cyclic"
    series = cyc.series_global_idleness_s
    assert series.shape == (2, cyc.series_t_s.size) and series[:, 0].tolist() == [0.0, 0.0]


def test_json_has_every_figure_with_mean_and_spread(result: CompareResult) -> None:
    data = json.loads(json.dumps(to_json(result, series=True)))
    assert set(data["strategies"]) == {"cyclic", "nearest", "random"}
    cyc = data["strategies"]["cyclic"]
    for figure in FIGURES:
        assert set(cyc[figure]) == {"mean", "spread", "min", "max", "per_seed"}
        assert len(cyc[figure]["per_seed"]) == 2
    assert cyc["steady_worst_idleness_s"]["mean"] == pytest.approx(4.0)
    assert len(cyc["series"]["t_s"]) == len(cyc["series"]["global_idleness_s_mean"])
    assert "series" not in to_json(result)["strategies"]["cyclic"]
    assert data["best"] == "cyclic" and data["horizon_s"] == HORIZON


def test_csv_has_one_row_per_run(result: CompareResult) -> None:
    rows = list(csv.DictReader(io.StringIO(to_csv(result))))
    assert len(rows) == 3 * 2
    assert {r["strategy"] for r in rows} == {"cyclic", "nearest", "random"}
    cyc = [r for r in rows if r["strategy"] == "cyclic"]
    assert float(cyc[0]["steady_worst_idleness_s"]) == pytest.approx(4.0)


def test_table_lists_best_first(result: CompareResult) -> None:
    text = format_table(result)
    lines = text.splitlines()
    assert lines[2].startswith("cyclic") and "1.00" in lines[2]
    assert "±" in text and "nearest" in text and "P/2" in lines[0]


def test_plot_writes_a_png(result: CompareResult, tmp_path: Path) -> None:
    out = tmp_path / "idleness.png"
    plot(result, str(out))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_arguments() -> None:
    with pytest.raises(ColmasError, match="cyclic"):
        compare(ring_space, ["cyclc"], seeds=[0], horizon_s=10.0, settings=EngineSettings())
    with pytest.raises(ColmasError, match="seed"):
        compare(ring_space, ["cyclic"], seeds=[], horizon_s=10.0, settings=EngineSettings())
    with pytest.raises(ColmasError, match="warmup"):
        compare(ring_space, ["cyclic"], seeds=[0], horizon_s=10.0, settings=EngineSettings(warmup_fraction=1.0))
    with pytest.raises(ColmasError, match="horizon"):
        compare(ring_space, ["cyclic"], seeds=[0], horizon_s=0.0, settings=EngineSettings())
