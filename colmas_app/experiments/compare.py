"""Compare strategies on one space: every strategy, every seed, the same horizon; figures, table, CSV, plot.

Each run is a fresh space from ``space_factory`` and a fresh policy from
:func:`colmas_app.policies.registry.make_policy`, run through the :class:`~colmas_app.engine.engine.Engine`
to ``horizon_s``; its figures come from the exact idleness ledger
(:meth:`~colmas_app.evaluation.idleness.IdlenessLedger.summary`) over the whole run and over the
steady state (the last ``1 − warmup_fraction`` of it).

Names say which convention a figure follows (see :mod:`colmas_app.evaluation.idleness`):

* ``average_idleness_s`` — per-target, time-averaged: **P/2** for a target visited every P seconds
  (SimPatrol's and the paper's "average idleness");
* ``average_global_idleness_s`` — the paper's Ī_T: the **sum** over targets, time-averaged;
* ``worst_idleness_s`` — the largest instantaneous idleness of any target (≈ the longest interval);
* ``steady_weighted_idleness_s`` — the ``weighted`` objective: idleness weighted by the targets' ``priority``;
* ``interval_mean_s`` / ``interval_max_s`` — statistics of the **intervals** between visits (≈ P,
  what ROS patrolling_sim calls idleness).

Over seeds each figure is reported as mean, spread (sample standard deviation; 0 for one seed), min
and max.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from colmas_app.engine.engine import Engine, drive
from colmas_app.engine.space import EngineSettings, Space
from colmas_app.errors import ColmasError
from colmas_app.evaluation.idleness import IdlenessSummary, idleness_series
from colmas_app.evaluation.objectives import weighted_idleness_s
from colmas_app.policies.registry import check_strategy, make_policy

__all__ = ["CompareResult", "RunFigures", "StrategyResult", "compare", "format_table", "plot", "to_csv",
           "to_json", "SERIES_POINTS"]

SERIES_POINTS = 200
OBJECTIVE_FIGURES = {"average": "steady_average_idleness_s", "worst": "steady_worst_idleness_s",
                     "weighted": "steady_weighted_idleness_s"}
"""The steady-state figure of each ``learning.objective``."""
"""Samples of I(t) kept per run for plotting."""


@dataclass(frozen=True)
class RunFigures:
    """The figures of one run (one strategy, one seed)."""

    seed: int
    average_idleness_s: float
    """Per-target time-averaged idleness over the whole run (P/2 convention)."""
    average_global_idleness_s: float
    """The paper's Ī_T over the whole run: time average of the SUM over targets."""
    worst_idleness_s: float
    """Largest instantaneous idleness of any target over the whole run."""
    interval_mean_s: float
    """Mean interval between consecutive visits over the whole run (P convention)."""
    interval_max_s: float
    """Longest interval between consecutive visits over the whole run."""
    steady_average_idleness_s: float
    """Per-target time-averaged idleness over the steady state (P/2 convention)."""
    steady_average_global_idleness_s: float
    """The paper's Ī_T (SUM over targets) over the steady state."""
    steady_worst_idleness_s: float
    """Largest instantaneous idleness of any target over the steady state."""
    steady_interval_mean_s: float
    """Mean interval between visits over the steady state (P convention)."""
    steady_interval_max_s: float
    """Longest interval between visits over the steady state."""
    steady_weighted_idleness_s: float
    """Priority-weighted time-averaged idleness over the steady state (:mod:`~colmas_app.evaluation.objectives`)."""
    danger_crossings: float
    """Danger-zone entries, all UAVs, whole run."""
    distance_m: float
    """Distance flown, all UAVs, whole run [m]."""
    decisions: float
    """Policy decisions, whole run."""
    converged: float
    """1 when every UAV's pattern was stable at the end of the run (:meth:`Engine.converged`), else 0."""
    wall_s: float
    """Wall-clock time of the run (policy reset included) [s]."""


FIGURES: tuple[str, ...] = tuple(f.name for f in fields(RunFigures) if f.name != "seed")
"""The figure names of :class:`RunFigures`, in order."""


@dataclass
class StrategyResult:
    """One strategy's runs over the seeds."""

    name: str
    runs: list[RunFigures] = field(default_factory=list)
    series_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """(K,) sample times of the I(t) series [s]."""
    series_global_idleness_s: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    """(seeds, K) global idleness I(t), the SUM over targets, per run."""

    def values(self, figure: str) -> np.ndarray:
        return np.array([getattr(r, figure) for r in self.runs], dtype=float)

    def mean(self, figure: str) -> float:
        v = self.values(figure)
        return float(np.mean(v)) if v.size else math.nan

    def spread(self, figure: str) -> float:
        """Sample standard deviation over seeds (0 with a single seed)."""
        v = self.values(figure)
        return float(np.std(v, ddof=1)) if v.size > 1 else 0.0


