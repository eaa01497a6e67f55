"""Tours judged with their fly-over visits (:mod:`colmas_app.policies.flyover`), and the learner flying them."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from colmas_app.engine.space import EngineSettings
from colmas_app.graphs.graph import PatrolGraph, build_graph
from colmas_app.policies.flyover import FlyoverModel, polish_plan, tour_value
from colmas_app.policies.team_learner import MEASURED_TIE, best_measured
from colmas_app.policies.team_plans import Group, TeamPlan, group_length_m
from tests.policies.test_plan_learner import fly_graph

# 7 nodes, a tree and one extra edge (lengths in graph units): the shortest closed tour is 19 long, but its
# legs pass the nodes at uneven times; a tour 20 long passes them better
EDGES = (("0", "1", 3.0), ("1", "2", 1.0), ("1", "3", 2.0), ("2", "4", 3.0), ("0", "5", 2.0), ("3", "6", 1.0),
         ("2", "5", 1.0))
SHORTEST = (0, 1, 3, 6, 2, 4, 5)


def _graph() -> PatrolGraph:
    return build_graph("seven", tuple(str(i) for i in range(7)), EDGES)


def _model() -> FlyoverModel:
    g = _graph()
    return FlyoverModel(np.asarray(g.distance_matrix()), g.predecessors())


def test_the_value_counts_every_node_a_leg_passes() -> None:
    # the shortest tour 0-1-3-6-2-4-5 walks 0 →1 →3 →6 →3 →1 →2 →4 →2 →5 →0 (19 long): node 1 is passed at
    # 3 and 9, node 2 at 10 and 16, node 3 at 5 and 7, nodes 0, 4, 5, 6 once, so over one lap
    # Σ g² = 4 · 19² + (6² + 13²) + (6² + 13²) + (2² + 17²) = 1444 + 205 + 205 + 293 = 2147, ÷ (2 · 19) = 56.5
    # node-seconds per second; the closed form's 7 · 19 / 2 = 66.5 counts no fly-over
    model = _model()
    value, worst = tour_value(model, SHORTEST, 1, np.ones(7), "average")
    assert value == pytest.approx(56.5) and worst == pytest.approx(19.0)
    assert group_length_m(model.dist, SHORTEST) == pytest.approx(19.0)
    # two UAVs half a lap apart: every gap is cut at 9.5
    assert tour_value(model, SHORTEST, 2, np.ones(7), "worst")[0] == pytest.approx(9.5)


SCRAMBLED = (0, 4, 6, 5, 3, 2, 1)  # 29 long: 65.6 node-s/s


@pytest.mark.parametrize("uavs", [1, 2])
@pytest.mark.parametrize("objective", ["average", "worst"])
@pytest.mark.parametrize("start", [SHORTEST, SCRAMBLED])
def test_the_polished_tour_is_the_best_of_all_orders(uavs: int, objective: str, start: tuple[int, ...]) -> None:
    # the oracle: every one of the 6! orders from node 0 (one UAV, average: 54.2 at a tour 20 long; worst: 19)
    model = _model()
    w = np.ones(7)
    best = min(tour_value(model, (0, *p), uavs, w, objective) for p in itertools.permutations(range(1, 7)))
    team = tuple(f"u{k}" for k in range(uavs))
    polished = polish_plan(TeamPlan((Group(start, team, group_length_m(model.dist, start), 1.0),)), model, w,
                           objective).groups[0]
    assert tour_value(model, polished.order, uavs, w, objective) == pytest.approx(best)
    assert sorted(polished.order) == list(range(7)) and polished.uavs == team
    assert polished.length_m == pytest.approx(group_length_m(model.dist, polished.order))
    if (uavs, objective, start) == (1, "average", SHORTEST):  # longer than the shortest tour, and better
        assert best[0] == pytest.approx(54.2) and polished.length_m == pytest.approx(20.0)


def test_the_search_stops_at_its_budget_and_leaves_what_it_cannot_judge() -> None:
    model = _model()
    w = np.ones(7)
    plan = TeamPlan((Group(SCRAMBLED, ("u",), 29.0, 1.0), Group((0, 1, 2), ("v",), 6.0, 1.0)))
    same = polish_plan(plan, model, w, "average", budget=1)  # one evaluation: the start's own
    assert same.groups == plan.groups
    moved = polish_plan(plan, model, w, "average")
    assert moved.groups[0].order != SCRAMBLED and moved.groups[1] is plan.groups[1]  # 3 stops: left as it is
    # two components (a graph the loader refuses, as scipy's closure gives it): no path from 1 to 2, so no value,
    # and no walk along the missing predecessors (-9999)
    inf, none = np.inf, -9999
    apart = FlyoverModel(np.array([[0, 1, inf, inf], [1, 0, inf, inf], [inf, inf, 0, 1], [inf, inf, 1, 0]]),
                         np.array([[none, 0, none, none], [1, none, none, none], [none, none, none, 2],
                                   [none, none, 3, none]], dtype=np.int32))
    assert tour_value(apart, [0, 1, 2, 3], 1, np.ones(4), "average") == (np.inf, np.inf)


def test_an_unknown_objective_is_refused() -> None:
    with pytest.raises(ValueError, match="objective must be one of"):
        tour_value(_model(), SHORTEST, 1, np.ones(7), "median")


def test_the_planned_learner_flies_the_polished_tour_at_the_value_it_was_judged() -> None:
    # one UAV: the candidates are the polished tour and the closed form's (the shortest) as it was; the trials
    # fly both and keep the polished one, and the steady average idleness flown equals the model's value ÷ 7
    # (the model is exact for one UAV), below the shortest tour's, which the prior alone flies
    model = _model()
    prior, prior_avg = fly_graph(_graph(), 1, learn=False)
    learned, avg = fly_graph(_graph(), 1, learn=True)
    w = np.ones(7)
    assert prior_avg == pytest.approx(tour_value(model, prior.plan.groups[0].order, 1, w, "average")[0] / 7, rel=0.005)
    trials = learned.trials
    assert [len(c.groups) for c in trials.candidates] == [1, 1] and trials.best == 1
    assert learned.plan is trials.candidates[1]
    assert trials.candidates[0].groups[0].order == prior.plan.groups[0].order
    assert avg == pytest.approx(tour_value(model, learned.plan.groups[0].order, 1, w, "average")[0] / 7, rel=0.005)
    assert avg < 0.97 * prior_avg


def test_trials_within_a_tenth_of_a_percent_are_decided_by_the_worst_gap() -> None:
    # measured averages 5.000, 4.998, 5.200 s with worst gaps 10, 12, 9 s: without a tie the lowest average wins;
    # with the planned learner's tie (0.1 %) 5.000 is tied with 4.998, and its worst gap of 10 s beats 12 s (5.200
    # is 4 % off, not tied, whatever its worst gap)
    assert best_measured([5.000, 4.998, 5.200], [10.0, 12.0, 9.0], 0.0) == 1
    assert best_measured([5.000, 4.998, 5.200], [10.0, 12.0, 9.0], MEASURED_TIE) == 0
    assert best_measured([5.0, 5.0], [10.0, 10.0], MEASURED_TIE) == 0  # a full tie: the earlier trial


def test_the_modules_examples_hold() -> None:
    import doctest

    from colmas_app.policies import flyover, team_learner

    for module in (flyover, team_learner):
        result = doctest.testmod(module)
        assert result.attempted >= 3 and result.failed == 0


def test_the_gap_each_stop_closes_counts_the_walks_own_passes() -> None:
    # the shortest tour's walk above: stop 1 is reached at 1 (as the leg 0 → 1 ends, t = 3) and passed at 9; the
    # arrival at 3 closes the gap from 9 a lap before: 19 − 9 + 3 = 13. Stop 3 is reached at 5 and passed at 7:
    # 19 − 7 + 5 = 17. Stop 2 reached at 10, passed at 16: 19 − 16 + 10 = 13. The others are visited once: 19
    from colmas_app.policies.flyover import stop_gaps

    gaps = stop_gaps(_model(), SHORTEST, 1)
    assert gaps == pytest.approx({0: 19.0, 1: 13.0, 3: 17.0, 6: 19.0, 2: 13.0, 4: 19.0, 5: 19.0})
    # two UAVs half a lap (9.5) apart: stop 1 visited at 3 and 9 mod 9.5, arrival at 3 closes 3 + 9.5 − 9 = 3.5
    assert stop_gaps(_model(), SHORTEST, 2)[1] == pytest.approx(3.5)


def test_one_uav_whose_walk_passes_its_stops_settles_after_its_trials(tmp_path: Path) -> None:
    # random_maps' four far clusters (seed 2026), one UAV: its tour passes over stops on the way to them, so it found
    # them fresher than its period and the plan's prior vanished there: exploration chose between the stop and
    # skipping it every lap, and the pattern never held (converged in 1 of 3 seeds). Measured against what the walk
    # itself leaves there, the prior holds: no skip once the trials are over, converged
    from colmas_app.experiments.headless import run_headless
    from colmas_app.graphs.space import graph_space
    from colmas_app.policies.plan_learner import PlanLearner

    graph, settings = _random_map(tmp_path, "rand_clusters36", 2026)
    learner = PlanLearner(settings.learning)
    run = run_headless(graph_space(graph, 1, seed=0), learner, strategy="qlearning", settings=settings, seed=2,
                       evaluate_plan=False)
    assert not learner.trials.running and len(learner.trials.measured) >= 2
    assert [t for t in learner.skips_s if t > learner.trials.end_s] == []
    assert run.engine.converged()


def _random_map(tmp_path: Path, kind: str, seed: int) -> tuple[PatrolGraph, EngineSettings]:
    """One of ``benchmarks/random_maps.py``'s maps, written and loaded, with its graph settings."""
    from colmas_app.graphs import load_graph
    from colmas_app.graphs.space import graph_settings
    from tests.benchmark_modules import benchmark_module

    random_maps = benchmark_module("random_maps")
    path = tmp_path / f"{kind}.graph"
    random_maps.write_graph(path, *random_maps.random_map(kind, seed))
    graph = load_graph(path)
    return graph, graph_settings(graph)


