"""A simulation running in a background thread, driven by commands and read through snapshots.

Viewers (the viser editor, tests) never touch the engine: they call :class:`SimulationRunner`'s
commands (start, pause, step, reset, speed, strategy, edit) and subscribe to :class:`Snapshot`s,
published at most ``snapshot_hz`` times per wall second. One lock serialises the engine.

The thread never dies: an exception in the engine sets status ``error`` with a message (Reset
recovers), and so does the engine's watchdog (:mod:`colmas_app.engine.watchdog`) when decisions keep
coming while simulated time stands still.
Commands take effect within one decision even when the simulation is slow (the engine's ``stop``
callback sees them). A live run pauses at ``simulation.horizon_s`` unless ``keep_running``, and it keeps
only the newest :data:`~colmas_app.limits.MAX_LIVE_VISITS_KEPT` visits and the idleness history since
the oldest of them (figures of a long run cover that window), so memory stays flat.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from colmas_app.engine.engine import Engine
from colmas_app.engine.snapshot import PatternView, Snapshot, Trails, pattern_view, take_snapshot
from colmas_app.errors import ColmasError
from colmas_app.limits import MAX_LIVE_VISITS_KEPT
from colmas_app.scenario.model import Scenario

if TYPE_CHECKING:
    from colmas_app.terrain import Terrain

__all__ = ["SimulationRunner", "Status"]

Status = Literal["idle", "running", "paused", "error"]
PATTERN_CACHE_SIZE = 256
"""Drawn patterns kept for reuse (a learning run keeps changing them; the current ones are redrawn at once)."""


def default_policy_factory(name: str, scenario: Scenario) -> Any:
    from colmas_app.policies.registry import make_policy

    return make_policy(name, scenario.settings.learning)


class SimulationRunner:
    """Owns one engine at a time; thread-safe commands; snapshots to subscribers."""

    def __init__(self, scenario: Scenario, terrain: Terrain, *, strategy: str | None = None,
                 snapshot_hz: float = 20.0, speed: float | None = None, keep_running: bool = False,
                 policy_factory: Callable[[str, Scenario], Any] = default_policy_factory,
                 visits_kept: int = MAX_LIVE_VISITS_KEPT) -> None:
        self.scenario = scenario
        self.terrain = terrain
        self.strategy = strategy or scenario.settings.learning.strategy
        self.snapshot_hz = snapshot_hz
        self.speed = speed
        """Simulated seconds per wall second; None = as fast as possible."""
        self.keep_running = keep_running
        """Run past ``simulation.horizon_s`` (False: pause there)."""
        self.policy_factory = policy_factory
        self.visits_kept = visits_kept
        """Visits counted but no longer kept (the oldest)."""
        self._waiting = 0
        """Commands waiting for the lock: while any, the engine stops at its next decision."""
        self._waiting_lock = threading.Lock()
        self.lock = threading.RLock()
        self.status: Status = "idle"
        self.message = ""
        self._subscribers: list[Callable[[Snapshot], None]] = []
        self._wake = threading.Event()
        self._closed = False
        self._pattern_cache: dict[tuple[str, tuple[str, ...], int], PatternView] = {}
        self.trails = Trails()
        self._series_t: list[float] = []
        self._series_v: list[float] = []
        self._build()
        self._thread = threading.Thread(target=self._loop, name="colmas-sim", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ commands
    def _build(self) -> None:
        from colmas_app.world.world import World  # the engine package never imports the world at import time

        world = World(self.scenario, self.terrain)
        self.engine = Engine(world, self.policy_factory(self.strategy, self.scenario))
        self.trails.clear()
        self._series_t.clear()
        self._series_v.clear()
        self._pattern_cache.clear()

    @property
    def horizon_s(self) -> float:
        return self.scenario.settings.simulation.horizon_s

    @contextlib.contextmanager
    def _command(self) -> Iterator[None]:
        """The engine lock, taken promptly: a running stretch stops at its next decision to hand it over."""
        with self._waiting_lock:
            self._waiting += 1
        try:
            self.lock.acquire()
        finally:
            with self._waiting_lock:
                self._waiting -= 1
        try:
            yield
        finally:
            self.lock.release()

    def _stop_now(self) -> bool:
        """The engine's ``stop`` callback: a command is waiting (or the runner is closing)."""
        return self._waiting > 0 or self._closed

    def start(self) -> None:
        with self.lock:
            if self.status != "error":
                self.status = "running"
                self.message = ""
        self._wake.set()

    def pause(self) -> None:
        with self._command():
            if self.status == "running":
                self.status = "paused"
        self.publish()

    def step(self, sim_s: float | None = None) -> None:
        """Advance by ``sim_s`` simulated seconds, or to the next decision when None; then pause."""
        with self._command():
            if self.status == "error":
                return
            if self.status == "running":
                self.status = "paused"
            try:
                if sim_s is None:
                    n = self.engine.decisions
                    self.engine.run(self.engine.time_s + 1e7, stop=lambda: self._stop_now() or self.engine.decisions > n)
                else:
                    self.engine.run(self.engine.time_s + sim_s, stop=self._stop_now)
            except Exception as exc:
                self._failed(exc)
            else:
                if self.status == "idle":
                    self.status = "paused"
                self._record()
        self.publish()

    def reset(self) -> None:
        with self._command():
            self._build()
            self.status = "idle"
            self.message = ""
        self.publish()

    def set_speed(self, sim_s_per_wall_s: float | None) -> None:
        with self._command():
            self.speed = sim_s_per_wall_s

    def set_keep_running(self, keep: bool) -> None:
        with self._command():
            self.keep_running = keep

    def set_strategy(self, name: str) -> None:
        """Switch strategy; the run restarts (a ColmasError for an unknown name leaves everything as it was)."""
        with self._command():
            self.policy_factory(name, self.scenario)
            self.strategy = name
            self._build()
            self.status = "idle"
        self.publish()

    def edit(self, scenario: Scenario) -> None:
        """Apply an edited scenario at once: a running simulation re-plans and keeps learning."""
        with self._command():
            self.scenario = scenario
            self.engine.apply_scenario(scenario)
            self._pattern_cache.clear()
        self.publish()

    def close(self) -> None:
        self._closed = True
        self._wake.set()
        self._thread.join(timeout=5)

    def subscribe(self, callback: Callable[[Snapshot], None]) -> Callable[[], None]:
        self._subscribers.append(callback)

        def unsubscribe() -> None:
            if callback in self._subscribers:
                self._subscribers.remove(callback)

        return unsubscribe

    # ------------------------------------------------------------------ reading
    def snapshot(self) -> Snapshot:
        with self.lock:
            e = self.engine
            patterns = {}
            for u in e.space.uavs:
                key_cycle = e.tracker.pattern(u)
                if key_cycle is None:
                    continue
                key = (u, tuple(key_cycle.targets), e.space.version)
                view = self._pattern_cache.get(key)
                if view is None:
                    view = pattern_view(e, u)
                    if view is not None:
                        if len(self._pattern_cache) >= PATTERN_CACHE_SIZE:  # patterns seen long ago
                            self._pattern_cache.clear()
                        self._pattern_cache[key] = view
                if view is not None:
                    patterns[u] = PatternView(view.uav, view.targets, view.polyline, view.length_m, view.period_s,
                                              e.tracker.stable(u))
            return take_snapshot(e, status=self.status, strategy=self.strategy, trails=self.trails,
                                 series=(np.array(self._series_t), np.array(self._series_v)),
                                 patterns=patterns, message=self.message)

    def solution(self) -> dict[str, Any]:
        """The current solution as GeoJSON (same format as ``colmas run``)."""
        from colmas_app.export.solution import solution_geojson

        with self.lock:
            return solution_geojson(self.engine, self.terrain, strategy=self.strategy)

    def publish(self) -> None:
        if not self._subscribers:
            return
        snap = self.snapshot()
        for cb in list(self._subscribers):
            try:
                cb(snap)
            except Exception:  # a broken viewer must not stop the simulation
                traceback.print_exc()

    # ------------------------------------------------------------------ thread
    def _failed(self, exc: BaseException) -> None:
        """Stop on an error the user sees (status ``error``, the message); Reset recovers."""
        self.status = "error"
        self.message = f"simulation stopped: {exc}" if isinstance(exc, ColmasError) else \
            f"simulation stopped: {type(exc).__name__}: {exc}"
        if not isinstance(exc, ColmasError):
            traceback.print_exc()

    def _record(self) -> None:
        e = self.engine
        excess = len(e.visits) - self.visits_kept
        if excess > self.visits_kept // 4:  # trimmed in batches (the ledger's cut is O(n))
            e.ledger.forget_before(e.visits[excess].time_s)  # the idleness history goes with the visits
            for _ in range(excess):
                e.visits.popleft()
        t = e.time_s
        self.trails.record(t, e.positions())
        if t > 0 and (not self._series_t or t > self._series_t[-1]):
            n = max(1, len(e.space.target_ids))
            self._series_t.append(t)
            self._series_v.append(e.ledger.integral(t) / t / n)
            if len(self._series_t) > 2000:
                del self._series_t[::2]
                del self._series_v[::2]

    def _loop(self) -> None:
        period = 1.0 / self.snapshot_hz
        last_pub = 0.0
        last_wall = time.perf_counter()
        while not self._closed:
            if self.status != "running":
                self._wake.wait(0.1)
                self._wake.clear()
                last_wall = time.perf_counter()
                continue
            now = time.perf_counter()
            wall_dt = now - last_wall
            last_wall = now
            with self.lock:
                if self.status == "running":
                    try:
                        self._advance(wall_dt, period, last_pub + period)
                        self._record()
                    except Exception as exc:  # shown to the user; the thread and the server keep running
                        self._failed(exc)
            now = time.perf_counter()
            if now - last_pub >= period or self.status != "running":
                # A steady cadence: the next snapshot is due one period after this one was due.
                last_pub = max(last_pub + period, now - period)
                self.publish()
            time.sleep(0.002 if self.speed is None else min(period / 2, 0.02))

    def _advance(self, wall_dt: float, period: float, publish_at: float) -> None:
        e = self.engine
        end_s = math.inf if self.keep_running else self.horizon_s
        if e.time_s >= end_s:
            self.status = "paused"
            self.message = f"reached the horizon ({self.horizon_s:,.0f} simulated s): Reset, or tick Keep running"
            return
        if self.speed is None:
            # Run up to the next publication, so viewers get snapshot_hz snapshots per second.
            deadline = max(time.perf_counter() + period * 0.2, publish_at)
            e.run(min(e.time_s + 1e9, end_s), stop=lambda: self._stop_now() or time.perf_counter() >= deadline)
        else:
            e.run(min(e.time_s + self.speed * min(wall_dt, 0.25), end_s), stop=self._stop_now)
