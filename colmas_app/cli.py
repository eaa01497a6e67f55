"""The ``colmas`` command: serve, run, validate, compare, sweep. Argument handling only; the logic lives elsewhere."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from colmas_app.errors import ColmasError, ScenarioError

__all__ = ["main"]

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


def _check_run_options(args: argparse.Namespace) -> None:
    """``--seed`` and ``--sim-time`` in the ranges of the settings they override."""
    from colmas_app.scenario.validation import SETTING_RANGES, range_problem

    for value, option, key in ((args.seed, "--seed", "simulation.seed"), (args.sim_time, "--sim-time", "simulation.horizon_s")):
        bad = None if value is None else range_problem(value, SETTING_RANGES[key], option, "")
        if bad is not None:
            raise ColmasError(f"{option}: {bad.message}")


def _inputs(space: Any, scenario_path: str) -> list[str]:
    """The files a run reads: the scenario and its DEM."""
    files = [scenario_path]
    if space.scenario is None:  # a benchmark graph
        return files
    dem = space.scenario.settings.terrain.dem
    base = space.scenario.base_dir
    if dem is not None:
        files.append(str(Path(base) / dem) if base and not Path(dem).is_absolute() else dem)
    return files


def cmd_run(args: argparse.Namespace) -> int:
    from colmas_app.experiments.headless import run_headless
    from colmas_app.experiments.spaces import open_space
    from colmas_app.export.solution import solution_geojson, summary_dict, write_solution
    from colmas_app.policies.registry import check_strategy, make_policy
    from colmas_app.scenario.atomic import check_output_path

    _check_run_options(args)
    check_output_path(args.output, inputs=[args.scenario])  # before any work: a bad path costs nothing
    for flag, value in (("--plan", args.plan), ("--kml", args.kml)):
        if value and not Path(value).parent.exists():
            raise ColmasError(f"{flag} {value}: the folder {Path(value).parent} does not exist; create it or choose "
                              "another path")
    space, settings, terrain = open_space(args.scenario, uavs=args.uavs, seed=args.seed, sim_time_s=args.sim_time)
    out = check_output_path(args.output, inputs=_inputs(space, args.scenario))
    if (args.plan or args.kml) and terrain is None:
        raise ColmasError("--plan/--kml need a geographic scenario (GeoJSON on a terrain), not a benchmark graph")
    strategy = check_strategy(args.strategy or settings.learning.strategy)
    policy = make_policy(strategy, settings.learning)
    result = run_headless(space, policy, strategy=strategy, settings=settings, sim_time_s=args.sim_time,
                          until_converged=args.until_converged, seed=args.seed,
                          progress=_progress_bar(args.json))
    if not args.json and sys.stderr.isatty():
        sys.stderr.write("\n")
    stable = {u: result.engine.tracker.stable(u) for u in result.engine.space.uavs}
    sol = solution_geojson(result.engine, terrain, strategy=strategy, plan=result.plan, run_time_s=result.wall_s)
    write_solution(args.output, sol)
    if terrain is not None and (args.plan or args.kml):
        from colmas_app.export.kml import solution_kml, write_kml
        from colmas_app.export.plan import mission_plans, write_plans

        if args.plan:
            written = write_plans(args.plan, mission_plans(result.engine, terrain))
            print(f"{len(written)} QGroundControl plan(s) written to {args.plan}", file=sys.stderr)
        if args.kml:
            write_kml(args.kml, solution_kml(result.engine, terrain, name=settings.name or "COLMAS patrol"))
            print(f"KML written to {args.kml}", file=sys.stderr)
    if args.json:
        print(json.dumps({"output": str(args.output), "strategy": strategy, "converged": result.converged,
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
          f"distance flown {sum(result.engine.flown_m().values()) / 1000:,.1f} km; solution written to {args.output}"
          + (f" (through the link to {out})" if Path(args.output).is_symlink() else ""))
    if args.until_converged and not result.converged:
        print(f"not converged by {result.engine.time_s:,.0f} simulated s (exit 3)", file=sys.stderr)
        return 3
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from colmas_app.experiments.compare import compare, format_table, plot, to_csv, to_json
    from colmas_app.experiments.spaces import open_space
    from colmas_app.policies.registry import STRATEGIES, check_strategy

    names = [s.strip() for s in args.strategies.split(",")] if args.strategies else list(STRATEGIES)
    for n in names:
        check_strategy(n)
    if args.seeds < 1:
        raise ColmasError(f"--seeds must be at least 1, got {args.seeds}")
    space, settings, _terrain = open_space(args.scenario, uavs=args.uavs, seed=0, sim_time_s=args.sim_time)
    horizon = args.sim_time or settings.horizon_s
    result = compare(lambda: space, names, seeds=list(range(args.seeds)), horizon_s=horizon, settings=settings)
    if args.plot:
        plot(result, args.plot)
    if args.csv:
        print(to_csv(result))
    elif args.json:
        print(json.dumps(to_json(result), indent=1))
    else:
        print(format_table(result))
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.study == "report":
        from colmas_app.experiments.sweep_report import write_report

        if args.results is None:
            raise ColmasError("colmas sweep report RESULTS: name the results folder of a study")
        report, plots = write_report(args.results, out=args.out)
        print(f"report written to {report} with {len(plots)} plot(s)")
        return 0
    if args.results is not None:
        raise ColmasError(f"unexpected {args.results!r}: run `colmas sweep STUDY.toml [--out RESULTS]` "
                          "or `colmas sweep report RESULTS`")
    from colmas_app.experiments.study import read_study
    from colmas_app.experiments.sweep import run_study, scheduler_address

    study = read_study(args.study)
    out = Path(args.out) if args.out else Path(args.study).with_name(f"{Path(args.study).stem}_results")
    where = scheduler_address(args.scheduler) or (
        "serially in this process" if args.workers == 0 else f"a local cluster of {args.workers or 'all'} workers")
    print(f"study {study.name!r}: {len(study.cells)} cells on {where}; results in {out}", file=sys.stderr)
    summary = run_study(study, out, scheduler=args.scheduler, workers=args.workers,
                        progress=not args.quiet and sys.stderr.isatty())
    print(f"{summary.cells} cells: {summary.skipped} already done, {summary.ok} ran ok, {summary.failed} failed "
          f"in {summary.wall_s:.1f} s; results in {summary.results}/results.csv and {summary.results}/parquet")
    return 0


def _writable(path: str, flag: str) -> Path:
    out = Path(path)
    if out.parent and not out.parent.exists():
        raise ColmasError(f"{flag} {out}: the folder {out.parent} does not exist; create it or choose another path")
    return out


def cmd_preferences(args: argparse.Namespace) -> int:
    """``colmas preferences learn`` / ``apply``: weights from an expert solution, plans under weights."""
    from colmas_app.preferences.candidates import PreferenceContext
    from colmas_app.preferences.expert import read_expert, solution_document
    from colmas_app.preferences.workflow import (
        features_dict,
        features_table,
        learn_into_scenario,
        plan_side_by_side,
        weights_text,
    )
    from colmas_app.scenario.geojson_io import write_json_atomic, write_scenario
    from colmas_app.world.load import open_scenario

    out = _writable(args.output, "-o") if args.output else None
    scenario, world = open_scenario(args.scenario, seed=args.seed)
    ctx = PreferenceContext(world)
    report: dict[str, Any] = {}
    if args.action == "learn":
        if out is None:
            raise ColmasError("preferences learn needs -o SCENARIO_WITH_WEIGHTS (the scenario to write)")
        expert = read_expert(args.expert, world)
        learned, result = learn_into_scenario(scenario, ctx, expert, method=args.method,
                                              learner_time_s=args.learner_time, seed=args.seed or 0)
        write_scenario(learned, out)
        report = {"output": str(out), "weights": dict(zip(result.expert.features.as_dict(), result.weights.tolist(),
                                                             strict=True)),
                  "preferences": vars(learned.settings.preferences), "margin": result.margin,
                  "candidates": len(result.candidates), "iterations": result.iterations,
                  "wall_s": round(result.wall_s, 3), "cpu_s": round(result.cpu_s, 3),
                  "expert_source": expert.source, "rounds": result.history}
        text = [f"learned from {args.expert} ({', '.join(f'{u}: {s}' for u, s in expert.source.items())}) against "
                f"{len(result.candidates)} alternatives in {result.wall_s:.1f} s ({args.method}, "
                f"{result.iterations} planner round(s)); margin {result.margin:+.4f} (≥ 0: the expert is optimal "
                "among them)", "weights (sum 1):", weights_text(result.weights),
                f"scenario with colmas.preferences written to {out}"]
        prefs = learned.settings.preferences
    else:
        prefs = scenario.settings.preferences
        text = []
        if args.weights_from:
            from colmas_app.scenario.geojson_io import read_scenario

            prefs = read_scenario(args.weights_from).settings.preferences
            text.append(f"weights of {args.weights_from} applied to {args.scenario}")
    mine, default = plan_side_by_side(ctx, prefs, seed=args.seed or 0)
    report.update({"planned": features_dict(mine.features), "default": features_dict(default.features),
                   "cycles": {u: list(c) for u, c in mine.cycles.items()}})
    if args.action == "apply" and out is not None:
        write_json_atomic(out, solution_document(ctx.table, mine.cycles,
                                                 meta={"preferences": vars(prefs), "features": report["planned"]}))
        text.append(f"solution under these weights written to {out}")
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    for line in text:
        print(line)
    print(f"\n{scenario.settings.name or args.scenario}: planned under these weights vs the default weights")
    print(features_table([mine, default]))
    for u, c in mine.cycles.items():
        print(f"  {u}: {' → '.join(c) if c else '-'}")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from colmas_app.viewer.app import serve_forever
    from colmas_app.viewer.autosave import Autosaver

    if not 0 <= args.port <= 65535:
        raise ColmasError(f"--port {args.port}: a port is 1-65535 (0 = any free port)")
    autosave = None if args.no_autosave else Autosaver(args.autosave_dir)
    serve_forever(args.scenario, host=args.host, port=args.port, require_token=args.token,
                  autosave=autosave, restore=args.restore)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colmas", description="COLMAS Studio: multi-UAV patrol planning over real terrain")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("serve", help="start the browser editor and live viewer (viser)")
    s.add_argument("scenario", nargs="?", help="scenario GeoJSON (default: the embedded default scenario)")
    s.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1); beyond loopback an access token is required")
    s.add_argument("--port", type=int, default=8080, help="port (default 8080; a busy port is an error; 0 = any free)")
    s.add_argument("--token", action="store_true", help="require the access token on loopback too")
    s.add_argument("--autosave-dir", help="folder for autosaves (default $COLMAS_AUTOSAVE_DIR, "
                                          "else $XDG_STATE_HOME/colmas/autosave or ~/.local/state/colmas/autosave)")
    s.add_argument("--no-autosave", action="store_true", help="do not autosave edits")
    s.add_argument("--restore", action="store_true", help="open the session a crashed server autosaved")
    s.set_defaults(func=cmd_serve)

    v = sub.add_parser("validate", help="check a scenario and report every problem (exit 2 when any)")
    v.add_argument("file")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("run", help="learn headless and write the solution GeoJSON")
    r.add_argument("scenario", help="scenario GeoJSON, SimPatrol .xml, patrolling_sim .graph or a classic map name")
    r.add_argument("-o", "--output", required=True, help="solution GeoJSON to write")
    r.add_argument("--seed", type=int)
    r.add_argument("--until-converged", action="store_true",
                   help="stop once every UAV's pattern is stable; --sim-time (or the horizon) is the cap, "
                        "and reaching it unconverged exits 3")
    r.add_argument("--sim-time", type=float, help="simulated seconds to run (default: the scenario's horizon)")
    r.add_argument("--strategy", help="the scenario's learning.strategy by default; teams, qlearning, or a baseline: cyclic, partition, ...")
    r.add_argument("--uavs", type=int, help="team size on a benchmark graph")
    r.add_argument("--json", action="store_true", help="print a JSON summary instead of the table")
    r.add_argument("--plan", metavar="DIR", help="also write one QGroundControl .plan mission per UAV into DIR")
    r.add_argument("--kml", metavar="FILE", help="also write the patterns, targets and UAV starts as KML")
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("compare", help="compare strategies on a scenario or benchmark map")
    c.add_argument("scenario", help="scenario GeoJSON, benchmark graph file or classic map name (map_a, ...)")
    c.add_argument("--strategies", help="comma-separated names (default: all)")
    c.add_argument("--uavs", type=int)
    c.add_argument("--seeds", type=int, default=1)
    c.add_argument("--sim-time", type=float)
    c.add_argument("--json", action="store_true")
    c.add_argument("--csv", action="store_true")
    c.add_argument("--plot", help="PNG of average idleness over time per strategy")
    c.set_defaults(func=cmd_compare)

    w = sub.add_parser("sweep", help="run a study (scenarios x strategies x team sizes x parameters x seeds) "
                                     "on dask; `colmas sweep report RESULTS` tabulates and plots it")
    w.add_argument("study", help="study TOML (see docs/sweep.md), or `report`")
    w.add_argument("results", nargs="?", help="with `report`: the results folder")
    w.add_argument("--out", help="results folder (default STUDY_results beside the study); with report: "
                                 "where report.md and plots/ go (default the results folder)")
    w.add_argument("--scheduler", help="an existing dask cluster, tcp://HOST:PORT (default: "
                                       "$DASK_SCHEDULER_ADDRESS, else a local cluster)")
    w.add_argument("--workers", type=int, help="local cluster size (default: all cores); 0 = serial, no dask")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_sweep)

    pr = sub.add_parser("preferences", help="learn objective weights from an expert solution, plan under them")
    act = pr.add_subparsers(dest="action", required=True)
    le = act.add_parser("learn", help="recover weights under which EXPERT is optimal; write the scenario with them")
    le.add_argument("scenario")
    le.add_argument("expert", help="solution GeoJSON: one pattern LineString per UAV (colmas run output, QGIS-edited)")
    le.add_argument("-o", "--output", required=True, help="scenario GeoJSON to write, with colmas.preferences")
    le.add_argument("--method", choices=("mmp", "maxmargin"), default="mmp")
    le.add_argument("--learner-time", type=float, help="also run the Q-learner this many simulated seconds "
                    "(or until it converges) and add its patterns to the alternatives")
    ap = act.add_parser("apply", help="plan under the scenario's weights, side by side with the default weights")
    ap.add_argument("scenario")
    ap.add_argument("-o", "--output", help="solution GeoJSON to write")
    ap.add_argument("--weights-from", help="take colmas.preferences from this scenario (transfer to SCENARIO)")
    for q in (le, ap):
        q.add_argument("--seed", type=int)
        q.add_argument("--json", action="store_true")
        q.set_defaults(func=cmd_preferences)
    return p


@contextmanager
def _sigterm_exits() -> Iterator[None]:
    """SIGTERM raises SystemExit(143) while a command runs, so every ``finally`` (temporary files) runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with _sigterm_exits():
            return int(args.func(args))
    except ScenarioError as exc:
        print(exc.report(), file=sys.stderr)
        return 2
    except ColmasError as exc:
        print(f"colmas: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("colmas: interrupted; nothing was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
