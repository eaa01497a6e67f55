"""Closed TSP tours over a cost matrix, for the cyclic baselines and tour-based candidate sets.

Three solvers (measured by ``benchmarks/bench_tsp.py``):

* ``lkh`` (the default for symmetric costs when the ``lkh`` extra is installed): Helsgaun's LKH-3 through
  the ``elkai`` package, one run of
  at most 50 trials from LKH's fixed seed, with no time limit. The matrix is scaled to a maximum of
  10⁶ and rounded, and the tour is priced on the real costs. It does not look at the clock, so the same
  matrix gives the same tour every time, however loaded the CPU (``tests/policies/test_tsp.py``). On
  500 uniform points it is as short as fast-tsp's 0.1 s tour (−0.3 % to +0.0 %) in about 0.3 s of CPU.
  LKH itself is free for academic and non-commercial use only (its author's terms, shipped by elkai),
  so it is an opt-in extra (``pip install -e '.[lkh]'``), never a core dependency of this MIT project.
* ``fast_tsp`` (MIT; within 0.2 % of LKH on 500 points in 0.1 s): symmetric integer costs below
  65 536 only, so the matrix is scaled to a maximum of 60 000 and rounded; the tour is then priced on
  the real costs. It has no seed and searches for ``time_limit_s`` of wall-clock time, so above 20
  nodes its tour changes with the CPU load (seen at 200 and 500 points); kept for comparison.
* ``local``: nearest-neighbour start, then 2-opt and Or-opt (segments of 1–3, either orientation)
  with every candidate move of the 10 nearest neighbours priced at once in numpy, then iterated
  double-bridge kicks drawn from ``seed`` until ``patience`` kicks in a row bring nothing. It handles
  asymmetric costs exactly (segment reversals are priced with prefix sums of both directions), does
  not look at the clock, and is deterministic under its seed. n ≤ 8 is solved exactly.

``method="auto"`` takes LKH for finite symmetric costs over more than 8 nodes and the local search
otherwise (also when elkai is missing, so ``auto`` never depends on the clock).
Infinite costs (unreachable pairs) are allowed only if some tour avoids them; otherwise a ValueError
names an unreachable pair.
"""

from __future__ import annotations

import hashlib
import importlib
import itertools
import threading
from collections.abc import Sequence
from types import ModuleType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from colmas_app.policies.memo import LruMemo


