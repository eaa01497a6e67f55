"""`colmas sweep` on real dask clusters: a LocalCluster of 2 worker processes, and a `dask scheduler` with
two `dask worker` processes started here on 127.0.0.1, one of them killed mid-study; resume after an
interrupted run. Every run must give the serial run's figures, and every cell exactly once."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from colmas_app.cli import main
from colmas_app.experiments.compare import FIGURES
from colmas_app.experiments.study import Study, read_study
from colmas_app.experiments.sweep import ResultStore, run_study

# 1r5 has 12 nodes (exact TSP tours: runs are reproducible); 3 strategies x 3 team sizes x 2 seeds = 18 cells
STUDY = """name = "dask test"
scenarios = ["1r5"]
strategies = ["cyclic", "partition", "qlearning"]
seeds = 2
uavs = [1, 2, 3]
horizon_s = 400
"""
RESULT = [f for f in FIGURES if f != "wall_s"]


def figures(rows: list[dict[str, Any]]) -> dict[str, tuple[Any, ...]]:
    return {r["cell"]: (r["status"], *(r[f] for f in RESULT)) for r in rows}


def rows_on_disk(folder: Path) -> list[dict[str, Any]]:
    """Every row of every Parquet part, duplicates included (the store itself keeps one per cell)."""
    return pq.read_table(folder / "parquet").to_pylist()


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Study:
    path = tmp_path_factory.mktemp("study") / "study.toml"
    path.write_text(STUDY)
    return read_study(path)


@pytest.fixture(scope="module")
def serial(study: Study, tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Any, ...]]:
    out = tmp_path_factory.mktemp("serial")
    summary = run_study(study, out, workers=0)
    assert (summary.ok, summary.failed) == (18, 0)
    return figures(ResultStore(out).rows())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def cluster() -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """A real scheduler and two single-threaded workers (no nanny: the PID is the worker), on 127.0.0.1."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(Path.cwd()), os.environ.get("PYTHONPATH")]))}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for name in ("w1", "w2"):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--no-nanny", "--host",
                 "127.0.0.1", "--no-dashboard", "--name", name],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=90)
        yield address, procs
    finally:
        for p in reversed(procs):  # workers first, so none waits for a scheduler that is gone
            if p.poll() is None:
                p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_local_cluster_of_two_workers_gives_the_serial_figures(study: Study, serial, tmp_path: Path) -> None:
    summary = run_study(study, tmp_path, workers=2)
    assert (summary.cells, summary.skipped, summary.ok, summary.failed) == (18, 0, 18, 0)
    rows = rows_on_disk(tmp_path)
    assert figures(rows) == serial
    assert len(rows) == 18 and len({r["pid"] for r in rows}) == 2 and os.getpid() not in {r["pid"] for r in rows}


def test_existing_cluster_same_figures_and_a_killed_worker_loses_no_cell(
        study: Study, serial, cluster, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    address, procs = cluster
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)  # the CLI finds the cluster through the environment
    assert main(["sweep", str(study.path), "--out", str(tmp_path / "env"), "--quiet"]) == 0
    assert "18 ran ok, 0 failed" in capsys.readouterr().out
    env_rows = rows_on_disk(tmp_path / "env")
    assert figures(env_rows) == serial
    workers = {p.pid for p in procs[1:]}
    assert {r["pid"] for r in env_rows} <= workers

    by_pid = {p.pid: p for p in procs[1:]}
    seen: list[dict[str, Any]] = []

    def kill_the_busy_worker(row: dict[str, Any]) -> None:
        seen.append(row)
        if len(seen) == 1:  # the worker that sent the first row is already running its next cell: kill it
            os.kill(row["pid"], signal.SIGKILL)  # a worker of ours, by PID
            by_pid[row["pid"]].wait(timeout=20)

    summary = run_study(study, tmp_path / "killed", scheduler=address, on_row=kill_the_busy_worker)
    victim = seen[0]["pid"]
    assert by_pid[victim].poll() is not None
    assert (summary.ok, summary.failed) == (18, 0)
    rows = rows_on_disk(tmp_path / "killed")
    assert Counter(r["cell"] for r in rows) == Counter({c.key: 1 for c in study.cells})  # each exactly once
    assert figures(rows) == serial
    (survivor,) = set(by_pid) - {victim}
    assert Counter(r["pid"] for r in rows) == Counter({victim: 1, survivor: 17})  # the survivor did the rest


def test_resume_after_an_interrupted_run(study: Study, serial, tmp_path: Path) -> None:
    count = 0

    def counting(row: dict[str, Any]) -> None:
        nonlocal count
        count += 1
        if count == 5:
            raise KeyboardInterrupt  # what Ctrl-C does mid-study

    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path, workers=2, on_row=counting)
    first = rows_on_disk(tmp_path)
    assert len(first) == 5  # the rows received before the interruption were written
    again = run_study(study, tmp_path, workers=2)
    assert (again.skipped, again.ok, again.failed) == (5, 13, 0)
    rows = rows_on_disk(tmp_path)
    assert Counter(r["cell"] for r in rows) == Counter({c.key: 1 for c in study.cells})
    assert figures(rows) == serial
    kept = {r["cell"]: r["finished_at"] for r in first}
    assert all(r["finished_at"] == kept[r["cell"]] for r in rows if r["cell"] in kept)  # not recomputed
    third = run_study(study, tmp_path, workers=2)
    assert (third.skipped, third.ok) == (18, 0)


def test_an_unreachable_scheduler_is_a_clear_error(study: Study, tmp_path: Path) -> None:
    from colmas_app.errors import ColmasError

    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    with pytest.raises(ColmasError, match=r"cannot reach the dask scheduler at tcp://127\.0\.0\.1:\d+.*dask scheduler"):
        run_study(study, tmp_path, scheduler=address, connect_timeout_s=2.0)
    assert not (tmp_path / "parquet").exists()  # nothing half-written
