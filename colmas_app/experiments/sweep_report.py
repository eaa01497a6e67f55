"""``colmas sweep report RESULTS``: a Markdown table and PNG plots of a study's results folder.

Rows are grouped by scenario, parameters, strategy and team size; each group shows the steady-state
figures of :mod:`colmas_app.experiments.compare` as mean ± sample standard deviation over its seeds
(the P/2 convention for ``average idleness``). One plot per scenario and parameter combination:
average idleness against team size, one line per strategy (mean over seeds, error bar = standard
deviation, shaded band = min-max). Failed cells are listed with their errors.
"""

from __future__ import annotations

import math
import re
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

from colmas_app.errors import ColmasError
from colmas_app.experiments.sweep import ResultStore

__all__ = ["write_report"]

SHOWN = (("steady_average_idleness_s", "avg idleness [s] (P/2)"), ("steady_worst_idleness_s", "worst [s]"),
         ("steady_interval_mean_s", "interval mean [s] (P)"), ("distance_m", "distance [m]"),
         ("cell_wall_s", "wall per cell [s]"))

Group = tuple[str, str, str, int]
"""(scenario, params JSON, strategy, uavs)."""


def _pm(values: list[float]) -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "-"
    mean = statistics.fmean(finite)
    return f"{mean:,.2f} ± {statistics.stdev(finite):,.2f}" if len(finite) > 1 else f"{mean:,.2f}"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")[:80] or "study"


def _groups(rows: list[dict[str, Any]]) -> dict[Group, list[dict[str, Any]]]:
    out: dict[Group, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["status"] == "ok":
            out[(r["scenario"], r["params"], r["strategy"], int(r["uavs"]))].append(r)
    return dict(sorted(out.items()))


def _plot(scenario: str, params: str, groups: dict[Group, list[dict[str, Any]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    strategies = sorted({g[2] for g in groups if g[0] == scenario and g[1] == params})
    for strategy in strategies:
        sizes = sorted(g[3] for g in groups if g[:3] == (scenario, params, strategy))
        values = [[r["steady_average_idleness_s"] for r in groups[(scenario, params, strategy, n)]] for n in sizes]
        means = [statistics.fmean(v) for v in values]
        spreads = [statistics.stdev(v) if len(v) > 1 else 0.0 for v in values]
        line = ax.errorbar(sizes, means, yerr=spreads, marker="o", capsize=3, label=strategy)
        ax.fill_between(sizes, [min(v) for v in values], [max(v) for v in values], alpha=0.12,
                        color=line.lines[0].get_color())
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("team size [UAVs]")
    ax.set_ylabel("steady average idleness per target [s] (P/2)")
    ax.set_title(f"{scenario}" + (f"  {params}" if params != "{}" else ""), fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_report(results: str | Path, *, out: str | Path | None = None) -> tuple[Path, list[Path]]:
    """Write ``report.md`` and ``plots/*.png`` (into ``out``, default the results folder); their paths."""
    store = ResultStore(results)
    rows = store.rows()
    if not rows:
        raise ColmasError(f"{results}: no results here (expected {store.parts}/part-*.parquet written by "
                          "`colmas sweep STUDY.toml --out RESULTS`)")
    folder = Path(out) if out is not None else store.folder
    (folder / "plots").mkdir(parents=True, exist_ok=True)
    groups = _groups(rows)
    failed = [r for r in rows if r["status"] != "ok"]
    lines = [f"# Sweep report: {store.folder}", "",
             f"{len(rows)} cells: {len(rows) - len(failed)} ok, {len(failed)} failed. Steady-state figures, "
             "mean ± sample standard deviation over seeds.", "",
             "| scenario | params | strategy | UAVs | seeds | " + " | ".join(h for _, h in SHOWN) + " |",
             "|---|---|---|---:|---:|" + "---:|" * len(SHOWN)]
    for (scenario, params, strategy, n), members in groups.items():
        cols = [_pm([float(r[f]) for r in members]) for f, _ in SHOWN]
        lines.append(f"| {scenario} | {params} | {strategy} | {n} | {len(members)} | " + " | ".join(cols) + " |")
    plots = []
    for scenario, params in sorted({(g[0], g[1]) for g in groups}):
        path = folder / "plots" / f"{_slug(scenario)}{'' if params == '{}' else '_' + _slug(params)}.png"
        _plot(scenario, params, groups, path)
        plots.append(path)
    lines += ["", "## Plots", ""] + [f"![{p.stem}](plots/{p.name})" for p in plots]
    if failed:
        lines += ["", "## Failed cells", "", "| scenario | strategy | UAVs | params | seed | error |",
                  "|---|---|---:|---|---:|---|"]
        lines += [f"| {r['scenario']} | {r['strategy']} | {r['uavs']} | {r['params']} | {r['seed']} | "
                  f"{str(r['error']).replace('|', '/')} |" for r in failed]
    report = folder / "report.md"
    report.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return report, plots
