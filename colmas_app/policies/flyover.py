"""Tours judged with the visits a UAV makes to the nodes it flies over, and reordered on that judgement.

On a graph (the classic maps) a leg follows a shortest path, and every node passed on the way is a visit
(SimPatrol's rule, ``Space.passes_nodes``). The team planner's closed form counts only the stops, each
revisited once per period, so the tour it is given is the shortest one. With fly-overs a slightly longer
tour can be better: one whose legs pass the same nodes at well-spread times (cumberland, one agent: the
shortest tour, 387.1 long, flies an average idleness of 172.9 s; reordered here, 390.4 long, 167.6 s, where
the reactive baseline flies 169.2 s).

:func:`tour_value` is the exact steady value of one group: k UAVs evenly spaced on the closed walk that
the tour's shortest paths make, each node's visits being every time the walk reaches it, stops and
fly-overs alike; only the group's own targets count (visits to other groups' nodes are not credited,
so a plan of several groups is judged group by group). :func:`polish_plan` reorders each paced group of a
plan by first-improvement local search (2-opt and moving one stop, deterministic, within an evaluation
budget) on that value. The search runs compiled (numba, :mod:`colmas_app.policies.flyover_kernel`, loaded on
first use). The ``planned`` learner gives the polished plans to its trials
(:class:`~colmas_app.policies.team_learner.PlanTrials`), which measure what is really flown.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from colmas_app.policies.team_plans import TeamPlan, group_length_m

__all__ = ["MAX_EVALUATIONS", "FlyoverModel", "polish_plan", "stop_gaps", "tour_value"]

MAX_EVALUATIONS = 100_000
"""Tour evaluations the local search may spend per group (a budget in work, not time: deterministic).
One pass over every move on broughton's 163 nodes is about 40 000."""

_OBJECTIVES = ("average", "weighted", "worst")


def _check(objective: str) -> None:
    if objective not in _OBJECTIVES:
        raise ValueError(f"objective must be one of {sorted(_OBJECTIVES)}, got {objective!r}")


@dataclass(frozen=True, eq=False)
class FlyoverModel:
    """A graph's shortest paths as its space flies them: the metric closure and its predecessor matrix."""

    dist: NDArray[np.float64]
    """(M, M) shortest-path length from row node to column node [m; graph units]."""
    pred: NDArray[np.int32]
    """(M, M) the node before the column node on the shortest path from the row node (the space's paths)."""


def tour_value(model: FlyoverModel, order: tuple[int, ...] | list[int], uavs: int, weights: np.ndarray,
               objective: str) -> tuple[float, float]:
    """(objective, tie-break) of ``uavs`` UAVs evenly spaced on the closed walk through ``order``.

    The objective is the group's weighted idleness integral per second, Σ w·Σ g²/(2Q) over its targets
    (divide by the total weight for the average), or under ``worst`` its largest revisit gap [s at unit speed].

    >>> ring = FlyoverModel(np.array([[0., 1., 2., 1.], [1., 0., 1., 2.], [2., 1., 0., 1.], [1., 2., 1., 0.]]),
    ...                     np.array([[0, 0, 1, 0], [1, 1, 1, 2], [3, 2, 2, 2], [3, 0, 3, 3]], dtype=np.int32))
    >>> tour_value(ring, [0, 1, 2, 3], 1, np.ones(4), "average")    # 4 nodes, each once per lap of 4: 4 · 4²/8
    (8.0, 4.0)
    >>> tour_value(ring, [0, 2], 1, np.ones(4), "average")   # the same walk; only its stops 0 and 2 count
    (4.0, 4.0)
    >>> tour_value(ring, [0, 1, 2, 3], 2, np.ones(4), "worst")      # two UAVs half a lap apart
    (2.0, 4.0)
    """
    _check(objective)
    if len(order) < 2:
        return 0.0, 0.0
    from colmas_app.policies.flyover_kernel import walk_value

    v0, v1 = walk_value(np.asarray(order, dtype=np.int64), int(uavs), model.pred, model.dist,
                        np.asarray(weights, dtype=np.float64), objective == "worst")
    return float(v0), float(v1)


def polish_plan(plan: TeamPlan, model: FlyoverModel, weights: np.ndarray, objective: str, *,
                budget: int = MAX_EVALUATIONS) -> TeamPlan:
    """``plan`` with each paced group's tour reordered for the least :func:`tour_value` (fly-overs counted).

    A group whose members fly unpaced (the model's even spacing does not hold) or with fewer than four
    stops is left as it is, as is one the search could not improve.
    """
    _check(objective)
    from colmas_app.policies.flyover_kernel import polish

    w = np.asarray(weights, dtype=np.float64)
    groups = []
    for g in plan.groups:
        if len(g.order) < 4 or not g.uavs or (len(g.uavs) > 1 and not g.paced):
            groups.append(g)
            continue
        before = np.asarray(g.order, dtype=np.int64)
        after = polish(before, len(g.uavs), model.pred, model.dist, w, objective == "worst", int(budget))
        if np.array_equal(after, before):
            groups.append(g)
            continue
        order = tuple(int(i) for i in after)
        groups.append(replace(g, order=order, length_m=group_length_m(model.dist, order)))
    return TeamPlan(tuple(groups))


def stop_gaps(model: FlyoverModel, order: tuple[int, ...] | list[int], uavs: int) -> dict[int, float]:
    """For each stop of ``order``: the gap its arrival closes when ``uavs`` UAVs fly the walk evenly spaced, every
    visit counted (stops and fly-overs) [graph units; ÷ the pace for seconds]. A stop passed over on the way to
    it is found fresher than the group's period, by design of the walk: this is what the plan expects there.

    >>> line = FlyoverModel(np.array([[0., 1., 2.], [1., 0., 1.], [2., 1., 0.]]),
    ...                     np.array([[0, 0, 1], [1, 1, 1], [1, 2, 2]], dtype=np.int32))
    >>> stop_gaps(line, [0, 2], 1)       # the walk 0 → 1 → 2 → 1 → 0 (length 4): each stop once a lap
    {0: 4.0, 2: 4.0}
    >>> stop_gaps(line, [1, 0, 2], 1)    # 1 → 0 → 1 → 2 → 1: node 1 is passed at 2, then reached as a stop at 4
    {1: 2.0, 0: 4.0, 2: 4.0}
    >>> stop_gaps(line, [0, 2], 2)       # two UAVs half a lap apart
    {0: 2.0, 2: 2.0}
    """
    n = len(order)
    if n < 2:
        return {}
    visits: dict[int, list[float]] = {}
    arrivals: dict[int, float] = {}
    t = 0.0
    for i in range(n):
        a, b = int(order[i]), int(order[(i + 1) % n])
        if not np.isfinite(model.dist[a, b]):
            return {}
        x = b
        while x != a:
            visits.setdefault(x, []).append(t + float(model.dist[a, x]))
            x = int(model.pred[a, x])
        t += float(model.dist[a, b])
        arrivals[b] = t
    q = t / max(1, int(uavs))
    if not q > 0.0:
        return {}
    out: dict[int, float] = {}
    for stop in (int(o) for o in order):
        arrive = arrivals[stop] % q
        # the latest visit (of any member: times mod q) strictly before this arrival, cyclically
        gaps = [(arrive - v % q) % q for v in visits[stop]]
        positive = [g for g in gaps if g > 1e-9 * q]
        out[stop] = min(positive) if positive else q
    return out
