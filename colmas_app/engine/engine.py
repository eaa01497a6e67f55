"""The run loop: UAVs fly legs chosen by a policy through a space, and every visit feeds the ledger.

While nothing moves the engine jumps from arrival to arrival with a heap (event-driven, exact
arrival times). When targets move it steps in ``dt_s``, re-planning each leg toward its target's
current place. Timed scenario events and live edits apply at their time in both modes: the world
re-plans, legs in flight re-route from where the UAVs are, and the policy is told.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from colmas_app.engine.space import Space
from colmas_app.engine.watchdog import Watchdog
from colmas_app.evaluation.idleness import IdlenessLedger
from colmas_app.evaluation.patterns import PatternTracker
from colmas_app.policies.base import PatrolContext, Policy, UavConstraints
from colmas_app.scenario.model import Event, Scenario
from colmas_app.world.geometry import Path

if TYPE_CHECKING:
    from colmas_app.engine.fast_forward import FastForward

__all__ = ["Engine", "Leg", "Visit", "MIN_LEG_S"]

PATTERN_CHECK_EVERY = 25
"""Patterns are re-extracted every this many decisions of a UAV (stability is judged on whole windows)."""
MIN_LEG_S = 1.0
"""How long [s] a UAV told to stay at the target it has just reached loiters before deciding again."""


@dataclass
class Leg:
    """One UAV's current flight toward a target."""

    target: str
    path: Path
    depart_s: float
    speed_mps: float
    seq: int
    goal_xy: np.ndarray

    min_s: float = 0.0
    """Shortest duration [s]: a UAV told to stay at the target it is at loiters this long."""

    @property
    def arrive_s(self) -> float:
        return self.depart_s + max(self.path.length_m / self.speed_mps, self.min_s)

    def flown_m(self, t_s: float) -> float:
        return min(self.path.length_m, max(0.0, (t_s - self.depart_s) * self.speed_mps))

    def position(self, t_s: float) -> np.ndarray:
        return np.asarray(self.path.point_at(self.flown_m(t_s)), dtype=float)


class Visit(NamedTuple):
    """A UAV reached a target (a tuple: cheap to build by the million, outside the garbage collector's work)."""

    time_s: float
    uav: str
    target: str


def constraints_of(scenario: Scenario) -> dict[str, UavConstraints]:
    out = {u.id: UavConstraints() for u in scenario.uavs}
    for c in scenario.constraints:
        uc = out.setdefault(c.uav, UavConstraints())
        if c.kind == "no_flight_target" and c.target:
            uc.no_targets.add(c.target)
        elif c.kind == "no_flight_path" and c.from_target and c.to_target:
            uc.no_paths.add((c.from_target, c.to_target))
        elif c.kind == "desired_path" and c.from_target and c.to_target:
            uc.desired.setdefault(c.from_target, []).append(c.to_target)
    return out


