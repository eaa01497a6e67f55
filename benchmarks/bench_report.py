"""Benchmark report: every strategy on generated layouts, the shipped scenarios and the classic maps, as ratios.

Runs the generated layouts of :mod:`layouts` (uniform 100 × 10, 200 × 20 and 25 × 5, four far clusters
8 × 60, a wall of zones with a gap, mixed speeds 15/25/40 m/s, mixed priorities; one layout per seed,
horizon 10⁵ s × ``--horizon-scale``, ``learning.objective`` from ``--objective``), ``scenarios/*.geojson``
and the classic maps shipped in ``colmas_app/data/maps`` (SimPatrol ``simpatrol/*.xml``, ROS
``patrolling_sim/*.graph``; ``--maps DIR`` for others; ``learning.objective`` from ``--objective`` too)
for each strategy and seed, writes a
Markdown table of each strategy's steady-state idleness divided by the best strategy's (per-target
time-averaged idleness, P/2, and the worst idleness) and prints the headline: the learner before
(``qlearning:colmas``, the plan-free ``colmas`` learner, last round's default) and after (``qlearning``
with the default ``planned`` learner) divided by the best *baseline*: every other strategy, the team
planner ``teams`` (the planned learner's own prior) and ``teams_learned`` included, on average and worst
idleness. A strategy written ``qlearning:DESIGN`` is the learner with ``learning.learner = DESIGN``.

    python benchmarks/bench_report.py [OUT.md] [--seeds 1] [--strategies teams,qlearning,cyclic,...]
        [--uavs 1,2,4,8] [--horizon-scale 1.0] [--only map_a] [--objective average|worst|weighted]
        [--no-layouts] [--no-files] [--learner planned|colmas|paper] [--seed-base 0]
        [--files-objective worst]

Scenario files run to their own ``horizon_s``; benchmark graphs to the graph space's default horizon
(:data:`colmas_app.graphs.space.LAPS_PER_HORIZON` lower-bound tours); ``--horizon-scale`` multiplies
all. A run that fails is reported as such and the others go on.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from colmas_app.engine.space import EngineSettings, Space  # noqa: E402
from colmas_app.errors import ColmasError  # noqa: E402
from colmas_app.experiments.compare import CompareResult, compare, format_table  # noqa: E402
from colmas_app.policies.registry import STRATEGIES, check_strategy  # noqa: E402

__all__ = ["Case", "main"]

BENCHMARKS = ROOT / "colmas_app" / "data" / "maps"
"""The classic maps shipped in the package (SimPatrol and patrolling_sim; sources in its README)."""
LEARNER = "qlearning"
BEFORE = "qlearning:colmas"
FIGURE = "steady_average_idleness_s"
WORST = "steady_worst_idleness_s"
OBJECTIVE_FIGURE = {"average": FIGURE, "weighted": "steady_weighted_idleness_s", "worst": WORST}
"""The headline's first figure: the one ``learning.objective`` ranks by."""


@dataclass
class Case:
    """One scenario or map with a team size: how to build its space, for how long to run it."""

    name: str
    factory: Callable[[], Space]
    horizon_s: float
    warmup_fraction: float
    result: CompareResult | None = None
    errors: dict[str, str] = field(default_factory=dict)
    probe: Callable[[], Space] | None = None
    """A space to read the settings from without taking one from ``factory`` (None: ``factory``)."""
    objective: str | None = None
    """``learning.objective`` of the case: a classic map's (it has no scenario), or a shipped file's under
    ``--files-objective``; None: the settings' own."""


def scenario_cases(scale: float, only: str | None, objective: str | None = None) -> list[Case]:
    """The shipped scenarios, each at its own horizon × ``scale``; ``objective``: their ``learning.objective``
    (None: each file's own)."""
    files = sorted((ROOT / "scenarios").glob("*.geojson"))
    if not files:
        print("no scenarios/*.geojson: skipping the scenario files", file=sys.stderr)
    out: list[Case] = []
    for path in files:
        if only and only not in path.stem:
            continue
        from colmas_app.scenario.geojson_io import read_scenario
        from colmas_app.world.load import build_world, load_terrain

        scenario = read_scenario(path)
        terrain = load_terrain(scenario)
        build_world(scenario, terrain)  # refuse a broken file once, up front

        def factory(scenario: Any = scenario, terrain: Any = terrain) -> Space:
            return build_world(scenario, terrain, check=False)

        sim = scenario.settings.simulation
        name = path.stem if objective is None else f"{path.stem} ({objective})"
        out.append(Case(name, factory, sim.horizon_s * scale, sim.warmup_fraction, objective=objective))
    return out


