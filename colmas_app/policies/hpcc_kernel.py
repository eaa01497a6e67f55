"""One ``hpcc`` decision in one compiled call (numba, ``cache=True``): the coordinator's new goal and the
pathfinder's next stop.

:meth:`colmas_app.policies.baselines.HpccPolicy.choose` used to build a handful of boolean masks over all
targets per decision and filter them key by key; here one loop over the targets does the same with the same
floating-point operations in the same order (``time_s - last_visit_s``, ``idle / denominator``,
``c + g <= budget + 1e-9``, ``(1 + slack) · cost``, ``budget − cost``), and every "best" is the
lexicographic minimum with ties to the lowest index, as ``_best`` filtered them. So the decisions are the
plain reading's, bit for bit (``tests/policies/test_hpcc.py`` replays whole runs against it).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["decide", "step"]


@numba.njit(cache=True, nogil=True)
def decide(cost_m: np.ndarray, costs: np.ndarray, last_visit_s: np.ndarray, time_s: float, allowed: np.ndarray,
           eligible: np.ndarray, denominator: np.ndarray, claimed: np.ndarray, goal: int, at: int,
           budget_m: float, slack: float) -> tuple[int, int, float]:
    """(goal, next stop, budget left after flying to it) for a UAV at target ``at`` (-1: elsewhere).

    ``costs`` are the distances from where it is; ``allowed`` the targets it may fly to next (at least one);
    ``eligible`` those it may take as a goal (reachable, not forbidden, not ``at``); ``denominator`` the
    distance term of ``I / d**p``; ``claimed`` (non-zero) the others' goals and headings; ``goal`` its current goal
    (-1: none), kept unless it is ``at`` or unreachable, else replaced and the budget set to
    ``(1 + slack)`` × its distance.
    """
    m = costs.shape[0]
    if goal < 0 or goal == at or not math.isfinite(costs[goal]):
        goal = -1
        free = False
        for j in range(m):
            if eligible[j] and not claimed[j]:
                free = True
                break
        best_u = 0.0
        best_c = 0.0
        for j in range(m):
            if not eligible[j] or (free and claimed[j]):
                continue
            u = -((time_s - last_visit_s[j]) / denominator[j])
            if goal < 0 or u < best_u or (u == best_u and costs[j] < best_c):
                goal, best_u, best_c = j, u, costs[j]
        if goal < 0:  # nothing eligible: the first allowed target
            for j in range(m):
                if allowed[j]:
                    goal = j
                    break
        budget_m = (1.0 + slack) * costs[goal]
    # the pathfinder: the most idle unclaimed allowed stop nearer the goal within the budget
    step = -1
    best_i = 0.0
    best_c = 0.0
    limit = budget_m + 1e-9
    direct = costs[goal]
    for j in range(m):
        if not allowed[j] or j == goal or claimed[j]:
            continue
        g = cost_m[j, goal]
        if costs[j] + g <= limit and g < direct:
            i = -(time_s - last_visit_s[j])
            if step < 0 or i < best_i or (i == best_i and costs[j] < best_c):
                step, best_i, best_c = j, i, costs[j]
    if step < 0:
        if allowed[goal]:
            step = goal
        else:  # the goal is not allowed next: the allowed stop with the shortest way to it
            for j in range(m):
                if not allowed[j]:
                    continue
                via = costs[j] + cost_m[j, goal]
                if step < 0 or via < best_i or (via == best_i and costs[j] < best_c):
                    step, best_i, best_c = j, via, costs[j]
    return goal, step, budget_m - costs[step]


@numba.njit(cache=True, nogil=True)
def step(u: int, at: int, time_s: float, goal: np.ndarray, heading: np.ndarray, budget_m: np.ndarray,
         cost_m: np.ndarray, costs: np.ndarray, last_visit_s: np.ndarray, allowed: np.ndarray, eligible: np.ndarray,
         denominator: np.ndarray, claimed: np.ndarray, slack: float) -> int:
    """UAV ``u``'s decision at target ``at`` (-1: elsewhere): the next stop's index. ``goal`` and ``budget_m`` (per
    UAV, -1: no goal) are updated in place; ``heading`` (per UAV, -1: none) is where each UAV flies, and the
    others' goals and headings are what :func:`decide` reads as claimed (``claimed``: a scratch row). The one
    decision step both :meth:`~colmas_app.policies.baselines.HpccPolicy.choose` and the engine's compiled loop
    (:func:`colmas_app.engine.fast_kernel.run_hpcc`) call."""
    claimed[:] = 0
    for v in range(goal.shape[0]):
        if v != u:
            if goal[v] >= 0:
                claimed[goal[v]] = 1
            if heading[v] >= 0:
                claimed[heading[v]] = 1
    g, nxt, left = decide(cost_m, costs, last_visit_s, time_s, allowed, eligible, denominator, claimed, goal[u], at,
                          budget_m[u], slack)
    goal[u] = g
    budget_m[u] = left
    return nxt
