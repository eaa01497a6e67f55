"""Exact idleness bookkeeping: last-visit times, the running integral of I(t), and interval statistics.

Definitions (paper §2). The idleness of target m at time t is I_m(t) = t − V_m(t), V_m(t) being its last
visit (every target counts as visited when it appears: at ``t0`` or when added). The *global* idleness
is the sum I(t) = Σ_m I_m(t) over the targets that exist at t, and the *average global idleness* over a
window of length T is Ī_T = (1/T)∫ I(t) dt. Between two events I(t) is linear (slope = number of
targets), so the integral is kept exactly, in O(1) per event, never by sampling.

Naming convention — peers differ, so mind which figure you compare:

* ``average_global_idleness_s`` is the paper's Ī_T: the **sum** over targets, time-averaged.
* ``average_idleness_s`` is the per-target time-averaged idleness, ∫I dt / ∫N dt (N(t) = number of
  targets; for a constant target set that is Ī_T / M). A target visited every P seconds has **P/2**:
  this is SimPatrol's and the paper's "average idleness".
* ``interval_*_s`` are statistics of the **intervals** between consecutive visits (≈ P for the same
  target), which is what ROS patrolling_sim reports as "idleness". The first interval of a target
  counts from when it appeared; the open interval at the end of the window is not an interval, but it
  does count for ``worst_idleness_s`` (the largest instantaneous idleness any target reached).

Memory: the ledger keeps every event (≈ 56 bytes each, in ``array('d')``) so that summaries over any
later window and plots of I(t) stay exact. A ledger told the starts of the windows it may be asked for
(:meth:`IdlenessLedger.bound`: headless runs, of a known length or until convergence) keeps only the
latest events and folds older ones into per-segment sums (:mod:`colmas_app.evaluation.windows`), so its
memory stays flat.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from colmas_app.evaluation.windows import Part, Segment, TargetStats, target_part

__all__ = ["KEEP_EVENTS", "IdlenessLedger", "IdlenessSummary", "KeptHistory", "TargetStats", "advance_running",
           "idleness_series", "running_integral", "visit_value"]

KEEP_EVENTS = 10_000
"""Events of history a bounded ledger (:meth:`IdlenessLedger.bound`) keeps at least (and twice as many at most:
~1.2 MB; a fold costs one pass over the targets per segment it crosses, every ``KEEP_EVENTS`` events)."""


def advance_running(now_s: float, value: float, area: float, count: float, t_s: float) -> tuple[float, float]:
    """(I(t), ∫I dt up to t) from the state (I, ∫I dt) at ``now_s`` with ``count`` targets and no event between.

    This and :func:`visit_value` are the ledger's steps, plain functions over numbers that the engine's
    compiled path (:mod:`colmas_app.engine.fast_kernel`) compiles as they are."""
    dt = t_s - now_s
    return value + count * dt, area + value * dt + 0.5 * count * dt * dt


def running_integral(now_s: float, value: float, area: float, count: float, t_s: float) -> float:
    """∫I dt up to ``t_s`` ≥ ``now_s`` from the state at ``now_s`` (the area part of :func:`advance_running`)."""
    dt = t_s - now_s
    return area + value * dt + 0.5 * count * dt * dt


def visit_value(value: float, t_s: float, last_s: float) -> float:
    """I(t) right after a visit at ``t_s`` of a target last visited at ``last_s`` (I(t) before: ``value``)."""
    v = value - (t_s - last_s)
    return v if not v < 0.0 else 0.0


@dataclass(frozen=True)
class KeptHistory:
    """How much history a ledger holds (:meth:`IdlenessLedger.kept`): what bounds its memory."""

    events: int
    """Events (visits, targets added or removed) whose state is kept for exact queries of the past."""
    visits: int
    """Visit times kept, all targets."""
    targets: tuple[str, ...]
    """Targets with history kept (those existing now, and removed ones still inside the kept history)."""
    segments: int
    """Window segments, one per declared window start and t0 (0 for a ledger that keeps everything)."""


@dataclass(frozen=True)
class IdlenessSummary:
    """Idleness figures of a run over the window [start_s, end_s]; see the module docstring for the names."""

    start_s: float
    """Window start."""
    end_s: float
    """Window end."""
    average_global_idleness_s: float
    """The paper's Ī_T = (1/T)∫ I(t) dt with I the SUM of the targets' idleness."""
    average_idleness_s: float
    """Per-target time-averaged idleness ∫I dt / ∫N dt (= Ī_T / M for M fixed targets); P/2 for period P."""
    worst_idleness_s: float
    """Largest instantaneous idleness of any target over the window (open end intervals included)."""
    average_targets: float
    """Time-averaged number of targets, ∫N dt / T."""
    visits: int
    """Visits inside the window, all targets."""
    interval_mean_s: float
    """Mean of all intervals between consecutive visits (pooled over targets; NaN when there is none)."""
    interval_max_s: float
    """Longest interval between consecutive visits (NaN when there is none)."""
    interval_qmean_s: float
    """Quadratic mean of the intervals (NaN when there is none)."""
    per_target: dict[str, TargetStats]
    """The same figures per target, for the targets that existed in the window."""
    visits_by_uav: dict[str, int]
    """Visits in the window per UAV id (visits recorded without a UAV id are not listed)."""
    steady: IdlenessSummary | None = field(default=None)
    """The same summary over the steady-state window [steady_from_s, end_s], when one was asked for."""


class IdlenessLedger:
    """Last-visit times of the targets and the exact running integral of the global idleness.

    >>> ledger = IdlenessLedger(["a", "b"])
    >>> ledger.visit("a", 10.0)
    >>> ledger.global_idleness(10.0), ledger.integral(10.0)
    (10.0, 100.0)
    """

    def __init__(self, target_ids: Iterable[str], *, t0_s: float = 0.0) -> None:
        self.t0_s = float(t0_s)
        """Where summaries start (the ledger's start, or where :meth:`forget_before` left it)."""
        self.kept_from_s = self.t0_s
        """Queries of the past (``integral``, ``idleness``, series) may ask from here on."""
        self._segments: list[Segment] = []
        """Window segments by start, t0 first (bounded ledgers); sums of the history before ``_folded_s``."""
        self._folded_s = self.t0_s
        self._keep = 0
        self._last: dict[str, float] = {}
        self._visits: dict[str, array[float]] = {}
        self._lives: dict[str, list[list[float]]] = {}
        self._visit_uav: list[str | None] = []
        self._visit_t = array("d")
        self._now = self.t0_s
        self._value = 0.0
        self._area = 0.0
        # State right after each event, for exact queries of the past and vectorised series.
        self._ev_t = array("d")
        self._ev_value = array("d")
        self._ev_area = array("d")
        self._ev_count = array("d")
        for target_id in target_ids:
            if target_id in self._last:
                raise ValueError(f"target {target_id!r} is listed twice")
            self._appear(target_id, self.t0_s)
        self._log()

    # -- events ---------------------------------------------------------------------------------

    def visit(self, target_id: str, t_s: float, uav_id: str | None = None) -> None:
        """Record a visit of an existing target at ``t_s`` (not before the previous event)."""
        t = self._advance(t_s)
        if target_id not in self._last:
            raise ValueError(f"visit of target {target_id!r} at t = {t} s, which does not exist then")
        self._value = visit_value(self._value, t, self._last[target_id])
        self._last[target_id] = t
        self._visits[target_id].append(t)
        self._visit_uav.append(uav_id)
        self._visit_t.append(t)
        self._log()
        if self._keep and len(self._ev_t) > 2 * self._keep:
            self._fold()

    def add_target(self, target_id: str, t_s: float) -> None:
        """A target appears at ``t_s`` (idleness 0 then); an id removed earlier may come back."""
        t = self._advance(t_s)
        if target_id in self._last:
            raise ValueError(f"target {target_id!r} already exists at t = {t} s")
        self._appear(target_id, t)
        self._log()

    def remove_target(self, target_id: str, t_s: float) -> None:
        """A target disappears at ``t_s``; its idleness stops counting, its statistics stay."""
        t = self._advance(t_s)
        if target_id not in self._last:
            raise ValueError(f"cannot remove target {target_id!r} at t = {t} s: it does not exist then")
        self._value = visit_value(self._value, t, self._last.pop(target_id))
        self._lives[target_id][-1][1] = t
        self._log()

    def running(self) -> tuple[float, float, float]:
        """(time of the latest event, I then, ∫I dt up to then): what a batch of visits continues from."""
        return self._now, self._value, self._area

    def extend_visits(self, times: NDArray[np.float64], targets: NDArray[np.int64], target_ids: Sequence[str],
                      uavs: NDArray[np.int64], uav_ids: Sequence[str], values: NDArray[np.float64],
                      areas: NDArray[np.float64]) -> None:
        """Record a batch of visits made elsewhere (a compiled loop), continuing from :meth:`running`:
        visit k of ``target_ids[targets[k]]`` by ``uav_ids[uavs[k]]`` at ``times[k]``, after which I(t)
        was ``values[k]`` and ∫I dt ``areas[k]``. The caller guarantees what :meth:`visit` checks (times
        in order, existing targets, the same arithmetic); the ledger is then as after the same visits
        recorded one by one."""
        n = len(times)
        if not n:
            return
        t = np.ascontiguousarray(times, dtype=np.float64)
        order = np.argsort(targets, kind="stable")  # each target's visits stay in time order
        cuts = np.searchsorted(targets[order], np.arange(len(target_ids) + 1))
        for i in np.flatnonzero(np.diff(cuts)).tolist():
            tid = target_ids[i]
            if tid not in self._last:
                raise ValueError(f"visit of target {tid!r}, which does not exist now")
            picked = t[order[cuts[i]:cuts[i + 1]]]
            self._visits[tid].frombytes(picked.tobytes())
            self._last[tid] = float(picked[-1])
        self._visit_uav.extend(map(uav_ids.__getitem__, uavs.tolist()))
        self._visit_t.frombytes(t.tobytes())
        self._ev_t.frombytes(t.tobytes())
        self._ev_value.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
        self._ev_area.frombytes(np.ascontiguousarray(areas, dtype=np.float64).tobytes())
        self._ev_count.frombytes(np.full(n, float(len(self._last))).tobytes())
        self._now, self._value, self._area = float(t[-1]), float(values[-1]), float(areas[-1])
        if self._keep and len(self._ev_t) > 2 * self._keep:
            self._fold()

    def _appear(self, target_id: str, t: float) -> None:
        self._last[target_id] = t
        self._visits.setdefault(target_id, array("d"))
        self._lives.setdefault(target_id, []).append([t, math.inf])

    def _advance(self, t_s: float) -> float:
        t = float(t_s)
        if not t >= self._now:  # also refuses NaN
            raise ValueError(f"event at t = {t} s is before the previous event (t = {self._now} s)")
        self._value, self._area = advance_running(self._now, self._value, self._area, len(self._last), t)
        self._now = t
        return t

    def _log(self) -> None:
        self._ev_t.append(self._now)
        self._ev_value.append(self._value)
        self._ev_area.append(self._area)
        self._ev_count.append(float(len(self._last)))

    def forget_before(self, t_s: float) -> None:
        """Drop the history before ``t_s`` (a long live run keeps bounded memory); later queries stay exact.

        ``t0_s`` becomes ``t_s`` (earlier times can no longer be asked; summaries start there); integrals
        still count from the original start. Each target keeps its last visit before ``t_s``, so idleness
        after it is exact.
        """
        t = min(float(t_s), self._now)
        if not t > self.t0_s:
            return
        self._drop_before(t)
        self.t0_s = t
        if self._segments:
            self._segments = [seg for seg in self._segments if seg.start_s >= t]
            if t >= self._folded_s and (not self._segments or self._segments[0].start_s != t):
                self._segments.insert(0, Segment(t))

    def bound(self, windows_from_s: Iterable[float] = (), *, keep_events: int = KEEP_EVENTS) -> None:
        """Keep between ``keep_events`` and twice as many events of history (memory stays flat however long
        the run), while the summaries from ``t0_s`` and from each of ``windows_from_s`` stay exact: the history
        dropped is first folded into one segment per window start (:mod:`colmas_app.evaluation.windows`).
        Calling it again declares the windows anew: a start no longer declared stops being one (its sums join
        the segment before it), a new start must lie in the kept history. Queries of the past then reach back
        only to :attr:`kept_from_s`, and a summary from an undeclared start before it is refused."""
        if keep_events < 1:
            raise ValueError(f"keep_events must be at least 1, not {keep_events}")
        old = {seg.start_s: seg for seg in self._segments}
        starts = sorted({self.t0_s, *(float(x) for x in windows_from_s)})
        for a in starts:
            if a not in old and not a >= self.kept_from_s:
                raise ValueError(f"a window from {a} s is before the kept history (from {self.kept_from_s} s)")
        if not self._segments:
            self._folded_s = self.kept_from_s
        wanted = set(starts)
        segments: list[Segment] = []
        for seg in self._segments:  # in time order: an undeclared start's sums join the segment before it
            if seg.start_s in wanted:
                segments.append(seg)
            elif segments:
                segments[-1].add(seg)
        segments.extend(Segment(a) for a in starts if a not in old)  # in the kept history: nothing folded yet
        self._segments = sorted(segments, key=lambda seg: seg.start_s)
        self._keep = int(keep_events)

    def kept(self) -> KeptHistory:
        """How much history the ledger holds now."""
        return KeptHistory(events=len(self._ev_t), visits=len(self._visit_t), targets=tuple(self._lives),
                           segments=len(self._segments))

    def _fold(self) -> None:
        """Fold the oldest events into the segments' sums and drop them (all but the latest ``keep``)."""
        c = self._ev_t[len(self._ev_t) - self._keep]
        lo = self._folded_s
        if not c > lo:
            return
        ends = [seg.start_s for seg in self._segments[1:]] + [math.inf]
        for seg, end in zip(self._segments, ends, strict=True):
            a, b = max(seg.start_s, lo), min(end, c)
            if not b > a:
                continue
            if seg.integral_at_start is None:
                seg.integral_at_start = self.integral(seg.start_s)
            for target_id, lives in self._lives.items():
                part = target_part(np.frombuffer(self._visits[target_id], dtype=np.float64), lives, a, b)
                if part.present:
                    seg.parts.setdefault(target_id, Part()).add(part)
            self._count_by_uav(a, b, seg.visits_by_uav)
        self._folded_s = c
        self._drop_before(c)

    def _count_by_uav(self, a: float, b: float, into: dict[str, int]) -> None:
        """Add the visits in (a, b] per UAV to ``into``."""
        visit_t = np.frombuffer(self._visit_t, dtype=np.float64)
        start = int(np.searchsorted(visit_t, a, side="right"))
        end = int(np.searchsorted(visit_t, b, side="right"))
        del visit_t  # a view would keep the array from shrinking
        for uav in self._visit_uav[start:end]:
            if uav is not None:
                into[uav] = into.get(uav, 0) + 1

    def _drop_before(self, t: float) -> None:
        if not t > self.kept_from_s:
            return
        # the state holding at t (numpy views are temporaries: an array exporting its buffer cannot shrink)
        k = max(int(np.searchsorted(np.frombuffer(self._ev_t, dtype=np.float64), t, side="right")) - 1, 0)
        for arr in (self._ev_t, self._ev_value, self._ev_area, self._ev_count):
            del arr[:k]
        for visits in self._visits.values():
            j = int(np.searchsorted(np.frombuffer(visits, dtype=np.float64), t, side="right"))
            del visits[:max(j - 1, 0)]
        for target_id in list(self._lives):
            kept = [life for life in self._lives[target_id] if life[1] >= t]
            if kept:
                self._lives[target_id] = kept
            elif target_id not in self._last:
                del self._lives[target_id], self._visits[target_id]
        j = int(np.searchsorted(np.frombuffer(self._visit_t, dtype=np.float64), t, side="left"))
        del self._visit_t[:j], self._visit_uav[:j]
        self.kept_from_s = t

    # -- queries --------------------------------------------------------------------------------

    @property
    def target_ids(self) -> tuple[str, ...]:
        """Targets that exist now (after the latest event)."""
        return tuple(self._last)

    def last_visit(self, target_id: str) -> float:
        """V_m of an existing target (its appearance time if never visited)."""
        return self._last[target_id]

    def idleness(self, target_id: str, t_s: float) -> float:
        """I_m(t) of one target; 0 at times it does not exist. ``t_s`` may lie in the past."""
        if target_id not in self._lives:
            raise KeyError(f"unknown target {target_id!r}")
        t = self._check_time(t_s)
        if t >= self._now and target_id in self._last:
            return t - self._last[target_id]
        for start, end in self._lives[target_id]:
            if start <= t <= end:
                visits = np.frombuffer(self._visits[target_id], dtype=np.float64)
                k = int(np.searchsorted(visits, t, side="right"))
                last = max(start, float(visits[k - 1])) if k else start
                return t - last
        return 0.0

    def global_idleness(self, t_s: float) -> float:
        """I(t) = Σ_m (t − V_m(t)) over the targets existing at t (right after any event at t)."""
        if t_s >= self._now:
            return float(self._value + len(self._last) * (t_s - self._now))
        return float(self._series(np.asarray([t_s], dtype=np.float64))[0][0])

    def integral(self, t_s: float) -> float:
        """∫_{t0}^{t} I(u) du, exact. ``t_s`` may lie in the past or after the latest event."""
        if t_s >= self._now:
            return float(running_integral(self._now, self._value, self._area, len(self._last), t_s))
        return float(self._series(np.asarray([t_s], dtype=np.float64))[1][0])

    def _check_time(self, t_s: float) -> float:
        t = float(t_s)
        if not t >= self.kept_from_s:
            raise ValueError(f"t = {t} s is before the history the ledger keeps (from {self.kept_from_s} s)")
        return t

    def _series(self, times: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if times.size and not float(times.min()) >= self.kept_from_s:
            raise ValueError(f"times before the history the ledger keeps (from {self.kept_from_s} s)")
        ev_t = np.frombuffer(self._ev_t, dtype=np.float64)
        k = np.searchsorted(ev_t, times, side="right") - 1
        count = np.frombuffer(self._ev_count, dtype=np.float64)[k]
        value = np.frombuffer(self._ev_value, dtype=np.float64)[k]
        area = np.frombuffer(self._ev_area, dtype=np.float64)[k]
        return advance_running(ev_t[k], value, area, count, times)  # type: ignore[arg-type,return-value]

    # -- summaries ------------------------------------------------------------------------------

    def summary(self, t_end_s: float, *, steady_from_s: float | None = None) -> IdlenessSummary:
        """Figures over [t0, t_end_s], plus ``steady`` over [steady_from_s, t_end_s] when asked."""
        end = self._check_time(t_end_s)
        if end < self._now:
            raise ValueError(f"t_end_s = {end} s is before the latest event (t = {self._now} s)")
        steady = None
        if steady_from_s is not None:
            if not self.t0_s <= steady_from_s <= end:
                raise ValueError(
                    f"steady_from_s = {steady_from_s} s must lie in [t0, t_end] = [{self.t0_s}, {end}] s"
                )
            steady = self._window(float(steady_from_s), end)
        whole = self._window(self.t0_s, end)
        return replace(whole, steady=steady)

    def _window(self, a: float, b: float) -> IdlenessSummary:
        first = next((k for k, seg in enumerate(self._segments) if seg.start_s == a), None)
        folded = self._segments[first:] if first is not None else []
        lo = max(a, self._folded_s) if folded else a
        if not lo >= self.kept_from_s:
            raise ValueError(f"a summary from {a} s needs history this ledger no longer keeps (kept from "
                             f"{self.kept_from_s} s): bound() it with that window start")
        total = Segment(a)  # the folded sums from a on (the segments themselves stay as they are)
        for seg in folded:
            total.add(seg)
        parts, visits_by_uav = total.parts, total.visits_by_uav
        for target_id, lives in self._lives.items():
            part = target_part(np.frombuffer(self._visits[target_id], dtype=np.float64), lives, lo, b)
            if part.present:
                parts.setdefault(target_id, Part()).add(part)
        pooled = Part()
        for part in parts.values():
            pooled.add(part)
        mean, longest, qmean = pooled.interval_stats()
        at_start = folded[0].integral_at_start if folded else None
        area = self.integral(b) - (at_start if at_start is not None else self.integral(a))
        duration = b - a
        self._count_by_uav(lo, b, visits_by_uav)
        return IdlenessSummary(
            start_s=a,
            end_s=b,
            average_global_idleness_s=area / duration if duration > 0 else 0.0,
            average_idleness_s=area / pooled.exists_s if pooled.exists_s > 0 else 0.0,
            worst_idleness_s=max((p.worst_s for p in parts.values()), default=0.0),
            average_targets=pooled.exists_s / duration if duration > 0 else float(len(parts)),
            visits=pooled.intervals,
            interval_mean_s=mean,
            interval_max_s=longest,
            interval_qmean_s=qmean,
            per_target={t: p.stats() for t, p in parts.items()},
            visits_by_uav=visits_by_uav,
        )


def idleness_series(
    source: IdlenessLedger | Mapping[str, Sequence[float]],
    times: ArrayLike,
    *,
    t0_s: float = 0.0,
) -> NDArray[np.float64]:
    """Global idleness I(t) at each of ``times`` (any order), for plotting.

    ``source`` is a ledger, or a mapping target id → visit times (every target existing from ``t0_s``).

    >>> idleness_series({"a": [2.0], "b": []}, [0.0, 2.0, 3.0]).tolist()
    [0.0, 2.0, 4.0]
    """
    if isinstance(source, IdlenessLedger):
        ledger = source
    else:
        ledger = IdlenessLedger(source.keys(), t0_s=t0_s)
        events = sorted((float(t), tid) for tid, ts in source.items() for t in ts)
        for t, tid in events:
            ledger.visit(tid, t)
    grid = np.asarray(times, dtype=np.float64)
    return ledger._series(grid.ravel())[0].reshape(grid.shape)
