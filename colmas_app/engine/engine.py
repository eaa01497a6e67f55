"""The run loop as an environment: UAVs fly legs through a space, and each arrival is a decision point.

:meth:`Engine.reset` starts a run from one root seed; :meth:`Engine.advance` simulates until a UAV
must choose its next target and returns that :class:`~colmas_app.engine.legs.Decision` (observation:
the context, the action mask, the reward of the transition that just ended); :meth:`Engine.act`
applies the choice. :func:`drive` is the short driver that lets a policy make every choice
(:meth:`Engine.run` drives with the engine's own). Rewards are computed here by a reward object
chosen by name (:mod:`colmas_app.engine.rewards`) and handed to the policy in ``ctx.rewards``.

While nothing moves the loop jumps from arrival to arrival with a heap (event-driven, exact arrival
times). When targets move it steps in ``dt_s``, re-planning each leg toward its target's current
place. Timed scenario events and live edits apply at their time in both modes: the space re-plans,
legs in flight re-route from where the UAVs are, and the policy is told. A run works on a fork of
the space it was given (:meth:`~colmas_app.engine.space.Space.fork`), which it never changes.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from collections.abc import Callable, Generator
from typing import TYPE_CHECKING, Literal

import numpy as np

from colmas_app.engine.legs import Decision, Leg, Visit, constraints_of
from colmas_app.engine.rewards import COMPILED_REWARDS, Reward, RewardBook, make_reward
from colmas_app.engine.space import EngineSettings, Space, SpaceBound, run_seeds
from colmas_app.engine.watchdog import Watchdog
from colmas_app.errors import ColmasError
from colmas_app.evaluation.idleness import IdlenessLedger
from colmas_app.evaluation.patterns import PatternTracker, pattern_window_for
from colmas_app.policies.base import FastPolicy, PatrolContext, Policy
from colmas_app.scenario.model import Event, Scenario

if TYPE_CHECKING:
    from colmas_app.engine.fast_forward import FastForward

__all__ = ["Decision", "Engine", "Leg", "Visit", "MIN_LEG_S", "drive"]

PATTERN_CHECK_EVERY = 25
"""Patterns are re-extracted every this many decisions of a UAV (stability is judged on whole windows)."""
MIN_LEG_S = 1.0
"""How long [s] a UAV told to stay at the target it has just reached loiters before deciding again."""

AUTO_FAST_AFTER = 25_000
"""With ``fast_forward="auto"`` the compiled path starts after this many decisions: importing numba and
loading its compiled code take about as long as this many decisions on the plain loop, so short runs
(and the start of every run) stay on the plain loop. Both paths give the same visits bit for bit."""
VISIT_LOG = (20_000, 100_000)
"""How many of the latest visits :attr:`Engine.visits` keeps (~100 bytes each; memory stays flat however long the
run): twice every UAV's ``stable_decisions`` or pattern window, whichever is longer (:meth:`Engine.converged`
reads back that far), within these bounds
(beyond the upper one it may deny convergence, never claim it falsely)."""

_APPLIED = object()
"""What the loop yields once a choice is applied (the driver may stop there)."""
Loop = Generator["Decision | object | None", "str | None", None]


class Engine:
    """Runs one space as a multi-agent environment. Not thread-safe: the runner serialises access.

    ``policy`` makes the choices in :meth:`run` (an outside agent may make them with :meth:`advance` /
    :meth:`act` instead; then it may be None). ``settings`` default to the space's scenario's.
    The constructor makes no decision: the first UAV decides on the first :meth:`advance`.
    """

    def __init__(self, space: Space, policy: Policy | None = None, *, settings: EngineSettings | None = None,
                 seed: int | None = None, on_visit: Callable[[Visit], None] | None = None,
                 check_choices: bool = False) -> None:
        self.given = space
        """The space as given; runs use forks of it."""
        self.policy = policy
        if settings is None:
            settings = EngineSettings.for_space(space)
        if settings.events and space.scenario is None:
            raise ColmasError("timed events need a space built from a scenario file")
        self.settings = settings
        self.on_visit = on_visit
        self.check_choices = check_choices
        """Verify every choice against the constraints (tests; costs a numpy pass per decision)."""
        self.fast_forward: bool | Literal["auto"] = "auto"
        """Let :meth:`run` do static stretches in compiled batches when numba and the policy allow (same visits):
        True always, False never, ``"auto"`` once :data:`AUTO_FAST_AFTER` decisions are made (at once for a policy
        whose decisions are compiled already, ``policy.compiled``: hpcc). Only a ``FastPolicy`` ever loads it."""
        self.seed = space.seed if seed is None else int(seed)
        self.reset(advance=False)

    # ------------------------------------------------------------------ environment
    def reset(self, seed: int | None = None, *, advance: bool = True) -> Decision | None:
        """Start afresh from ``seed`` (default: the last one) and return the first decision point.

        Every generator comes from one root ``SeedSequence(seed)`` (:func:`~colmas_app.engine.space.run_seeds`):
        its first child drives the space's target motion, its second the policy, whose children drive each
        UAV's exploration, so one seed reproduces the whole run.
        """
        self.seed = self.seed if seed is None else int(seed)
        motion_seed, policy_seed = run_seeds(self.seed)
        self.space: Space = self.given.fork(motion_seed)
        space = self.space
        learning = self.settings.learning
        self.time_s = 0.0
        self.dt_s = self.settings.dt_s
        self.ledger = IdlenessLedger(space.target_ids, t0_s=0.0)
        self.tracker = PatternTracker(window=pattern_window_for(learning.pattern_window, len(space.target_ids)),
                                      stable_decisions=learning.stable_decisions,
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
        self.visits: deque[Visit] = deque(maxlen=int(np.clip(2 * len(space.uavs) * self._cover_visits(), *VISIT_LOG)))
        """The latest visits (see :data:`VISIT_LOG`; the ledger keeps every figure of all of them)."""
        self.visit_count = 0
        """Visits made so far."""
        self.events: list[Event] = list(self.settings.events)
        self._visits_at_change = 0
        """:attr:`visit_count` when the world last changed (the coverage check reads only visits since)."""
        self._regime = 0
        """The context's ``regime`` at the last decision (a change restarts the pattern record)."""
        self.watchdog = Watchdog()
        self.reward: Reward = make_reward(self.settings.reward_name, space=space, settings=self.settings)
        self.ctx = self._make_context()
        self.reward.reset(self.ctx)
        self.reward_state = RewardBook(self.ctx)
        starts = [(u, np.array(spec.start_xy, dtype=float)) for u, spec in space.uavs.items()]
        # every UAV's start costs before reset, so a policy can plan the whole team (partition's assignment)
        for (u, _), c in zip(starts, space.costs_from_many(starts), strict=True):
            self.ctx.start_cost_m[u] = c
        if self.policy is not None:
            if isinstance(self.policy, SpaceBound):
                self.policy.bind(space, self.settings)
            self.policy.reset(self.ctx, policy_seed)
        self._fast: FastForward | None = None
        self._until_s = self.settings.horizon_s
        self._queue: list[tuple[str, np.ndarray]] = list(starts)
        """UAVs that must decide away from any target before time goes on (starts, re-routes)."""
        self._pending: Decision | None = None
        self._inside = False
        self._batch = False
        self._loop: Loop = self._simulate()
        return self.advance() if advance else None

    @property
    def compiled_decisions(self) -> int:
        """Decisions the compiled path has made in this run (0 while it has not run)."""
        return 0 if self._fast is None else self._fast.decisions

    @property
    def compiled_calls(self) -> int:
        """Compiled calls the compiled path has made in this run."""
        return 0 if self._fast is None else self._fast.batches

    @property
    def pending(self) -> Decision | None:
        """The decision point waiting for :meth:`act`, if any."""
        return self._pending

    def advance(self, until_s: float | None = None) -> Decision | None:
        """Simulate until a UAV must choose (returned, and :attr:`pending` until :meth:`act`) or until
        ``until_s`` (default: the previous bound, first the horizon) is reached (None)."""
        if self._pending is not None:
            return self._pending
        if until_s is not None:
            self._until_s = until_s
        out = self._loop.send(None)
        self._pending = out if isinstance(out, Decision) else None
        return self._pending

    def act(self, target: str) -> None:
        """Apply the pending decision: the UAV leaves for ``target``."""
        if self._pending is None:
            raise RuntimeError("no decision is pending: call advance() first")
        self._pending = None
        assert self._loop.send(target) is _APPLIED

    def run(self, until_s: float, *, stop: Callable[[], bool] | None = None) -> None:
        """Let the engine's own policy make every choice until ``until_s``: :func:`drive` with it."""
        if self.policy is None:
            raise RuntimeError("this engine has no policy: drive(engine, policy, until_s), or advance() and act()")
        drive(self, self.policy, until_s, stop=stop)

    def use_policy(self, policy: Policy) -> None:
        """Let ``policy`` make the choices from now on (and hear of live edits). It is reset on the current
        context with the run's policy seed, as the constructor's policy is by :meth:`reset`."""
        self.policy = policy
        self._fast = None  # the compiled path is built for one policy
        if isinstance(policy, SpaceBound):
            policy.bind(self.space, self.settings)
        policy.reset(self.ctx, run_seeds(self.seed)[1])

    # ------------------------------------------------------------------ context
    def _make_context(self) -> PatrolContext:
        s = self.space
        ids = s.target_ids
        return PatrolContext(
            time_s=self.time_s, target_ids=list(ids), cost_m=s.cost_matrix(),
            last_visit_s=np.array([self.ledger.last_visit(t) for t in ids], dtype=float),
            uav_ids=list(s.uavs), speed_mps={u: spec.speed_mps for u, spec in s.uavs.items()},
            heading={u: (self.legs[u].target if u in self.legs else None) for u in s.uavs},
            constraints=constraints_of(s.constraints, list(s.uavs)), idleness_integral=self.ledger.integral(self.time_s),
            horizon_s=self.settings.horizon_s, version=s.version, perceive=self._perceive,
            priority={t.id: t.priority for t in s.scenario.targets} if s.scenario is not None else {})

    def _perceive(self, uav: str) -> list[str]:
        return self.space.perceive(uav, self.position(uav))

    # ------------------------------------------------------------------ the loop
    def _simulate(self) -> Loop:
        while True:
            yield from self._drain()
            if self.time_s >= self._until_s:
                yield None
                continue
            next_event = self.events[0].at_s if self.events else math.inf
            t_end = min(self._until_s, next_event)
            if self.space.moving():
                yield from self._run_stepped(t_end)
            else:
                yield from self._run_events(t_end)
            if self.events and self.events[0].at_s <= self.time_s + 1e-9:
                self._inside = True
                try:
                    self.apply_event(self.events.pop(0))
                finally:
                    self._inside = False

    def _drain(self) -> Loop:
        while self._queue:
            uav, xy = self._queue.pop(0)
            yield from self._decide(uav, None, xy)

    def _decide(self, uav: str, at: str | None, xy: np.ndarray) -> Loop:
        ctx = self.ctx
        if not ctx.target_ids:
            self.legs.pop(uav, None)
            return
        ctx.heading[uav] = None
        if self.space.moving():
            ctx.cost_m = self.space.cost_matrix()
        if at is None:
            ctx.start_cost_m[uav] = self.space.costs_from(uav, xy)
        ctx.time_s = self.time_s
        ctx.idleness_integral = self.ledger.integral(self.time_s)
        reward = self.reward_state.decide(uav, ctx.index.get(at) if at is not None else None, self.reward, ctx)
        if reward is None:
            ctx.rewards.pop(uav, None)
        else:
            ctx.rewards[uav] = reward
        target = yield Decision(uav, at, self.time_s, reward, ctx)
        if self.check_choices or target is None:
            allowed = ctx.allowed_next(uav, at)
            if target not in ctx.index or not allowed[ctx.index[target]]:
                who = self.policy.name if self.policy is not None else "the agent"
                raise RuntimeError(f"{who} chose {target!r} for {uav}, which is not allowed")
        assert target is not None
        if ctx.regime != self._regime:  # the policy changed what it flies: its patterns prove themselves anew
            self._regime = ctx.regime
            self.tracker.restart()
        self.decisions += 1
        self.watchdog.tick(self.time_s, uav, at, target)
        self._fly(uav, target, xy, at, hold_s=max(0.0, float(ctx.hold_s.pop(uav, 0.0))))
        yield _APPLIED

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
            via = self.space.nodes_on(path)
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
            self.danger_crossings[uav] += self.space.danger_crossings(leg.path, flown)
        return leg.position(t_s)

    def _arrive(self, uav: str, t_s: float) -> Loop:
        leg = self.legs[uav]
        xy = self._close_leg(uav, t_s)
        self._visit(t_s, uav, leg.target)
        self.tracker.record(uav, leg.target)
        self.last_target[uav] = leg.target
        yield from self._decide(uav, leg.target, xy)

    def _visit(self, t_s: float, uav: str, target: str) -> None:
        self.ledger.visit(target, t_s, uav)
        i = self.ctx.index.get(target)
        if i is not None:
            self.ctx.last_visit_s[i] = t_s
        visit = Visit(t_s, uav, target)
        self.visits.append(visit)
        self.visit_count += 1
        if self.on_visit is not None:
            self.on_visit(visit)

    def _fast_advance(self, t_end: float) -> None:
        """The optional compiled path: as many arrivals as it can take up to ``t_end`` (maybe none)."""
        if self._fast is None:
            from colmas_app.engine.fast_forward import FastForward

            self._fast = FastForward(self)
        self._fast.advance(t_end)

    def _run_events(self, t_end: float) -> Loop:
        switch_at = None
        policy = self.policy
        # judged without loading the compiled path (numba and LLVM: ~125 MB, a second): a policy with an array form
        # under a reward it computes. The loop below finishes what it leaves; a policy whose own decisions are
        # compiled has loaded numba already: no reason to wait
        if self._batch and isinstance(policy, FastPolicy) and type(self.reward) in COMPILED_REWARDS:
            after = 0 if policy.compiled else AUTO_FAST_AFTER
            if self.fast_forward is True or self.decisions >= after:
                self._fast_advance(t_end)
            else:
                switch_at = after
        while self.heap and self.heap[0][0] <= min(t_end, self._until_s):
            if self.passes and self.passes[0][0] <= self.heap[0][0]:
                self._pass()
                continue
            t, seq, uav = heapq.heappop(self.heap)
            leg = self.legs.get(uav)
            if leg is None or leg.seq != seq:
                continue
            self.time_s = t
            yield from self._arrive(uav, t)
            if self._queue:
                yield from self._drain()
            if switch_at is not None and self.decisions >= switch_at:
                switch_at = None
                self._fast_advance(t_end)
        bound = min(t_end, self._until_s)
        while self.passes and self.passes[0][0] <= bound:
            self._pass()
        self.time_s = max(self.time_s, bound)

    def _pass(self) -> None:
        """A UAV flies over a node on the way to its target (graph spaces): a visit, not a decision."""
        t, seq, uav, node = heapq.heappop(self.passes)
        leg = self.legs.get(uav)
        if leg is None or leg.seq != seq:
            return
        self.time_s = t
        self._visit(t, uav, node)

    def _run_stepped(self, t_end: float) -> Loop:
        radius = self.space.visit_radius_m
        while self.time_s < min(t_end, self._until_s) - 1e-9:
            dt = min(self.dt_s, min(t_end, self._until_s) - self.time_s)
            self.space.advance_targets(dt)
            self.time_s += dt
            for uav in list(self.legs):
                leg = self.legs[uav]
                goal = self.space.target_position(leg.target)
                pos = leg.position(self.time_s)
                if np.hypot(*(pos - goal)) <= radius:
                    yield from self._arrive(uav, self.time_s)
                    continue
                # re-plan toward a moving target when it has drifted by more than half the visit radius or
                # a tenth of the way still to fly, whichever is larger (far away, small drifts do not matter)
                remaining = leg.path.length_m - leg.flown_m(self.time_s)
                if np.hypot(*(goal - leg.goal_xy)) > max(radius / 2, 0.1 * remaining):
                    xy = self._close_leg(uav, self.time_s)
                    self._fly(uav, leg.target, xy)
            yield from self._drain()

    # ------------------------------------------------------------------ edits
    def apply_event(self, ev: Event) -> None:
        s = self.space.scenario
        if s is None:
            raise ColmasError("timed events need a space built from a scenario file")
        self.apply_scenario(s.with_event(ev))

    def apply_scenario(self, scenario: Scenario) -> None:
        """A live edit: the space re-plans, legs re-route from where the UAVs are, the policy adapts.

        UAVs that lose their target decide again (away from any target) before time goes on; called
        from outside the loop, the engine's policy makes those choices at once.
        """
        if self._pending is not None:
            raise RuntimeError("a decision is pending: act() on it before editing the scenario")
        before = set(self.space.target_ids)
        self.space.update(scenario)
        after = set(self.space.target_ids)
        for t in before - after:
            self.ledger.remove_target(t, self.time_s)
        for t in after - before:
            self.ledger.add_target(t, self.time_s)
        self.heap.clear()
        self.passes.clear()
        self.tracker.restart()  # patterns prove themselves anew, on decisions in the new world
        self._visits_at_change = self.visit_count
        old_legs = dict(self.legs)
        old_ids = self.ctx.target_ids
        self.ctx = self._make_context()
        self._regime = self.ctx.regime
        self.reward_state.world_changed(self.ctx, old_ids)
        self.reward.reset(self.ctx)
        if self.policy is not None:
            self.policy.world_changed(self.ctx)
        for u, leg in old_legs.items():
            if u not in self.space.uavs:  # the UAV was removed
                del self.legs[u]
                continue
            xy = self._close_leg(u, self.time_s)
            if leg.target in after and np.isfinite(self.space.costs_from(u, xy)[self.ctx.index[leg.target]]):
                self._fly(u, leg.target, xy)
            else:
                self._queue.append((u, xy))
        # UAVs that have not flown yet (still queued at their start) are queued again below, from their
        # start as the edit has it; one removed before its first decision just leaves
        self._queue = [(u, xy) for u, xy in self._queue if u in old_legs]
        for u in self.space.uavs:
            if u not in old_legs:
                self.last_target[u] = None
                self.distance_m.setdefault(u, 0.0)
                self.danger_crossings.setdefault(u, 0)
                self._queue.append((u, np.array(self.space.uavs[u].start_xy, dtype=float)))
        if not self._inside and self.policy is not None:
            self._decide_queued(self.policy)

    def _decide_queued(self, policy: Policy) -> None:
        """Let ``policy`` make the queued decisions now (a live edit from outside the loop)."""
        while self._queue:
            uav, xy = self._queue.pop(0)
            steps = self._decide(uav, None, xy)
            decision = next(steps, None)
            if isinstance(decision, Decision):
                steps.send(policy.choose(uav, None, self.ctx))
                steps.close()

    # ------------------------------------------------------------------ reading
    def position(self, uav: str) -> np.ndarray:
        leg = self.legs.get(uav)
        if leg is None:
            return np.array(self.space.uavs[uav].start_xy, dtype=float)
        return leg.position(self.time_s)

    def positions(self) -> dict[str, np.ndarray]:
        return {u: self.position(u) for u in self.space.uavs}

    def flown_m(self) -> dict[str, float]:
        """Distance flown by each UAV so far [m], the leg in flight included."""
        return {u: self.distance_m.get(u, 0.0) + (self.legs[u].flown_m(self.time_s) if u in self.legs else 0.0)
                for u in self.space.uavs}

    def converged(self) -> bool:
        """No timed event is pending, every UAV of the team has a stable pattern (found and held for
        ``stable_decisions`` of its decisions since the world last changed: the tracker forgets the actions
        before a change, :meth:`PatternTracker.restart`), and the latest visits since then reach every target
        some UAV may visit (stable patterns that abandon a target are not a solution)."""
        if self.events or not all(self.tracker.stable(u) for u in self.space.uavs):
            return False
        return self._recent_visits_cover(self._cover_visits())

    def _cover_visits(self) -> int:
        """How many of each UAV's latest visits the coverage check reads: ``stable_decisions``, or the pattern
        window when that is longer (a cycle through more targets than ``stable_decisions``, e.g. one UAV on
        300 targets, must still be seen whole)."""
        return max(self.settings.learning.stable_decisions, self.tracker.window)

    def _recent_visits_cover(self, per_uav: int) -> bool:
        """Whether each UAV's latest ``per_uav`` visits since the world last changed (pass-through visits included)
        together reach every target that some UAV may visit (read from the end of the visit log: O(UAVs × per_uav))."""
        ctx = self.ctx
        visitable = {t for t in ctx.target_ids if any(t not in ctx.constraints[u].no_targets for u in ctx.uav_ids)}
        left = dict.fromkeys(self.space.uavs, per_uav)
        seen: set[str] = set()
        since = self.visit_count - self._visits_at_change
        for v in itertools.islice(reversed(self.visits), since):
            n = left.get(v.uav, 0)
            if n > 0:
                seen.add(v.target)
                left[v.uav] = n - 1
                if n == 1 and not any(left.values()):
                    break
        return visitable <= seen


