"""The measured trade-off between average and worst idleness: every plan the planner can give, flown.

``bench_report``'s headline asks the learner for an average idleness ≤ 1.00 × the best baseline's *and* a worst
idleness ≤ 1.10 × the best worst of any baseline. Where the baseline best on average and the baseline best on
the worst are different plans, that asks for a plan better than both at once. This script looks for one: it
flies the whole family of team plans the planner gives (both objectives, every group count from one shared tour
to one tour each, and on a classic map each tour also reordered for its fly-overs under either objective,
:func:`~colmas_app.policies.flyover.polish_plan`), each to the case's horizon as ``teams`` flies a plan, plus the
learner (``qlearning``) and the plan baselines (:data:`STRATEGIES`), and prints

* every flown plan's steady average and worst idleness, the Pareto-optimal ones marked ``*``;
* the two bounds (the best average of the baselines flown here, 1.10 × the best worst) and how many plans meet
  both (``both: none`` says that no plan of the family does: the two demands conflict on that case).

    python benchmarks/plan_front.py [--maps 1r5x8,map_islandsx8] [--map-dir DIR] [--layouts wall] [--seeds 1]
                                    [--out FILE.md]

A map is ``NAME×UAVS`` (``x`` works too), NAME a file stem in a subfolder of ``--map-dir`` (default
``colmas_app/data/maps``; ``benchmarks/random_maps.py DIR`` writes maps never seen there); a layout is a kind of
:mod:`layouts` (one layout per seed). One run per plan and seed; the runs are deterministic under the seed.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402

from colmas_app.engine.space import EngineSettings, Space  # noqa: E402
from colmas_app.experiments.headless import run_headless  # noqa: E402
from colmas_app.policies.base import PatrolContext  # noqa: E402
from colmas_app.policies.flyover import polish_plan  # noqa: E402
from colmas_app.policies.plan_learner import PlanLearner  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.policies.team_learner import plan_shape  # noqa: E402
from colmas_app.policies.team_plans import TeamPlan  # noqa: E402

__all__ = ["Flown", "family", "front", "main"]

MAPS = ROOT / "colmas_app" / "data" / "maps"
WORST_BOUND = 1.10
"""The headline's bound on the worst idleness, as a multiple of the best baseline's worst."""
STRATEGIES = ("qlearning", "teams", "teams_learned", "partition_time", "partition", "cyclic_paced", "cyclic")
"""Flown beside the plans: the learner and every plan baseline (the best on average or on the worst in every case of
``bench_report`` is one of them; ``reactive``, ``nearest``, ``hpcc`` and ``random`` never are)."""


@dataclass(frozen=True)
class Flown:
    """One plan or strategy flown on one seed: what it is, its steady average and worst idleness [s]."""

    label: str
    average_s: float
    worst_s: float


class _Capture(PlanLearner):
    """The planned learner that records the context it plans in (to ask the planner for the family there)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.ctx: PatrolContext | None = None

    def _plan(self, ctx: PatrolContext, *, keep: bool) -> None:
        if self.ctx is None:
            self.ctx = ctx
        super()._plan(ctx, keep=keep)


def family(space: Callable[[], Space], settings: EngineSettings, seed: int) -> list[tuple[str, TeamPlan]]:
    """The planner's plans for the case: for each objective and group count its best, and on a space with a
    fly-over model that plan reordered under each objective; a plan found twice is kept once (named for both
    objectives when both give it)."""
    probe = _Capture(settings.learning)
    run_headless(space(), probe, strategy="qlearning", settings=settings, seed=seed, evaluate_plan=False,
                 sim_time_s=1.0)
    ctx = probe.ctx
    assert ctx is not None, "the learner did not plan"
    model = probe._flyover_model
    weights = np.ones(len(ctx.target_ids))
    found: dict[Any, tuple[list[str], int, str, TeamPlan]] = {}  # shape → (objectives, group count, how, plan)
    n = max(1, min(len(ctx.uav_ids), len(ctx.target_ids)))
    for objective in ("average", "worst"):
        for k in range(1, n + 1):
            plan = probe._candidates(ctx, keep=False, objective=objective, group_counts=[k])[0]
            variants = [("as planned", plan)]
            if model is not None and model.dist.shape[0] == len(ctx.target_ids):
                variants += [(f"reordered for {o}", polish_plan(plan, model, weights, o)) for o in ("average", "worst")]
            for how, p in variants:
                entry = found.setdefault(plan_shape(p, orders=True), ([], k, how, p))
                if (entry[1], entry[2]) == (k, how) and objective not in entry[0]:
                    entry[0].append(objective)  # both objectives give this plan: flown once, named for both
    out: list[tuple[str, TeamPlan]] = []
    for objectives, k, how, p in found.values():
        sizes = "/".join(str(len(g.uavs)) for g in sorted(p.groups, key=lambda g: -len(g.uavs)))
        out.append((f"{' and '.join(objectives)}'s best of {k} group(s) [{sizes}], {how}", p))
    return out