def _load(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(name)
    except ImportError:  # a declared dependency, but the local search keeps working without it
        return None


_FAST_TSP = _load("fast_tsp")
_ELKAI = _load("elkai._elkai")
_LKH_LOCK = threading.Lock()
"""LKH keeps its state in C globals: one solve at a time per process."""
_LKH_MEMO: LruMemo[tuple[int, ...]] = LruMemo()
"""LKH's tours by its exact input (the scaled costs; its seed is fixed, so a tour depends on nothing else), the
latest :data:`_LKH_MEMO_SIZE` kept: the team planner asks again for the tours of groups it has solved before
(broughton, 8 agents: 279 calls at the start, 180 distinct)."""
_LKH_MEMO_SIZE = 1024

__all__ = ["solve_tour", "tour_length"]

Method = Literal["auto", "lkh", "fast_tsp", "local"]
_NEIGHBOURS = 10
_PATIENCE = 30
_EXACT_UP_TO = 8
_FAST_TSP_MAX = 60_000
_LKH_MAX = 1_000_000
_LKH_TRIALS = 50


def tour_length(cost: ArrayLike, tour: Sequence[int]) -> float:
    """Length of the closed tour (the last node leads back to the first)."""
    c = np.asarray(cost, dtype=np.float64)
    t = np.asarray(tour, dtype=np.int64)
    if sorted(t.tolist()) != list(range(c.shape[0])):
        raise ValueError(f"a tour must visit each of the {c.shape[0]} nodes exactly once, got {list(t)}")
    if t.size < 2:
        return 0.0
    return float(c[t, np.roll(t, -1)].sum())


def solve_tour(
    cost: ArrayLike,
    *,
    time_limit_s: float = 0.1,
    seed: int = 0,
    method: Method = "auto",
    patience: int = _PATIENCE,
) -> list[int]:
    """A short closed tour over all nodes of ``cost`` (row = from, column = to), starting at node 0.

    ``time_limit_s`` is fast-tsp's search budget, used only by ``method="fast_tsp"`` (LKH and the
    local search stop by themselves; the local search after ``patience`` double-bridge kicks in a row
    bring nothing, drawn from ``seed``). For
    symmetric costs the tour is oriented so that its second node is smaller than its last.

    >>> square = [[0, 1, 2, 1], [1, 0, 1, 2], [2, 1, 0, 1], [1, 2, 1, 0]]
    >>> solve_tour(square)
    [0, 1, 2, 3]
    """
    c = _checked(cost)
    n = c.shape[0]
    finite = bool(np.isfinite(c).all())
    symmetric = finite and bool(np.allclose(c, c.T, rtol=1e-12, atol=0.0))
    if not finite:
        _check_reachable(c)
    if method == "auto":
        method = "lkh" if _ELKAI is not None and symmetric and n > _EXACT_UP_TO else "local"
    if method in ("lkh", "fast_tsp"):
        _check_symmetric_finite(method, finite, symmetric)
    if method == "lkh":
        tour = _lkh(c)
    elif method == "fast_tsp":
        tour = _fast_tsp(c, time_limit_s)
    elif method == "local":
        tour = _local(c, seed, patience)
    else:
        raise ValueError(f"method must be 'auto', 'lkh', 'fast_tsp' or 'local', got {method!r}")
    tour = _normalised(tour, symmetric)
    if not finite:
        legs = np.asarray(tour)
        bad = np.flatnonzero(~np.isfinite(c[legs, np.roll(legs, -1)]))
        if bad.size:
            i, j = tour[bad[0]], tour[(bad[0] + 1) % n]
            raise ValueError(
                f"no finite tour found: it would need the unreachable leg {i} -> {j} (cost inf); "
                "pass the metric closure (shortest-path costs) instead of a sparse cost matrix"
            )
    return tour


def _checked(cost: ArrayLike) -> NDArray[np.float64]:
    c = np.array(cost, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] != c.shape[1] or c.shape[0] == 0:
        raise ValueError(f"cost must be a non-empty square matrix, got shape {c.shape}")
    np.fill_diagonal(c, 0.0)
    if np.isnan(c).any():
        i, j = np.argwhere(np.isnan(c))[0]
        raise ValueError(f"cost[{i}, {j}] is NaN")
    if (c < 0).any():
        i, j = np.argwhere(c < 0)[0]
        raise ValueError(f"cost[{i}, {j}] = {c[i, j]} is negative")
    return c


def _check_reachable(c: NDArray[np.float64]) -> None:
    from scipy.sparse.csgraph import connected_components  # scipy loads only for unreachable pairs

    count, labels = connected_components(np.isfinite(c).astype(np.int8), directed=True, connection="strong")
    if count > 1:
        outside = int(np.flatnonzero(labels != labels[0])[0])
        reach = np.isfinite(c)
        seen = np.zeros(len(c), bool)
        seen[0] = True
        frontier = seen.copy()
        while frontier.any():
            frontier = reach[frontier].any(axis=0) & ~seen
            seen |= frontier
        pair = (0, int(np.flatnonzero(~seen)[0])) if not seen.all() else (outside, 0)
        raise ValueError(
            f"no closed tour exists: node {pair[1]} cannot be reached from node {pair[0]} "
            f"(cost[{pair[0]}, {pair[1]}] is inf and no finite path leads there)"
        )


def _normalised(tour: Sequence[int], symmetric: bool) -> list[int]:
    t = [int(x) for x in tour]
    k = t.index(0)
    t = t[k:] + t[:k]
    if symmetric and len(t) > 2 and t[1] > t[-1]:
        t = [t[0]] + t[:0:-1]
    return t


def _check_symmetric_finite(method: str, finite: bool, symmetric: bool) -> None:
    package, label = ("elkai", "LKH") if method == "lkh" else ("fast-tsp", "fast-tsp")
    if (_ELKAI if method == "lkh" else _FAST_TSP) is None:
        raise ValueError(f"method={method!r} needs the {package} package: pip install {package}")
    if not finite:
        raise ValueError(f"{label} cannot price unreachable pairs (infinite costs): use method='local'")
    if not symmetric:
        raise ValueError(f"{label} needs symmetric costs (cost[i, j] == cost[j, i]): use method='local'")


def _lkh(c: NDArray[np.float64]) -> list[int]:
    n = len(c)
    top = float(c.max())
    if n < 3 or top <= 0.0:
        return list(range(n))
    scaled = np.rint(c * (_LKH_MAX / top)).astype(np.int64)
    key = (n, hashlib.sha1(scaled.tobytes()).digest())
    known = _LKH_MEMO.get(key)
    if known is not None:
        return list(known)
    # half LKH's default ascent period above 200 nodes: 500 points in 0.3 s of CPU, tours as short
    params = (f"RUNS = 1\nMAX_TRIALS = {min(n, _LKH_TRIALS)}\nINITIAL_PERIOD = {max(n // 4, 100)}\n"
              "SEED = 1\nTRACE_LEVEL = 0\nPROBLEM_FILE = :stdin:\n")
    rows = "\n".join(" ".join(map(str, row)) for row in scaled.tolist())
    problem = (f"TYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
               f"EDGE_WEIGHT_SECTION\n{rows}\nEOF\n")
    assert _ELKAI is not None
    with _LKH_LOCK:
        tour = [int(i) - 1 for i in _ELKAI.solve_problem(params, problem)]  # LKH numbers nodes from 1
    if sorted(tour) != list(range(n)):
        raise RuntimeError(f"LKH returned a tour that is not a permutation of the {n} nodes: {tour[:20]}")
    _LKH_MEMO.put(key, tuple(tour), _LKH_MEMO_SIZE)
    return tour


def _fast_tsp(c: NDArray[np.float64], time_limit_s: float) -> list[int]:
    top = float(c.max())
    if top <= 0.0:
        return list(range(len(c)))
    scaled = np.rint(c * (_FAST_TSP_MAX / top)).astype(np.int64)
    assert _FAST_TSP is not None
    return list(_FAST_TSP.find_tour(scaled, duration_seconds=max(time_limit_s, 1e-3), max_threads=1))


def _exact(c: NDArray[np.float64]) -> list[int]:
    n = len(c)
    if n <= 2:
        return list(range(n))
    perms = np.array(list(itertools.permutations(range(1, n))), dtype=np.int64)
    full = np.hstack([np.zeros((len(perms), 1), np.int64), perms])
    lengths = c[full, np.roll(full, -1, axis=1)].sum(axis=1)
    return [int(x) for x in full[int(np.argmin(lengths))]]


def _local(c: NDArray[np.float64], seed: int, patience: int) -> list[int]:
    n = len(c)
    work = c
    if not np.isfinite(c).all():
        finite = c[np.isfinite(c)]
        # any tour with an unreachable leg must cost more than every tour without one
        work = np.where(np.isfinite(c), c, (float(finite.max()) + 1.0) * (n + 1))
    if n <= _EXACT_UP_TO:
        return _exact(work)
    search = _LocalSearch(work)
    best = search.descend(search.nearest_neighbour())
    best_len = search.length(best)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    misses = 0
    while misses < patience:
        cuts = np.sort(rng.choice(np.arange(1, n), size=3, replace=False))
        a, b, d = (int(x) for x in cuts)
        kicked = np.concatenate([best[:a], best[b:d], best[a:b], best[d:]])
        candidate = search.descend(kicked, awake=best[[a - 1, a, b - 1, b, d - 1, d % n]])
        length = search.length(candidate)
        if length < best_len - search.eps:
            best, best_len, misses = candidate, length, 0
        else:
            misses += 1
    return [int(x) for x in best]


class _LocalSearch:
    """2-opt + Or-opt best-improvement descent over candidate neighbour lists, priced in numpy.

    Only moves starting at *active* nodes are priced ("don't-look bits"): a node goes to sleep once
    none of its moves improves, and wakes up when a move changes one of its tour edges. After a
    double-bridge kick only the kick's endpoints are awake, so a re-descent costs little.
    """

    def __init__(self, c: NDArray[np.float64]) -> None:
        self.c = c
        n = len(c)
        self.n = n
        k = min(n - 1, _NEIGHBOURS)
        near = np.minimum(c, c.T)
        np.fill_diagonal(near, np.inf)
        self.knn = np.argsort(near, axis=1, kind="stable")[:, :k]
        self.eps = 1e-10 * max(float(np.mean(c)), 1e-300) * n

    def length(self, t: NDArray[np.int64]) -> float:
        return float(self.c[t, np.roll(t, -1)].sum())

    def nearest_neighbour(self) -> NDArray[np.int64]:
        free = np.ones(self.n, bool)
        tour = [0]
        free[0] = False
        for _ in range(self.n - 1):
            row = np.where(free, self.c[tour[-1]], np.inf)
            nxt = int(np.argmin(row))
            tour.append(nxt)
            free[nxt] = False
        return np.asarray(tour, dtype=np.int64)

    def descend(self, tour: NDArray[np.int64], awake: NDArray[np.int64] | None = None) -> NDArray[np.int64]:
        """Local optimum from ``tour``, looking first at the nodes in ``awake`` (all when None)."""
        n = self.n
        t = tour.copy()
        active = np.zeros(n, bool)
        active[t if awake is None else awake] = True
        while active.any():
            pos = np.empty(n, np.int64)
            pos[t] = np.arange(n)
            starts = pos[np.flatnonzero(active)]
            two = self._two_opt(t, pos, starts)
            orm = self._or_opt(t, pos, starts)
            best_start = np.full(n, np.inf)
            for delta, origin, *_ in (two, orm):
                np.minimum.at(best_start, t[origin], delta)
            active &= best_start < -self.eps
            d2 = float(two[0].min()) if two[0].size else 0.0
            d3 = float(orm[0].min()) if orm[0].size else 0.0
            if min(d2, d3) >= -self.eps:
                continue
            if d2 <= d3:
                k = int(np.argmin(two[0]))
                a, b = int(two[2][k]), int(two[3][k])
                touched = t[[a, a + 1, b, (b + 1) % n]]
                t[a + 1 : b + 1] = t[a + 1 : b + 1][::-1]
            else:
                k = int(np.argmin(orm[0]))
                i, seg, at, rev = int(orm[1][k]), int(orm[2][k]), int(orm[3][k]), bool(orm[4][k])
                touched = t[[(i - 1) % n, i, (i + seg - 1) % n, (i + seg) % n, at, (at + 1) % n]]
                t = self._apply_or_opt(t, i, seg, at, rev)
            active[touched] = True
        return t

    def _two_opt(
        self, t: NDArray[np.int64], pos: NDArray[np.int64], starts: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Deltas of the 2-opt moves adding an edge from each start to a candidate neighbour."""
        c, n = self.c, self.n
        nxt = np.roll(t, -1)
        fw = np.concatenate([[0.0], np.cumsum(c[t, nxt])])
        bw = np.concatenate([[0.0], np.cumsum(c[nxt, t])])
        i = np.repeat(starts, self.knn.shape[1])
        j = pos[self.knn[t[starts]].ravel()]
        # new edge t_i–t_j as the first (pair i, j) or the second (pair i-1, j-1) edge of the move
        ip, jp = (i - 1) % n, (j - 1) % n
        origin = np.concatenate([i, i])
        lo = np.concatenate([np.minimum(i, j), np.minimum(ip, jp)])
        hi = np.concatenate([np.maximum(i, j), np.maximum(ip, jp)])
        ok = hi - lo >= 2
        a, b, origin = lo[ok], hi[ok], origin[ok]
        ta, ta1, tb, tb1 = t[a], t[a + 1], t[b], nxt[b]
        delta = c[ta, tb] + c[ta1, tb1] - c[ta, ta1] - c[tb, tb1] + (bw[b] - bw[a + 1]) - (fw[b] - fw[a + 1])
        return delta, origin, a, b

    def _or_opt(
        self, t: NDArray[np.int64], pos: NDArray[np.int64], starts: NDArray[np.int64]
    ) -> tuple[
        NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]
    ]:
        """Deltas of moving the segment of 1–3 nodes at each start next to a candidate neighbour."""
        c, n = self.c, self.n
        kn = self.knn.shape[1]
        parts: list[tuple[NDArray, ...]] = []
        for seg in (1, 2, 3):
            if seg > n - 3:
                break
            i = starts
            s0, sl = t[i], t[(i + seg - 1) % n]
            prev, after = t[(i - 1) % n], t[(i + seg) % n]
            inner_f = np.zeros(i.size)
            inner_b = np.zeros(i.size)
            for m in range(seg - 1):
                u, v = t[(i + m) % n], t[(i + m + 1) % n]
                inner_f += c[u, v]
                inner_b += c[v, u]
            removed = c[prev, s0] + c[sl, after] - c[prev, after]
            near0, nearl = pos[self.knn[s0]], pos[self.knn[sl]]
            # insert after t_k: next to a neighbour of the first or the last node, either orientation
            k = (np.concatenate([near0, near0 - 1, nearl - 1, nearl], axis=1) % n).ravel()
            rev = np.tile(np.repeat([False, True, False, True], kn), i.size)
            row = np.repeat(np.arange(i.size), 4 * kn)
            gap = (k - i[row]) % n
            ok = (gap >= seg) & (gap != n - 1)
            k, rev, row = k[ok], rev[ok], row[ok]
            tk, tk1 = t[k], t[(k + 1) % n]
            s0r, slr = s0[row], sl[row]
            insert = np.where(
                rev,
                c[tk, slr] + c[s0r, tk1] + inner_b[row] - inner_f[row],
                c[tk, s0r] + c[slr, tk1],
            )
            delta = insert - c[tk, tk1] - removed[row]
            parts.append((delta, i[row], np.full(row.size, seg), k, rev))
        if not parts:
            empty = np.empty(0, np.int64)
            return np.empty(0), empty, empty, empty, np.empty(0, bool)
        delta, origin, segs, ks, revs = (np.concatenate(col) for col in zip(*parts, strict=True))
        return delta, origin, segs, ks, revs.astype(bool)

    def _apply_or_opt(self, t: NDArray[np.int64], i: int, seg: int, k: int, rev: bool) -> NDArray[np.int64]:
        idx = (i + np.arange(seg)) % self.n
        piece = t[idx][::-1] if rev else t[idx]
        anchor = t[k]
        rest = np.delete(t, idx)
        at = int(np.flatnonzero(rest == anchor)[0]) + 1
        return np.concatenate([rest[:at], piece, rest[at:]])
