"""Patrolling patterns (paper §4): the recurrent closed walk in each UAV's recent actions, and its schedule.

"Navigation patterns are identified using a history of the 100 latest executed actions for each UAV.
A pattern is defined by a recurrent trajectory." Here a pattern is a :class:`Cycle`: the closed walk
(target ids, in visiting order, the last one leading back to the first; a target may repeat) that best
explains the last ``window`` actions.

Extraction (:func:`extract_cycle`). Each period p (up to ``window // min_repeats``) is scored by how
much of the history a p-periodic sequence explains: the positions are grouped by phase (counted from
the most recent action backwards), each phase keeps its most frequent target, and the score is the
fraction of positions that match their phase's target. A noisy action costs one position, so 5 %
random deviations still score ≈ 0.95. The smallest p scoring at least ``threshold`` (0.9) wins and its
per-phase targets, in the order of the most recent period, are the cycle (kind ``"periodic"``).
When no period reaches the threshold, the fallback is the most frequent *first-return loop* (a segment
from a target to its next occurrence): the one covering the most positions, if it occurs at least
``min_repeats`` times (kind ``"frequent"``, ``support`` = fraction covered); otherwise None.

Canonical form: a cycle starts at its lexicographically smallest rotation, so two cycles are the same
walk exactly when their ``targets`` are equal (direction matters: A B C and A C B differ).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, MutableSequence, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from colmas_app.evaluation.idleness import IdlenessLedger, IdlenessSummary

Ints = MutableSequence[int]
"""A list or an integer numpy array (:func:`periodic_cycle` runs on both)."""

__all__ = [
    "Cycle",
    "CyclicPlan",
    "PatternTracker",
    "TrackerArrays",
    "Track",
    "canonical_cycle",
    "cycle_schedule",
    "evaluate_cyclic_plans",
    "extract_cycle",
    "pattern_window_for",
    "periodic_cycle",
    "settled_since",
]


@dataclass(frozen=True)
class Cycle:
    """A recurrent closed walk over targets, in canonical rotation."""

    targets: tuple[str, ...]
    """Target ids in visiting order; the walk returns from the last to the first."""
    support: float
    """Fraction of the examined history the cycle explains (0..1)."""
    kind: Literal["periodic", "frequent"] = "periodic"
    """``periodic``: the history is (mostly) periodic with this cycle; ``frequent``: the fallback loop."""


def canonical_cycle(targets: Sequence[str]) -> tuple[str, ...]:
    """The lexicographically smallest rotation of a closed walk.

    >>> canonical_cycle(["c", "a", "b", "a"])
    ('a', 'b', 'a', 'c')
    """
    walk = tuple(targets)
    if not walk:
        return walk
    first = min(walk)
    return min(walk[i:] + walk[:i] for i, target in enumerate(walk) if target == first)


def extract_cycle(
    history: Sequence[str],
    *,
    window: int = 100,
    min_repeats: int = 2,
    threshold: float = 0.9,
    fallback: bool = True,
) -> Cycle | None:
    """The recurrent closed walk explaining the last ``window`` actions (see the module docstring).

    With ``fallback=False`` only a periodic cycle is returned (None otherwise), which is cheaper.

    >>> extract_cycle(list("ABAC") * 10)
    Cycle(targets=('A', 'B', 'A', 'C'), support=1.0, kind='periodic')
    """
    if window < 1 or min_repeats < 1:
        raise ValueError(f"window ({window}) and min_repeats ({min_repeats}) must be at least 1")
    recent = list(history)[-window:]
    n = len(recent)
    if n < min_repeats:
        return None
    index: dict[str, int] = {}
    codes = [index.setdefault(t, len(index)) for t in recent]
    symbols = list(index)
    k = len(symbols)
    rank = [0] * k
    for r, c in enumerate(sorted(range(k), key=symbols.__getitem__)):
        rank[c] = r
    found = [0] * n
    p, support = periodic_cycle(codes, n, min_repeats, threshold, rank, [-1] * k, [0] * n, [0] * n,
                                [0] * ((n // min_repeats) * k + 1), [0] * n, [0] * n, [0] * n, found)
    if p:
        return Cycle(tuple(symbols[c] for c in found[:p]), support, "periodic")
    return _frequent_loop(recent, min_repeats) if fallback else None


def periodic_cycle(recent: Ints, n: int, min_repeats: int, threshold: float, rank: Ints, code_of: Ints, syms: Ints,
                   codes: Ints, cnt: Ints, best: Ints, modes: Ints, walk: Ints, found: Ints) -> tuple[int, float]:
    """The periodic search of :func:`extract_cycle` over the integer symbols ``recent[:n]``: (length, support)
    of the canonical cycle written to ``found`` (length 0: none).

    ``rank[s]``: the order of symbol s as a target id (the canonical rotation starts at the smallest);
    ``code_of`` (one per symbol) must be all -1 and is left so; the rest is scratch space: ``cnt`` for
    ``(n // min_repeats)·k`` counts (k distinct symbols), the others for ``n`` numbers. Plain Python over
    lists or arrays: :func:`extract_cycle` calls it, and the engine's compiled path compiles it as it is.
    """
    if n < min_repeats:
        return 0, 0.0
    k = 0
    for x in range(n):
        s = recent[x]
        if code_of[s] < 0:
            code_of[s] = k
            syms[k] = s
            k += 1
        codes[x] = code_of[s]
    for c in range(k):
        code_of[syms[c]] = -1
    slack = 2.0 * (1.0 - threshold) * n
    for p in range(1, n // min_repeats + 1):
        need = (n - p) - slack - 1e-9
        lag = 0
        misses = 0
        for x in range(n - p):
            if codes[x] == codes[x + p]:
                lag += 1
            else:
                misses += 1
                if not (n - p) - misses >= need:  # even a perfect rest could not pass: same outcome, sooner
                    break
        if not lag >= need:
            continue
        for x in range(p * k):
            cnt[x] = 0
        for x in range(n):
            cnt[(x % p) * k + codes[n - 1 - x]] += 1
        covered = 0
        for r in range(p):
            b = 0
            for c in range(k):
                if cnt[r * k + c] > b:
                    b = cnt[r * k + c]
            best[r] = b
            covered += b
        support = float(covered) / n
        if not support >= threshold:
            continue
        for r in range(p):
            latest = codes[n - 1 - r]
            if cnt[r * k + latest] == best[r]:
                modes[r] = latest
            else:
                arg = 0
                for c in range(1, k):
                    if cnt[r * k + c] > cnt[r * k + arg]:
                        arg = c
                modes[r] = arg
        for x in range(p):
            walk[x] = syms[modes[p - 1 - x]]
        start = -1
        low = rank[walk[0]]
        for x in range(1, p):
            if rank[walk[x]] < low:
                low = rank[walk[x]]
        for s in range(p):
            if rank[walk[s]] != low:
                continue
            if start < 0:
                start = s
                continue
            for d in range(p):
                a, b = rank[walk[(s + d) % p]], rank[walk[(start + d) % p]]
                if a != b:
                    if a < b:
                        start = s
                    break
        for x in range(p):
            found[x] = walk[(start + x) % p]
        return p, support
    return 0, 0.0


def settled_since(had: bool, has: bool, same: bool, decisions: int, since: int) -> int:
    """A track's ``since`` after a pattern check at ``decisions``: kept when a cycle was held (``had``), one is
    found (``has``) and it is the ``same``; else the new pattern (or none) dates from now. A plain function,
    like :func:`periodic_cycle`."""
    return since if had and has and same else decisions


def _frequent_loop(recent: list[str], min_repeats: int) -> Cycle | None:
    next_at: dict[str, int] = {}
    loops: dict[tuple[str, ...], list[tuple[int, int]]] = {}
    for i in range(len(recent) - 1, -1, -1):
        j = next_at.get(recent[i])
        if j is not None:
            loops.setdefault(canonical_cycle(recent[i:j]), []).append((i, j))
        next_at[recent[i]] = i
    best: tuple[int, int, tuple[str, ...]] | None = None
    for key, spans in loops.items():
        if len(spans) < min_repeats:
            continue
        covered, reach = 0, -1
        for i, j in reversed(spans):  # spans were found newest first: reversed is by start
            covered += j - max(i, reach) if j > reach else 0
            reach = max(reach, j)
        rank = (-covered, len(key), key)
        if best is None or rank < best:
            best = rank
    if best is None:
        return None
    return Cycle(best[2], -best[0] / len(recent), "frequent")


@dataclass
class Track:
    """One UAV's record in a :class:`PatternTracker` (public so a compiled driver can read and restore it)."""

    history: deque[str]
    """Its last ``window`` targets."""
    decisions: int = 0
    checked_at: int = -1
    """``decisions`` at the latest pattern check."""
    current: Cycle | None = None
    """The periodic cycle found at the latest check."""
    since: int = 0
    """``decisions`` when ``current`` was first found (stability is judged from there)."""
    fallback_at: int = -1
    fallback: Cycle | None = None


@dataclass
class TrackerArrays:
    """A :class:`PatternTracker`'s state as arrays (:meth:`PatternTracker.to_arrays`), per UAV ``u`` in the
    order asked, targets as symbol codes: the current targets first, then any other id the tracks hold."""

    names: list[str]
    """Target id of each code."""
    rank: np.ndarray
    """(S,) the order of each code's id as a string (canonical rotations start at the smallest)."""
    hist: np.ndarray
    """(U, window) each UAV's last actions, a ring starting at ``counts[u, 5]``."""
    counts: np.ndarray
    """(U, 6) history length, decisions, decisions at the latest check, since, current cycle length, ring head."""
    cycle: np.ndarray
    """(U, W) the current periodic cycle's codes (its length in ``counts[u, 4]``; 0: none)."""
    support: np.ndarray
    """(U,) its support."""
    params: np.ndarray
    """check_every, window, min_repeats."""
    threshold: float


WINDOW_PER_TARGET = 2.25
"""The tracker's window holds at least this many actions per target: a cycle over every target (one UAV
alone, or a team sharing one tour) must fit :data:`min_repeats` = 2 times, with room for a few deviations."""


def pattern_window_for(window: int, n_targets: int) -> int:
    """The window a run's tracker uses: ``learning.pattern_window`` (the paper's 100 by default), widened to
    ⌈2.25 · M⌉ actions for M targets, so that a cycle through all of them can be found at all (with 200
    targets on one shared tour the paper's 100 actions never hold one lap)."""
    return max(int(window), math.ceil(WINDOW_PER_TARGET * n_targets))


class PatternTracker:
    """Per-UAV action histories, their patterns, and whether those patterns have settled.

    The periodic pattern is re-extracted every ``check_every`` decisions (and on every query), which
    keeps recording cheap; a pattern counts as *stable* once the same periodic cycle has been found at
    every check of the last ``stable_decisions`` decisions of that UAV. Only periodic cycles can be
    stable; :meth:`pattern` falls back to the most frequent loop when the history is not periodic.
    """

    def __init__(
        self,
        *,
        window: int = 100,
        stable_decisions: int = 200,
        check_every: int = 10,
        min_repeats: int = 2,
        threshold: float = 0.9,
    ) -> None:
        if check_every < 1 or stable_decisions < 0:
            raise ValueError("check_every must be at least 1 and stable_decisions non-negative")
        self.window = window
        self.stable_decisions = stable_decisions
        self.check_every = check_every
        self.min_repeats = min_repeats
        self.threshold = threshold
        self.tracks: dict[str, Track] = {}
        """Each UAV's record, in the order of their first decisions."""

    @property
    def uav_ids(self) -> tuple[str, ...]:
        """UAVs that have recorded at least one decision."""
        return tuple(self.tracks)

    def record(self, uav_id: str, target_id: str) -> None:
        """The UAV decided to fly to ``target_id`` (or reached it: record one of the two, consistently)."""
        track = self.tracks.get(uav_id)
        if track is None:
            track = self.tracks[uav_id] = Track(deque(maxlen=self.window))
        track.history.append(target_id)
        track.decisions += 1
        if track.decisions % self.check_every == 0:
            self._check(track)

    def history(self, uav_id: str) -> tuple[str, ...]:
        """The last ``window`` actions of the UAV, oldest first."""
        track = self.tracks.get(uav_id)
        return tuple(track.history) if track else ()

    def decisions(self, uav_id: str) -> int:
        """How many decisions the UAV has recorded (since the latest :meth:`restart`)."""
        track = self.tracks.get(uav_id)
        return track.decisions if track else 0

    def pattern(self, uav_id: str) -> Cycle | None:
        """The UAV's current pattern: periodic if possible, else the most frequent loop, else None."""
        track = self.tracks.get(uav_id)
        if track is None:
            return None
        self._check(track)
        if track.current is not None:
            return track.current
        if track.fallback_at != track.decisions:
            track.fallback_at = track.decisions
            track.fallback = extract_cycle(
                track.history, window=self.window, min_repeats=self.min_repeats, threshold=self.threshold
            )
        return track.fallback

    def stable(self, uav_id: str) -> bool:
        """True when the same periodic cycle has held for the last ``stable_decisions`` decisions."""
        track = self.tracks.get(uav_id)
        if track is None:
            return False
        self._check(track)
        return track.current is not None and track.decisions - track.since >= self.stable_decisions

    def converged(self) -> bool:
        """Every UAV seen since the start (or the latest :meth:`restart`) has a stable pattern (False before any
        decision)."""
        return bool(self.tracks) and all(self.stable(uav_id) for uav_id in self.tracks)

    def restart(self) -> None:
        """The world changed: every track is forgotten, and each UAV of the team starts a new one at its next
        decision, as in a run that starts in the changed world (its actions, counts and pattern checks from
        there). Actions from before a change are not a pattern of the new world: a history still full of the
        old cycle would hide the new one until it had flushed it out. A removed UAV's track is gone with them."""
        self.tracks.clear()

    def to_arrays(self, uav_ids: Sequence[str], target_ids: Sequence[str]) -> TrackerArrays:
        """The tracks of ``uav_ids`` as arrays (:meth:`from_arrays` takes them back); ``target_ids`` get the
        first codes, in their order."""
        tracks = self.tracks.values()
        extra = set().union(*(t.history for t in tracks), *(t.current.targets for t in tracks if t.current))
        names = list(target_ids) + sorted(extra - set(target_ids))
        code = {t: c for c, t in enumerate(names)}
        rank = np.empty(len(names), dtype=np.int64)
        rank[sorted(range(len(names)), key=names.__getitem__)] = np.arange(len(names))
        window = self.window
        width = max([window, *(len(t.current.targets) for t in tracks if t.current)])
        n = len(uav_ids)
        hist = np.zeros((n, window), dtype=np.int64)
        counts = np.zeros((n, 6), dtype=np.int64)
        cycle = np.zeros((n, width), dtype=np.int64)
        support = np.zeros(n)
        for u, uav in enumerate(uav_ids):
            track = self.tracks.get(uav)
            if track is None:
                counts[u, 2] = -1
                continue
            h = [code[t] for t in track.history][-window:]
            hist[u, : len(h)] = h
            counts[u] = (len(h), track.decisions, track.checked_at, track.since,
                         len(track.current.targets) if track.current else 0, 0)
            if track.current:
                cycle[u, : len(track.current.targets)] = [code[t] for t in track.current.targets]
                support[u] = track.current.support
        params = np.array([self.check_every, window, self.min_repeats], dtype=np.int64)
        return TrackerArrays(names, rank, hist, counts, cycle, support, params, self.threshold)

    def from_arrays(self, arrays: TrackerArrays, uav_ids: Sequence[str], recorded: Iterable[int]) -> None:
        """Take back the state :meth:`to_arrays` gave, as changed in place; ``recorded``: the UAVs (indices
        into ``uav_ids``) that recorded actions meanwhile, in the order of their first record."""
        window = self.window
        names = arrays.names
        for u in recorded:
            uav = uav_ids[u]
            track = self.tracks.get(uav)
            if track is None:
                track = self.tracks[uav] = Track(deque(maxlen=window))
            length, decisions, checked, since, clen, head = (int(x) for x in arrays.counts[u])
            ring = arrays.hist[u, (head + np.arange(length)) % window].tolist()
            track.history = deque(map(names.__getitem__, ring), maxlen=window)
            if checked != track.checked_at:
                track.current = (Cycle(tuple(names[c] for c in arrays.cycle[u, :clen].tolist()),
                                       float(arrays.support[u]), "periodic") if clen else None)
            track.decisions, track.checked_at, track.since = decisions, checked, since

    def _check(self, track: Track) -> None:
        if track.checked_at == track.decisions:
            return
        track.checked_at = track.decisions
        found = extract_cycle(
            track.history,
            window=self.window,
            min_repeats=self.min_repeats,
            threshold=self.threshold,
            fallback=False,
        )
        old = track.current
        track.since = settled_since(old is not None, found is not None,
                                    old is not None and found is not None and old.targets == found.targets,
                                    track.decisions, track.since)
        track.current = found


def cycle_schedule(
    cycle_targets: Sequence[str], travel_time_s: Callable[[str, str], float]
) -> tuple[float, tuple[float, ...]]:
    """Period of a closed walk and the arrival offset of each of its visits within one period.

    >>> cycle_schedule(["a", "b", "c"], lambda u, v: 10.0)
    (30.0, (0.0, 10.0, 20.0))
    """
    walk = list(cycle_targets)
    if not walk:
        raise ValueError("a cycle needs at least one target")
    offsets = [0.0]
    for u, v in zip(walk[:-1], walk[1:], strict=True):
        offsets.append(offsets[-1] + float(travel_time_s(u, v)))
    period = offsets[-1] + float(travel_time_s(walk[-1], walk[0]))
    if not (math.isfinite(period) and all(math.isfinite(o) for o in offsets)):
        raise ValueError(f"the cycle {walk} has an unreachable leg (infinite travel time)")
    return period, tuple(offsets)


@dataclass(frozen=True)
class CyclicPlan:
    """One UAV repeating a closed walk forever: visit i happens at ``start_s + offsets_s[i] + k·period_s``."""

    uav_id: str
    targets: tuple[str, ...]
    """The closed walk, in visiting order."""
    period_s: float
    """Time of one loop."""
    offsets_s: tuple[float, ...]
    """Arrival time of each visit within the loop (see :func:`cycle_schedule`)."""
    start_s: float = 0.0
    """When the UAV is at offset 0 of its first loop (its phase)."""


def evaluate_cyclic_plans(
    plans: Iterable[CyclicPlan],
    target_ids: Iterable[str],
    *,
    end_s: float,
    steady_from_s: float | None = None,
    t0_s: float = 0.0,
) -> IdlenessSummary:
    """Idleness of fixed cyclic plans flown from ``t0_s`` to ``end_s`` (e.g. extracted patterns).

    Targets no plan visits keep growing idle, as they would in the field.
    """
    ids = list(target_ids)
    known = set(ids)
    times: list[np.ndarray] = []
    names: list[np.ndarray] = []
    uavs: list[np.ndarray] = []
    for plan in plans:
        missing = sorted(set(plan.targets) - known)
        if missing:
            raise ValueError(f"plan of {plan.uav_id!r} visits unknown targets {missing}")
        if len(plan.offsets_s) != len(plan.targets) or not plan.period_s > 0:
            raise ValueError(f"plan of {plan.uav_id!r} needs one offset per visit and a positive period")
        loops = max(0, math.ceil((end_s - plan.start_s) / plan.period_s) + 1)
        grid = plan.start_s + np.add.outer(np.arange(loops) * plan.period_s, plan.offsets_s).ravel()
        keep = (grid >= t0_s) & (grid <= end_s)
        times.append(grid[keep])
        names.append(np.tile(np.asarray(plan.targets, dtype=object), loops)[keep])
        uavs.append(np.full(int(keep.sum()), plan.uav_id, dtype=object))
    ledger = IdlenessLedger(ids, t0_s=t0_s)
    if times:
        all_t = np.concatenate(times)
        order = np.argsort(all_t, kind="stable")
        for t, target, uav in zip(
            all_t[order], np.concatenate(names)[order], np.concatenate(uavs)[order], strict=True
        ):
            ledger.visit(str(target), float(t), str(uav))
    return ledger.summary(end_s, steady_from_s=steady_from_s)
