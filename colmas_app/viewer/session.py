"""The one editing session every browser tab shares: the scenario, undo/redo, selection and validation.

No GUI here. Panels call :meth:`EditSession.apply` with a new (frozen) Scenario; the session keeps
the previous ones on an undo stack, validates the new one (structure, and geometry on the terrain)
and tells its listeners. One lock guards it, because viser runs callbacks from a thread pool.
"""

from __future__ import annotations

import re
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from colmas_app.errors import Problem, ScenarioError
from colmas_app.scenario.geojson_io import scenario_from_dict, scenario_to_dict
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import Terrain
from colmas_app.world.world import World

__all__ = ["Change", "EditSession", "problem_feature_id", "validate"]

_FEATURE_PLACE = re.compile(r"^feature '([^']+)'")


def problem_feature_id(problem: Problem) -> str | None:
    """The feature id a problem names (its place reads ``feature 'ID'``), if any."""
    m = _FEATURE_PLACE.match(problem.place)
    return m.group(1) if m else None


def validate(scenario: Scenario, terrain: Terrain) -> list[Problem]:
    """Every problem of a scenario: structural (as the file reader sees it), then geometric on the terrain."""
    try:
        scenario_from_dict(scenario_to_dict(scenario))
    except ScenarioError as exc:
        return list(exc.problems)
    try:
        return World(scenario, terrain).geometry_problems()
    except Exception as exc:  # a geometry the world cannot even build is a problem to show, not a crash
        traceback.print_exc()
        return [Problem("scenario", "", f"cannot check the geometry: {type(exc).__name__}: {exc}")]


@dataclass(frozen=True)
class Change:
    """What a listener learns after every edit, undo, redo or terrain change."""

    scenario: Scenario
    previous: Scenario
    label: str
    """What happened (``add target t-3``, ``undo``...)."""
    problems: tuple[Problem, ...]


class EditSession:
    """The shared scenario with its history; thread-safe."""

    def __init__(self, scenario: Scenario, terrain: Terrain, *, history: int = 200,
                 validator: Callable[[Scenario, Terrain], list[Problem]] = validate) -> None:
        self.lock = threading.RLock()
        self._scenario = scenario
        self._terrain = terrain
        self._history = history
        self._validator = validator
        self._undo: list[Scenario] = []
        self._redo: list[Scenario] = []
        self._problems: tuple[Problem, ...] = tuple(validator(scenario, terrain))
        self._selected: str | None = None
        self._also: tuple[str, ...] = ()
        """Features selected with shift besides :attr:`selected` (in the order they were added)."""
        self._on_change: list[Callable[[Change], None]] = []
        self._on_select: list[Callable[[str | None], None]] = []

    # ------------------------------------------------------------------ reading
    @property
    def scenario(self) -> Scenario:
        return self._scenario

    @property
    def terrain(self) -> Terrain:
        return self._terrain

    @property
    def problems(self) -> tuple[Problem, ...]:
        return self._problems

    @property
    def valid(self) -> bool:
        return not self._problems

    def problem_ids(self) -> set[str]:
        """Ids of the features named by the current problems."""
        return {fid for p in self._problems if (fid := problem_feature_id(p)) is not None}

    @property
    def selected(self) -> str | None:
        return self._selected

    @property
    def selection(self) -> tuple[str, ...]:
        """Every selected feature id, the primary one (:attr:`selected`, the last added) last."""
        return (*self._also, self._selected) if self._selected is not None else self._also

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    # ------------------------------------------------------------------ listeners
    def on_change(self, callback: Callable[[Change], None]) -> Callable[[Change], None]:
        self._on_change.append(callback)
        return callback

    def on_select(self, callback: Callable[[str | None], None]) -> Callable[[str | None], None]:
        self._on_select.append(callback)
        return callback

    # ------------------------------------------------------------------ edits
    def apply(self, scenario: Scenario, label: str) -> bool:
        """Make ``scenario`` current (undoable); False when it equals the current one."""
        with self.lock:
            if scenario == self._scenario:
                return False
            self._undo.append(self._scenario)
            del self._undo[:-self._history]
            self._redo.clear()
            self._set(scenario, label)
        return True

    def undo(self) -> bool:
        with self.lock:
            if not self._undo:
                return False
            self._redo.append(self._scenario)
            self._set(self._undo.pop(), "undo")
        return True

    def redo(self) -> bool:
        with self.lock:
            if not self._redo:
                return False
            self._undo.append(self._scenario)
            self._set(self._redo.pop(), "redo")
        return True

    def set_terrain(self, terrain: Terrain, scenario: Scenario | None = None) -> None:
        """Switch terrain (and optionally the scenario pointing at it); the history is kept."""
        with self.lock:
            self._terrain = terrain
            new = self._scenario if scenario is None else scenario
            if new != self._scenario:
                self._undo.append(self._scenario)
                self._redo.clear()
            self._set(new, "terrain")

    def select(self, feature_id: str | None) -> None:
        """Select one feature (None: nothing); a shift-built selection is dropped."""
        with self.lock:
            if feature_id is not None and self._scenario.get(feature_id) is None:
                feature_id = None
            if feature_id == self._selected and not self._also:
                return
            self._selected, self._also = feature_id, ()
        self._tell_selection()

    def toggle(self, feature_id: str) -> None:
        """Shift+click: add a feature to the selection (it becomes the primary one), or take it out."""
        with self.lock:
            if self._scenario.get(feature_id) is None:
                return
            ids = list(self.selection)
            if feature_id in ids:
                ids.remove(feature_id)
            else:
                ids.append(feature_id)
            self._also, self._selected = tuple(ids[:-1]), (ids[-1] if ids else None)
        self._tell_selection()

    def _tell_selection(self) -> None:
        for cb in list(self._on_select):
            cb(self._selected)

    def _set(self, scenario: Scenario, label: str) -> None:
        previous = self._scenario
        problems = tuple(self._validator(scenario, self._terrain))  # before anyone sees the new scenario
        kept = tuple(i for i in self.selection if scenario.get(i) is not None)
        dropped = kept != self.selection
        if dropped:  # before the new scenario is seen: a reader never sees it with a deleted feature selected
            self._also, self._selected = kept[:-1], (kept[-1] if kept else None)
        self._scenario, self._problems = scenario, problems
        if dropped:
            self._tell_selection()
        change = Change(scenario, previous, label, self._problems)
        for cb in list(self._on_change):
            cb(change)