def _fixed(plan: TeamPlan) -> Callable[[PatrolContext], TeamPlan]:
    """A plan source that always gives ``plan``."""
    return lambda ctx: plan


def fly(space: Callable[[], Space], policy: Any, settings: EngineSettings, seed: int, label: str) -> Flown:
    r = run_headless(space(), policy, strategy="qlearning", settings=settings, seed=seed, evaluate_plan=False)
    s = r.online.steady
    assert s is not None, "the run has no steady window"
    return Flown(label, float(s.average_idleness_s), float(s.worst_idleness_s))


def front(rows: list[Flown]) -> set[str]:
    """Labels of the Pareto-optimal rows (no other row is no worse on both figures and better on one)."""
    return {r.label for r in rows
            if not any((o.average_s <= r.average_s and o.worst_s <= r.worst_s)
                       and (o.average_s < r.average_s or o.worst_s < r.worst_s) for o in rows)}


def run_case(name: str, space: Callable[[], Space], settings: EngineSettings, seed: int) -> list[str]:
    t0 = time.perf_counter()
    rows = [fly(space, make_policy(s, settings.learning), settings, seed, s) for s in STRATEGIES]
    for label, plan in family(space, settings, seed):
        rows.append(fly(space, PlanLearner(settings.learning, plan_source=_fixed(plan), learn=False),
                        settings, seed, label))
    baselines = [r for r in rows if r.label in STRATEGIES and r.label != "qlearning"]
    best_avg = min(r.average_s for r in baselines)
    best_worst = min(r.worst_s for r in baselines)
    bound = WORST_BOUND * best_worst
    both = [r for r in rows if r.average_s <= best_avg * (1 + 5e-4) and r.worst_s <= bound]
    pareto = front(rows)
    lines = [f"### {name}, seed {seed}", "",
             f"bounds: average ≤ {best_avg:.3f} s (the best baseline's), worst ≤ {bound:.2f} s "
             f"({WORST_BOUND:.2f} × {best_worst:.2f} s); plans and strategies meeting both: "
             f"{', '.join(r.label for r in both) or 'none'} ({time.perf_counter() - t0:.0f} s)", "",
             "| | flown | average [s] | worst [s] |", "|---|---|---:|---:|"]
    for r in sorted(rows, key=lambda r: (r.average_s, r.worst_s)):
        lines.append(f"| {'*' if r.label in pareto else ''} | {r.label} | {r.average_s:.3f} | {r.worst_s:.2f} |")
    return [*lines, ""]


def _map_case(spec: str, root: Path = MAPS) -> tuple[str, Callable[[], Space], EngineSettings]:
    from colmas_app.graphs import load_graph
    from colmas_app.graphs.space import graph_settings, graph_space

    stem, sep, n_text = spec.replace("×", "x").rpartition("x")
    paths = sorted(root.glob(f"*/{stem}.*")) if sep else []
    if not paths or not n_text.isdigit():
        raise SystemExit(f"--maps: {spec!r} is not NAME×UAVS with NAME a map under {root} (e.g. 1r5x8)")
    graph = load_graph(paths[0])
    n = int(n_text)
    settings = graph_settings(graph)
    settings = replace(settings, learning=replace(settings.learning, objective="average"))
    return f"{paths[0].parent.name}/{stem} ×{n}", lambda: graph_space(graph, n, seed=0), settings


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="1r5x8,map_islandsx8,cumberlandx8,map_bx8,examplex8")
    ap.add_argument("--map-dir", type=Path, default=MAPS,
                    help="the folder whose subfolders hold the maps (default: the shipped ones; e.g. random_maps.py's)")
    ap.add_argument("--layouts", default="wall", help="kinds of benchmarks/layouts.py, comma-separated ('' for none)")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="also write the tables to this Markdown file")
    args = ap.parse_args(argv)
    lines: list[str] = []

    def emit(block: list[str]) -> None:
        print("\n".join(block), flush=True)
        lines.extend(block)

    for spec in filter(None, args.maps.split(",")):
        name, space, settings = _map_case(spec, args.map_dir)
        for seed in range(args.seeds):
            emit(run_case(name, space, settings, seed))
    if args.layouts:
        from layouts import LAYOUTS, layout

        from colmas_app.terrain import default_terrain
        from colmas_app.world.load import build_world

        terrain = default_terrain()
        for kind in filter(None, args.layouts.split(",")):
            if kind not in LAYOUTS:
                raise SystemExit(f"--layouts: unknown layout {kind!r}; choose from {', '.join(LAYOUTS)}")
            for seed in range(args.seeds):
                scenario = layout(kind, seed, objective="average", horizon_s=100_000.0)
                settings = EngineSettings.for_space(build_world(scenario, terrain, check=False))
                emit(run_case(f"{kind} layout", partial(build_world, scenario, terrain, check=False),
                              settings, seed))
    if args.out is not None:
        args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
