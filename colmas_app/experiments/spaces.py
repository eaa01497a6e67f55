"""Open what a run works on: a scenario file or a classic patrolling map, as a space with its settings."""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.engine.space import EngineSettings, Space
from colmas_app.errors import ColmasError

if TYPE_CHECKING:
    from colmas_app.terrain import Terrain

__all__ = ["open_space"]


def open_space(path: str | None, *, uavs: int | None, seed: int | None,
               sim_time_s: float | None) -> tuple[Space, EngineSettings, Terrain | None]:
    """The space, engine settings and terrain (None on a graph) of a scenario file, a benchmark graph file
    or a classic map name (``--uavs`` sets the team size of a graph)."""
    from colmas_app.graphs.maps import is_graph_ref

    if is_graph_ref(path):
        from colmas_app.graphs.maps import load_map
        from colmas_app.graphs.space import graph_settings, graph_space

        if uavs is None:
            uavs = 1
        if uavs < 1:
            raise ColmasError(f"--uavs must be at least 1, got {uavs}")
        graph = load_map(str(path))
        return (graph_space(graph, uavs, seed=seed or 0),
                graph_settings(graph, seed=seed or 0, horizon_s=sim_time_s), None)
    if uavs is not None:
        raise ColmasError("--uavs applies to benchmark graphs (.xml, .graph, classic map names); "
                         "a scenario file lists its UAVs")
    from colmas_app.world.load import open_scenario

    scenario, world = open_scenario(path, seed=seed)  # the seed drives moving targets too
    return world, EngineSettings.from_scenario(scenario, seed=seed), world.terrain