def _steady(graph: PatrolGraph, n: int, settings: EngineSettings, policy: object, strategy: str,
            seed: int) -> tuple[float, float]:
    """A whole run of ``n`` agents on ``graph`` (start nodes drawn at seed 0, as bench_report's): steady average and
    worst idleness."""
    from colmas_app.experiments.headless import run_headless
    from colmas_app.graphs.space import graph_space

    run = run_headless(graph_space(graph, n, seed=0), policy, strategy=strategy, settings=settings, seed=seed,
                       evaluate_plan=False)
    s = run.engine.ledger.summary(run.engine.time_s, steady_from_s=0.5 * run.engine.time_s).steady
    assert s is not None
    return s.average_idleness_s, s.worst_idleness_s


def test_the_trials_keep_no_plan_whose_worst_gap_grows_past_the_slack_over_the_planned_plans(tmp_path: Path) -> None:
    # random_maps' geometric graph of 40 nodes at seed 2027 (a map the project had not seen), two UAVs: a
    # fly-over-polished tour measured 827.5 s on average in its trial against the planner's best's 871.5 s (as planned),
    # with a worst gap of 2 215 s against 1 965 s (1.127 ×), and was kept. Now a trial is kept only within WORST_SLACK (10 %) of the
    # worst gap of the best measured planned plan: the learner flies that plan's average and worst gap, as `teams` does
    from colmas_app.policies.plan_learner import PlanLearner
    from colmas_app.policies.team_learner import WORST_SLACK
    from colmas_app.policies.team_policy import TeamPolicy

    graph, settings = _random_map(tmp_path, "rand_geo40", 2027)
    learner = PlanLearner(settings.learning)
    avg, worst = _steady(graph, 2, settings, learner, "qlearning", 0)
    teams_avg, teams_worst = _steady(graph, 2, settings, TeamPolicy(settings.learning.objective), "teams", 0)
    trials = learner.trials
    ref = trials.reference
    assert ref >= 0 and not trials.running
    # the guard is what decided: a trial better on average by > 3 % had a worst gap past the slack
    assert any(m < 0.97 * trials.measured[ref] and w > (1.0 + WORST_SLACK) * trials.tie_break[ref]
               for m, w in zip(trials.measured, trials.tie_break, strict=True))
    assert trials.tie_break[trials.best] <= (1.0 + WORST_SLACK) * trials.tie_break[ref]
    assert worst <= (1.0 + WORST_SLACK) * teams_worst
    assert avg <= 1.001 * teams_avg


