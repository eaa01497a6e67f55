"""A small thread-safe memo of the latest results by an exact key (least recently used dropped first).

The planners remember work they are asked for again within one start: LKH's tours by their scaled costs
(:mod:`colmas_app.policies.tsp`) and the team planner's one-group-count searches by their whole input
(:mod:`colmas_app.policies.team_plans`). Keys are hashable (digests of the numpy inputs); values are kept as given,
so they must not be mutated by callers (tuples, frozen plans).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

__all__ = ["LruMemo"]

V = TypeVar("V")


class LruMemo(Generic[V]):
    """The latest results by key; :meth:`put` takes the size limit, so a caller may read it from a setting."""

    def __init__(self) -> None:
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> V | None:
        """The value remembered for ``key`` (now the most recently used), or None."""
        with self._lock:
            value = self._items.get(key)
            if value is not None:
                self._items.move_to_end(key)
            return value

    def put(self, key: Hashable, value: V, limit: int) -> None:
        """Remember ``value``, keeping at most ``limit`` entries (0: none)."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > max(limit, 0):
                self._items.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
