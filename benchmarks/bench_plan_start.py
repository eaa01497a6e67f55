"""How long the planned learner takes to choose its first plan (its start), with and without LKH's remembered tours.

The team planner asks LKH again for tours it has solved before (the same group of targets in another candidate,
objective or kick); :mod:`colmas_app.policies.tsp` remembers LKH's tours by their exact input. For each case this
script builds the engine (the learner's reset: the planner's candidate plans, and on a graph their fly-over
reordering) twice in this process, first with the memo off (``_LKH_MEMO_SIZE = 0``), then on (cleared first; the
planner's memo of one-count searches, ``team_plans._ALONE``, is cleared before each), and prints the wall and CPU
seconds of each, LKH's calls and the ratio. The plans are the same either way (LKH's seed
is fixed): the script checks it.

    python benchmarks/bench_plan_start.py [--maps broughtonx8,DIAG_floor1x8] [--layouts uniform_200x20,mixed]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.engine.space import EngineSettings, Space  # noqa: E402
from colmas_app.policies import team_plans, tsp  # noqa: E402
from colmas_app.policies.plan_learner import PlanLearner  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.policies.team_learner import plan_shape  # noqa: E402


def start(space: Callable[[], Space], settings: EngineSettings) -> tuple[float, float, int, object]:
    """(wall s, CPU s, LKH calls, the first plan's shape) of one engine construction."""
    calls = [0]
    assert tsp._ELKAI is not None
    solve = tsp._ELKAI.solve_problem

    def counted(params: str, problem: str) -> list[int]:
        calls[0] += 1
        return solve(params, problem)

    tsp._ELKAI.solve_problem = counted
    try:
        learner = make_policy("qlearning", settings.learning)
        assert isinstance(learner, PlanLearner)
        built = space()
        t0, c0 = time.perf_counter(), time.process_time()
        Engine(built, learner, settings=settings, seed=0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        tsp._ELKAI.solve_problem = solve
    plans = learner.trials.candidates or [learner.plan]
    return wall, cpu, calls[0], [plan_shape(p, orders=True) for p in plans]


def cases(maps: str, layouts: str) -> list[tuple[str, Callable[[], Space], EngineSettings]]:
    out: list[tuple[str, Callable[[], Space], EngineSettings]] = []
    from colmas_app.graphs.maps import load_map
    from colmas_app.graphs.space import graph_settings, graph_space

    for spec in filter(None, maps.split(",")):
        name, _, n = spec.replace("×", "x").rpartition("x")
        graph = load_map(name)
        out.append((f"{name} ×{n}", lambda g=graph, k=int(n): graph_space(g, k, seed=0), graph_settings(graph)))
    if layouts:
        from layouts import layout

        from colmas_app.terrain import default_terrain
        from colmas_app.world.load import build_world

        terrain = default_terrain()
        for kind in filter(None, layouts.split(",")):
            scenario = layout(kind, 0, horizon_s=100_000.0)
            out.append((f"{kind} layout", lambda s=scenario: build_world(s, terrain, check=False),
                        EngineSettings.from_scenario(scenario)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="broughtonx8,DIAG_floor1x8,cumberlandx4")
    ap.add_argument("--layouts", default="uniform_200x20,mixed")
    args = ap.parse_args(argv)
    print("| case | memo off: wall / CPU [s], LKH calls | memo on | wall ratio | same plans |")
    print("|---|---|---|---:|---|")
    size = tsp._LKH_MEMO_SIZE
    for name, space, settings in cases(args.maps, args.layouts):
        tsp._LKH_MEMO_SIZE = 0
        tsp._LKH_MEMO.clear()
        team_plans._ALONE.clear()  # the planner's own memo of one-count searches starts empty in both runs
        off = start(space, settings)
        tsp._LKH_MEMO_SIZE = size
        tsp._LKH_MEMO.clear()
        team_plans._ALONE.clear()
        on = start(space, settings)
        print(f"| {name} | {off[0]:.2f} / {off[1]:.2f}, {off[2]} | {on[0]:.2f} / {on[1]:.2f}, {on[2]} | "
              f"{off[0] / on[0]:.2f} | {'yes' if off[3] == on[3] else 'NO'} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
