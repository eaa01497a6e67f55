"""The one interface every patrolling strategy implements, and the context it decides in.

A policy answers one question: UAV ``u`` has just reached target ``at`` (or is at its start, ``at is
None``); which target next? It may read the :class:`PatrolContext` (travel costs, the central node's
last-visit times, where the other UAVs are heading, the per-UAV constraints) and must return a target
the context allows (:meth:`PatrolContext.allowed_next`). Policies never move UAVs.

Constraint semantics (paper §5, Figure 4), applied here for every strategy alike:

- ``no_flight_target`` (u, m): u never chooses m.
- ``no_flight_path`` (u, a → b): u, having reached a, never chooses b next.
- ``desired_path`` (u, a → b): u, having reached a, always goes to b next (with several desired paths
  out of a, it chooses among them). A desired path to a forbidden target is ignored.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from colmas_app.policies.baselines import HpccArrays
    from colmas_app.policies.qlearning import LearnerArrays

__all__ = ["FastPolicy", "PatrolContext", "Policy", "UavConstraints"]


@dataclass
class UavConstraints:
    """One UAV's constraints, by target id."""

    no_targets: set[str] = field(default_factory=set)
    no_paths: set[tuple[str, str]] = field(default_factory=set)
    desired: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class PatrolContext:
    """What a policy may read when it decides. The engine owns it and keeps it current."""

    time_s: float
    target_ids: list[str]
    """Targets that exist now, in a fixed order; arrays below are indexed the same way."""
    cost_m: np.ndarray
    """(M, M) shortest flight distance [m] between targets (inf where unreachable)."""
    last_visit_s: np.ndarray
    """(M,) time of the last visit of each target (the central node's knowledge)."""
    uav_ids: list[str]
    speed_mps: dict[str, float]
    heading: dict[str, str | None]
    """Each UAV's current destination (its announced intention), None while it decides."""
    constraints: dict[str, UavConstraints]
    idleness_integral: float = 0.0
    """∫ I(t) dt from the start to ``time_s`` [target·s²] (for the paper's team reward)."""
    horizon_s: float = 1.0
    """T of the paper's reward."""
    version: int = 0
    """Changes whenever targets or travel costs change (policies re-derive candidate sets)."""
    perceive: Callable[[str], list[str]] | None = None
    """Targets the UAV sees now (radius + line of sight over the DEM), nearest first."""
    start_cost_m: dict[str, np.ndarray] = field(default_factory=dict)
    """(M,) distance [m] from a UAV's current position to each target, for decisions away from a target."""
    hold_s: dict[str, float] = field(default_factory=dict)
    """A policy may set ``hold_s[uav]`` in :meth:`Policy.choose` to make that UAV loiter where it is for so
    many seconds before it leaves for the chosen target (e.g. to take its slot on a shared tour)."""
    priority: dict[str, float] = field(default_factory=dict)
    """Target id → its ``priority`` (the ``weighted`` objective's weight; 1 when absent), as the space's
    scenario has it now (timed events and live edits included)."""
    rewards: dict[str, float] = field(default_factory=dict)
    """The environment's reward for each UAV's transition that has just ended, set at its decision point
    (absent after a start or a world change); see :mod:`colmas_app.engine.rewards`. Learners read it."""
    regime: int = 0
    """A policy adds 1 when it changes, on its own, what the team flies (a plan on trial gives way to the next, or
    to the best one): the engine then starts every UAV's pattern record anew, as after a world change (the flight
    before it is not the pattern that follows; on moving_targets the plan kept after the open policy's trial
    converged in 6 of 9 seeds while the old flight was flushed out of the record, in 9 of 9 with it restarted)."""

    def __post_init__(self) -> None:
        self.index = {t: i for i, t in enumerate(self.target_ids)}

    def idleness(self) -> np.ndarray:
        """(M,) idleness of each target now [s]."""
        return self.time_s - self.last_visit_s

    def costs_from(self, uav: str, at: str | None) -> np.ndarray:
        """(M,) distances [m] from where ``uav`` is (target ``at``, or its current position) to each target."""
        if at is not None and at in self.index:
            return self.cost_m[self.index[at]]
        return self.start_cost_m[uav]

    def allowed_next(self, uav: str, at: str | None) -> np.ndarray:
        """(M,) bool: targets ``uav`` may choose next, after the constraints and reachability."""
        costs = self.costs_from(uav, at)
        ok = np.isfinite(costs)
        if at is not None and at in self.index and len(self.target_ids) > 1:
            ok[self.index[at]] = False
        c = self.constraints.get(uav)
        if c is None:
            return ok
        for t in c.no_targets:
            if t in self.index:
                ok[self.index[t]] = False
        if at is not None:
            for a, b in c.no_paths:
                if a == at and b in self.index:
                    ok[self.index[b]] = False
            wanted = [self.index[b] for b in c.desired.get(at, []) if b in self.index and ok[self.index[b]]]
            if wanted:
                only = np.zeros_like(ok)
                only[wanted] = True
                return only
        return ok


class Policy(Protocol):
    """A patrolling strategy (the learner or a baseline)."""

    name: str

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        """Start afresh on the context's targets (called once before the first decision)."""

    def world_changed(self, ctx: PatrolContext) -> None:
        """Targets, zones or costs changed while running: re-derive what depends on them, keep what was learned."""

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        """The next target of ``uav``, which has just reached ``at`` (None: it is away from any target)."""
        ...


@runtime_checkable
class FastPolicy(Protocol):
    """A policy whose decisions the engine's compiled loop (:mod:`colmas_app.engine.fast_forward`) can make, with
    its state as arrays (:class:`~colmas_app.policies.qlearning.QLearningPolicy`,
    :class:`~colmas_app.policies.baselines.HpccPolicy`). The engine checks this before it loads the compiled
    path, so a policy without it (``planned``, the planners) never loads numba."""

    compiled: bool
    """Its own decisions are compiled already (numba is loaded at :meth:`Policy.reset`: hpcc), so the engine's
    ``fast_forward="auto"`` need not wait :data:`~colmas_app.engine.engine.AUTO_FAST_AFTER` decisions."""

    def to_arrays(self, ctx: PatrolContext) -> LearnerArrays | HpccArrays | None:
        """The state as arrays for a compiled stretch (None: this stretch runs on the plain loop)."""

    def from_arrays(self, arrays: Any) -> None:
        """Take back the state the compiled stretch changed in place."""
