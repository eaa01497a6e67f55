"""The baseline strategies the learner is compared with, all behind the :class:`Policy` interface.

=============  ==================================================================================
``cyclic``     Chevaleyre 2004: one TSP tour, UAVs evenly spaced on it in time
               (:class:`~colmas_app.policies.tour_baselines.CyclicPolicy`).
``partition``  one tour per UAV over a balanced piece of the targets
               (:class:`~colmas_app.policies.tour_baselines.PartitionPolicy`).
``nearest``    the paper's nearest-neighbour strategy (§7): fly to the closest target. From a target
               the closest other target is usually the one just left, so UAVs ping-pong between two
               targets and abandon the rest: its idleness grows with the horizon. That is the point
               of the baseline, not a bug.
``reactive``   Machado et al. 2002's *conscientious reactive* agent: among its neighbours, go to
               the one *it* visited longest ago (its own memory, no communication). Neighbours are
               the k nearest targets (k = ``LearningSettings.actions``), repaired until every
               target stays reachable (:func:`~colmas_app.policies.candidates.build_candidates`),
               the learner's own action sets without tour links; on a benchmark graph that is
               the k nearest in the metric closure, close to the graph's adjacency.
``hpcc``       Almeida et al. 2004's *heuristic pathfinder cognitive coordinated* agents, as read
               here: a central coordinator gives a UAV that reached its goal a new goal anywhere,
               the target with the most idleness per unit of travel, ``I / d`` (shared idleness
               over distance from the UAV), among the targets no other UAV is heading for or
               aiming at; the *pathfinder* then routes it through idle targets: each next stop is
               the most idle unclaimed target that brings it closer to the goal while the whole
               route stays within 1.5x the direct distance (else the goal itself). Measured on
               SimPatrol Map A (5 and 10 agents): ``I / d`` 1.4-1.6x cyclic, a normalised
               ``I/I_max - d/d_max`` 2.1x; ``I / d**2`` (``distance_power=2``) 1.25-1.3x but worse
               for a single agent. A route budget of 1.5x beat 1.25x on the geographic scenarios.
``random``     a uniformly drawn allowed target, from the seed given to ``reset``.
=============  ==================================================================================

Every strategy chooses only among ``ctx.allowed_next`` (no-flight targets and paths, desired paths)
and re-derives what depends on the costs in ``world_changed``. All are deterministic under the seed
passed to ``reset``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.candidates import CandidateSets, build_candidates, nearest_actions
from colmas_app.policies.tour_baselines import CyclicPolicy, PartitionPolicy

__all__ = [
    "CyclicPolicy",
    "HPCC_MAX_PAIRS",
    "HpccArrays",
    "HpccPolicy",
    "NearestPolicy",
    "PartitionPolicy",
    "RandomPolicy",
    "ReactivePolicy",
]


def _best(candidates: np.ndarray, *keys: np.ndarray) -> int:
    """The candidate minimising ``keys`` (arrays over all targets) lexicographically, first key first;
    remaining ties go to the earlier candidate."""
    left = np.asarray(candidates)
    for key in keys:
        values = key[left]
        left = left[values == values.min()]
        if left.size == 1:
            break
    return int(left[0])


def _allowed(ctx: PatrolContext, uav: str, at: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the allowed targets, costs from here); raises when nothing is allowed."""
    allowed = ctx.allowed_next(uav, at)
    idx = np.flatnonzero(allowed)
    if idx.size == 0:
        raise ValueError(f"{uav} may not fly to any target from {at or 'its position'}")
    return idx, ctx.costs_from(uav, at)


class NearestPolicy:
    """The closest allowed target (ties by target order)."""

    name = "nearest"

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        """Nothing to prepare."""

    def world_changed(self, ctx: PatrolContext) -> None:
        """Nothing depends on the costs between decisions."""

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        idx, costs = _allowed(ctx, uav, at)
        return ctx.target_ids[_best(idx, costs)]


