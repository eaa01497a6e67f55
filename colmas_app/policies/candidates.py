"""Action sets of the learner: which targets a UAV may choose next from each target.

The paper's learner chooses among the k nearest targets (§6: k = 3). Such a graph is often not strongly
connected (25 targets, 3 nearest: 5 separate groups), and then some targets are never visited again, so
the sets are *repaired*: the cheapest links out of every closed group are added until the graph is one
strongly connected component. Each UAV gets its own graph, built from :meth:`PatrolContext.allowed_next`
(no-flight targets and paths removed, desired paths forced), and repaired again inside what that UAV may
fly, so every target it may visit stays reachable in *its* graph.

The k-nearest graph also caps quality: the best closed walk inside it is 1.22-1.41x the cyclic
reference (notes/learning.md), because good tours use links it lacks. ``mode="nearest+tour"`` (the
learner's default) adds both neighbours of each target on one shared TSP tour (restricted to the
targets the UAV may visit), so following the tour is always an option; ``k`` keeps meaning "k nearest".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from colmas_app.policies.base import PatrolContext

__all__ = [
    "CandidateMode",
    "CandidateSets",
    "allowed_matrix",
    "build_candidates",
    "nearest_actions",
    "repair",
    "strong_components",
    "strongly_connected",
    "tour_neighbours",
]

CandidateMode = Literal["nearest", "nearest+tour"]


@dataclass(frozen=True)
class CandidateSets:
    """One UAV's action graph over the context's targets (indices into ``ctx.target_ids``)."""

    actions: tuple[tuple[int, ...], ...]
    """Per target: the targets the UAV may choose next from it, cheapest first (never empty when the
    UAV may go anywhere from there)."""
    visitable: tuple[bool, ...]
    """Per target: whether this UAV may visit it at all (not a no-flight target, reachable)."""
    added: int
    """Links the repair added to the k-nearest (and tour) sets."""


def allowed_matrix(ctx: PatrolContext, uav: str) -> np.ndarray:
    """(M, M) bool: ``[i, j]`` is True when ``uav``, having reached target i, may choose j next."""
    return np.array([ctx.allowed_next(uav, t) for t in ctx.target_ids], dtype=bool).reshape(
        len(ctx.target_ids), len(ctx.target_ids))


def nearest_actions(cost_m: np.ndarray, allowed: np.ndarray, k: int) -> list[list[int]]:
    """Per row, the (at most) k cheapest allowed columns, cheapest first (ties by index)."""
    masked = np.where(allowed, cost_m, np.inf)
    order = np.argsort(masked, axis=1, kind="stable")[:, :k]
    return [[int(j) for j in row if np.isfinite(masked[i, j])] for i, row in enumerate(order)]


def tour_neighbours(tour: Sequence[int], keep: Sequence[bool]) -> dict[int, tuple[int, int]]:
    """(predecessor, successor) of every kept target on ``tour`` with the other targets skipped."""
    kept = [i for i in tour if keep[i]]
    n = len(kept)
    return {kept[p]: (kept[p - 1], kept[(p + 1) % n]) for p in range(n)} if n > 1 else {}


def strong_components(edges: np.ndarray) -> tuple[int, np.ndarray]:
    """Number and labels of the strongly connected components of a boolean adjacency matrix."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n, labels = connected_components(csr_matrix(edges), directed=True, connection="strong")
    return int(n), labels


def strongly_connected(edges: np.ndarray, members: np.ndarray) -> bool:
    """Whether the boolean adjacency matrix ``edges`` restricted to the ``members`` mask is one strongly
    connected component: every member is reached from the first one, and reaches it."""
    idx = np.flatnonzero(members)
    sub = edges[np.ix_(idx, idx)]
    for graph in (sub, sub.T):
        seen = np.zeros(len(idx), dtype=bool)
        seen[:1] = True
        frontier = seen.copy()
        while frontier.any():
            frontier = graph[frontier].any(axis=0) & ~seen
            seen |= frontier
        if not seen.all():
            return False
    return True


