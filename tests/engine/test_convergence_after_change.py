"""Convergence after a change of the world: a pattern proves itself on decisions made since, as in a fresh run.

Rings of targets on the default terrain flown by :class:`RingPolicy` (every UAV goes round the ring, over the
targets that exist), so every figure is countable by hand. The tracker is queried after every decision (the
``stop`` of :meth:`Engine.run`), so a periodic cycle is found as soon as its history holds two laps of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from colmas_app.engine.engine import Engine
from colmas_app.policies.base import PatrolContext
from colmas_app.scenario.model import (
    Event,
    LearningSettings,
    Scenario,
    Settings,
    SimulationSettings,
    Target,
    Uav,
    Zone,
)
from colmas_app.terrain import default_terrain
from colmas_app.world.load import build_world

STABLE = 50
"""``learning.stable_decisions`` of these runs (the pattern window stays the default 100 actions)."""


def _lonlat(x_m: float, y_m: float) -> tuple[float, float]:
    t = default_terrain()
    lon, lat = t.to_lonlat(t.width_m / 2 + x_m, t.height_m / 2 + y_m)
    return float(lon), float(lat)


def ring(n: int, radius_m: float = 2000.0) -> tuple[Target, ...]:
    """``n`` targets t-0 … t-(n-1) evenly on a circle, in order."""
    return tuple(Target(f"t-{k}", _lonlat(radius_m * math.cos(2 * math.pi * k / n),
                                          radius_m * math.sin(2 * math.pi * k / n))) for k in range(n))


def scenario(targets: Sequence[Target], uavs: Sequence[Uav], events: Sequence[Event] = (), *,
             stable: int = STABLE) -> Scenario:
    return Scenario(settings=Settings(simulation=SimulationSettings(horizon_s=1e6), events=tuple(events),
                                      learning=LearningSettings(stable_decisions=stable)),
                    targets=tuple(targets), uavs=tuple(uavs))


class RingPolicy:
    """Every UAV flies to the next target of ``order`` that exists after the one it reached (or, re-routed
    because its target went, after that one; at the start: the first); ``skip`` is left out once the world
    has changed."""

    name = "ring"

    def __init__(self, order: Sequence[str], skip: Sequence[str] = ()) -> None:
        self.order = list(order)
        self.skip = set(skip)
        self.changed = False
        self.heading: dict[str, str] = {}

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.heading = {}

    def world_changed(self, ctx: PatrolContext) -> None:
        self.changed = True

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        after = at if at is not None else self.heading.get(uav)
        k = self.order.index(after) if after is not None else -1
        n = len(self.order)
        nxt = next(t for t in (self.order[(k + d) % n] for d in range(1, n + 1))
                   if t in ctx.index and not (self.changed and t in self.skip))
        self.heading[uav] = nxt
        return nxt


def decisions_to_converge(engine: Engine, uav: str, limit_s: float) -> int:
    """Run until :meth:`Engine.converged` (asked after every decision); the UAV's decisions by then (since the
    world last changed: the tracker's count starts anew at a change)."""
    engine.run(limit_s, stop=engine.converged)
    assert engine.converged(), f"not converged by {limit_s} s"
    return engine.tracker.decisions(uav)


def test_after_targets_are_removed_the_new_cycle_converges_as_soon_as_in_a_fresh_run() -> None:
    """One UAV on a ring of 8; at 7000 s (its 114th decision or so) every other target goes, and it flies the
    remaining 4 in ring order. A fresh run on the 4-ring finds the cycle at its 8th decision (two laps) and has
    held it for 50 decisions at the 58th. After the change it must be the same 8 + 50 = 58 decisions. Before,
    the pattern window (100 actions) still held the 8-cycle: the 4-cycle explained 90 % of it only after 90
    decisions, and the run converged 138 decisions after the change."""
    targets = ring(8)
    uav = Uav("u-1", _lonlat(2000.0, -300.0))
    order = [t.id for t in targets]
    removed = [Event(at_s=7000.0, remove=t.id) for t in targets[1::2]]

    fresh = Engine(build_world(scenario(targets[0::2], [uav]), default_terrain()), RingPolicy(order))
    assert decisions_to_converge(fresh, "u-1", 1e5) == 2 * 4 + STABLE

    engine = Engine(build_world(scenario(targets, [uav], removed), default_terrain()), RingPolicy(order))
    engine.run(6999.0)
    assert engine.tracker.decisions("u-1") > 100 and engine.tracker.stable("u-1")  # (an event is pending)
    engine.run(7000.0)
    assert engine.tracker.uav_ids == () and not engine.converged()  # the 8-cycle's actions are forgotten
    assert decisions_to_converge(engine, "u-1", 1e5) == 2 * 4 + STABLE