class RandomPolicy:
    """A uniformly drawn allowed target."""

    name = "random"

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.rng = np.random.default_rng(seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        """Nothing depends on the costs."""

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        idx, _ = _allowed(ctx, uav, at)
        return ctx.target_ids[int(idx[self.rng.integers(idx.size)])]


class ReactivePolicy:
    """Conscientious reactive: the neighbour this UAV itself visited longest ago."""

    name = "reactive"

    def __init__(self, k: int = 3) -> None:
        if k < 1:
            raise ValueError(f"the reactive agent needs at least one neighbour per target, got k = {k}")
        self.k = k
        self.sets: dict[str, CandidateSets] = {}
        self.own_visit_s: dict[str, dict[str, float]] = {}
        """Per UAV: target id → when this UAV last visited it."""
        self.appeared_s: dict[str, float] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.own_visit_s = {u: {} for u in ctx.uav_ids}
        self.appeared_s = {t: ctx.time_s for t in ctx.target_ids}
        self._build(ctx)

    def world_changed(self, ctx: PatrolContext) -> None:
        for t in ctx.target_ids:
            self.appeared_s.setdefault(t, ctx.time_s)
        self._build(ctx)

    def _build(self, ctx: PatrolContext) -> None:
        self.sets = {u: build_candidates(ctx, u, self.k, mode="nearest") for u in ctx.uav_ids}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        own = self.own_visit_s.setdefault(uav, {})
        if at is not None:
            own[at] = ctx.time_s
        allowed = ctx.allowed_next(uav, at)
        costs = ctx.costs_from(uav, at)
        sets = self.sets.get(uav)
        if at is not None and at in ctx.index and sets is not None:
            neighbours = list(sets.actions[ctx.index[at]])
        else:
            neighbours = nearest_actions(costs[None, :], allowed[None, :], self.k)[0]
        cand = np.array([j for j in neighbours if allowed[j]], dtype=int)
        if cand.size == 0:
            cand, _ = _allowed(ctx, uav, at)
        last = np.array([own.get(t, self.appeared_s.get(t, 0.0)) for t in ctx.target_ids])
        return ctx.target_ids[_best(cand, last, costs)]


HPCC_MAX_PAIRS = 1 << 21
"""The compiled loop keeps (UAV, target, target) arrays for hpcc (rows and legs, ~60 bytes an entry): beyond this
many entries (e.g. 10 UAVs x 500 targets) the plain loop runs instead."""


@dataclass
class HpccArrays:
    """An :class:`HpccPolicy`'s state as arrays, for the engine's compiled stretch of decisions
    (:func:`colmas_app.engine.fast_kernel.run_hpcc`, which calls :func:`~colmas_app.policies.hpcc_kernel.step`
    as :meth:`HpccPolicy.choose` does). Indices: UAV ``u`` in ``ctx.uav_ids`` order, target ``i``, ``j``."""

    goal: np.ndarray
    """(U,) each UAV's goal (-1: none), changed in place."""
    budget_m: np.ndarray
    """(U,) how much further each may fly on its way to its goal, changed in place."""
    cost_m: np.ndarray
    """(M, M) the cost matrix."""
    costs: np.ndarray
    """(U, M, M) the policy's cached rows from each target: costs, allowed next, eligible as a goal, distance term."""
    allowed: np.ndarray
    eligible: np.ndarray
    denominator: np.ndarray
    slack: float


class HpccPolicy:
    """Heuristic pathfinder cognitive coordinated: coordinated goals, routed through idle targets.

    A decision is one compiled call (:func:`colmas_app.policies.hpcc_kernel.step`) over arrays kept per
    world version and cost matrix: for each (UAV, target it is at), the allowed next targets, the targets it may
    take as a goal and the distance term ``max(d, 1e-9) ** p``; only the claimed targets (the others' goals and
    headings) and the idleness are read afresh. The decisions are the plain reading's
    (``tests/policies/hpcc_reference.py``), measured ``benchmarks/bench_hpcc.py``. :meth:`to_arrays` gives the
    state to the engine's compiled loop, which calls the same step.
    """

    name = "hpcc"
    compiled = True
    """Its decisions are compiled (numba is loaded at :meth:`reset`), so the engine's ``fast_forward="auto"``
    need not wait :data:`~colmas_app.engine.engine.AUTO_FAST_AFTER` decisions (the numba import it saves short
    runs is paid already)."""

    def __init__(self, *, distance_power: float = 1.0, slack: float = 0.5) -> None:
        self.distance_power = distance_power
        self.slack = slack
        self.goals: dict[str, str] = {}
        self.budget_m: dict[str, float] = {}
        """Per UAV, how much further it may fly on its way to its goal (``(1 + slack)`` x the direct distance)."""
        self._rows: dict[tuple[str, int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        """Per (UAV, index of the target it is at): costs, allowed, eligible, distance term (see :meth:`_masks`)."""
        self._stack: HpccArrays | None = None
        """Every row stacked (made by :meth:`to_arrays`, kept with the rows)."""
        self._ctx: PatrolContext | None = None
        self._version = -1
        self._cost_m: np.ndarray | None = None
        """The context, its version and its cost matrix (a new one while targets move) the rows were made for."""
        self._cost = np.zeros((0, 0))
        self._slot: dict[str, int] = {}
        """Each UAV's index in ``ctx.uav_ids``."""
        self._goal = np.zeros(0, dtype=np.int64)
        self._budget = np.zeros(0)
        self._heading = np.zeros(0, dtype=np.int64)
        self._claimed = np.zeros(0, dtype=np.uint8)
        """Per UAV goal index, budget and heading index (``goals``/``budget_m`` as of the last sync), scratch row."""

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.goals, self.budget_m, self._rows, self._stack, self._ctx = {}, {}, {}, None, None
        from colmas_app.policies.hpcc_kernel import step  # numba: loaded only when hpcc runs

        self._step = step

    def world_changed(self, ctx: PatrolContext) -> None:
        self.goals = {u: g for u, g in self.goals.items() if g in ctx.index and u in ctx.uav_ids}
        self._rows, self._stack, self._ctx = {}, None, None

    def _sync(self, ctx: PatrolContext) -> None:
        """Rows and per-UAV arrays for this context (made afresh when it, its version or its costs change)."""
        if ctx is self._ctx and ctx.version == self._version and ctx.cost_m is self._cost_m:
            return
        self._rows, self._stack, self._ctx, self._version, self._cost_m = {}, None, ctx, ctx.version, ctx.cost_m
        self._cost = np.array(ctx.cost_m, dtype=np.float64, order="C")  # writable, C order: one signature
        index, uavs = ctx.index, ctx.uav_ids
        self._slot = {u: k for k, u in enumerate(uavs)}
        self._goal = np.array([index.get(self.goals.get(u, ""), -1) for u in uavs], dtype=np.int64)
        self._budget = np.array([self.budget_m.get(u, 0.0) for u in uavs], dtype=np.float64)
        self._heading = np.full(len(uavs), -1, dtype=np.int64)
        self._claimed = np.zeros(len(ctx.target_ids), dtype=np.uint8)

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        self._sync(ctx)
        index = ctx.index
        i = index.get(at, -1) if at is not None else -1
        rows = self._rows.get((uav, i)) if i >= 0 else None
        if rows is None:
            rows = self._masks(uav, at, i, ctx)
            if i >= 0:
                self._rows[(uav, i)] = rows
        costs, allowed, eligible, denominator = rows
        heading, where = self._heading, ctx.heading
        for k, v in enumerate(ctx.uav_ids):
            t = where.get(v)
            heading[k] = index.get(t, -1) if t is not None else -1
        u = self._slot[uav]
        step = self._step(u, i, float(ctx.time_s), self._goal, heading, self._budget, self._cost, costs,
                          ctx.last_visit_s, allowed, eligible, denominator, self._claimed, self.slack)
        ids = ctx.target_ids
        self.goals[uav] = ids[int(self._goal[u])]
        self.budget_m[uav] = float(self._budget[u])
        return ids[step]

    def to_arrays(self, ctx: PatrolContext) -> HpccArrays | None:
        """The state as arrays for the compiled loop (None when a UAV may fly nowhere from some target:
        the plain loop then raises where it happens); :meth:`from_arrays` takes it back."""
        self._sync(ctx)
        n, m = len(ctx.uav_ids), len(ctx.target_ids)
        if n * m * m > HPCC_MAX_PAIRS:
            return None
        if self._stack is None:
            rows = []
            try:
                for uav in ctx.uav_ids:
                    for i, at in enumerate(ctx.target_ids):
                        row = self._rows.get((uav, i))
                        if row is None:
                            row = self._rows[(uav, i)] = self._masks(uav, at, i, ctx)
                        rows.append(row)
            except ValueError:
                return None
            costs, allowed, eligible, denominator = (np.ascontiguousarray(np.stack(x).reshape(n, m, m))
                                                     for x in zip(*rows, strict=True))
            self._stack = HpccArrays(self._goal, self._budget, self._cost, costs, allowed, eligible, denominator,
                                     float(self.slack))
        return self._stack

    def from_arrays(self, arrays: HpccArrays) -> None:
        """Take back the goals and budgets the compiled loop changed in place."""
        assert self._ctx is not None
        ids = self._ctx.target_ids
        for u, uav in enumerate(self._ctx.uav_ids):
            g = int(arrays.goal[u])
            if g >= 0:
                self.goals[uav] = ids[g]
                self.budget_m[uav] = float(arrays.budget_m[u])

    def _masks(self, uav: str, at: str | None, i: int,
               ctx: PatrolContext) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(costs, allowed next, eligible as a goal, distance term) from where ``uav`` is; raises when nothing
        is allowed."""
        costs = np.array(ctx.costs_from(uav, at), dtype=np.float64, order="C")  # writable: one signature
        allowed = np.array(ctx.allowed_next(uav, at), dtype=np.bool_, order="C")
        if not allowed.any():
            raise ValueError(f"{uav} may not fly to any target from {at or 'its position'}")
        eligible = np.isfinite(costs)
        c = ctx.constraints.get(uav)
        if c is not None:
            eligible[[ctx.index[t] for t in c.no_targets if t in ctx.index]] = False
        if i >= 0:
            eligible[i] = False
        distance = np.maximum(costs, 1e-9)
        denominator = distance if self.distance_power == 1.0 else distance ** self.distance_power
        return costs, allowed, eligible, np.ascontiguousarray(denominator, dtype=np.float64)