@dataclass
class CompareResult:
    """Every strategy's runs on one space."""

    strategies: dict[str, StrategyResult]
    seeds: list[int]
    horizon_s: float
    warmup_fraction: float
    space_name: str = ""
    objective: str = "average"
    """The scenario's ``learning.objective``: what :meth:`best` and the table's ratio rank by."""

    def best(self, figure: str | None = None) -> str:
        """The strategy with the lowest mean of ``figure`` (default: the objective's figure; NaN last)."""
        figure = figure or OBJECTIVE_FIGURES[self.objective]
        scored = [(self.strategies[n].mean(figure), n) for n in self.strategies]
        return min(scored, key=lambda p: (math.isnan(p[0]), p[0]))[1]


def _figures(seed: int, engine: Engine, whole: IdlenessSummary, wall_s: float) -> RunFigures:
    steady = whole.steady if whole.steady is not None else whole
    scenario = engine.space.scenario  # a graph has none: every target weighs 1
    priority = {t.id: t.priority for t in scenario.targets} if scenario is not None else {}
    return RunFigures(
        seed=seed,
        average_idleness_s=whole.average_idleness_s,
        average_global_idleness_s=whole.average_global_idleness_s,
        worst_idleness_s=whole.worst_idleness_s,
        interval_mean_s=whole.interval_mean_s,
        interval_max_s=whole.interval_max_s,
        steady_average_idleness_s=steady.average_idleness_s,
        steady_average_global_idleness_s=steady.average_global_idleness_s,
        steady_worst_idleness_s=steady.worst_idleness_s,
        steady_interval_mean_s=steady.interval_mean_s,
        steady_interval_max_s=steady.interval_max_s,
        steady_weighted_idleness_s=weighted_idleness_s(steady, priority),
        danger_crossings=float(sum(engine.danger_crossings.values())),
        distance_m=float(sum(engine.distance_m.values())),
        decisions=float(engine.decisions),
        converged=float(engine.converged()),
        wall_s=wall_s,
    )


def compare(space_factory: Callable[[], Space], strategies: list[str], *, seeds: list[int], horizon_s: float,
            settings: EngineSettings | None = None) -> CompareResult:
    """Run every strategy for every seed on a fresh space each time (see the module docstring).

    ``settings`` default to the first space's own (its scenario's, or the defaults on a graph)."""
    names = [check_strategy(s) for s in strategies]
    if not names:
        raise ColmasError("compare needs at least one strategy")
    if not seeds:
        raise ColmasError("compare needs at least one seed")
    if not (math.isfinite(horizon_s) and horizon_s > 0):
        raise ColmasError(f"horizon_s must be a positive number of seconds, got {horizon_s}")
    if settings is None:
        settings = EngineSettings.for_space(space_factory())
    warmup_fraction = settings.warmup_fraction
    if not 0.0 <= warmup_fraction < 1.0:
        raise ColmasError(f"warmup_fraction must lie in [0, 1), got {warmup_fraction}")
    times = np.linspace(0.0, horizon_s, SERIES_POINTS)
    result = CompareResult({}, list(seeds), float(horizon_s), float(warmup_fraction), space_name=settings.name)
    for name in names:
        entry = StrategyResult(name, series_t_s=times)
        series = []
        for seed in seeds:
            space = space_factory()
            result.objective = settings.learning.objective
            t0 = time.perf_counter()
            engine = Engine(space, settings=settings, seed=seed)
            drive(engine, make_policy(name, settings.learning), horizon_s)
            wall = time.perf_counter() - t0
            whole = engine.ledger.summary(engine.time_s, steady_from_s=warmup_fraction * engine.time_s)
            entry.runs.append(_figures(seed, engine, whole, wall))
            series.append(idleness_series(engine.ledger, times))
        entry.series_global_idleness_s = np.array(series)
        result.strategies[name] = entry
    return result


def _stats(values: np.ndarray) -> dict[str, Any]:
    v = [float(x) for x in values]
    finite = [x for x in v if math.isfinite(x)]
    return {
        "mean": _num(float(np.mean(finite))) if finite else None,
        "spread": _num(float(np.std(finite, ddof=1))) if len(finite) > 1 else 0.0,
        "min": _num(min(finite)) if finite else None,
        "max": _num(max(finite)) if finite else None,
        "per_seed": [_num(x) for x in v],
    }


def _num(x: float) -> float | None:
    """JSON has no NaN: None instead."""
    return x if math.isfinite(x) else None


