"""Open a scenario for simulation: read it, load its terrain, place it in a World, check its geometry.

Every problem found is raised together in one :class:`ScenarioError`: the structural ones of the file
first (then the terrain cannot be trusted to be what was meant), else the DEM's, else the geometric
ones (outside the terrain, inside a no-flight zone, unreachable).
"""

from __future__ import annotations

import os
from pathlib import Path

from colmas_app.errors import Problem, ScenarioError
from colmas_app.scenario.geojson_io import read_scenario
from colmas_app.scenario.model import Scenario
from colmas_app.scenario.validation import team_problems
from colmas_app.terrain import DEFAULT_DEM, Terrain, default_terrain
from colmas_app.world.checks import placement_problems
from colmas_app.world.world import World

__all__ = ["load_terrain", "open_scenario", "build_world", "DEFAULT_SCENARIO"]

DEFAULT_SCENARIO = Path(__file__).resolve().parents[1] / "data" / "default_scenario.geojson"
"""The embedded default scenario (opened by ``colmas serve`` without a file)."""


def load_terrain(scenario: Scenario) -> Terrain:
    """The scenario's DEM (relative to its file), or the embedded default terrain."""
    dem, cell_m = scenario.settings.terrain.dem, scenario.settings.terrain.cell_m
    if dem is None and cell_m is None:
        return default_terrain()
    from colmas_app.terrain.dem import load_dem  # rasterio loads only when a DEM file is read

    if dem is None:
        return load_dem(DEFAULT_DEM, cell_m=cell_m)
    path = Path(dem)
    if not path.is_absolute() and scenario.base_dir:
        path = Path(scenario.base_dir) / path
    if not path.exists():
        raise ScenarioError(Problem("colmas.terrain", "dem", f"DEM file {str(path)!r} does not exist: fix the path "
                                    "(relative to the scenario file) or remove it to use the default terrain"))
    return load_dem(path, cell_m=scenario.settings.terrain.cell_m)


def build_world(scenario: Scenario, terrain: Terrain | None = None, *, check: bool = True,
                seed: int | None = None) -> World:
    """A World for the scenario (``seed`` overrides the scenario's); with ``check``, raise every problem that
    makes it impossible to run (no UAV, no target, a UAV forbidden every target) or, when there is none,
    every geometric problem at once."""
    if check:
        team = team_problems(scenario)
        if team:
            raise ScenarioError(team)
    terrain = terrain if terrain is not None else load_terrain(scenario)
    if check:
        off_map, _ = placement_problems(scenario, terrain)
        if off_map:  # a World needs finite local coordinates for every zone and motion
            raise ScenarioError(off_map)
    world = World(scenario, terrain, seed=seed)
    if check:
        problems = world.geometry_problems()
        if problems:
            raise ScenarioError(problems)
    return world


def open_scenario(path: str | os.PathLike[str] | None, *, seed: int | None = None) -> tuple[Scenario, World]:
    """Read, load and check a scenario file (None = the embedded default); ``seed`` overrides the file's."""
    p = Path(path) if path is not None else DEFAULT_SCENARIO
    scenario = read_scenario(p)
    try:
        return scenario, build_world(scenario, seed=seed)
    except ScenarioError as exc:
        raise ScenarioError(exc.problems, source=str(p)) from None
