"""Classic patrolling benchmark maps (SimPatrol XML, ROS patrolling_sim ``.graph``) as patrol graphs.

The graph type and the readers (networkx, scipy) are imported on first use, so telling a map name
from a scenario file (:func:`colmas_app.graphs.maps.is_graph_ref`) loads neither.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.lazy import lazy_attributes

if TYPE_CHECKING:
    from colmas_app.graphs.graph import PatrolGraph, build_graph
    from colmas_app.graphs.readers import load_graph, read_patrolling_sim, read_simpatrol

__all__ = ["PatrolGraph", "build_graph", "load_graph", "read_patrolling_sim", "read_simpatrol"]
# GraphSpace lives in colmas_app.graphs.space: it needs the world and engine modules, which the readers do not.

__getattr__ = lazy_attributes(__name__, {
    "PatrolGraph": "colmas_app.graphs.graph",
    "build_graph": "colmas_app.graphs.graph",
    "load_graph": "colmas_app.graphs.readers",
    "read_patrolling_sim": "colmas_app.graphs.readers",
    "read_simpatrol": "colmas_app.graphs.readers",
})
