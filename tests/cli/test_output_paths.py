"""`colmas run -o`: the output path is checked before the run, never overwrites an input, and is written
atomically (umask modes, symlinks written through, no temporary file left on any exit, a full disk explained)."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import colmas_app.experiments.headless as headless
from colmas_app.cli import main
from colmas_app.errors import ColmasError
from colmas_app.scenario import atomic
from colmas_app.scenario.geojson_io import write_json_atomic
from tests.scenario.hostile import base

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    p = tmp_path / "s.geojson"
    p.write_text(json.dumps(base()))
    return p


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a run starts: every refusal here must come before any simulation."""
    def boom(*a, **k):
        raise AssertionError("the run started although the output path is bad")

    monkeypatch.setattr(headless, "run_headless", boom)


def run(scenario: Path, out: str | Path, capsys, *extra: str) -> tuple[int, str]:
    code = main(["run", str(scenario), "-o", str(out), "--sim-time", "2000", *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_output_onto_a_folder(scenario, tmp_path, capsys, no_run):
    code, err = run(scenario, tmp_path, capsys)
    assert code == 2 and "this is a folder" in err


def test_output_in_a_missing_folder(scenario, tmp_path, capsys, no_run):
    code, err = run(scenario, tmp_path / "nope" / "sol.geojson", capsys)
    assert code == 2 and "the folder" in err and "does not exist" in err


@pytest.mark.parametrize("how", ["same", "relative", "symlink"])
def test_output_equal_to_the_input_is_refused(scenario, tmp_path, capsys, no_run, monkeypatch, how):
    before = scenario.read_bytes()
    if how == "same":
        out: Path | str = scenario
    elif how == "relative":
        monkeypatch.chdir(tmp_path)
        out = "./s.geojson"
    else:
        out = tmp_path / "link.geojson"
        out.symlink_to(scenario)
    code, err = run(scenario, out, capsys)
    assert code == 2 and "this is the input file" in err
    assert scenario.read_bytes() == before


def test_output_equal_to_the_dem_is_refused(tmp_path, capsys):
    doc = base()
    doc["colmas"]["terrain"] = {"dem": "dem.tif"}
    import shutil

    from colmas_app.terrain import DEFAULT_DEM

    shutil.copy(DEFAULT_DEM, tmp_path / "dem.tif")
    s = tmp_path / "s.geojson"
    s.write_text(json.dumps(doc))
    before = (tmp_path / "dem.tif").read_bytes()
    code, err = run(s, tmp_path / "dem.tif", capsys)
    assert code == 2 and "this is the input file" in err and (tmp_path / "dem.tif").read_bytes() == before


def test_read_only_place(scenario, tmp_path, capsys, no_run, monkeypatch):
    """A read-only file system (EROFS from creating the temporary file: the check root cannot bypass)."""
    def erofs(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(atomic.tempfile, "mkstemp", erofs)
    code, err = run(scenario, tmp_path / "sol.geojson", capsys)
    assert code == 2 and "cannot write in" in err and "Read-only file system" in err


def test_full_disk_is_explained_and_keeps_the_old_file(scenario, tmp_path, capsys, monkeypatch):
    out = tmp_path / "sol.geojson"
    out.write_text("old")
    real = os.fsync

    def full(fd):
        real(fd)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.os, "fsync", full)
    code, err = run(scenario, out, capsys)
    assert code == 2 and "the disk is full" in err and "nothing was written" in err
    assert out.read_text() == "old" and leftovers(tmp_path) == []


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_interrupted_write_leaves_no_temporary_file(scenario, tmp_path, capsys, monkeypatch, exc):
    def interrupted(src, dst):
        raise exc()

    monkeypatch.setattr(atomic.os, "replace", interrupted)
    out = tmp_path / "sol.geojson"
    if exc is KeyboardInterrupt:
        code, err = run(scenario, out, capsys)
        assert code == 130 and "interrupted" in err
    else:
        with pytest.raises(SystemExit):
            run(scenario, out, capsys)
    assert not out.exists() and leftovers(tmp_path) == []


def test_sigterm_during_a_run_leaves_nothing(tmp_path):
    s = tmp_path / "s.geojson"
    doc = base()
    doc["colmas"]["simulation"]["horizon_s"] = 1e9
    s.write_text(json.dumps(doc))
    out = tmp_path / "sol.geojson"
    code = ("import sys; from colmas_app.cli import main; print('imported', flush=True); "
            f"sys.exit(main(['run', {str(s)!r}, '-o', {str(out)!r}]))")
    proc = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "imported"
    time.sleep(1.5)  # inside main(): reading, validating, then a run of 10⁹ simulated s
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "Traceback" not in err and not out.exists() and leftovers(tmp_path) == []


def test_new_file_mode_follows_the_umask(scenario, tmp_path, capsys):
    old = os.umask(0o027)
    try:
        code, _ = run(scenario, tmp_path / "sol.geojson", capsys)
    finally:
        os.umask(old)
    assert code == 0 and (tmp_path / "sol.geojson").stat().st_mode & 0o777 == 0o640


def test_replaced_file_keeps_its_mode(tmp_path):
    out = tmp_path / "x.json"
    out.write_text("{}")
    out.chmod(0o604)
    write_json_atomic(out, {"a": 1})
    assert out.stat().st_mode & 0o777 == 0o604 and json.loads(out.read_text()) == {"a": 1}


def test_symlink_is_written_through(scenario, tmp_path, capsys):
    real = tmp_path / "results" / "sol.geojson"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "latest.geojson"
    link.symlink_to(real)
    code, _ = run(scenario, link, capsys)
    assert code == 0 and link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads(real.read_text())["type"] == "FeatureCollection"
    assert leftovers(real.parent) == [] and leftovers(tmp_path) == []


def test_non_finite_values_are_refused_before_writing(tmp_path):
    out = tmp_path / "x.json"
    with pytest.raises(ColmasError, match="NaN or infinite; nothing was written"):
        write_json_atomic(out, {"a": float("inf")})
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("option,value,needle", [("--seed", "-1", "--seed: must be an integer >= 0"),
                                                 ("--sim-time", "nan", "--sim-time: expected a finite number"),
                                                 ("--sim-time", "0", "--sim-time: must be > 0")])
def test_bad_run_options(scenario, tmp_path, capsys, no_run, option, value, needle):
    code = main(["run", str(scenario), "-o", str(tmp_path / "o.geojson"), option, value])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err
