"""A study file (TOML) and its cells: scenarios x strategies x team sizes x parameter grid x seeds.

A study::

    name = "team size on the classic maps"
    scenarios = ["map_a", "map_circle", "scenarios/", "more/*.geojson"]  # files, folders, globs, map names
    strategies = ["cyclic", "partition", "qlearning"]
    seeds = 3                 # 0, 1, 2; or a list [0, 7, 9]
    uavs = [1, 2, 4]          # team sizes; graphs need them, a scenario file keeps its first n UAVs
    horizon_s = 3000          # simulated seconds per run (default: each scenario's own horizon)

    [grid]                    # every combination of these values runs
    alpha = [0.1, 0.3]        # short names: alpha gamma actions temperature objective speed_mps
    "simulation.warmup_fraction" = [0.5]   # or any setting by its dotted path

Relative paths are read from the study file's folder. Every problem of the file is reported at once
(:class:`~colmas_app.errors.ScenarioError`, the place being ``STUDY.toml: key``).

A :class:`Cell` is one run: its :attr:`Cell.key` hashes what determines the result (the scenario's
*content*, strategy, team size, parameters, seed, horizon), so a rerun recognises finished cells even
when the study file is moved or reordered. :func:`run_cell` runs one cell through
:func:`colmas_app.experiments.compare.compare` (the same figures as ``colmas compare``) and returns its
result row; it never raises: a failing cell comes back with ``status = "failed"`` and the error.
"""

from __future__ import annotations

import dataclasses
import functools
import glob
import hashlib
import itertools
import json
import math
import os
import socket
import time
import tomllib
import traceback
import typing
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from colmas_app.errors import ColmasError, Problem, ScenarioError
from colmas_app.graphs.maps import GRAPH_SUFFIXES, classic_maps, resolve_map
from colmas_app.scenario.model import Settings

__all__ = ["ALIASES", "Cell", "Study", "read_study", "run_cell", "row_columns"]

ALIASES: dict[str, str] = {
    "alpha": "learning.alpha",
    "gamma": "learning.gamma",
    "actions": "learning.actions",
    "temperature": "learning.exploration.temperature",
    "objective": "learning.objective",
    "speed_mps": "speed_mps",
}
"""Short parameter names and the setting each stands for (``speed_mps``: every UAV's speed)."""

SPEED = "speed_mps"
KEY_VERSION = 1
"""Part of every cell key: bump it when the meaning of a result row changes, so old rows rerun."""


@dataclass(frozen=True)
class Cell:
    """One run of a study."""

    scenario: str
    """The scenario as the study names it (a path relative to the study, or a classic map name)."""
    path: str
    """The file to read (absolute)."""
    digest: str
    """SHA-256 of the file's bytes."""
    strategy: str
    uavs: int | None
    """Team size (None: a scenario file's own team)."""
    params: tuple[tuple[str, Any], ...]
    """(dotted setting, value) pairs, sorted."""
    seed: int
    horizon_s: float | None
    """Simulated seconds (None: the scenario's own horizon)."""

    @property
    def is_graph(self) -> bool:
        return Path(self.path).suffix.lower() in GRAPH_SUFFIXES

    @property
    def key(self) -> str:
        """A stable hash of everything that determines this cell's result."""
        ident = [KEY_VERSION, self.digest, self.scenario, self.strategy, self.uavs, list(map(list, self.params)),
                 self.seed, self.horizon_s]
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:20]


@dataclass(frozen=True)
class Study:
    """A parsed study file."""

    name: str
    path: Path
    cells: tuple[Cell, ...]


def _setting_type(dotted: str) -> Any:
    """The declared type of a dotted setting of :class:`Settings`, or a ``ValueError`` saying why not."""
    cls: Any = Settings
    hint: Any = None
    for part in dotted.split("."):
        if not dataclasses.is_dataclass(cls):
            raise ValueError(f"{dotted!r}: {part!r} is below a value, not a group of settings")
        hints = typing.get_type_hints(cls)
        if part not in hints:
            raise ValueError(f"{dotted!r}: no setting {part!r} here; choose one of {', '.join(hints)}")
        hint = cls = hints[part]
    if dataclasses.is_dataclass(hint):
        raise ValueError(f"{dotted!r} is a group of settings; name one of its fields")
    return hint


