"""Per-target idleness figures over a window, kept as sums that add up piece by piece.

A summary window [a, b] of :class:`~colmas_app.evaluation.idleness.IdlenessLedger` splits at any time
c into [a, c] and [c, b] without changing a figure: visits (and the intervals they end) fall in one
piece or the other, the idleness integral ∫I_m dt adds, the worst instantaneous idleness is the larger
of the two, and the interval mean and quadratic mean come from sums of intervals and of their squares.
So a bounded ledger cuts time into segments (:class:`Segment`) at the starts of the windows it may be asked
for and folds the history it drops into each segment's :class:`Part` per target: a window from one of
those starts is the sum of the segments from it on plus the history still kept, exact (up to the order
of floating-point additions) however many windows there are, at the cost of the segments a fold crosses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["Part", "Segment", "TargetStats", "target_part"]


@dataclass(frozen=True)
class TargetStats:
    """Idleness statistics of one target over a window (only the time it existed in the window)."""

    visits: int
    """Visits in the window (a visit exactly at the window start counts as the start, not as a visit)."""
    exists_s: float
    """How long the target existed inside the window."""
    average_idleness_s: float
    """Time-averaged idleness ∫ I_m dt / exists_s; P/2 for a target visited every P seconds."""
    worst_idleness_s: float
    """Largest instantaneous idleness over the window, the open interval at the end included."""
    interval_mean_s: float
    """Mean interval between consecutive visits ending in the window (NaN when there is none)."""
    interval_max_s: float
    """Longest such interval (NaN when there is none)."""
    interval_qmean_s: float
    """Quadratic mean (root mean square) of those intervals (NaN when there is none)."""


@dataclass(slots=True)
class Part:
    """The figures of one target over a piece of a window, as sums."""

    present: bool = False
    """The target existed at some time of the piece."""
    exists_s: float = 0.0
    area: float = 0.0
    """∫ I_m dt over the piece."""
    worst_s: float = 0.0
    intervals: int = 0
    """Intervals ending in the piece (= visits in it)."""
    total_s: float = 0.0
    """Sum of those intervals."""
    squares: float = 0.0
    """Sum of their squares."""
    longest_s: float = -math.inf

    def add(self, other: Part) -> None:
        """Extend this piece by the next one."""
        self.present = self.present or other.present
        self.exists_s += other.exists_s
        self.area += other.area
        self.worst_s = max(self.worst_s, other.worst_s)
        self.intervals += other.intervals
        self.total_s += other.total_s
        self.squares += other.squares
        self.longest_s = max(self.longest_s, other.longest_s)

    def interval_stats(self) -> tuple[float, float, float]:
        """(mean, longest, quadratic mean) of the intervals (NaN when there is none)."""
        if not self.intervals:
            return math.nan, math.nan, math.nan
        return self.total_s / self.intervals, self.longest_s, math.sqrt(self.squares / self.intervals)

    def stats(self) -> TargetStats:
        mean, longest, qmean = self.interval_stats()
        return TargetStats(visits=self.intervals, exists_s=self.exists_s,
                           average_idleness_s=self.area / self.exists_s if self.exists_s > 0 else 0.0,
                           worst_idleness_s=self.worst_s, interval_mean_s=mean, interval_max_s=longest,
                           interval_qmean_s=qmean)


def target_part(visits: NDArray[np.float64], lives: Sequence[Sequence[float]], a: float, b: float) -> Part:
    """The figures of one target over [a, b] from its sorted visit times (those before ``a`` may be gone but
    the last one) and its lifetimes [start, end]."""
    part = Part()
    for start, end in lives:
        lo, hi = max(a, start), min(b, end)
        if hi < lo:
            continue
        part.present = True
        k_lo = int(np.searchsorted(visits, lo, side="right"))
        k_hi = int(np.searchsorted(visits, hi, side="right"))
        base = max(start, float(visits[k_lo - 1])) if k_lo else start
        inside = visits[k_lo:k_hi]
        gaps = np.diff(inside, prepend=base)
        last = float(inside[-1]) if inside.size else base
        open_gap = hi - last
        head = lo - base
        squares = float(np.dot(gaps, gaps))
        # ∫ I_m over [lo, hi]: full triangles of every gap and of the open end, minus the part before lo.
        part.area += 0.5 * (squares + open_gap * open_gap - head * head)
        longest = float(gaps.max()) if gaps.size else -math.inf
        part.worst_s = max(part.worst_s, open_gap, longest)
        part.longest_s = max(part.longest_s, longest)
        part.exists_s += hi - lo
        part.intervals += int(inside.size)
        part.total_s += float(gaps.sum())
        part.squares += squares
    return part


@dataclass
class Segment:
    """The figures of the targets from ``start_s`` (a window start a bounded ledger keeps exact) to the next
    segment's start, as far as the ledger has folded its dropped history into them."""

    start_s: float
    integral_at_start: float | None = None
    """∫I dt up to ``start_s`` (taken before the history there is dropped)."""
    parts: dict[str, Part] = field(default_factory=dict)
    visits_by_uav: dict[str, int] = field(default_factory=dict)

    def add(self, other: Segment) -> None:
        """Extend this segment by the next one (which then starts no window of its own)."""
        for target_id, part in other.parts.items():
            self.parts.setdefault(target_id, Part()).add(part)
        for uav, n in other.visits_by_uav.items():
            self.visits_by_uav[uav] = self.visits_by_uav.get(uav, 0) + n
