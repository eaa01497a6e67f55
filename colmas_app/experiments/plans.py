"""Judging extracted patterns: run each UAV's cycle as a fixed plan in the engine, and the cyclic reference.

A reactive learner need not repeat itself exactly (paper §4: patterns are extracted from the last 100
actions), so the solution it offers is the set of extracted cycles, flown as fixed plans
(:class:`FixedCyclePolicy`) through the same engine and space (paths around zones, constraints, speeds)
from the UAVs' start positions. :func:`evaluate_patterns` returns that run's idleness summary, its
steady-state part in ``.steady``.

A cycle is a route *and a timetable*: UAVs sharing one tour are worth their spacing, and flown from their
starts without it they bunch up (the shipped 25 targets / 5 UAVs: 797 s average idleness against 166 s
flown). So each pattern carries its :class:`CycleTiming`, read from the run (:func:`cycle_timing`: when the UAV
last started the cycle, the period it flew it in, and when it reaches each stop), the one the solution file
exports; the fixed plan keeps it, a UAV holding where it is until its stop's time comes.

The *cyclic reference* (Chevaleyre 2004) is the figure learners are compared with: n UAVs at speed v
evenly spread on one TSP tour of length L visit each target every L/(n·v), so the time-averaged
idleness per target is L/(2·n·v) (:func:`cyclic_reference_s`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from colmas_app.engine.engine import Engine, drive
from colmas_app.engine.legs import constraints_of
from colmas_app.engine.space import EngineSettings, Space
from colmas_app.evaluation.idleness import IdlenessSummary
from colmas_app.policies.base import PatrolContext
from colmas_app.policies.tsp import solve_tour, tour_length

__all__ = ["CycleTiming", "FixedCyclePolicy", "cover_targets", "cycle_timing", "cyclic_reference_s",
           "evaluate_patterns", "leg_offsets_s"]

PERIODS = 50
"""Default evaluation length in periods of the longest cycle (fixed plans settle within one period)."""


LATE_FRACTION = 0.25
"""A UAV on its cycle later than its stop's time by less than this fraction of its period leaves at once
(else it holds for the next period's time)."""
STEADY = 0.01
"""A cycle has a timetable when its last two periods agree within this fraction."""
ENTRY_LATE = 1e-9
"""Entering its cycle a UAV takes a stop's time it can make (in periods, float noise allowed)."""


@dataclass(frozen=True, slots=True)
class CycleTiming:
    """When a UAV flies its cycle: it started it (reached its first stop) at ``phase_s`` + k·``period_s`` for
    every integer k, and reaches stop q ``offsets_s[q]`` after each start."""

    phase_s: float
    period_s: float
    offsets_s: tuple[float, ...]

    def due_s(self, position: int, earliest_s: float, late: float = LATE_FRACTION) -> float:
        """The first time stop ``position`` is due at or after ``earliest_s`` less ``late`` periods (a UAV
        that late leaves at once: it cannot catch up, but waiting a period would cost more)."""
        base = self.phase_s + self.offsets_s[position]
        k = math.ceil((earliest_s - base) / self.period_s - late)
        return base + k * self.period_s


def leg_offsets_s(space: Space, uav: str, targets: Sequence[str]) -> tuple[list[float], float]:
    """When ``uav`` reaches each stop of its cycle ``targets`` flying its legs at full speed, from the first
    stop, and the time to fly the whole cycle [s]."""
    speed = max(space.uavs[uav].speed_mps, 1e-9)
    offsets, total = [], 0.0
    for a, b in zip(targets, (*targets[1:], targets[0]), strict=True):
        offsets.append(total)
        if a != b:
            total += space.plan(uav, space.target_position(a), b, from_target=a).length_m / speed
    return offsets, total


def cycle_timing(engine: Engine, uav: str, targets: Sequence[str]) -> CycleTiming | None:
    """The timing of ``uav``'s cycle ``targets`` as flown: the last time it reached the first stop, the
    period since the start of the cycle before (at least 0.9 of the time its legs take to fly, so a pass
    over the first stop inside a cycle on a graph is not taken for a start) and the stops' offsets along
    the cycle's legs, stretched by that period (a paced team flies every leg at its pace). None unless
    the visit log holds three starts and the last two periods agree within :data:`STEADY` (a reactive
    learner's cycles vary: held to the timetable of one of them, ``colmas``'s patterns on 25 targets / 5 UAVs
    flew at 241 s instead of 199 s untimed; flown at 200 s)."""
    space = engine.space
    if not targets or any(t not in space.target_ids for t in targets):
        return None
    arcs, arc = leg_offsets_s(space, uav, targets)
    starts = [v.time_s for v in engine.visits if v.uav == uav and v.target == targets[0]]
    if arc <= 0:
        return None
    cycles: list[float] = []  # the starts of the last three cycles, latest first
    for t in reversed(starts):
        if not cycles or cycles[-1] - t >= 0.9 * arc:
            cycles.append(t)
        if len(cycles) == 3:
            break
    if len(cycles) < 3:
        return None
    period, before = cycles[0] - cycles[1], cycles[1] - cycles[2]
    if abs(period - before) > STEADY * period:  # not flown to a timetable (a reactive learner's cycle)
        return None
    return CycleTiming(cycles[0], period, tuple(a * period / arc for a in arcs))


class FixedCyclePolicy:
    """Each UAV flies its cycle forever: it joins at the cycle target nearest to where it is (among those
    it may fly to), then follows the cycle order; with a :class:`CycleTiming` it holds where it is before
    each leg until it arrives on its stop's time. A UAV without a usable cycle flies to the target
    unvisited for longest (nearest first on ties), as does a UAV whose next cycle target is not allowed
    from where it is; it re-joins its cycle at the next decision it can."""

    name = "fixed_cycles"

    def __init__(self, cycles: Mapping[str, Sequence[str]], timing: Mapping[str, CycleTiming] | None = None) -> None:
        self.cycles = {u: list(c) for u, c in cycles.items()}
        self.timing = dict(timing or {})
        self._place: dict[str, int | None] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self._place = {u: None for u in ctx.uav_ids}

    def world_changed(self, ctx: PatrolContext) -> None:
        self._place = {u: None for u in ctx.uav_ids}

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        cycle = [t for t in self.cycles.get(uav, ()) if t in ctx.index]
        place = self._place.get(uav)
        if len(cycle) >= 2 and at is not None and place is not None and place < len(cycle) and cycle[place] == at:
            nxt = (place + 1) % len(cycle)
            if cycle[nxt] != at and ctx.allowed_next(uav, at)[ctx.index[cycle[nxt]]]:
                return self._go(uav, at, cycle, nxt, ctx)
        allowed = ctx.allowed_next(uav, at)
        costs = ctx.costs_from(uav, at)
        if len(cycle) >= 2:
            entries = [p for p, t in enumerate(cycle) if allowed[ctx.index[t]]]
            if entries:
                timing = self._timing(uav, cycle)
                if timing is None:
                    p = min(entries, key=lambda p: (costs[ctx.index[cycle[p]]], p))
                else:  # the entry whose time comes soonest once there, never late (it could not catch up)
                    speed = max(ctx.speed_mps.get(uav, 1.0), 1e-9)
                    p = min(entries, key=lambda p: (timing.due_s(p, ctx.time_s + costs[ctx.index[cycle[p]]] / speed,
                                                                 ENTRY_LATE), p))
                return self._go(uav, at, cycle, p, ctx, ENTRY_LATE)
        self._place[uav] = None
        ok = np.flatnonzero(allowed)
        if ok.size == 0:
            raise RuntimeError(f"{uav} has no target it may fly to from {at!r}")
        best = ok[np.lexsort((costs[ok], ctx.last_visit_s[ok]))[0]]
        return ctx.target_ids[int(best)]

    def _timing(self, uav: str, cycle: list[str]) -> CycleTiming | None:
        """The UAV's timing, when its cycle is the one it was read for (no target of it gone)."""
        timing = self.timing.get(uav)
        return timing if timing is not None and len(timing.offsets_s) == len(cycle) else None

    def _go(self, uav: str, at: str | None, cycle: list[str], p: int, ctx: PatrolContext,
            late: float = LATE_FRACTION) -> str:
        self._place[uav] = p
        timing = self._timing(uav, cycle)
        if timing is not None:
            leg_s = float(ctx.costs_from(uav, at)[ctx.index[cycle[p]]]) / max(ctx.speed_mps.get(uav, 1.0), 1e-9)
            hold = timing.due_s(p, ctx.time_s + leg_s, late) - (ctx.time_s + leg_s)
            if hold > 0:
                ctx.hold_s[uav] = hold
        return cycle[p]


def evaluate_patterns(source: Engine | Callable[[], Space], cycles: Mapping[str, Sequence[str]],
                      horizon_s: float | None = None, *, seed: int | None = None,
                      cover: bool = True, timing: Mapping[str, CycleTiming] | None = None) -> IdlenessSummary:
    """Idleness of the cycles flown as fixed plans from the UAVs' starts, steady state in ``.steady``.

    ``source`` is an engine (its space is reused as it is now, without its remaining timed events; the
    run forks it, so the engine it came from is left untouched) or a factory of fresh spaces. ``horizon_s`` defaults to 50 periods of the longest cycle (at most the
    scenario's horizon); the steady-state window skips the scenario's warm-up fraction. With ``cover``,
    targets no cycle visits (a 100-action window can miss a target a learner visits rarely) are first
    inserted where they lengthen a cycle least (:func:`cover_targets`); otherwise they stay unvisited.
    ``timing`` gives cycles their timetables (:func:`cycle_timing`; dropped for a cycle ``cover`` changed).
    """
    if isinstance(source, Engine):
        space = source.space
        settings = replace(source.settings, events=())
        seed = source.seed if seed is None else seed
    else:
        space = source()
        settings = EngineSettings.for_space(space)
    if horizon_s is None:
        horizon_s = min(settings.horizon_s, PERIODS * max(_longest_period_s(space, cycles), 1.0))
    if cover:
        covered = cover_targets(cycles, space.cost_matrix(), space.target_ids, _banned(space))
        timing = {u: t for u, t in (timing or {}).items() if list(covered.get(u, ())) == list(cycles.get(u, ()))}
        cycles = covered
    engine = Engine(space, settings=settings, seed=seed)
    drive(engine, FixedCyclePolicy(cycles, timing), horizon_s)
    return engine.ledger.summary(engine.time_s, steady_from_s=settings.warmup_fraction * engine.time_s)


def cover_targets(cycles: Mapping[str, Sequence[str]], cost_m: np.ndarray, target_ids: Sequence[str],
                  banned: Mapping[str, set[str]] | None = None) -> dict[str, list[str]]:
    """The cycles with every target no cycle visits inserted where it adds the least length.

    A target goes only into cycles of UAVs it is not banned for (``banned``: UAV → no-flight targets)
    and only between finite legs; a target no cycle can take stays out.

    >>> cost = np.array([[0, 1, 2, 1], [1, 0, 1, 2], [2, 1, 0, 1], [1, 2, 1, 0]], dtype=float)
    >>> cover_targets({"u": ["a", "b", "c"]}, cost, ["a", "b", "c", "d"])
    {'u': ['a', 'b', 'c', 'd']}
    """
    index = {t: i for i, t in enumerate(target_ids)}
    out = {u: [t for t in c if t in index] for u, c in cycles.items()}
    covered = {t for c in out.values() for t in c}
    banned = banned or {}
    for t in target_ids:
        if t in covered:
            continue
        m = index[t]
        best: tuple[float, str, int] | None = None
        for u, c in out.items():
            if len(c) < 2 or t in banned.get(u, set()):
                continue
            for p in range(len(c)):
                a, b = index[c[p]], index[c[(p + 1) % len(c)]]
                extra = float(cost_m[a, m] + cost_m[m, b] - cost_m[a, b])
                if np.isfinite(extra) and (best is None or extra < best[0]):
                    best = (extra, u, p + 1)
        if best is not None:
            out[best[1]].insert(best[2], t)
            covered.add(t)
    return out


def _banned(space: Space) -> dict[str, set[str]]:
    return {u: set(c.no_targets) for u, c in constraints_of(space.constraints, list(space.uavs)).items() if c.no_targets}


def _longest_period_s(space: Space, cycles: Mapping[str, Sequence[str]]) -> float:
    cost = space.cost_matrix()
    index = {t: i for i, t in enumerate(space.target_ids)}
    longest = 0.0
    for uav, cycle in cycles.items():
        walk = [index[t] for t in cycle if t in index]
        if len(walk) < 2 or uav not in space.uavs:
            continue
        length = float(sum(cost[a, b] for a, b in zip(walk, [*walk[1:], walk[0]], strict=True)))
        if np.isfinite(length):
            longest = max(longest, length / space.uavs[uav].speed_mps)
    if longest == 0.0:
        legs = cost[np.isfinite(cost) & (cost > 0)]
        speed = min((u.speed_mps for u in space.uavs.values()), default=1.0)
        longest = float(legs.sum() / max(speed, 1e-9)) if legs.size else 1.0
    return longest


def cyclic_reference_s(cost_m: np.ndarray, uavs: int, speed_mps: float) -> float:
    """L/(2·n·v): time-averaged idleness per target of n UAVs evenly spread on one TSP tour [s]."""
    if uavs < 1 or not speed_mps > 0:
        raise ValueError(f"need at least one UAV and a positive speed, got {uavs} UAVs at {speed_mps} m/s")
    cost = np.asarray(cost_m, dtype=float)
    if cost.shape[0] < 2:
        return 0.0
    return tour_length(cost, solve_tour(cost)) / (2.0 * uavs * speed_mps)
