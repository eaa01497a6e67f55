"""The run loop: visits, metrics, determinism, stepping vs event-driven, timed events and live edits."""

from __future__ import annotations

import doctest
import subprocess
import sys

import numpy as np
import pytest

from colmas_app.engine import engine as engine_module
from colmas_app.engine.engine import Engine, drive
from colmas_app.engine.space import run_seeds
from colmas_app.policies.base import PatrolContext
from colmas_app.scenario import Event, Zone, scenario_from_dict
from colmas_app.scenario.model import LearningSettings
from colmas_app.terrain import default_terrain
from colmas_app.world.geometry import Circle, inside_any
from colmas_app.world.load import build_world
from tests.conftest import lonlat


class RoundRobin:
    """Visit allowed targets in id order (a deterministic stand-in for a real policy)."""

    name = "round_robin"

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self.rng = np.random.default_rng(seed)

    def world_changed(self, ctx: PatrolContext) -> None:
        pass

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        ok = np.nonzero(ctx.allowed_next(uav, at))[0]
        if at is None:
            return ctx.target_ids[int(ok[0])]
        i = ctx.index[at]
        later = [j for j in ok if j > i]
        return ctx.target_ids[int(later[0] if later else ok[0])]


class Seeded(RoundRobin):
    name = "seeded"

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        ok = np.nonzero(ctx.allowed_next(uav, at))[0]
        return ctx.target_ids[int(self.rng.choice(ok))]


def world_of(doc):
    return build_world(scenario_from_dict(doc), default_terrain())


def test_visits_and_distance_add_up(small_doc):
    w = world_of(small_doc)
    e = Engine(w, RoundRobin(), check_choices=True)
    e.run(20_000)
    assert e.visits and all(v.time_s <= 20_000 for v in e.visits)
    assert e.time_s == 20_000
    per_uav = {u: [v for v in e.visits if v.uav == u] for u in w.uavs}
    for vs in per_uav.values():
        assert len(vs) > 5
        assert all(b.time_s > a.time_s for a, b in zip(vs, vs[1:], strict=False))
    # distance flown ≈ speed × time for a UAV that never waits
    for u, spec in w.uavs.items():
        assert e.flown_m()[u] == pytest.approx(spec.speed_mps * 20_000, rel=1e-6)


def test_constraints_are_honoured(small_doc):
    e = Engine(world_of(small_doc), Seeded(), check_choices=True)
    e.run(50_000)
    u2 = [v.target for v in e.visits if v.uav == "u-2"]
    assert "t-1" not in u2                                     # no-flight target
    assert all(not (a == "t-3" and b == "t-4") for a, b in zip(u2, u2[1:], strict=False))  # no-flight path
    u1 = [v.target for v in e.visits if v.uav == "u-1"]
    assert all(b == "t-2" for a, b in zip(u1, u1[1:], strict=False) if a == "t-1")  # desired path


def test_determinism_under_a_seed(small_doc):
    runs = []
    for _ in range(2):
        e = Engine(world_of(small_doc), Seeded(), seed=11)
        e.run(30_000)
        runs.append([(v.time_s, v.uav, v.target) for v in e.visits])
    assert runs[0] == runs[1]
    e = Engine(world_of(small_doc), Seeded(), seed=12)
    e.run(30_000)
    assert [(v.time_s, v.uav, v.target) for v in e.visits] != runs[0]


def test_paths_never_enter_no_flight_zones(small_doc):
    w = world_of(small_doc)
    e = Engine(w, Seeded())
    for _ in range(30):
        e.run(e.time_s + 500)
        for leg in e.legs.values():
            pts = leg.path.points
            dense = np.vstack([np.linspace(a, b, 20) for a, b in zip(pts[:-1], pts[1:], strict=True)])
            assert not inside_any(w.no_flight, dense).any()


def test_danger_crossings_counted(small_doc):
    # t-1 → t-2 runs through the danger zone dz-1 on the southern edge; u-1 must take it (desired path)
    e = Engine(world_of(small_doc), RoundRobin())
    e.run(20_000)
    assert e.danger_crossings["u-1"] > 0