def to_json(result: CompareResult, *, series: bool = False) -> dict[str, Any]:
    """``{"strategies": {name: {figure: {mean, spread, min, max, per_seed}}}, ...}``; I(t) with ``series``."""
    out: dict[str, Any] = {
        "space": result.space_name,
        "seeds": list(result.seeds),
        "horizon_s": result.horizon_s,
        "warmup_fraction": result.warmup_fraction,
        "objective": result.objective,
        "best": result.best(),
        "conventions": {
            "average_idleness_s": "per-target time-averaged idleness (P/2 for a target visited every P s)",
            "average_global_idleness_s": "the paper's average global idleness: time average of the SUM over targets",
            "worst_idleness_s": "largest instantaneous idleness of any target",
            "interval_mean_s": "mean interval between consecutive visits (P)",
            "steady_*": "the same over the steady state, the last (1 - warmup_fraction) of the run",
        },
        "strategies": {},
    }
    for name, entry in result.strategies.items():
        figures: dict[str, Any] = {f: _stats(entry.values(f)) for f in FIGURES}
        if series:
            figures["series"] = {"t_s": entry.series_t_s.tolist(),
                                 "global_idleness_s_mean": entry.series_global_idleness_s.mean(axis=0).tolist()}
        out["strategies"][name] = figures
    return out


def to_csv(result: CompareResult) -> str:
    """One row per run: strategy, seed and every figure."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["strategy", "seed", *FIGURES])
    for name, entry in result.strategies.items():
        for run in entry.runs:
            writer.writerow([name, run.seed, *(repr(float(getattr(run, f))) for f in FIGURES)])
    return buf.getvalue()


def _pm(entry: StrategyResult, figure: str, fmt: str) -> str:
    mean = entry.mean(figure)
    if math.isnan(mean):
        return "-"
    text = format(mean, fmt)
    return f"{text} ± {format(entry.spread(figure), fmt)}" if len(entry.runs) > 1 else text


def format_table(result: CompareResult) -> str:
    """A plain-text table, steady-state figures, mean ± spread over seeds, best strategy first."""
    head = ("strategy", "avg idleness/target [s] (P/2)", "worst [s]", "weighted [s]", "global Σ [s]",
            "interval mean [s] (P)",
            "danger", "distance", "wall [s]", "ratio")
    figure = OBJECTIVE_FIGURES[result.objective]
    best = result.strategies[result.best()].mean(figure)
    rows = []
    order = sorted(result.strategies.values(), key=lambda e: (math.isnan(e.mean(figure)), e.mean(figure)))
    for e in order:
        ratio = e.mean(figure) / best if best > 0 else math.nan
        rows.append((e.name, _pm(e, "steady_average_idleness_s", ",.1f"), _pm(e, "steady_worst_idleness_s", ",.1f"),
                     _pm(e, "steady_weighted_idleness_s", ",.1f"),
                     _pm(e, "steady_average_global_idleness_s", ",.0f"), _pm(e, "steady_interval_mean_s", ",.1f"),
                     _pm(e, "danger_crossings", ",.0f"), f"{e.mean('distance_m') / 1000:,.1f} km",
                     _pm(e, "wall_s", ".2f"), f"{ratio:.2f}"))
    widths = [max(len(str(r[i])) for r in (head, *rows)) for i in range(len(head))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in (head, *rows)]
    lines.insert(1, "  ".join("-" * w for w in widths))
    steady_from = result.warmup_fraction * result.horizon_s
    lines.append(f"steady state {steady_from:,.0f}-{result.horizon_s:,.0f} s; {len(result.seeds)} seed(s); "
                 f"ratio = {result.objective} idleness / the best strategy's (learning.objective)")
    return "\n".join(lines)


def plot(result: CompareResult, path_png: str) -> None:
    """Global idleness I(t) (SUM over targets) per strategy, mean over seeds with the min-max band, as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    top = 0.0
    low = math.inf
    for name, entry in result.strategies.items():
        s = entry.series_global_idleness_s
        if s.size == 0:
            continue
        t = entry.series_t_s
        ax.plot(t, s.mean(axis=0), label=name, linewidth=1.3)
        if s.shape[0] > 1:
            ax.fill_between(t, s.min(axis=0), s.max(axis=0), alpha=0.15)
        positive = s[:, 1:][s[:, 1:] > 0]
        if positive.size:
            top, low = max(top, float(positive.max())), min(low, float(positive.min()))
    if top > 0 and low < math.inf and top / low > 100:
        ax.set_yscale("log")
    ax.axvline(result.warmup_fraction * result.horizon_s, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("simulated time [s]")
    ax.set_ylabel("global idleness I(t) = Σ targets [s]")
    ax.set_title(f"{result.space_name or 'comparison'}: {len(result.seeds)} seed(s); dotted: end of warm-up")
    ax.legend(fontsize="small", ncol=2)
    fig.tight_layout()
    fig.savefig(path_png)
    plt.close(fig)
