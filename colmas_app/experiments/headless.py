"""Headless runs: learn (or run a baseline) to convergence or for a fixed time, then judge the patterns.

The online figures come from the run itself; the solution's figures come from the extracted patterns
run as fixed cyclic plans (a reactive learner need not repeat itself exactly, paper §4), so both are
reported.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from colmas_app.engine.engine import Engine, drive
from colmas_app.engine.space import EngineSettings, Space
from colmas_app.evaluation.idleness import IdlenessSummary

__all__ = ["RunResult", "run_headless"]


@dataclass
class RunResult:
    engine: Engine
    strategy: str
    wall_s: float
    converged: bool
    online: IdlenessSummary
    plan: IdlenessSummary | None
    cycles: dict[str, list[str]]

    def table_rows(self) -> list[tuple[str, str, str, str, str]]:
        """(UAV, pattern, targets, length, period) per UAV."""
        rows = []
        sp = self.engine.space
        for u in sp.uavs:
            cyc = self.cycles.get(u)
            if not cyc:
                rows.append((u, "-", "0", "-", "-"))
                continue
            length = sum(sp.cost_matrix()[sp.target_ids.index(a), sp.target_ids.index(b)]
                         for a, b in zip(cyc, [*cyc[1:], cyc[0]], strict=True) if a != b)
            rows.append((u, " → ".join(cyc), str(len(cyc)), f"{length:,.0f} m",
                         f"{length / sp.uavs[u].speed_mps:,.0f} s"))
        return rows


def run_headless(space: Space, policy: Any, *, strategy: str, settings: EngineSettings | None = None,
                 sim_time_s: float | None = None,
                 until_converged: bool = False, seed: int | None = None,
                 progress: Callable[[float, float, Engine], None] | None = None,
                 evaluate_plan: bool = True) -> RunResult:
    """Run until ``sim_time_s`` (default: the settings' horizon), stopping early on convergence if asked."""
    t0 = time.perf_counter()
    engine = Engine(space, settings=settings, seed=seed)
    horizon = sim_time_s if sim_time_s is not None else engine.settings.horizon_s
    chunks = 200
    ends = [horizon * k / chunks for k in range(1, chunks)] + [horizon]  # the last ends exactly at the horizon
    warm = engine.settings.warmup_fraction
    # the summary windows are known ahead, from warm·end of the chunk the run stops after (the horizon's when it
    # runs to the end): the ledger folds what it drops into their sums and its memory stays flat
    if not until_converged:
        engine.ledger.bound([warm * horizon])
    k = 0
    for k, end in enumerate(ends):
        if until_converged:  # a stop after this chunk or a later one: earlier windows' starts fold away
            engine.ledger.bound([warm * e for e in ends[k:]])
        drive(engine, policy, end)
        if progress is not None:
            progress(engine.time_s, horizon, engine)
        if until_converged and engine.converged():
            break
    wall = time.perf_counter() - t0
    online = engine.ledger.summary(engine.time_s, steady_from_s=warm * ends[k])
    cycles: dict[str, list[str]] = {}
    for u in space.uavs:
        c = engine.tracker.pattern(u)
        if c is not None:
            cycles[u] = list(c.targets)
    plan = None
    if evaluate_plan and cycles:
        from colmas_app.experiments.plans import cycle_timing, evaluate_patterns

        # exactly the exported patterns, with their timetables: no target added
        timing = {u: t for u, c in cycles.items() if (t := cycle_timing(engine, u, c)) is not None}
        plan = evaluate_patterns(engine, cycles, cover=False, timing=timing)
    return RunResult(engine, strategy, wall, engine.converged(), online, plan, cycles)
