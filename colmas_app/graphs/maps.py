"""The classic patrolling maps shipped in the package (``colmas_app/data/maps/``), addressable by name.

``map_a``, ``map_b``, ``map_circle``, ``map_corridor``, ``map_grid``, ``map_islands`` are SimPatrol's
XML maps (Santana et al. 2004, Machado et al. 2002); ``1r5``, ``DIAG_floor1``, ``DIAG_labs``,
``broughton``, ``cumberland``, ``example``, ``grid`` are ROS patrolling_sim graphs. Origin and
licence of each file: ``colmas_app/data/maps/README.md``.

:func:`resolve_map` turns what a user typed (a path or a name) into a file: an existing path wins, a
bare word that is not a file is looked up among the names, and an unknown name is a
:class:`~colmas_app.errors.ScenarioError` listing every known name.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from colmas_app.errors import Problem, ScenarioError

if TYPE_CHECKING:
    from colmas_app.graphs.graph import PatrolGraph

__all__ = ["MAPS_DIR", "GRAPH_SUFFIXES", "classic_maps", "is_graph_ref", "load_map", "resolve_map"]

MAPS_DIR = Path(__file__).resolve().parents[1] / "data" / "maps"
"""The folder of the shipped maps, one sub-folder per format."""

GRAPH_SUFFIXES = (".xml", ".graph")
"""File suffixes read as benchmark graphs (everything else is a scenario GeoJSON)."""


def classic_maps() -> dict[str, Path]:
    """Every shipped map by name (its file stem), sorted by name."""
    found = sorted(p for p in MAPS_DIR.glob("*/*") if p.suffix in GRAPH_SUFFIXES)
    return {p.stem: p for p in sorted(found, key=lambda p: p.stem.lower())}


def _bare_word(ref: str) -> bool:
    return bool(ref) and "/" not in ref and "\\" not in ref and Path(ref).suffix == ""


def is_graph_ref(ref: str | None) -> bool:
    """True for a benchmark graph: a ``.xml`` / ``.graph`` path or a bare word that is not a file (a map name)."""
    if ref is None:
        return False
    if Path(ref).suffix.lower() in GRAPH_SUFFIXES:
        return True
    return _bare_word(ref) and not Path(ref).exists()


def resolve_map(ref: str | Path) -> Path:
    """The file for ``ref``: an existing path as it is, else the shipped map of that name (exact, then any case)."""
    path = Path(ref)
    if path.is_file():
        return path
    text = str(ref)
    maps = classic_maps()
    if _bare_word(text):
        if text in maps:
            return maps[text]
        folded = {name.lower(): p for name, p in maps.items()}
        if text.lower() in folded:
            return folded[text.lower()]
        message = "no such file and no classic map of that name"
    else:
        message = "no such file"
    raise ScenarioError(Problem(text, "", f"{message}; give a path to a SimPatrol .xml or patrolling_sim .graph "
                                          f"file, or one of the classic maps: {', '.join(maps)}"))


def load_map(ref: str | Path) -> PatrolGraph:
    """:func:`~colmas_app.graphs.readers.load_graph` of :func:`resolve_map` (a path or a classic map name)."""
    from colmas_app.graphs.readers import load_graph

    return load_graph(resolve_map(ref))
