"""Open what a run works on: a scenario file or a classic patrolling map, as a space with its settings."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from colmas_app.engine.space import EngineSettings, Space
from colmas_app.errors import ColmasError

if TYPE_CHECKING:
    from colmas_app.terrain import Terrain

__all__ = ["GRAPH_SUFFIXES", "is_graph", "open_space"]

GRAPH_SUFFIXES = (".xml", ".graph")


def is_graph(path: str) -> bool:
    return Path(path).suffix.lower() in GRAPH_SUFFIXES


def open_space(path: str | None, *, uavs: int | None, seed: int | None,
               sim_time_s: float | None) -> tuple[Space, EngineSettings, Terrain | None]:
    """The space, engine settings and terrain (None on a graph) of a scenario file or a benchmark graph
    (``--uavs`` sets the team size of a graph)."""
    if path is not None and is_graph(path):
        from colmas_app.graphs import load_graph
        from colmas_app.graphs.space import graph_settings, graph_space

        if uavs is None:
            uavs = 1
        if uavs < 1:
            raise ColmasError(f"--uavs must be at least 1, got {uavs}")
        graph = load_graph(path)
        return (graph_space(graph, uavs, seed=seed or 0),
                graph_settings(graph, seed=seed or 0, horizon_s=sim_time_s), None)
    if uavs is not None:
        raise ColmasError("--uavs applies to benchmark graphs (.xml, .graph); a scenario file lists its UAVs")
    from colmas_app.world.load import open_scenario

    scenario, world = open_scenario(path, seed=seed)  # the seed drives moving targets too
    return world, EngineSettings.from_scenario(scenario, seed=seed), world.terrain


