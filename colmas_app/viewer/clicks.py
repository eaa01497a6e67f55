"""One click on the map, handled once and in order: viser's two reports of it, and the editor's serial queue.

What the browser sends (the viser 1.1.1 client, ``src/App.tsx`` and ``src/SceneTree.tsx``): a click on
the canvas sends a ``ScenePointerMessage``, and when a node with a click handler is under the cursor
(the editor gives every pickable node one, for viser's hover outline) a ``SceneNodeClickMessage``
too. Measured in Debian's Chromium (``tests/viewer/test_clicks.py`` replays what was seen):

- the two reports of one click carry the same screen position and camera origin, but ray directions
  about a pixel apart (the node's is three.js's event ray), so a dedup keyed on the ray never matched
  and a click on a zone in measure or polygon mode added two points;
- each kind goes through its own throttled sender (20 ms for the scene, 50 ms for a node) whose
  timer a busy page starves: a scene report was seen sent 430-550 ms after its node report (after the
  next click), or replaced by the next click's and never sent at all. So either report may come
  alone, first or late, and a dedup by time window also dropped a real second click on the same spot;
- viser runs plain callbacks in a 32-thread pool, so the two reports of one click, or two quick
  clicks, ran at the same time in any order (the measure line was removed twice).

:class:`ClickPairs` pairs a node report with the scene report of the same click: same client, same
camera origin, screen positions within viser's 3 px motion threshold, at most :data:`PAIR_WINDOW_S`
apart, and at most one report of each kind per click. A second report of the same kind is always a
new click, however soon and wherever it comes. :class:`SerialQueue` makes callbacks coroutines, which
viser awaits on its event loop in arrival order; each only hands the work to one worker thread, so the
editor's callbacks run one at a time in the order the user acted, and no slow one holds up viser's
messages. The tabs take turns on the worker, so one tab sending a flood of clicks does not hold up
another's.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["MAX_WAITING", "PAIR_WINDOW_S", "ClickPairs", "ReportKind", "SerialQueue", "screen_tolerance"]

ReportKind = Literal["scene", "node"]
PAIR_WINDOW_S = 5.0
"""How late the other report of one click may come (a starved throttle timer delayed it by 0.55 s)."""
MOTION_PX = 3.0
"""viser's click threshold (``MOTION_THRESHOLD_PX`` in the client): the two reports' pixels differ by no more."""
ORIGIN_TOLERANCE = 1e-6
"""Relative difference of camera origins still taken as one camera pose (both reports copy the same camera)."""
_MAX_UNPAIRED = 64
MAX_WAITING = 200
"""Callbacks one tab may have waiting on the editor's queue (a person clicks a few a second)."""


@dataclass(frozen=True)
class _Report:
    kind: ReportKind
    client_id: int
    screen_xy: tuple[float, float]
    origin: tuple[float, float, float]
    at_s: float


def screen_tolerance(client: Any) -> tuple[float, float]:
    """The motion threshold as a fraction of this client's canvas (screen positions are normalised)."""
    cam = getattr(client, "camera", None)
    w = int(getattr(cam, "image_width", 0) or 0)
    h = int(getattr(cam, "image_height", 0) or 0)
    return ((MOTION_PX + 0.5) / w if w > 0 else 0.005, (MOTION_PX + 0.5) / h if h > 0 else 0.005)


class ClickPairs:
    """Which click reports are the second report of a click already handled (not locked: the editor's queue uses it)."""

    def __init__(self, *, window_s: float = PAIR_WINDOW_S, clock: Callable[[], float] = time.monotonic) -> None:
        self.window_s = window_s
        self.clock = clock
        self._unpaired: list[_Report] = []
        """Reports handled whose other report has not come (yet), oldest first."""

    def is_second_report(self, kind: ReportKind, client_id: int, screen_xy: tuple[float, float],
                         origin: tuple[float, float, float], tolerance: tuple[float, float]) -> bool:
        """True: the other report of a click already handled (skip it). False: a new click (handle it)."""
        now = self.clock()
        self._unpaired = [r for r in self._unpaired if now - r.at_s <= self.window_s][-_MAX_UNPAIRED:]
        for i in range(len(self._unpaired) - 1, -1, -1):  # the latest first: the likeliest partner
            r = self._unpaired[i]
            if (r.kind != kind and r.client_id == client_id
                    and abs(r.screen_xy[0] - screen_xy[0]) <= tolerance[0]
                    and abs(r.screen_xy[1] - screen_xy[1]) <= tolerance[1]
                    and _same_origin(r.origin, origin)):
                del self._unpaired[i]
                return True
        self._unpaired.append(_Report(kind, client_id, screen_xy, origin, now))
        return False


def _same_origin(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    scale = max(1.0, *(abs(v) for v in a))
    return all(abs(p - q) <= ORIGIN_TOLERANCE * scale for p, q in zip(a, b, strict=True))


class SerialQueue:
    """Callbacks run one at a time on one worker thread: each tab's in the order it sent them, the tabs
    taking turns (a tab flooding the editor with clicks holds another tab's next callback up by one
    callback, not by the whole flood), and at most :data:`MAX_WAITING` of one tab's waiting (more are
    dropped and counted in :attr:`dropped`)."""

    def __init__(self, name: str) -> None:
        self._cv = threading.Condition()
        self._waiting: dict[Any, deque[tuple[Callable[[Any], Any], Any]]] = {}
        """Tab (client id) -> its callbacks waiting; dict order is the turn order."""
        self._busy = False
        self._closed = False
        self.dropped = 0
        """Callbacks refused because their tab had MAX_WAITING waiting already."""
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def wrap(self, func: Callable[[Any], Any]) -> Callable[[Any], Coroutine[Any, Any, None]]:
        """A coroutine callback for viser that queues ``func(event)`` (which should catch its own errors)."""

        async def queue(event: Any) -> None:
            self.put(func, event)

        return queue

    def put(self, func: Callable[[Any], Any], event: Any) -> None:
        """Queue ``func(event)`` behind the earlier callbacks of the event's tab."""
        tab = getattr(event, "client_id", None)
        with self._cv:
            if self._closed:
                return
            waiting = self._waiting.setdefault(tab, deque())
            if len(waiting) >= MAX_WAITING:
                self.dropped += 1
                return
            waiting.append((func, event))
            self._cv.notify_all()

    def _work(self) -> None:
        while True:
            with self._cv:
                while not self._waiting and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                tab, waiting = next(iter(self._waiting.items()))
                func, event = waiting.popleft()
                del self._waiting[tab]
                if waiting:
                    self._waiting[tab] = waiting  # to the back of the turn order
                self._busy = True
            try:
                func(event)
            except Exception:  # the editor's callbacks show their errors; anything else must not end the worker
                traceback.print_exc()
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def drain(self, timeout_s: float = 10.0) -> None:
        """Wait until nothing is waiting or running (tests); TimeoutError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while self._waiting or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"the queue still had work after {timeout_s:.0f} s")
                self._cv.wait(left)

    def close(self) -> None:
        """Drop what is waiting; the worker ends after the callback it is in."""
        with self._cv:
            self._closed = True
            self._waiting.clear()
            self._cv.notify_all()