def test_a_uav_lost_before_its_pattern_settled_does_not_hold_back_convergence() -> None:
    """Two UAVs both fly the ring of 8; u-2 is lost at 500 s, after a handful of decisions, its pattern not yet
    stable. u-1 goes on round the same ring and converges once it has found its cycle again (two laps, 16
    decisions) and held it for 50. Before, u-2's frozen, never stable track kept the run unconverged forever."""
    targets = ring(8)
    uavs = [Uav("u-1", _lonlat(2000.0, -300.0)), Uav("u-2", _lonlat(-2000.0, 300.0))]
    order = [t.id for t in targets]
    lost = [Event(at_s=500.0, remove="u-2")]
    engine = Engine(build_world(scenario(targets, uavs, lost), default_terrain()), RingPolicy(order))
    engine.run(499.0)
    assert 0 < engine.tracker.decisions("u-2") < 2 * 8 and not engine.tracker.stable("u-2")
    assert decisions_to_converge(engine, "u-1", 1e5) == 2 * 8 + STABLE
    assert engine.tracker.uav_ids == ("u-1",)


def test_visits_before_a_change_do_not_count_towards_covering_every_target() -> None:
    """One UAV on a ring of 5 (stable_decisions 20, so the coverage check reads its latest 100 visits). A zone
    appears far away at 7000 s and from then on the UAV circles t-0 … t-3 only: t-4 is abandoned. The 4-cycle
    is stable 8 + 20 decisions later, while the latest 100 visits still hold t-4 from before the change; the
    run has not converged (it would have, had the check read visits from before the change)."""
    targets = ring(5)
    ids = [t.id for t in targets]
    zone = Zone("nfz-far", "no_flight_zone", centre=_lonlat(9000.0, 9000.0), radius_m=300.0)
    sc = scenario(targets, [Uav("u-1", _lonlat(2000.0, -300.0))], [Event(at_s=7000.0, add=zone)], stable=20)
    engine = Engine(build_world(sc, default_terrain()), RingPolicy(ids, skip=["t-4"]))
    engine.run(7000.0 + 40 * 200.0)
    assert 2 * 4 + 20 <= engine.tracker.decisions("u-1") < 100 and engine.tracker.stable("u-1")
    assert "t-4" in [v.target for v in list(engine.visits)[-100:]]
    assert not engine.converged()


class SwitchingRing(RingPolicy):
    """Flies the ring of 8 until ``switch_s``, then only the even targets (as a policy that ends its trials and
    keeps a different plan), and says so through ``ctx.regime`` when ``announce``."""

    def __init__(self, order: Sequence[str], switch_s: float, *, announce: bool) -> None:
        super().__init__(order, skip=order[1::2])
        self.switch_s = switch_s
        self.announce = announce

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        if not self.changed and ctx.time_s >= self.switch_s:
            self.changed = True
            if self.announce:
                ctx.regime += 1
        return super().choose(uav, at, ctx)


def test_a_policy_that_changes_what_it_flies_has_its_new_pattern_proved_on_the_decisions_since() -> None:
    """As after a world change (the first test): the switch to the 4-cycle at 7000 s, announced in ``ctx.regime``,
    restarts the record, and the run converges on the 4-cycle 2 · 4 + 50 decisions later, as a fresh run on the 4
    targets would. Not announced, the record still holds the 8-cycle: the run is reported converged on a pattern it
    no longer flies."""
    targets = ring(8)
    uav = Uav("u-1", _lonlat(2000.0, -300.0))
    order = [t.id for t in targets]
    runs = {}
    for announce in (True, False):
        engine = Engine(build_world(scenario(targets, [uav]), default_terrain()),
                        SwitchingRing(order, 7000.0, announce=announce))
        engine.run(6999.0)
        assert engine.tracker.decisions("u-1") > 100 and engine.converged()
        engine.run(7500.0)
        runs[announce] = engine
    stale = runs[False]
    assert stale.converged() and len(stale.tracker.pattern("u-1").targets) == 8  # type: ignore[union-attr]
    engine = runs[True]
    assert not engine.converged() and engine.tracker.decisions("u-1") < 2 * 4 + STABLE
    assert decisions_to_converge(engine, "u-1", 1e5) == 2 * 4 + STABLE
    assert engine.tracker.pattern("u-1").targets == tuple(order[0::2])  # type: ignore[union-attr]