class Engine:
    """Runs one policy in one space. Not thread-safe: the runner serialises access."""

    def __init__(self, space: Space, policy: Policy, *, seed: int | None = None,
                 on_visit: Callable[[Visit], None] | None = None, check_choices: bool = False) -> None:
        self.space = space
        self.policy = policy
        self.seed = space.seed if seed is None else seed
        self.time_s = 0.0
        self.on_visit = on_visit
        self.check_choices = check_choices
        """Verify every choice against the constraints (tests; costs a numpy pass per decision)."""
        self.fast_forward = True
        """Run static stretches in compiled batches when numba and the policy allow (same visits, faster)."""
        self._fast: FastForward | None = None
        sim = space.scenario.settings.simulation
        learning = space.scenario.settings.learning
        self.dt_s = sim.dt_s
        self.ledger = IdlenessLedger(space.target_ids, t0_s=0.0)
        self.tracker = PatternTracker(window=learning.pattern_window, stable_decisions=learning.stable_decisions,
                                      check_every=PATTERN_CHECK_EVERY)
        self.legs: dict[str, Leg] = {}
        self.last_target: dict[str, str | None] = {u: None for u in space.uavs}
        self.heap: list[tuple[float, int, str]] = []
        self.passes: list[tuple[float, int, str, str]] = []
        """Nodes a UAV will fly over before its leg ends (time, leg seq, UAV, node): visits without decisions."""
        self._seq = 0
        self.decisions = 0
        self.distance_m = {u: 0.0 for u in space.uavs}
        self.danger_crossings = {u: 0 for u in space.uavs}
        self.visits: list[Visit] = []
        self.events: list[Event] = list(space.scenario.settings.events)
        self._decisions_at_change: dict[str, int] = {}
        self.watchdog = Watchdog()
        self.ctx = self._make_context()
        # every UAV's start costs before reset, so a policy can plan the whole team (partition's assignment)
        starts = [(u, np.array(spec.start_xy, dtype=float)) for u, spec in space.uavs.items()]
        many = getattr(space, "costs_from_many", None)
        costs = many(starts) if many is not None else [space.costs_from(u, xy) for u, xy in starts]
        for (u, _), c in zip(starts, costs, strict=True):
            self.ctx.start_cost_m[u] = c
        self.policy.reset(self.ctx, np.random.SeedSequence([self.seed, 1]))
        for u in space.uavs:
            self._decide(u, None, np.array(space.uavs[u].start_xy, dtype=float))

    # ------------------------------------------------------------------ context
    def _make_context(self) -> PatrolContext:
        s = self.space
        ids = s.target_ids
        return PatrolContext(
            time_s=self.time_s, target_ids=list(ids), cost_m=s.cost_matrix(),
            last_visit_s=np.array([self.ledger.last_visit(t) for t in ids], dtype=float),
            uav_ids=list(s.uavs), speed_mps={u: spec.speed_mps for u, spec in s.uavs.items()},
            heading={u: (self.legs[u].target if u in self.legs else None) for u in s.uavs},
            constraints=constraints_of(s.scenario), idleness_integral=self.ledger.integral(self.time_s),
            horizon_s=s.scenario.settings.simulation.horizon_s, version=s.version,
            perceive=self._perceive)

    def _perceive(self, uav: str) -> list[str]:
        return self.space.perceive(uav, self.position(uav))

    def _sync_context(self) -> None:
        self.ctx.time_s = self.time_s
        self.ctx.idleness_integral = self.ledger.integral(self.time_s)

    # ------------------------------------------------------------------ legs
    def position(self, uav: str) -> np.ndarray:
        leg = self.legs.get(uav)
        if leg is None:
            return np.array(self.space.uavs[uav].start_xy, dtype=float)
        return leg.position(self.time_s)

    def _decide(self, uav: str, at: str | None, xy: np.ndarray) -> None:
        if not self.ctx.target_ids:
            self.legs.pop(uav, None)
            return
        self.ctx.heading[uav] = None
        if self.space.moving():
            self.ctx.cost_m = self.space.cost_matrix()
        if at is None:
            self.ctx.start_cost_m[uav] = self.space.costs_from(uav, xy)
        self._sync_context()
        target = self.policy.choose(uav, at, self.ctx)
        if self.check_choices:
            allowed = self.ctx.allowed_next(uav, at)
            if target not in self.ctx.index or not allowed[self.ctx.index[target]]:
                raise RuntimeError(f"policy {self.policy.name!r} chose {target!r} for {uav}, which is not allowed")
        self.decisions += 1
        self.watchdog.tick(self.time_s, uav, at, target)
        self._fly(uav, target, xy, at, hold_s=max(0.0, float(self.ctx.hold_s.pop(uav, 0.0))))

    def _fly(self, uav: str, target: str, xy: np.ndarray, at: str | None = None, *, hold_s: float = 0.0) -> None:
        goal = self.space.target_position(target)
        path = self.space.plan(uav, xy, target, from_target=at)
        self._seq += 1
        # staying at the target just reached (one target left) takes a moment, so time always advances
        leg = Leg(target, path, self.time_s + hold_s, self.space.uavs[uav].speed_mps, self._seq, goal,
                  MIN_LEG_S if target == at else 0.0)
        self.legs[uav] = leg
        self.ctx.heading[uav] = target
        if not self.space.moving():
            heapq.heappush(self.heap, (leg.arrive_s, leg.seq, uav))
            via = getattr(path, "via", ())
            if len(via) > 2:  # nodes flown over on the way count as visits (SimPatrol's convention on graphs)
                cum = path.cumulative_m
                for k in range(1, len(via) - 1):
                    heapq.heappush(self.passes, (leg.depart_s + float(cum[k]) / leg.speed_mps, leg.seq, uav, via[k]))

    def _close_leg(self, uav: str, t_s: float) -> np.ndarray:
        """Account for the part of the current leg flown until ``t_s``; returns the position."""
        leg = self.legs[uav]
        flown = leg.flown_m(t_s)
        self.distance_m[uav] += flown
        if flown >= leg.path.length_m or t_s >= leg.arrive_s:  # (t - depart)·v may round below the length
            self.danger_crossings[uav] += self.space.danger_crossings(leg.path)
            return np.asarray(leg.path.points[-1], dtype=float)
        if flown > 0:
            self.danger_crossings[uav] += self.space.danger_crossings(_truncate(leg.path, flown))
        return leg.position(t_s)

    def _arrive(self, uav: str, t_s: float) -> None:
        leg = self.legs[uav]
        xy = self._close_leg(uav, t_s)
        self._visit(t_s, uav, leg.target)
        self.tracker.record(uav, leg.target)
        self.last_target[uav] = leg.target
        self._decide(uav, leg.target, xy)

    def _visit(self, t_s: float, uav: str, target: str) -> None:
        self.ledger.visit(target, t_s, uav)
        i = self.ctx.index.get(target)
        if i is not None:
            self.ctx.last_visit_s[i] = t_s
        visit = Visit(t_s, uav, target)
        self.visits.append(visit)
        if self.on_visit is not None:
            self.on_visit(visit)

    # ------------------------------------------------------------------ time
    def run(self, until_s: float, *, stop: Callable[[], bool] | None = None) -> None:
        """Advance to ``until_s`` (or until ``stop()`` says so, checked after each decision)."""
        while self.time_s < until_s:
            next_event = self.events[0].at_s if self.events else math.inf
            t_end = min(until_s, next_event)
            if self.space.moving():
                self._run_stepped(t_end, stop)
            else:
                self._run_events(t_end, stop)
            if stop is not None and stop():
                return
            if self.events and self.events[0].at_s <= self.time_s + 1e-9:
                self.apply_event(self.events.pop(0))
            elif t_end >= until_s:
                self.time_s = max(self.time_s, until_s)

    def _run_events(self, t_end: float, stop: Callable[[], bool] | None) -> None:
        if stop is None and self.fast_forward:  # optional compiled path; the loop below finishes the stretch
            if self._fast is None:
                from colmas_app.engine.fast_forward import FastForward

                self._fast = FastForward(self)
            self._fast.advance(t_end)
        while self.heap and self.heap[0][0] <= t_end:
            if self.passes and self.passes[0][0] <= self.heap[0][0]:
                self._pass()
                continue
            t, seq, uav = heapq.heappop(self.heap)
            leg = self.legs.get(uav)
            if leg is None or leg.seq != seq:
                continue
            self.time_s = t
            self._arrive(uav, t)
            if stop is not None and stop():
                return
        while self.passes and self.passes[0][0] <= t_end:
            self._pass()
        self.time_s = t_end

    def _pass(self) -> None:
        """A UAV flies over a node on the way to its target (graph spaces): a visit, not a decision."""
        t, seq, uav, node = heapq.heappop(self.passes)
        leg = self.legs.get(uav)
        if leg is None or leg.seq != seq:
            return
        self.time_s = t
        self._visit(t, uav, node)

    def _run_stepped(self, t_end: float, stop: Callable[[], bool] | None) -> None:
        radius = self.space.visit_radius_m
        while self.time_s < t_end - 1e-9:
            dt = min(self.dt_s, t_end - self.time_s)
            self.space.advance_targets(dt)
            self.time_s += dt
            for uav in list(self.legs):
                leg = self.legs[uav]
                goal = self.space.target_position(leg.target)
                pos = leg.position(self.time_s)
                if np.hypot(*(pos - goal)) <= radius:
                    self._arrive(uav, self.time_s)
                    continue
                # re-plan toward a moving target when it has drifted by more than half the visit radius or
                # a tenth of the way still to fly, whichever is larger (far away, small drifts do not matter)
                remaining = leg.path.length_m - leg.flown_m(self.time_s)
                if np.hypot(*(goal - leg.goal_xy)) > max(radius / 2, 0.1 * remaining):
                    xy = self._close_leg(uav, self.time_s)
                    self._fly(uav, leg.target, xy)
            if stop is not None and stop():
                return

    # ------------------------------------------------------------------ edits
    def apply_event(self, ev: Event) -> None:
        self.apply_scenario(self.space.scenario.with_event(ev))

    def apply_scenario(self, scenario: Scenario) -> None:
        """A live edit: the world re-plans, legs re-route from where the UAVs are, the policy adapts."""
        before = set(self.space.target_ids)
        self.space.update(scenario)
        after = set(self.space.target_ids)
        for t in before - after:
            self.ledger.remove_target(t, self.time_s)
        for t in after - before:
            self.ledger.add_target(t, self.time_s)
        self.heap.clear()
        self.passes.clear()
        self._decisions_at_change = {u: self.tracker.decisions(u) for u in self.space.uavs}
        old_legs = dict(self.legs)
        self.ctx = self._make_context()
        self.policy.world_changed(self.ctx)
        for u, leg in old_legs.items():
            if u not in self.space.uavs:  # the UAV was removed
                del self.legs[u]
                continue
            xy = self._close_leg(u, self.time_s)
            if leg.target in after and np.isfinite(self.space.costs_from(u, xy)[self.ctx.index[leg.target]]):
                self._fly(u, leg.target, xy)
            else:
                self._decide(u, None, xy)
        for u in self.space.uavs:
            if u not in old_legs:
                self.last_target[u] = None
                self.distance_m.setdefault(u, 0.0)
                self.danger_crossings.setdefault(u, 0)
                self._decide(u, None, np.array(self.space.uavs[u].start_xy, dtype=float))

    # ------------------------------------------------------------------ reading
    def positions(self) -> dict[str, np.ndarray]:
        return {u: self.position(u) for u in self.space.uavs}

    def flown_m(self) -> dict[str, float]:
        """Distance flown by each UAV so far [m], the leg in flight included."""
        return {u: self.distance_m.get(u, 0.0) + (self.legs[u].flown_m(self.time_s) if u in self.legs else 0.0)
                for u in self.space.uavs}

    def converged(self) -> bool:
        """Every UAV's pattern is stable, no timed event is pending, and every UAV has made
        ``stable_decisions`` decisions since the world last changed (a pattern must prove itself anew)."""
        if self.events or not self.tracker.converged():
            return False
        need = self.space.scenario.settings.learning.stable_decisions
        return all(self.tracker.decisions(u) - self._decisions_at_change.get(u, 0) >= need for u in self.space.uavs)


def _truncate(path: Path, length_m: float) -> Path:
    """The first ``length_m`` metres of a path."""
    if length_m >= path.length_m:
        return path
    pts = path.points
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.searchsorted(cum, length_m, side="right"))
    end = np.asarray(path.point_at(length_m), dtype=float)
    return Path(np.vstack([pts[:k], end[None, :]]))