def test_the_worst_gap_slack_bounds_average_and_weighted_trials_only() -> None:
    # three trials measured; the references are the first two (the planned plans), and the better measured of them
    # (the second, 100 s on average) bounds the worst gap at 1.1 × its 200 s = 220 s
    from colmas_app.policies.team_learner import PlanTrials

    plans = [TeamPlan((Group((k,), ("u",), 1.0, 1.0),)) for k in range(3)]
    for objective, expected in (("average", [True, True, False]), ("weighted", [True, True, False]), ("worst", [])):
        trials = PlanTrials(objective, dict, worst_slack=0.10)
        trials.candidates, trials.references = plans, [0, 1]
        trials.measured, trials.tie_break = [104.0, 100.0, 95.0], [150.0, 200.0, 221.0]
        assert trials.reference == 1
        assert trials._allowed() == expected
    # the first reference within REFERENCE_TIE (0.5 %) of the second on average: tied, and its shorter worst gap bounds
    # (1.1 × 150 s = 165 s), so the second reference itself is no longer kept (example ×4, seeds 3-5)
    tied = PlanTrials("average", dict, worst_slack=0.10)
    tied.candidates, tied.references = plans, [0, 1]
    tied.measured, tied.tie_break = [100.3, 100.0, 95.0], [150.0, 200.0, 160.0]
    assert tied.reference == 1 and tied._allowed() == [True, False, True]
    unbounded = PlanTrials("average", dict)
    unbounded.candidates, unbounded.references = plans[:2], [0]
    unbounded.measured, unbounded.tie_break = [100.0, 90.0], [100.0, 300.0]
    assert unbounded._allowed() == []
    unbounded.measured = [100.0]  # a trial still to measure: no reference yet
    assert unbounded.reference == -1