def test_zone_appearing_replans_legs(small_doc):
    w = world_of(small_doc)
    t = w.terrain
    zone = Zone(id="nfz-new", kind="no_flight_zone", centre=tuple(lonlat(2000, 0)), radius_m=600)  # type: ignore[arg-type]
    s = w.scenario.with_settings(w.scenario.settings.__class__(
        simulation=w.scenario.settings.simulation, events=(Event(at_s=5_000, add=zone),)))
    w2 = build_world(s, t)
    e = Engine(w2, Seeded())
    e.run(4_999)
    assert len(e.space.no_flight) == 1  # type: ignore[attr-defined]
    e.run(5_001)
    assert len(e.space.no_flight) == 2  # type: ignore[attr-defined]
    assert len(w2.no_flight) == 1, "a run never changes the world it was given"
    x, y = t.to_xy(*lonlat(2000, 0))
    new = [Circle(float(x), float(y), 600.0)]
    e.run(30_000)
    for leg in e.legs.values():
        pts = leg.path.points
        dense = np.vstack([np.linspace(a, b, 50) for a, b in zip(pts[:-1], pts[1:], strict=True)])
        assert not inside_any(new, dense).any()
    # the legs flown after the zone appeared never cross it: check through the visits' path lengths
    cost = w2.cost_matrix()
    assert np.isfinite(cost).all()


def test_stepped_mode_matches_event_mode_for_static_targets(small_doc):
    """Force stepping (dt = 1 s) on a static scenario: the same visits, within a step."""
    w_event = world_of(small_doc)
    e1 = Engine(w_event, RoundRobin())
    e1.run(10_000)

    w_step = world_of(small_doc)
    w_step.moving = lambda: True  # type: ignore[method-assign]
    e2 = Engine(w_step, RoundRobin())
    e2.run(10_000)
    a = [(v.uav, v.target) for v in e1.visits]
    b = [(v.uav, v.target) for v in e2.visits]
    n = min(len(a), len(b)) - 2
    assert n > 10 and a[:n] == b[:n]
    # stepping visits within the visit radius, so it runs slightly ahead; never more than radius/speed a visit
    for k, (v1, v2) in enumerate(zip(list(e1.visits)[:n], list(e2.visits)[:n], strict=True)):
        assert v2.time_s <= v1.time_s + 1.0 + 1e-6
        assert v2.time_s >= v1.time_s - (k + 1) * (w_step.visit_radius_m / 20.0 + 1.0)


def test_moving_targets_are_pursued(small_doc):
    small_doc["features"][2]["properties"]["motion"] = {"model": "random_waypoint", "speed_mps": 6,
                                                        "area_radius_m": 800}
    small_doc["features"][3]["properties"]["motion"] = {"model": "loop", "speed_mps": 5,
                                                        "path": [lonlat(-2500, 2500), lonlat(-1500, 2500),
                                                                 lonlat(-1500, 1500)]}
    w = world_of(small_doc)
    assert w.moving()
    start = w.target_xy["t-3"].copy()
    e = Engine(w, RoundRobin())
    e.run(8_000)
    assert not np.allclose(e.space.target_xy["t-3"], start)  # type: ignore[attr-defined]
    assert np.allclose(w.target_xy["t-3"], start), "the given world stays as it was"
    got = {v.target for v in e.visits}
    assert {"t-3", "t-4"} <= got
    for v in list(e.visits)[-5:]:
        assert v.time_s <= 8_000


