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
editor's callbacks run one at a time in the order the user acted, and no slow one holds up the
messages of another tab.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Coroutine
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["PAIR_WINDOW_S", "ClickPairs", "ReportKind", "SerialQueue", "screen_tolerance"]

ReportKind = Literal["scene", "node"]
PAIR_WINDOW_S = 5.0
"""How late the other report of one click may come (a starved throttle timer delayed it by 0.55 s)."""
MOTION_PX = 3.0
"""viser's click threshold (``MOTION_THRESHOLD_PX`` in the client): the two reports' pixels differ by no more."""
ORIGIN_TOLERANCE = 1e-6
"""Relative difference of camera origins still taken as one camera pose (both reports copy the same camera)."""
_MAX_UNPAIRED = 64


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
    """Which click reports are the second report of a click already handled."""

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
    """Callbacks run one at a time on one worker thread, in the order viser received their messages."""

    def __init__(self, name: str) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)

    def wrap(self, func: Callable[[Any], Any]) -> Callable[[Any], Coroutine[Any, Any, None]]:
        """A coroutine callback for viser that queues ``func(event)`` (which must catch its own errors)."""

        async def queue(event: Any) -> None:
            self._pool.submit(func, event)

        return queue

    def drain(self, timeout_s: float = 10.0) -> None:
        """Wait until everything queued so far has run (tests)."""
        self._pool.submit(lambda: None).result(timeout=timeout_s)

    def close(self) -> None:
        """Run nothing more that is queued; the worker ends after the callback it is in."""
        self._pool.shutdown(wait=False, cancel_futures=True)