def layout_cases(seeds: list[int], objective: str, scale: float, only: str | None) -> list[Case]:
    """The generated layouts of :mod:`layouts` (one case per layout; each seed is its own layout)."""
    from layouts import LAYOUTS, layout

    from colmas_app.terrain import default_terrain
    from colmas_app.world.load import build_world

    terrain = default_terrain()
    out: list[Case] = []
    for kind in LAYOUTS:
        if only and only not in kind:
            continue
        horizon = 100_000.0 * scale
        scenarios = {s: layout(kind, s, objective=objective, horizon_s=horizon) for s in seeds}
        counter = iter(range(10**9))

        def factory(scenarios: Any = scenarios, counter: Any = counter) -> Space:
            # compare() builds one space per (strategy, seed), seeds in order: cycle through the layouts
            return build_world(scenarios[seeds[next(counter) % len(seeds)]], terrain, check=False)

        out.append(Case(f"{kind} ({objective})", factory, horizon, 0.5,
                        probe=lambda s=scenarios[seeds[0]]: build_world(s, terrain, check=False)))
    return out


def graph_cases(team_sizes: list[int], scale: float, only: str | None, maps: Path = BENCHMARKS,
                objective: str = "average") -> list[Case]:
    files = sorted(maps.glob("simpatrol/*.xml")) + sorted(maps.glob("patrolling_sim/*.graph"))
    if not files:
        print(f"no benchmark maps under {maps}: skipping them (--maps DIR)", file=sys.stderr)
    from colmas_app.graphs import load_graph
    from colmas_app.graphs.space import graph_settings, graph_space

    out: list[Case] = []
    for path in files:
        label = f"{path.parent.name}/{path.stem}"
        if only and only not in label:
            continue
        graph = load_graph(path)
        for n in team_sizes:
            probe = graph_settings(graph)
            horizon = probe.horizon_s * scale

            def factory(graph: Any = graph, n: int = n) -> Space:
                return graph_space(graph, n, seed=0)

            out.append(Case(f"{label} ×{n}", factory, horizon, probe.warmup_fraction, objective=objective))
    return out