def test_references_tied_on_the_objective_bound_the_worst_gap_by_the_shorter_of_theirs() -> None:
    # example (patrolling_sim), 4 agents, seed 3: the tour each measured 31.11 s in its trial against the shared tour's
    # 31.19 s (they fly 31.20 and 31.19 s), so it bounded alone, at 1.1 × its 90.9 s. The trials kept a plan flying
    # 30.80 s / 90.9 s, 1.295 × the worst gap of `cyclic_paced` (31.19 s / 70.2 s), the best baseline on average. Tied
    # within REFERENCE_TIE, the shared tour's 70.2 s bounds, and the learner flies it
    from colmas_app.graphs import load_graph
    from colmas_app.graphs.space import graph_settings
    from colmas_app.policies.plan_learner import PlanLearner
    from colmas_app.policies.team_learner import REFERENCE_TIE, WORST_SLACK
    from colmas_app.policies.team_policy import TeamPolicy

    graph = load_graph(Path(__file__).resolve().parents[2] / "colmas_app" / "data" / "maps" / "patrolling_sim"
                       / "example.graph")
    settings = graph_settings(graph)
    learner = PlanLearner(settings.learning)
    avg, worst = _steady(graph, 4, settings, learner, "qlearning", 3)
    shared = TeamPolicy(settings.learning.objective, shape="shared")
    shared_avg, shared_worst = _steady(graph, 4, settings, shared, "cyclic_paced", 3)
    trials = learner.trials
    ref = trials.reference
    tied = [k for k in trials.references if k != ref
            and trials.measured[k] <= (1.0 + REFERENCE_TIE) * trials.measured[ref]]
    assert tied and min(trials.tie_break[k] for k in tied) < trials.tie_break[ref] / (1.0 + WORST_SLACK)
    assert worst <= (1.0 + WORST_SLACK) * shared_worst
    assert avg <= (1.0 + REFERENCE_TIE) * shared_avg