def _type_error(hint: Any, value: Any) -> str | None:
    """Why ``value`` does not fit the type ``hint`` (None when it fits)."""
    if typing.get_origin(hint) is typing.Literal:
        options = typing.get_args(hint)
        return None if value in options else f"choose one of {', '.join(map(repr, options))}"
    if hint is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        return None if ok else "expected a number"
    if hint is int:
        return None if isinstance(value, int) and not isinstance(value, bool) else "expected an integer"
    if hint is str:
        return None if isinstance(value, str) else "expected a string"
    if hint is bool:
        return None if isinstance(value, bool) else "expected true or false"
    return None


def _check_param(name: str, values: Any, place: str, problems: list[Problem]) -> tuple[str, list[Any]] | None:
    dotted = ALIASES.get(name, name)
    if not isinstance(values, list) or not values:
        problems.append(Problem(place, f"grid.{name}", "expected a non-empty list of values, e.g. [0.1, 0.3]"))
        return None
    if dotted == SPEED:
        hint: Any = float
    else:
        try:
            hint = _setting_type(dotted)
        except ValueError as exc:
            problems.append(Problem(place, f"grid.{name}", f"{exc} (short names: {', '.join(ALIASES)})"))
            return None
    for v in values:
        why = _type_error(hint, v)
        if why is None and dotted == SPEED and v <= 0:
            why = "a speed must be positive"
        if why:
            problems.append(Problem(place, f"grid.{name}", f"value {v!r}: {why}"))
    return dotted, values


def _expand(entry: str, base: Path) -> list[tuple[str, Path]]:
    """(name as the study gives it, file) for one ``scenarios`` entry: a map name, file, folder or glob."""
    maps = classic_maps()
    path = base / entry
    if path.is_file():
        return [(entry, path)]
    if path.is_dir():
        found = sorted(p for p in path.iterdir()
                       if p.is_file() and p.suffix.lower() in (".geojson", ".json", *GRAPH_SUFFIXES))
        return [(os.path.relpath(p, base), p) for p in found]
    if glob.has_magic(entry):
        found = sorted(Path(p) for p in glob.glob(str(base / entry), recursive=True) if Path(p).is_file())
        return [(os.path.relpath(p, base), p) for p in found]
    if entry in maps or entry.lower() in {m.lower() for m in maps}:
        return [(entry, resolve_map(entry))]
    return []


def _list(doc: dict[str, Any], key: str, kind: type, place: str, problems: list[Problem]) -> list[Any]:
    value = doc.get(key)
    if not isinstance(value, list) or not value or not all(isinstance(v, kind) and not isinstance(v, bool)
                                                            for v in value):
        problems.append(Problem(place, key, f"expected a non-empty list of {kind.__name__} values"))
        return []
    return value


