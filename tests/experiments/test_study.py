"""Study files and single cells, run serially (no dask): parsing, every problem at once, stable keys,
figures equal to `colmas compare`, parameters reaching the run, failures recorded, the report."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from colmas_app.cli import main
from colmas_app.errors import ScenarioError
from colmas_app.experiments.compare import FIGURES, compare
from colmas_app.experiments.study import read_study, run_cell
from colmas_app.experiments.sweep import ResultStore, run_study
from colmas_app.experiments.sweep_report import write_report
from colmas_app.graphs.maps import load_map
from colmas_app.graphs.space import graph_settings, graph_space

CIRCLE_TOUR = 151.78  # best tour of SimPatrol's circle map (optimal), see colmas_app/data/maps/README.md


def study(tmp_path: Path, body: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(body)
    return path


def test_cells_are_the_product_and_keys_survive_a_move(tmp_path: Path, write_doc, small_doc) -> None:
    (tmp_path / "sc").mkdir()
    write_doc(small_doc, "sc/a.geojson")
    body = ('scenarios = ["map_circle", "sc/", "sc/*.geojson"]\nstrategies = ["cyclic", "nearest"]\n'
            'seeds = [3, 4]\nuavs = [1, 2]\n[grid]\nalpha = [0.1, 0.2]\n"learning.gamma" = [0.9]\n')
    s = read_study(study(tmp_path, body))
    # the folder and the glob name the same file: it runs once; 2 files x 2 strategies x 2 sizes x 2 alphas x 2 seeds
    assert len(s.cells) == 2 * 2 * 2 * 2 * 2
    assert {c.scenario for c in s.cells} == {"map_circle", "sc/a.geojson"}
    assert dict(s.cells[0].params) == {"learning.alpha": 0.1, "learning.gamma": 0.9}
    assert len({c.key for c in s.cells}) == len(s.cells)
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copytree(tmp_path / "sc", moved / "sc")
    again = read_study(study(moved, body.replace('["cyclic", "nearest"]', '["nearest", "cyclic"]')))
    assert {c.key for c in again.cells} == {c.key for c in s.cells}
    (moved / "sc" / "a.geojson").write_text((moved / "sc" / "a.geojson").read_text().replace("t-1", "t-9"))
    changed = read_study(moved / "study.toml")
    assert {c.key for c in changed.cells if c.scenario == "sc/a.geojson"}.isdisjoint({c.key for c in s.cells})


def test_every_problem_of_a_study_at_once(tmp_path: Path) -> None:
    body = ('scenarios = ["map_circle", "nowhere/*.xml", "map_zz"]\nstrategies = ["cyclic", "qlearnin"]\n'
            'seeds = 0\nhorizon_s = -5\ncolour = "red"\n[grid]\nalpha = ["fast"]\n"learning.nothing" = [1]\n'
            'learning = [1]\nspeed_mps = [0]\n"simulation.navigation" = ["teleport"]\n')
    with pytest.raises(ScenarioError) as info:
        read_study(study(tmp_path, body))
    text = str(info.value)
    for expected in ("colour: unknown key", "'nowhere/*.xml' matches no file", "'map_zz' matches no file",
                     "Did you mean 'qlearning'", "seeds: expected a non-empty list", "horizon_s: expected a positive",
                     "grid.alpha: value 'fast': expected a number", "no setting 'nothing'",
                     "'learning' is a group of settings", "grid.speed_mps: value 0: a speed must be positive",
                     "choose one of 'planner', 'reactive'", "uavs: benchmark graphs have no UAVs"):
        assert expected in text, expected
    assert len(info.value.problems) == 12
    with pytest.raises(ScenarioError, match="not valid TOML"):
        read_study(study(tmp_path, "scenarios = [", "broken.toml"))


@pytest.mark.parametrize("name", ["1r5", "map_a"])
def test_a_cell_reports_what_compare_reports(tmp_path: Path, name: str) -> None:
    # 1r5 has 12 nodes, map_a 50: the learner's candidate tour over 50 comes from LKH, which does not look at
    # the clock, so the cell and the separate run agree figure for figure on a loaded machine too
    s = read_study(study(tmp_path, f'scenarios = ["{name}"]\nstrategies = ["qlearning"]\nseeds = [5]\n'
                                   'uavs = [3]\nhorizon_s = 600\n'))
    row = run_cell(s.cells[0])
    assert row["status"] == "ok" and row["error"] == "" and row["uavs"] == 3
    graph = load_map(name)
    ref = compare(lambda: graph_space(graph, 3, seed=0), ["qlearning"], seeds=[5], horizon_s=600.0,
                  settings=graph_settings(graph, horizon_s=600.0)).strategies["qlearning"].runs[0]
    for f in FIGURES:
        if f != "wall_s":
            assert row[f] == getattr(ref, f), f


def test_parameters_reach_the_run(tmp_path: Path) -> None:
    body = ('scenarios = ["map_circle"]\nstrategies = ["cyclic"]\nuavs = [2]\nhorizon_s = 1200\n'
            "[grid]\nspeed_mps = [1.0, 2.0]\n")
    rows = {json.loads(r["params"])["speed_mps"]: r for r in map(run_cell, read_study(study(tmp_path, body)).cells)}
    # two UAVs evenly spread on the optimal tour: worst idleness L / (n v)
    assert rows[1.0]["steady_worst_idleness_s"] == pytest.approx(CIRCLE_TOUR / 2, rel=0.01)
    assert rows[2.0]["steady_worst_idleness_s"] == pytest.approx(CIRCLE_TOUR / 4, rel=0.01)
    learn = read_study(study(tmp_path, 'scenarios = ["map_circle"]\nstrategies = ["qlearning"]\nuavs = [2]\n'
                                       'horizon_s = 600\n[grid]\n"learning.learner" = ["colmas"]\ngamma = [0.0, 0.95]\n', "g.toml"))
    a, b = (run_cell(c) for c in learn.cells)  # gamma matters to the plan-free learner (``planned`` flies a plan)
    assert a["status"] == b["status"] == "ok" and a["steady_average_idleness_s"] != b["steady_average_idleness_s"]


def test_failing_cells_are_recorded_and_do_not_stop_the_study(tmp_path: Path, write_doc, small_doc,
                                                              capsys) -> None:
    write_doc(small_doc, "two.geojson")  # a scenario with 2 UAVs
    body = 'scenarios = ["two.geojson"]\nstrategies = ["cyclic"]\nuavs = [5, 1]\nhorizon_s = 300\n'
    summary = run_study(read_study(study(tmp_path, body)), tmp_path / "out", workers=0, progress=True)
    assert (summary.ok, summary.failed) == (1, 1)
    bar = capsys.readouterr().err
    assert "2/2" in bar and "done=1" in bar and "failed=1" in bar  # the progress bar counts both
    rows = {r["uavs"]: r for r in ResultStore(tmp_path / "out").rows()}
    assert rows[1]["status"] == "ok" and math.isfinite(rows[1]["steady_average_idleness_s"])
    bad = rows[5]
    assert bad["status"] == "failed" and math.isnan(bad["steady_average_idleness_s"])
    assert "has 2 UAV(s); uavs = 5 needs more" in bad["error"]
    again = run_study(read_study(tmp_path / "study.toml"), tmp_path / "out", workers=0)
    assert (again.skipped, again.ok, again.failed) == (1, 0, 1)  # the failure is retried, the success is not
    assert len(ResultStore(tmp_path / "out").rows()) == 2


def test_cli_sweep_and_report(tmp_path: Path, capsys) -> None:
    path = study(tmp_path, 'scenarios = ["map_circle", "map_corridor"]\nstrategies = ["cyclic", "partition"]\n'
                           "seeds = 2\nuavs = [1, 2]\nhorizon_s = 400\n")
    assert main(["sweep", str(path), "--workers", "0", "--quiet"]) == 0
    assert "16 cells: 0 already done, 16 ran ok, 0 failed" in capsys.readouterr().out
    results = tmp_path / "study_results"
    table = pq.read_table(results / "parquet")
    assert table.num_rows == 16 and set(table.column("status").to_pylist()) == {"ok"}
    assert len((results / "results.csv").read_text().splitlines()) == 17
    assert main(["sweep", "report", str(results)]) == 0
    report = (results / "report.md").read_text()
    assert "| map_corridor | {} | cyclic | 2 | 2 |" in report
    plots = sorted(p.name for p in (results / "plots").iterdir())
    assert plots == ["map_circle.png", "map_corridor.png"]
    assert (results / "plots" / "map_circle.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sweep", "report", str(tmp_path / "empty")]) == 2
    assert "no results here" in capsys.readouterr().err
    assert main(["sweep", str(path), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2


def test_report_lists_failures(tmp_path: Path) -> None:
    path = study(tmp_path, 'scenarios = ["map_circle"]\nstrategies = ["cyclic"]\nuavs = [2]\nhorizon_s = 300\n'
                           '[grid]\n"simulation.warmup_fraction" = [0.5, 1.5]\n')
    run_study(read_study(path), tmp_path / "r", workers=0)
    report, _ = write_report(tmp_path / "r")
    text = report.read_text()
    assert "1 ok, 1 failed" in text and "## Failed cells" in text and "warmup_fraction must lie in [0, 1)" in text
