"""The run loop's watchdog: a run whose simulated time stops advancing ends with a clear error, not a hang.

Validation refuses the known causes (targets closer than the visit radius, absurd speeds), but a live
edit or a timed event can still bring two targets together. The engine ticks the watchdog once per
decision; when :data:`~colmas_app.limits.MAX_STALLED_DECISIONS` decisions in a row advanced simulated time
by less than :data:`~colmas_app.limits.MIN_STEP_S` each on average, it raises :class:`SimulationStalled`.
The check is two comparisons per decision.
"""

from __future__ import annotations

from colmas_app import limits
from colmas_app.errors import ColmasError

__all__ = ["SimulationStalled", "Watchdog"]


class SimulationStalled(ColmasError):
    """Simulated time stopped advancing: decisions follow each other at (almost) the same instant."""


class Watchdog:
    """Counts decisions since simulated time last advanced by a window's worth."""

    __slots__ = ("max_decisions", "min_step_s", "_since_t", "_count")

    def __init__(self, *, max_decisions: int = limits.MAX_STALLED_DECISIONS,
                 min_step_s: float = limits.MIN_STEP_S) -> None:
        self.max_decisions = max_decisions
        self.min_step_s = min_step_s
        self._since_t = 0.0
        self._count = 0

    def tick(self, time_s: float, *last: object, decisions: int = 1) -> None:
        """``decisions`` decisions (one, or a compiled batch) up to simulated ``time_s``; ``last`` (the UAV, where
        it was, what it chose) names the last one in the error. Raises SimulationStalled when the run makes
        no progress; formats nothing otherwise (it runs once per decision)."""
        self._count += decisions
        if self._count < self.max_decisions:
            return
        if time_s - self._since_t < self.max_decisions * self.min_step_s:
            where = f" (last decision: {' / '.join(str(x) for x in last)})" if last else ""
            raise SimulationStalled(
                f"the simulation stalled at t = {time_s:,.6f} s: {self._count:,} decisions advanced simulated "
                f"time by {time_s - self._since_t:.3g} s{where}. Usually two targets are at the same place, "
                "or a UAV flies absurdly fast: merge the targets or fix the speed")
        self._since_t = time_s
        self._count = 0