def run_case(case: Case, strategies: list[str], seeds: list[int], learner: str | None = None) -> None:
    """Every strategy on the case, one compare() each so that a failure costs only its own column;
    ``learner`` overrides ``learning.learner`` (the design ``qlearning`` runs) of every case."""
    merged: CompareResult | None = None
    base = EngineSettings.for_space((case.probe or case.factory)())
    if case.objective is not None:
        base = replace(base, learning=replace(base.learning, objective=case.objective))
    for name in strategies:
        strategy, _, design = name.partition(":")
        design = design or learner or base.learning.learner
        settings = replace(base, learning=replace(base.learning, learner=design))
        t0 = time.perf_counter()
        try:
            r = compare(case.factory, [strategy], seeds=seeds, horizon_s=case.horizon_s, settings=settings)
            r.strategies = {name: replace(r.strategies[strategy], name=name)}
        except Exception as exc:  # a benchmark goes on; the table says what failed
            case.errors[name] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            print(f"  {case.name}: {name} failed: {case.errors[name]}", file=sys.stderr)
            continue
        print(f"  {case.name}: {name} {r.strategies[name].mean(FIGURE):,.1f} s "
              f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
        if merged is None:
            merged = r
        else:
            merged.strategies.update(r.strategies)
    case.result = merged


def _check(name: str) -> str:
    """A strategy name, or ``qlearning:DESIGN`` for the learner with that design."""
    strategy, colon, design = name.partition(":")
    check_strategy(strategy)
    if colon and (strategy != "qlearning" or design not in ("planned", "colmas", "paper")):
        raise ColmasError(f"{name!r}: only qlearning takes a design (qlearning:planned, :colmas or :paper)")
    return name


def ratios(case: Case, figure: str) -> dict[str, float]:
    """Each strategy's mean ``figure`` divided by the best (lowest) one's."""
    if case.result is None:
        return {}
    means = {n: e.mean(figure) for n, e in case.result.strategies.items()}
    finite = [v for v in means.values() if math.isfinite(v) and v > 0]
    best = min(finite) if finite else math.nan
    return {n: v / best for n, v in means.items()}


def _cell(case: Case, name: str, figure: str) -> str:
    if name in case.errors:
        return "failed"
    if case.result is None or name not in case.result.strategies:
        return "–"
    value = case.result.strategies[name].mean(figure)
    ratio = ratios(case, figure)[name]
    mark = "**" if math.isclose(ratio, 1.0, rel_tol=1e-9) else ""
    return f"{mark}{ratio:.2f}{mark} ({value:,.1f})"


def markdown(cases: list[Case], strategies: list[str], seeds: list[int], scale: float) -> str:
    lines = ["# COLMAS benchmark report", "",
             f"Strategies: {', '.join(strategies)}. Seeds: {', '.join(map(str, seeds))}. "
             f"Horizon scale {scale:g} (scenario files: their own horizon; graphs: the graph space's default). "
             "Each cell: ratio to the best strategy of that row (in bold), then the mean value in seconds "
             "(graph units at unit speed on benchmark maps).", ""]
    for title, figure in (("Steady-state average idleness per target (time-averaged, P/2)", FIGURE),
                          ("Steady-state worst idleness", WORST)):
        lines += [f"## {title}", "", "| scenario | horizon [s] | " + " | ".join(strategies) + " |",
                  "|---|---:|" + "---:|" * len(strategies)]
        for case in cases:
            cells = [_cell(case, s, figure) for s in strategies]
            lines.append(f"| {case.name} | {case.horizon_s:,.0f} | " + " | ".join(cells) + " |")
        lines.append("")
    failures = [(c.name, s, msg) for c in cases for s, msg in c.errors.items()]
    if failures:
        lines += ["## Failed runs", ""] + [f"- {c} / {s}: {msg}" for c, s, msg in failures] + [""]
    return "\n".join(lines)


def versus_best(case: Case, name: str, figure: str) -> tuple[float, str]:
    """``name``'s mean ``figure`` ÷ the best *baseline*'s (any strategy but the learner, ``qlearning[:DESIGN]``),
    and that baseline."""
    if case.result is None or name not in case.result.strategies:
        return math.nan, "-"
    means = {n: e.mean(figure) for n, e in case.result.strategies.items()
             if n.partition(":")[0] != "qlearning" and math.isfinite(e.mean(figure))}
    if not means:
        return math.nan, "-"
    best = min(means, key=lambda n: means[n])
    return case.result.strategies[name].mean(figure) / means[best], best


def _pareto(case: Case, objective: str) -> list[str]:
    """The learner's worst idleness ÷ that of the baseline best on the objective, and the baselines that
    dominate the learner (no worse on the objective and on the worst idleness, better on one, by > 0.1 %)."""
    assert case.result is not None
    runs = case.result.strategies
    if LEARNER not in runs:
        return ["-", "-"]
    _, best = versus_best(case, LEARNER, objective)
    own = (runs[LEARNER].mean(objective), runs[LEARNER].mean(WORST))
    ratio = own[1] / runs[best].mean(WORST) if best in runs else math.nan
    better = [n for n, e in runs.items() if n.partition(":")[0] != "qlearning"
              and all(e.mean(f) <= v * 1.001 for f, v in zip((objective, WORST), own, strict=True))
              and any(e.mean(f) < v / 1.001 for f, v in zip((objective, WORST), own, strict=True))]
    return [f"{ratio:.3f}", ", ".join(better) or "none"]


def headline(cases: list[Case]) -> list[str]:
    """Per case: before (``qlearning:colmas``) and after (``qlearning``) ÷ the best baseline, on the objective's
    figure (average, weighted or worst idleness) and on the worst idleness, and the learner's runs that converged."""
    rows = ["| case | best baseline (objective) | before | after | best baseline (worst) | before worst "
            "| after worst | after worst ÷ the objective's best's | dominated by | converged before / after |",
            "|---|---|---:|---:|---|---:|---:|---:|---|---:|"]
    for case in cases:
        if case.result is None:
            rows.append(f"| {case.name} | no run succeeded | | | | | | | | |")
            continue
        cells = [case.name]
        objective = OBJECTIVE_FIGURE.get(case.result.objective, FIGURE)
        for figure in (objective, WORST):
            _, best = versus_best(case, LEARNER, figure)
            cells += [best] + [f"{versus_best(case, n, figure)[0]:.3f}" for n in (BEFORE, LEARNER)]
        cells += _pareto(case, objective)
        done = [case.result.strategies[n].values("converged") if n in case.result.strategies else None
                for n in (BEFORE, LEARNER)]
        cells.append(" / ".join("-" if d is None else f"{int(d.sum())}/{d.size}" for d in done))
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", default=str(ROOT / "out" / "benchmark_report.md"))
    p.add_argument("--seeds", type=int, default=1, help="seeds per strategy (default 1)")
    p.add_argument("--strategies", help=f"comma-separated (default: {BEFORE} and all of {', '.join(STRATEGIES)})")
    p.add_argument("--uavs", default="1,2,4,8", help="team sizes on the benchmark graphs (default 1,2,4,8)")
    p.add_argument("--horizon-scale", type=float, default=1.0, help="multiply every horizon (default 1)")
    p.add_argument("--only", help="run only the cases whose name contains this")
    p.add_argument("--objective", default="average", help="learning.objective of the generated layouts and the classic maps")
    p.add_argument("--learner", choices=("planned", "colmas", "paper"),
                   help="learning.learner of qlearning in every case (default: each case's own)")
    p.add_argument("--seed-base", type=int, default=0, help="seeds are seed-base .. seed-base + seeds - 1")
    p.add_argument("--no-layouts", action="store_true", help="skip the generated layouts")
    p.add_argument("--no-files", action="store_true", help="skip the shipped scenarios and the classic maps")
    p.add_argument("--no-scenarios", action="store_true", help="skip the shipped scenarios")
    p.add_argument("--files-objective", choices=("average", "worst", "weighted"),
                   help="learning.objective of the shipped scenarios (default: each file's own)")
    p.add_argument("--maps", default=str(BENCHMARKS), help=f"folder of the classic maps (default {BENCHMARKS})")
    args = p.parse_args(argv)
    try:
        names = [s.strip() for s in args.strategies.split(",")] if args.strategies else [BEFORE, *STRATEGIES]
        strategies = [_check(n) for n in names]
        team = [int(n) for n in args.uavs.split(",") if n.strip()]
    except (ColmasError, ValueError) as exc:
        print(f"bench_report: {exc}", file=sys.stderr)
        return 2
    seeds = list(range(args.seed_base, args.seed_base + args.seeds))
    cases = [] if args.no_layouts else layout_cases(seeds, args.objective, args.horizon_scale, args.only)
    if not args.no_files:
        if not args.no_scenarios:
            cases += scenario_cases(args.horizon_scale, args.only, args.files_objective)
        cases += graph_cases(team, args.horizon_scale, args.only, Path(args.maps), args.objective)
    t0 = time.perf_counter()
    for case in cases:
        print(f"{case.name} (horizon {case.horizon_s:,.0f} s)", file=sys.stderr)
        run_case(case, strategies, seeds, args.learner)
        if case.result is not None:
            print(f"\n## {case.name}\n{format_table(case.result)}\n")
            print(f"headline row: {headline([case])[-1]}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(cases, strategies, seeds, args.horizon_scale), encoding="utf-8")
    print(f"report written to {out} ({time.perf_counter() - t0:,.0f} s)\n")
    print(f"Headline — before ({BEFORE}) and after ({LEARNER}, default learner) ÷ the best baseline, steady state, "
          "on the objective's idleness and the worst idleness; converged = the learner's runs that converged "
          "within the horizon:")
    for row in headline(cases):
        print(f"  {row}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