def drive(engine: Engine, policy: Policy, until_s: float, *, stop: Callable[[], bool] | None = None) -> None:
    """Run ``engine`` until ``until_s`` with ``policy`` answering every decision point.

    The driver over :meth:`Engine.advance` / :meth:`Engine.act`: each decision goes to
    ``policy.choose(uav, at, ctx)`` and is applied; ``stop()``, if given, is checked after each one and
    ends the drive early. A policy new to the engine takes over through :meth:`Engine.use_policy`
    (reset from the run's policy seed), so ``drive(Engine(space), policy, t)`` is
    ``Engine(space, policy).run(t)``. Without ``stop``, static stretches may run in compiled batches
    (:attr:`Engine.fast_forward`; the same visits bit for bit).

    >>> from colmas_app.experiments.plans import FixedCyclePolicy
    >>> from colmas_app.graphs import build_graph
    >>> from colmas_app.graphs.space import graph_settings, graph_space
    >>> graph = build_graph("pair", ["a", "b"], [("a", "b", 5.0)], positions={"a": (0, 0), "b": (3, 4)})
    >>> engine = Engine(graph_space(graph, 1), settings=graph_settings(graph, horizon_s=20.0))
    >>> drive(engine, FixedCyclePolicy({"u-1": ["a", "b"]}), 20.0)
    >>> [(v.time_s, v.target) for v in engine.visits]  # it starts on b, where graph_space put it
    [(0.0, 'b'), (5.0, 'a'), (10.0, 'b'), (15.0, 'a'), (20.0, 'b')]
    """
    if policy is not engine.policy:
        engine.use_policy(policy)
    engine._batch = stop is None and engine.fast_forward is not False
    loop = engine._loop
    try:
        decision = engine.advance(until_s)
        while decision is not None:  # act() and advance(), inlined: this is the plain loop's hot path
            engine._pending = None
            loop.send(policy.choose(decision.uav, decision.at, engine.ctx))
            if stop is not None and stop():
                return
            out = loop.send(None)
            decision = engine._pending = out if out.__class__ is Decision else None  # type: ignore[assignment]
    finally:
        engine._batch = False