def repair(cost_m: np.ndarray, actions: list[list[int]], allowed: np.ndarray,
           nodes: np.ndarray) -> int:
    """Add the cheapest allowed links until the action graph on ``nodes`` is as connected as ``allowed``.

    Inside every strongly connected component of the allowed graph (restricted to ``nodes``) the action
    graph becomes strongly connected; every component with an allowed way out keeps at least one link
    out. ``actions`` is changed in place; returns the number of links added.
    """
    m = len(actions)
    sub = allowed & nodes[:, None] & nodes[None, :]
    # the labels only group the nodes: one group when all are connected (the usual case, no search needed)
    full = np.zeros(m, dtype=np.intp) if strongly_connected(sub, nodes) else strong_components(sub)[1]
    edges = np.zeros((m, m), dtype=bool)
    for i, row in enumerate(actions):
        edges[i, row] = True
    edges &= sub
    added = 0

    def add(i: int, j: int) -> None:
        nonlocal added
        actions[i].append(j)
        edges[i, j] = True
        added += 1

    for c in np.unique(full[nodes]):
        members = nodes & (full == c)
        if members.sum() < 2:
            continue
        while not strongly_connected(edges, members):
            _, labels = strong_components(edges & members[:, None] & members[None, :])
            comps = np.unique(labels[members])
            for comp in comps:
                inside = members & (labels == comp)
                out = edges[inside][:, members & ~inside]
                if out.any():
                    continue
                i, j = _cheapest(cost_m, sub, inside, members & ~inside)
                add(i, j)
    for c in np.unique(full[nodes]):
        members = nodes & (full == c)
        outside = nodes & ~members
        if sub[members][:, outside].any() and not edges[members][:, outside].any():
            i, j = _cheapest(cost_m, sub, members, outside)
            add(i, j)
    return added


def _cheapest(cost_m: np.ndarray, allowed: np.ndarray, src: np.ndarray, dst: np.ndarray) -> tuple[int, int]:
    block = np.where(allowed & src[:, None] & dst[None, :], cost_m, np.inf)
    flat = int(np.argmin(block))
    i, j = divmod(flat, block.shape[1])
    assert np.isfinite(block[i, j]), "a strongly connected component has no allowed link out"
    return i, j


def build_candidates(ctx: PatrolContext, uav: str, k: int, *, mode: CandidateMode = "nearest+tour",
                     tour: Sequence[int] | None = None) -> CandidateSets:
    """The repaired action graph of ``uav`` in ``ctx``.

    ``mode="nearest+tour"`` needs ``tour``, an order of all target indices (a shared TSP tour). From a
    target with desired paths out of it, the actions are exactly those desired targets.
    """
    if k < 1:
        raise ValueError(f"the learner needs at least one action per target (actions = {k}); use 1 or more")
    m = len(ctx.target_ids)
    cost = np.asarray(ctx.cost_m, dtype=float)
    allowed = allowed_matrix(ctx, uav)
    c = ctx.constraints.get(uav)
    forbidden = c.no_targets if c is not None else set()
    reachable = allowed.any(axis=0) | (m == 1)
    nodes = np.array([t not in forbidden for t in ctx.target_ids], dtype=bool) & reachable
    actions = nearest_actions(cost, allowed, k)
    forced = [bool(c is not None and any(b in ctx.index and allowed[i, ctx.index[b]]
                                         for b in c.desired.get(t, ())))
              for i, t in enumerate(ctx.target_ids)]
    for i in range(m):
        if forced[i]:
            actions[i] = [int(j) for j in np.flatnonzero(allowed[i])]
    if mode == "nearest+tour":
        if tour is None:
            raise ValueError("mode 'nearest+tour' needs a tour of the targets")
        for i, (pred, succ) in tour_neighbours(tour, nodes.tolist()).items():
            for j in (succ, pred):
                if not forced[i] and allowed[i, j] and j not in actions[i]:
                    actions[i].append(j)
    elif mode != "nearest":
        raise ValueError(f"unknown candidate mode {mode!r}: expected 'nearest' or 'nearest+tour'")
    added = repair(cost, actions, allowed, nodes)
    ordered = tuple(tuple(sorted(set(row), key=lambda j: (float(cost[i, j]), j))) for i, row in enumerate(actions))
    return CandidateSets(ordered, tuple(bool(x) for x in nodes), added)
