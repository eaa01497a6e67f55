"""The live layer (paper Figure 5): UAVs, their trails and patterns, target idleness colours, streamed.

:class:`SnapshotPump` subscribes to a :class:`~colmas_app.engine.runner.SimulationRunner`, keeps only
the newest snapshot and hands it to its consumers from its own thread at most ``hz`` times a second,
inside ``server.atomic()``: the simulation never waits for the browser, and a burst of snapshots
costs one scene update. :class:`LiveLayer` turns a snapshot into scene updates, sending only what
changed (UAV poses every frame, trails a few times a second, patterns when they change). Trails and
patterns are two line-segment nodes created once and updated in place (points and colours), never
removed and re-created; an empty set just hides its node.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from colmas_app.engine.runner import SimulationRunner
from colmas_app.engine.snapshot import Snapshot
from colmas_app.scenario.model import Scenario
from colmas_app.viewer.frame import SceneFrame
from colmas_app.viewer.scene import MapScene, flight_altitude_m
from colmas_app.viewer.shapes import aircraft, heading_wxyz, hex_rgb, idleness_colours

__all__ = ["LiveLayer", "SnapshotPump", "uav_poses"]

Polyline = tuple[NDArray[np.float64], float, tuple[int, int, int], bool, float]
"""(local (K, 2) points, altitude [m AMSL], colour, closed, longest step drawn [m])."""
UAV_GLYPH_SCALE = 3.5
"""UAV glyph size in marker radii."""
UAV_LABEL_LIMIT = 16
"""UAVs are labelled only up to this many (each label is a scene node updated every frame)."""


def uav_poses(snapshot: Snapshot | None, scenario: Scenario,
              frame: SceneFrame) -> tuple[tuple[str, ...], NDArray[np.float64], NDArray[np.float64]]:
    """(ids, local (N, 2) positions, headings) of the scenario's UAVs: where the run has them, else at their starts.

    Before a run starts (status ``idle``) every UAV sits at its start, so moving a start shows at once;
    a UAV just added while the run goes on sits at its start until the run picks it up.
    """
    live: dict[str, int] = {}
    if snapshot is not None and snapshot.status != "idle":
        live = {u: i for i, u in enumerate(snapshot.uav_ids)}
    ids = tuple(u.id for u in scenario.uavs)
    xy = frame.lonlat_to_xy([u.position[0] for u in scenario.uavs],
                            [u.position[1] for u in scenario.uavs]).reshape(-1, 2)
    heading = np.zeros(len(ids))
    if snapshot is not None:
        for k, u in enumerate(ids):
            i = live.get(u)
            if i is not None:
                xy[k] = snapshot.uav_xy[i]
                heading[k] = snapshot.uav_heading_rad[i]
    return ids, xy, heading


class SnapshotPump:
    """Delivers the newest runner snapshot to consumers at most ``hz`` times per second."""

    def __init__(self, server: viser.ViserServer, *, hz: float = 20.0, lock: threading.RLock | None = None) -> None:
        self.server = server
        self.lock = lock if lock is not None else threading.RLock()
        """Held while consumers run (the app's scene lock)."""
        self.period_s = 1.0 / hz
        self.consumers: list[Callable[[Snapshot], None]] = []
        self.frames = 0
        """Scene updates pushed so far."""
        self.busy_s = 0.0
        """Wall time spent pushing them [s] (server side)."""
        self.offers = 0
        """Snapshots the runner has offered (pushed or superseded)."""
        self.latest: Snapshot | None = None
        self._pending: Snapshot | None = None
        self._wake = threading.Event()
        self._closed = False
        self._unsubscribe: Callable[[], None] | None = None
        self._thread = threading.Thread(target=self._loop, name="colmas-viewer-pump", daemon=True)
        self._thread.start()

    def attach(self, runner: SimulationRunner) -> None:
        """Follow ``runner`` (and stop following the previous one)."""
        if self._unsubscribe is not None:
            self._unsubscribe()
        self._unsubscribe = runner.subscribe(self.offer)
        self.offer(runner.snapshot())

    def offer(self, snapshot: Snapshot) -> None:
        self.offers += 1
        self._pending = snapshot
        self._wake.set()

    def close(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()
        self._closed = True
        self._wake.set()
        self._thread.join(timeout=2)

    def _loop(self) -> None:
        due = 0.0
        while not self._closed:
            self._wake.wait(0.5)
            self._wake.clear()
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            snap, self._pending = self._pending, None
            if snap is None or self._closed:
                continue
            start = time.perf_counter()
            # A steady cadence (late wake-ups do not lower the rate), without bursts after an idle spell.
            due = max(due + self.period_s, start)
            self.push(snap)
            self.busy_s += time.perf_counter() - start

    def push(self, snap: Snapshot) -> None:
        """Hand one snapshot to every consumer, as one atomic scene update."""
        self.latest = snap
        self.frames += 1
        with self.lock, self.server.atomic():
            for consume in list(self.consumers):
                try:
                    consume(snap)
                except Exception:  # one broken panel must not stop the stream
                    traceback.print_exc()


class LiveLayer:
    """Scene nodes that follow the simulation: UAVs, trails, patterns; target colours via the MapScene."""

    def __init__(self, server: viser.ViserServer, scene: MapScene, scenario: Callable[[], Scenario], *,
                 trail_every: int = 4, trail_sample_s: float = 10.0) -> None:
        self.server = server
        self.map = scene
        self.scenario = scenario
        """Returns the current (edited) scenario."""
        self.trail_every = trail_every
        """Trails and idleness colours are re-sent every this many frames."""
        self.trail_sample_s = trail_sample_s
        """Simulated time between trail points [s]: longer hops (a fast-forward) are not drawn."""
        self._frame = 0
        self._uavs: Any = None
        self._uav_count = -1
        self._uav_colours: NDArray[np.uint8] | None = None
        self._labels: dict[str, Any] = {}
        self._trails: Any = None
        self._patterns: Any = None
        self._pattern_key: Any = None
        self._glider = aircraft()
        self.last: Snapshot | None = None

    def show(self, snap: Snapshot | None) -> None:
        """Update the scene from a snapshot (None: just show the UAVs at their starts)."""
        self.last = snap
        scenario = self.scenario()
        self._show_uavs(snap, scenario)
        if snap is None or snap.status == "idle":
            self.map.reset_target_colours()
            self._show_trails({}, scenario)
            self._show_patterns(None, scenario)
            return
        # Idleness colours and trails change slowly to the eye: a few times a second is enough.
        if self._frame % self.trail_every == 0 or snap.status != "running":
            scale = max(2.0 * float(snap.target_idleness_s.mean()) if snap.target_idleness_s.size else 1.0, 1.0)
            self.map.show_target_state(snap.target_ids, snap.target_xy,
                                       idleness_colours(snap.target_idleness_s, scale))
            self._show_trails(snap.trails, scenario)
        elif self._moving_targets(snap):
            self.map.show_target_state(snap.target_ids, snap.target_xy, self.map.target_colours())
        self._show_patterns(snap, scenario)
        self._frame += 1

    def _moving_targets(self, snap: Snapshot) -> bool:
        return any(t.motion.model != "static" for t in self.scenario().targets) and len(snap.target_ids) > 0

    def refresh(self) -> None:
        """Redraw everything (after an edit or a frame change)."""
        self._uav_count = -1
        self._pattern_key = None
        self.show(self.last)

    # ------------------------------------------------------------------ UAVs
    def _show_uavs(self, snap: Snapshot | None, scenario: Scenario) -> None:
        f = self.map.frame
        ids, xy, heading = uav_poses(snap, scenario, f)
        alt = self._altitudes(scenario)
        z = np.array([alt[u] for u in ids])
        pts = f.to_scene(xy[:, 0], xy[:, 1], z).reshape(-1, 3)
        colours = np.array([hex_rgb(u.colour) for u in scenario.uavs], dtype=np.uint8).reshape(-1, 3)
        wxyz = heading_wxyz(heading)
        if len(ids) != self._uav_count:
            if self._uavs is not None:
                self._uavs.remove()
                self._uavs = None
            if ids:
                v, faces = self._glider
                self._uavs = self.server.scene.add_batched_meshes_simple(
                    "/layers/uavs/glyphs", v * (UAV_GLYPH_SCALE * f.marker_m), faces, batched_wxyzs=wxyz, batched_positions=pts,
                    batched_colors=colours, cast_shadow=False, receive_shadow=False, lod="off")
                if self.map.on_node_click is not None:
                    self._uavs.on_click(self.map.on_node_click)
            self._uav_count = len(ids)
            self._uav_colours = colours
        elif self._uavs is not None:
            self._uavs.batched_positions = pts
            self._uavs.batched_wxyzs = wxyz
            if self._uav_colours is None or not np.array_equal(colours, self._uav_colours):
                self._uavs.batched_colors = colours
                self._uav_colours = colours
        self.map.uav_markers = (ids, pts, UAV_GLYPH_SCALE * 0.6 * f.marker_m)  # the glyph spans ±0.6 of its scale
        self._show_uav_labels(ids, pts)

    def _show_uav_labels(self, ids: tuple[str, ...], pts: NDArray[np.float64]) -> None:
        wanted = dict(zip(ids, pts, strict=True)) if self.map.labels and len(ids) <= UAV_LABEL_LIMIT else {}
        for u in [u for u in self._labels if u not in wanted]:
            self._labels.pop(u).remove()
        lift = np.array([0.0, 0.0, 2.0 * self.map.frame.marker_m])
        for u, p in wanted.items():
            if u not in self._labels:
                self._labels[u] = self.server.scene.add_label(f"/layers/uavs/labels/{u}", u, position=p + lift,
                                                              anchor="bottom-center")
            else:
                self._labels[u].position = p + lift

    # ------------------------------------------------------------------ paths
    def _segments(self, lines: list[Polyline]) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
        """(S, 2, 3) scene segments and (S, 2, 3) colours of many polylines, in one vectorised pass."""
        xy_parts, z_parts, rgb_parts, steps_parts = [], [], [], []
        for xy, z, rgb, closed, max_step_m in lines:
            if closed and not np.array_equal(xy[0], xy[-1]):
                xy = np.vstack([xy, xy[:1]])
            xy_parts.append(xy)
            z_parts.append(np.full(len(xy), z))
            rgb_parts.append(np.broadcast_to(np.array(rgb, dtype=np.uint8), (len(xy), 3)))
            limit = np.full(len(xy), max_step_m)
            limit[-1] = -1.0  # no segment from one line's end to the next line's start
            steps_parts.append(limit)
        xy_all = np.concatenate(xy_parts)
        pts = self.map.frame.to_scene(xy_all[:, 0], xy_all[:, 1], np.concatenate(z_parts)).reshape(-1, 3)
        keep = np.hypot(*np.diff(xy_all, axis=0).T) <= np.concatenate(steps_parts)[:-1]
        segs = np.stack([pts[:-1], pts[1:]], axis=1)[keep]
        rgb_all = np.concatenate(rgb_parts)[:-1][keep]
        return segs, np.repeat(rgb_all[:, None, :], 2, axis=1)

    def _show_trails(self, trails: dict[str, NDArray[np.float64]], scenario: Scenario) -> None:
        alt = self._altitudes(scenario)
        lines: list[Polyline] = []
        for u in scenario.uavs:
            pts = trails.get(u.id)
            if pts is not None and len(pts) >= 2:
                hop_m = 2.0 * u.speed_mps * self.trail_sample_s
                lines.append((pts, alt[u.id], _lighter(hex_rgb(u.colour)), False, hop_m))
        segs, colours = self._segments(lines) if lines else (np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8))
        self._trails = self._update_lines(self._trails, "/layers/trails/lines", segs, colours, 2.0)

    def _show_patterns(self, snap: Snapshot | None, scenario: Scenario) -> None:
        patterns = snap.patterns if snap is not None else {}
        key = (tuple((u, p.targets, p.polyline.shape, p.stable) for u, p in sorted(patterns.items())),
               snap.version if snap is not None else -1, self.map.frame.exaggeration,
               tuple((u.id, u.colour, u.altitude_m) for u in scenario.uavs))
        if key == self._pattern_key:
            return
        self._pattern_key = key
        colour = {u.id: hex_rgb(u.colour) for u in scenario.uavs}
        alt = self._altitudes(scenario)
        lines: list[Polyline] = [(np.asarray(p.polyline, dtype=float), alt[u], colour[u], True, np.inf)
                                 for u, p in sorted(patterns.items()) if u in colour and len(p.polyline) >= 2]
        segs, colours = self._segments(lines) if lines else (np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8))
        self._patterns = self._update_lines(self._patterns, "/layers/patterns/lines", segs, colours, 5.0)

    def _update_lines(self, handle: Any, name: str, segs: NDArray[np.float64], colours: NDArray[np.uint8],
                      thickness: float) -> Any:
        """One line-segment node, created on first use, then updated in place (hidden when empty)."""
        if len(segs) == 0:
            if handle is not None and handle.visible:
                handle.visible = False
            return handle
        if handle is None:
            return self.server.scene.add_line_segments(name, segs, colors=colours, thickness=thickness,
                                                       thickness_units="screen")
        pts = segs.astype(np.float32)
        if handle.points.shape != pts.shape or not np.array_equal(handle.points, pts):
            handle.points = pts
        if handle.colors.shape != colours.shape or not np.array_equal(handle.colors, colours):
            handle.colors = colours
        if not handle.visible:
            handle.visible = True
        return handle

    def _altitudes(self, scenario: Scenario) -> dict[str, float]:
        default = flight_altitude_m(scenario, self.map.terrain)
        return {u.id: u.altitude_m if u.altitude_m is not None else default for u in scenario.uavs}


def _lighter(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    r, g, b = rgb
    return (r + 255) // 2, (g + 255) // 2, (b + 255) // 2