def read_study(path: str | Path) -> Study:
    """Parse and check a study file; every problem at once, else the study with all its cells."""
    from colmas_app.policies.registry import check_strategy

    path = Path(path)
    place = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(Problem(place, "", f"cannot read the study file: {exc.strerror or exc}")) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(Problem(place, "", f"not valid TOML: {exc}")) from None
    problems: list[Problem] = []
    known = {"name", "scenarios", "strategies", "seeds", "uavs", "horizon_s", "grid"}
    for extra in sorted(set(doc) - known):
        problems.append(Problem(place, extra, f"unknown key; a study has {', '.join(sorted(known))}"))
    base = path.resolve().parent
    files: list[tuple[str, Path]] = []
    for entry in _list(doc, "scenarios", str, place, problems):
        found = _expand(entry, base)
        if not found:
            problems.append(Problem(place, "scenarios", f"{entry!r} matches no file, folder or classic map "
                                                        f"(maps: {', '.join(classic_maps())})"))
        files += found
    strategies = _list(doc, "strategies", str, place, problems)
    for s in strategies:
        try:
            check_strategy(s)
        except ColmasError as exc:
            problems.append(Problem(place, "strategies", str(exc)))
    seeds_doc = doc.get("seeds", 1)
    if isinstance(seeds_doc, int) and not isinstance(seeds_doc, bool) and seeds_doc >= 1:
        seeds = list(range(seeds_doc))
    else:
        seeds = _list({"seeds": seeds_doc}, "seeds", int, place, problems)
    uavs: list[int | None] = [None]
    if "uavs" in doc:
        uavs = list(_list(doc, "uavs", int, place, problems))
        if any(n < 1 for n in uavs if n is not None):
            problems.append(Problem(place, "uavs", "team sizes must be at least 1"))
    elif any(p.suffix.lower() in GRAPH_SUFFIXES for _, p in files):
        problems.append(Problem(place, "uavs", "benchmark graphs have no UAVs of their own: give team sizes, "
                                               "e.g. uavs = [1, 2, 4]"))
    horizon = doc.get("horizon_s")
    if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int | float)
                                or not math.isfinite(horizon) or horizon <= 0):
        problems.append(Problem(place, "horizon_s", "expected a positive number of simulated seconds"))
    grid_doc = doc.get("grid", {})
    grid: list[tuple[str, list[Any]]] = []
    if not isinstance(grid_doc, dict):
        problems.append(Problem(place, "grid", "expected a table: [grid] then name = [values]"))
    else:
        for name, values in grid_doc.items():
            checked = _check_param(name, values, place, problems)
            if checked:
                grid.append(checked)
    if len({d for d, _ in grid}) != len(grid):
        problems.append(Problem(place, "grid", "a setting is given twice (a short name and its dotted path?)"))
    if problems:
        raise ScenarioError(problems)
    digests = {p: hashlib.sha256(p.read_bytes()).hexdigest() for _, p in files}
    combos = [tuple(sorted(zip([d for d, _ in grid], vals, strict=True)))
              for vals in itertools.product(*(v for _, v in grid))]
    cells = [Cell(name, str(p.resolve()), digests[p], s, n, combo, seed, float(horizon) if horizon else None)
             for (name, p), s, n, combo, seed in itertools.product(files, strategies, uavs, combos, seeds)]
    unique = list(dict.fromkeys(cells))  # a file named twice (a folder and a glob) runs once
    return Study(str(doc.get("name") or path.stem), path, tuple(unique))


def _with_settings(settings: Settings, params: dict[str, Any]) -> Settings:
    """``settings`` with each dotted parameter replaced (frozen dataclasses all the way down)."""

    def put(obj: Any, parts: list[str], value: Any) -> Any:
        if len(parts) == 1:
            return dataclasses.replace(obj, **{parts[0]: value})
        return dataclasses.replace(obj, **{parts[0]: put(getattr(obj, parts[0]), parts[1:], value)})

    for dotted, value in params.items():
        settings = put(settings, dotted.split("."), value)
    return settings


@functools.lru_cache(maxsize=32)
def _graph(path: str, digest: str) -> Any:
    """A worker process reads each map once (its drawing layout costs a second on 50 nodes); the
    digest keys the cache, so an edited file is read again. Graphs are frozen: sharing one is safe."""
    from colmas_app.graphs.readers import load_graph

    return load_graph(path)