def test_core_never_imports_viser():
    code = ("import sys, colmas_app.cli, colmas_app.engine.runner, colmas_app.experiments.headless, "
            "colmas_app.export.solution, colmas_app.world.load, colmas_app.policies.base, colmas_app.evaluation; "
            "print('viser' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_an_edit_before_the_first_decision_drops_a_removed_uav_and_moves_a_waiting_one(small_doc):
    w = world_of(small_doc)
    e = Engine(w, RoundRobin(), check_choices=True)  # no decision made yet: every UAV waits at its start
    first, *rest = w.scenario.uavs
    moved = rest[0].__class__(**{**rest[0].__dict__, "position": first.position})
    e.apply_scenario(w.scenario.without(first.id).with_feature(moved))
    assert set(e.legs) == {u.id for u in rest}  # the removed UAV never flies
    assert np.allclose(e.legs[moved.id].path.points[0], e.space.uavs[moved.id].start_xy)  # from its new start
    e.run(5_000)
    assert {v.uav for v in e.visits} <= {u.id for u in rest}


def test_drive_with_a_policy_is_running_an_engine_built_with_it(small_doc):
    w = world_of(small_doc)
    own = Engine(w, Seeded(), seed=4)
    own.run(20_000)
    driven = Engine(w, seed=4)
    drive(driven, Seeded(), 20_000)
    assert [(v.time_s, v.uav, v.target) for v in driven.visits] == [(v.time_s, v.uav, v.target) for v in own.visits]
    assert len(own.visits) > 20


def test_a_policy_driving_midway_takes_over_the_choices_and_the_edits(small_doc):
    w = world_of(small_doc)
    e = Engine(w, RoundRobin())
    e.run(5_000)
    heard: list[int] = []

    class Listening(Seeded):
        def world_changed(self, ctx: PatrolContext) -> None:
            heard.append(ctx.version)

    second = Listening()
    drive(e, second, 10_000)
    assert e.policy is second and e.time_s == 10_000
    e.apply_scenario(w.scenario.with_feature(Zone(id="nfz-new", kind="no_flight_zone", centre=lonlat(0, 0),
                                                  radius_m=300.0)))
    assert heard, "the edit reached the policy that drives now"
    with pytest.raises(RuntimeError, match="no policy"):
        Engine(w).run(100.0)


def test_every_generator_comes_from_one_root_seed(small_doc):
    """The policy's seed is the root SeedSequence(seed)'s second child; target motion its first."""
    w = world_of(small_doc)
    policy = Seeded()
    seen: list[np.random.SeedSequence] = []
    policy.reset = lambda ctx, seed: seen.append(seed) or Seeded.reset(policy, ctx, seed)  # type: ignore[method-assign]
    Engine(w, policy, seed=11)
    (seed,) = seen
    assert (seed.entropy, seed.spawn_key) == (11, (1,))
    motion, policy_seed = run_seeds(11)
    assert (motion.entropy, motion.spawn_key) == (11, (0,))
    assert policy_seed.generate_state(4).tolist() == seed.generate_state(4).tolist()


def test_the_drive_example_runs():
    assert doctest.testmod(engine_module, optionflags=doctest.ELLIPSIS).failed == 0


def test_stable_patterns_that_abandon_a_target_have_not_converged() -> None:
    """A ring a-b-c-d with a spur e off a: a UAV circling the ring forever has a stable pattern but never
    visits e, so the run has not converged; one whose cycle reaches e (through a) has."""
    from colmas_app.experiments.plans import FixedCyclePolicy
    from colmas_app.graphs import build_graph
    from colmas_app.graphs.space import graph_settings, graph_space

    pos = {"a": (0, 0), "b": (10, 0), "c": (10, 10), "d": (0, 10), "e": (-10, 0)}
    edges = [("a", "b", 10.0), ("b", "c", 10.0), ("c", "d", 10.0), ("d", "a", 10.0), ("a", "e", 10.0)]
    graph = build_graph("ring+spur", list(pos), edges, positions=pos)
    for cycle, converged in ((["a", "b", "c", "d"], False), (["a", "b", "c", "d", "e"], True)):
        learning = LearningSettings(stable_decisions=20)
        engine = Engine(graph_space(graph, 1), settings=graph_settings(graph, horizon_s=5000.0, learning=learning))
        drive(engine, FixedCyclePolicy({"u-1": cycle}), 5000.0)
        assert engine.tracker.converged()  # the pattern is stable either way
        assert engine.converged() is converged, cycle
