"""The ``colmas`` command: serve, run, validate, compare. Argument handling only; the logic lives elsewhere."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from colmas_app.errors import ColmasError, ScenarioError

__all__ = ["main"]

GRAPH_SUFFIXES = (".xml", ".graph")


def _is_graph(path: str) -> bool:
    return Path(path).suffix.lower() in GRAPH_SUFFIXES


def open_space(path: str | None, *, uavs: int | None, seed: int | None, sim_time_s: float | None) -> Any:
    """A Space for a scenario file or a benchmark graph (``--uavs`` sets the team size of a graph)."""
    if path is not None and _is_graph(path):
        from colmas_app.graphs import load_graph
        from colmas_app.graphs.space import graph_scenario

        if uavs is None:
            uavs = 1
        if uavs < 1:
            raise ColmasError(f"--uavs must be at least 1, got {uavs}")
        return graph_scenario(load_graph(path), uavs, seed=seed or 0,
                              horizon_s=sim_time_s if sim_time_s is not None else None)
    if uavs is not None:
        raise ColmasError("--uavs applies to benchmark graphs (.xml, .graph); a scenario file lists its UAVs")
    from colmas_app.world.load import open_scenario

    _scenario, world = open_scenario(path, seed=seed)  # the seed drives moving targets too
    return world


def cmd_validate(args: argparse.Namespace) -> int:
    from colmas_app.world.load import open_scenario

    scenario, world = open_scenario(args.file)
    t = world.terrain
    print(f"{args.file}: OK — {len(scenario.targets)} targets, {len(scenario.uavs)} UAVs, {len(scenario.zones)} zones, "
          f"{len(scenario.constraints)} constraints, {len(scenario.settings.events)} timed events; terrain "
          f"{t.shape[1]}×{t.shape[0]} cells of {t.cell_m:g} m (EPSG:{t.epsg}), flight altitude {world.altitude_m:.0f} m AMSL")
    return 0


def _progress_bar(quiet: bool) -> Any:
    if quiet or not sys.stderr.isatty():
        return None

    def show(t: float, horizon: float, engine: Any) -> None:
        frac = min(1.0, t / horizon) if horizon else 1.0
        bar = "█" * int(30 * frac) + "·" * (30 - int(30 * frac))
        sys.stderr.write(f"\r{bar} {t:,.0f}/{horizon:,.0f} s  {engine.decisions:,} decisions"
                         f"{'  converged' if engine.converged() else ''}   ")
        sys.stderr.flush()

    return show


def cmd_run(args: argparse.Namespace) -> int:
    from colmas_app.engine.headless import run_headless
    from colmas_app.export.solution import solution_geojson, summary_dict, write_solution
    from colmas_app.policies.registry import make_policy

    out = Path(args.output)
    if out.parent and not out.parent.exists():
        raise ColmasError(f"-o {out}: the folder {out.parent} does not exist; create it or choose another path")
    space = open_space(args.scenario, uavs=args.uavs, seed=args.seed, sim_time_s=args.sim_time)
    settings = space.scenario.settings
    strategy = args.strategy or settings.learning.strategy
    policy = make_policy(strategy, settings.learning, lambda: {t.id: t.priority for t in space.scenario.targets})
    result = run_headless(space, policy, strategy=strategy, sim_time_s=args.sim_time,
                          until_converged=args.until_converged, seed=args.seed,
                          progress=_progress_bar(args.json))
    if not args.json and sys.stderr.isatty():
        sys.stderr.write("\n")
    stable = {u: result.engine.tracker.stable(u) for u in result.engine.space.uavs}
    terrain = getattr(space, "terrain", None)
    sol = solution_geojson(result.engine, terrain, strategy=strategy, plan=result.plan, run_time_s=result.wall_s)
    write_solution(str(out), sol)
    if args.json:
        print(json.dumps({"output": str(out), "strategy": strategy, "converged": result.converged,
                          "sim_time_s": result.engine.time_s, "decisions": result.engine.decisions,
                          "wall_s": round(result.wall_s, 3), "patterns": result.cycles,
                          "online": summary_dict(result.online),
                          "plan": summary_dict(result.plan) if result.plan else None,
                          "converged_by_uav": stable}, indent=1))
        return 3 if args.until_converged and not result.converged else 0
    print(f"strategy {strategy}: {result.engine.decisions:,} decisions over {result.engine.time_s:,.0f} simulated s "
          f"in {result.wall_s:.2f} s wall; converged: {'yes' if result.converged else 'no'} "
          f"({sum(stable.values())} of {len(stable)} UAVs stable: "
          f"{', '.join(u for u, ok in stable.items() if ok) or 'none'})")
    rows = [("UAV", "pattern", "m", "cycle length", "period"), *result.table_rows()]
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
    s = result.online.steady or result.online
    print(f"online (steady state from {s.start_s:,.0f} s): average idleness {s.average_idleness_s:,.1f} s per target "
          f"(global, summed: {s.average_global_idleness_s:,.0f} s), worst {s.worst_idleness_s:,.0f} s")
    if result.plan is not None:
        p = result.plan.steady or result.plan
        print(f"patterns as fixed plans: average idleness {p.average_idleness_s:,.1f} s per target, "
              f"worst {p.worst_idleness_s:,.0f} s")
    print(f"danger-zone crossings {sum(result.engine.danger_crossings.values())}, "
          f"distance flown {sum(result.engine.flown_m().values()) / 1000:,.1f} km; solution written to {out}")
    if args.until_converged and not result.converged:
        print(f"not converged by {result.engine.time_s:,.0f} simulated s (exit 3)", file=sys.stderr)
        return 3
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from colmas_app.evaluation.compare import compare, format_table, plot, to_csv, to_json
    from colmas_app.policies.registry import STRATEGIES, check_strategy

    names = [s.strip() for s in args.strategies.split(",")] if args.strategies else list(STRATEGIES)
    for n in names:
        check_strategy(n)
    if args.seeds < 1:
        raise ColmasError(f"--seeds must be at least 1, got {args.seeds}")
    probe = open_space(args.scenario, uavs=args.uavs, seed=0, sim_time_s=args.sim_time)
    horizon = args.sim_time or probe.scenario.settings.simulation.horizon_s

    def factory() -> Any:
        return open_space(args.scenario, uavs=args.uavs, seed=0, sim_time_s=args.sim_time)

    result = compare(factory, names, seeds=list(range(args.seeds)), horizon_s=horizon,
                     warmup_fraction=probe.scenario.settings.simulation.warmup_fraction)
    if args.plot:
        plot(result, args.plot)
    if args.csv:
        print(to_csv(result))
    elif args.json:
        print(json.dumps(to_json(result), indent=1))
    else:
        print(format_table(result))
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from colmas_app.viewer.app import serve_forever

    serve_forever(args.scenario, host=args.host, port=args.port)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colmas", description="COLMAS Studio: multi-UAV patrol planning over real terrain")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("serve", help="start the browser editor and live viewer (viser)")
    s.add_argument("scenario", nargs="?", help="scenario GeoJSON (default: the embedded default scenario)")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; the editor has no authentication)")
    s.add_argument("--port", type=int, default=8080)
    s.set_defaults(func=cmd_serve)

    v = sub.add_parser("validate", help="check a scenario and report every problem (exit 2 when any)")
    v.add_argument("file")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("run", help="learn headless and write the solution GeoJSON")
    r.add_argument("scenario", help="scenario GeoJSON, SimPatrol .xml or patrolling_sim .graph")
    r.add_argument("-o", "--output", required=True, help="solution GeoJSON to write")
    r.add_argument("--seed", type=int)
    r.add_argument("--until-converged", action="store_true",
                   help="stop once every UAV's pattern is stable; --sim-time (or the horizon) is the cap, "
                        "and reaching it unconverged exits 3")
    r.add_argument("--sim-time", type=float, help="simulated seconds to run (default: the scenario's horizon)")
    r.add_argument("--strategy", help="the scenario's learning.strategy by default; teams, qlearning, or a baseline: cyclic, partition, ...")
    r.add_argument("--uavs", type=int, help="team size on a benchmark graph")
    r.add_argument("--json", action="store_true", help="print a JSON summary instead of the table")
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("compare", help="compare strategies on a scenario or benchmark map")
    c.add_argument("scenario")
    c.add_argument("--strategies", help="comma-separated names (default: all)")
    c.add_argument("--uavs", type=int)
    c.add_argument("--seeds", type=int, default=1)
    c.add_argument("--sim-time", type=float)
    c.add_argument("--json", action="store_true")
    c.add_argument("--csv", action="store_true")
    c.add_argument("--plot", help="PNG of average idleness over time per strategy")
    c.set_defaults(func=cmd_compare)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        print(exc.report(), file=sys.stderr)
        return 2
    except ColmasError as exc:
        print(f"colmas: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