def build_space(cell: Cell) -> tuple[Any, Any]:
    """The engine space of one cell and its engine settings, with its team size and parameters applied."""
    from colmas_app.engine.space import EngineSettings

    params = dict(cell.params)
    speed = params.pop(SPEED, None)
    if cell.is_graph:
        from colmas_app.graphs.space import graph_settings, graph_space
        from colmas_app.scenario.model import Settings

        assert cell.uavs is not None  # read_study requires team sizes with graphs
        # a classic map is found in this worker's own installation when its paths differ from the client's
        path = cell.path if Path(cell.path).is_file() else str(resolve_map(cell.scenario))
        graph = _graph(path, cell.digest)
        space = graph_space(graph, cell.uavs, seed=0)
        base = _with_settings(Settings(), params)  # a graph has no scenario: the defaults, with the cell's parameters
        settings = graph_settings(graph, seed=0, horizon_s=cell.horizon_s, learning=base.learning,
                                  warmup_fraction=base.simulation.warmup_fraction)
        if speed is not None:  # the graph space reads speeds when it prices a leg
            space.uavs = {u: dataclasses.replace(spec, speed_mps=float(speed)) for u, spec in space.uavs.items()}
        return space, settings
    from colmas_app.scenario import read_scenario
    from colmas_app.world.load import build_world

    scenario = read_scenario(cell.path)
    team = scenario.uavs
    if cell.uavs is not None:
        if cell.uavs > len(team):
            raise ColmasError(f"{cell.scenario} has {len(team)} UAV(s); uavs = {cell.uavs} needs more: "
                              "add UAVs to the scenario or lower the team size")
        team = team[: cell.uavs]
    if speed is not None:
        team = tuple(dataclasses.replace(u, speed_mps=float(speed)) for u in team)
    keep = {u.id for u in team}
    scenario = dataclasses.replace(scenario, settings=_with_settings(scenario.settings, params), uavs=team,
                                   constraints=tuple(c for c in scenario.constraints if c.uav in keep))
    # like `colmas compare`: the seed varies the run, not the layout
    return build_world(scenario, seed=0), EngineSettings.from_scenario(scenario, horizon_s=cell.horizon_s)


def row_columns() -> list[tuple[str, str]]:
    """(column, pyarrow type name) of a result row, in order."""
    from colmas_app.experiments.compare import FIGURES

    head = [("cell", "string"), ("scenario", "string"), ("scenario_name", "string"), ("strategy", "string"),
            ("uavs", "int64"), ("params", "string"), ("seed", "int64"), ("horizon_s", "float64"),
            ("status", "string"), ("error", "string")]
    tail = [("cell_wall_s", "float64"), ("cell_cpu_s", "float64"), ("host", "string"), ("pid", "int64"), ("finished_at", "string")]
    return head + [(f, "float64") for f in FIGURES] + tail


def cell_row(cell: Cell, **values: Any) -> dict[str, Any]:
    """A complete result row for ``cell``: ``values`` over NaN figures and a failed status."""
    row: dict[str, Any] = {name: (math.nan if kind == "float64" else None) for name, kind in row_columns()}
    row.update(cell=cell.key, scenario=cell.scenario, scenario_name=Path(cell.scenario).stem,
               strategy=cell.strategy, uavs=cell.uavs if cell.uavs is not None else -1,
               params=json.dumps(dict(cell.params), sort_keys=True), seed=cell.seed,
               horizon_s=cell.horizon_s if cell.horizon_s is not None else math.nan, status="failed", error="",
               host=socket.gethostname(), pid=os.getpid(), finished_at=datetime.now(UTC).isoformat())
    row.update(values)
    return row


def run_cell(cell: Cell) -> dict[str, Any]:
    """Run one cell and return its row; any error is caught and recorded in the row (``status = failed``)."""
    from colmas_app.experiments.compare import FIGURES, compare

    t0, cpu0 = time.perf_counter(), time.process_time()
    try:
        space, settings = build_space(cell)
        horizon = settings.horizon_s
        result = compare(lambda: space, [cell.strategy], seeds=[cell.seed], horizon_s=horizon, settings=settings)
        run = result.strategies[cell.strategy].runs[0]
        return cell_row(cell, status="ok", scenario_name=result.space_name or Path(cell.scenario).stem,
                        uavs=len(space.uavs), horizon_s=float(horizon),
                        cell_wall_s=time.perf_counter() - t0, cell_cpu_s=time.process_time() - cpu0, **{f: float(getattr(run, f)) for f in FIGURES})
    except Exception as exc:  # a cell never stops the study: its error is its result
        where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        at = f" (at {Path(where.filename).name}:{where.lineno})" if where else ""
        return cell_row(cell, error=f"{type(exc).__name__}: {exc}{at}", cell_wall_s=time.perf_counter() - t0)
