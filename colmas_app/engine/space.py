"""What the engine needs from the space it runs in, the settings it runs with, and the seeds of a run.

Two kinds of space answer the same questions ("which targets, where, how far, which path from here
to target m"), so policies, metrics and export never look at geometry:
:class:`colmas_app.world.world.World` (free flight over terrain, around zones) and
:class:`colmas_app.graphs.space.GraphSpace` (movement along the edges of a benchmark graph).

This module imports nothing from either at run time: both import :class:`UavSpec` from here. The engine's own
settings (:class:`EngineSettings`) are passed to it explicitly, so a space needs no scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from colmas_app.scenario.model import Constraint, Event, LearningSettings, PreferenceSettings, Scenario

if TYPE_CHECKING:  # a type only: the world package imports this module, never the other way at run time
    from colmas_app.world.geometry import Path as Route

__all__ = ["EngineSettings", "Space", "SpaceBound", "UavSpec", "run_seeds"]


def run_seeds(seed: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """(target motion, policy) seeds of a run: the first two children of the one root
    ``numpy.random.SeedSequence(seed)``. The space draws each moving target's generator from the first
    (:meth:`Space.fork`), the policy each UAV's exploration generator from the second, so one seed
    reproduces the whole run and the streams never overlap."""
    motion, policy = np.random.SeedSequence(seed).spawn(2)
    return motion, policy


@dataclass(frozen=True)
class UavSpec:
    """A UAV's fixed properties in the space's local frame."""

    id: str
    start_xy: tuple[float, float]
    """Start position [m]."""
    speed_mps: float
    altitude_m: float
    """Flight altitude [m AMSL] (0 on a graph)."""
    perception_radius_m: float
    colour: str


@dataclass(frozen=True)
class EngineSettings:
    """How the engine runs: horizon, step, warm-up, learning settings, timed events, reward.

    :meth:`from_scenario` reads them from a scenario; a graph space gets them from
    :func:`colmas_app.graphs.space.graph_settings`.
    """

    name: str = ""
    """What the run is on (the scenario's or graph's name), for reports."""
    seed: int = 0
    """The root seed when :meth:`~colmas_app.engine.engine.Engine.reset` is given none."""
    horizon_s: float = 200_000.0
    """T [s]: a headless run's length and the paper's reward scale."""
    dt_s: float = 1.0
    """Step [s] while targets move (otherwise the engine jumps from decision to decision)."""
    warmup_fraction: float = 0.5
    """Fraction of a run treated as warm-up; steady-state metrics cover the rest."""
    learning: LearningSettings = field(default_factory=LearningSettings)
    """The learner's settings (pattern window and convergence are the engine's too)."""
    events: tuple[Event, ...] = ()
    """Timed scenario edits (need a space built from a scenario)."""
    reward: str | None = None
    """Name of the reward object (:data:`colmas_app.engine.rewards.REWARDS`); None: the one the learner's
    design was made for (``team`` for ``paper``; for ``colmas``, ``colmas`` under the default preferences
    and ``weighted`` under any others)."""
    preferences: PreferenceSettings = field(default_factory=PreferenceSettings)
    """The objective's weights (``colmas.preferences``), which the ``weighted`` reward prices transitions by."""

    @property
    def reward_name(self) -> str:
        if self.reward is not None:
            return self.reward
        if self.learning.learner == "paper":
            return "team"
        return "colmas" if self.preferences.is_default else "weighted"

    @classmethod
    def for_space(cls, space: Space) -> EngineSettings:
        """The settings of the space's scenario, or the defaults (with the space's seed) when it has none."""
        scenario = space.scenario
        return cls.from_scenario(scenario) if scenario is not None else cls(seed=space.seed)

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, seed: int | None = None,
                      horizon_s: float | None = None) -> EngineSettings:
        s = scenario.settings
        sim = s.simulation
        return cls(name=s.name, seed=sim.seed if seed is None else seed,
                   horizon_s=sim.horizon_s if horizon_s is None else horizon_s, dt_s=sim.dt_s,
                   warmup_fraction=sim.warmup_fraction, learning=s.learning, events=s.events,
                   preferences=s.preferences)


class Space(Protocol):
    """The questions the engine asks of the space it runs in (all positions local metres, times seconds)."""

    seed: int
    """The seed the space was built with (the engine's default root seed)."""
    version: int
    """Changes whenever targets or travel costs change."""
    visit_radius_m: float
    uavs: dict[str, UavSpec]
    passes_nodes: bool
    """Whether legs fly over targets on the way, which then count as visits (graphs: SimPatrol's rule)."""

    @property
    def scenario(self) -> Scenario | None:
        """The scenario a geographic space was built from (timed events and live edits need it); None on a graph."""
        ...

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """Per-UAV constraints (no-flight targets and paths, desired paths) by target id."""
        ...

    @property
    def target_ids(self) -> list[str]: ...

    def target_position(self, target: str) -> np.ndarray: ...

    def cost_matrix(self) -> np.ndarray:
        """(M, M) travel distances [m] between targets, in ``target_ids`` order (inf = unreachable)."""
        ...

    def costs_from(self, uav: str, xy: np.ndarray) -> np.ndarray:
        """(M,) travel distances [m] from a free position to every target."""
        ...

    def costs_from_many(self, queries: Sequence[tuple[str, np.ndarray]]) -> list[np.ndarray]:
        """:meth:`costs_from` for many (UAV, position) pairs at once (a space may batch them)."""
        ...

    def plan(self, uav: str, xy: np.ndarray, target: str, *, from_target: str | None = None) -> Route:
        """The path from ``xy`` to ``target``; ``from_target`` says ``xy`` is that target (paths may be cached)."""
        ...

    def nodes_on(self, path: Route) -> tuple[str, ...]:
        """The targets at the path's points when the space counts fly-overs (``passes_nodes``), else ()."""
        ...

    def moving(self) -> bool: ...

    def advance_targets(self, dt_s: float) -> None: ...

    def danger_crossings(self, path: Route, flown_m: float | None = None) -> int:
        """Danger zones entered along the path, or along its first ``flown_m`` metres."""
        ...

    def perceive(self, uav: str, xy: np.ndarray) -> list[str]: ...

    def update(self, scenario: Scenario) -> None:
        """A live edit of a geographic space (a graph space accepts only its own, unchanged scenario)."""
        ...

    def fork(self, seed: np.random.SeedSequence) -> Space:
        """A space in this one's initial state with its own moving parts (targets' motion drawn from
        ``seed``), sharing what never changes (terrain, planners). Runs use forks, so the space they
        were given is never changed."""
        ...


@runtime_checkable
class SpaceBound(Protocol):
    """A policy that reads the space it runs on before it starts: :meth:`Engine.reset` and
    :meth:`Engine.use_policy` call :meth:`bind` with the run's own fork of the space (so live edits and
    timed events reach it) and the run's settings, before the policy's ``reset``."""

    def bind(self, space: Space, settings: EngineSettings) -> None:
        """Take what the policy needs from ``space`` and ``settings`` (e.g. the preferences' plan)."""
