"""The compiled search of :mod:`colmas_app.policies.flyover`: the walk's exact value and the local search on it.

Plain Python functions over arrays, compiled with ``numba.njit`` when numba is there (it is a core dependency);
without it they stay plain Python (correct, slow). Imported only when a tour is judged, so a run that judges none
never loads numba.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

numba: Any
try:
    import numba
except ImportError:  # the plain functions still run
    numba = None

__all__ = ["polish", "walk_value"]


def _jit(f: Callable[..., Any]) -> Callable[..., Any]:
    return numba.njit(cache=True, nogil=True)(f) if numba is not None else f


@_jit
def walk_value(order: np.ndarray, k: int, pred: np.ndarray, dist: np.ndarray, weights: np.ndarray,
               worst_first: bool) -> tuple[float, float]:
    """(objective, tie-break) of the walk through ``order``: Σ over the group's own targets of w·Σ g²/(2Q)
    (their weighted idleness integral per second), and the largest gap; the other way round ``worst_first``."""
    n = order.size
    m = dist.shape[0]
    own = np.zeros(m, dtype=np.bool_)
    for i in range(n):
        own[order[i]] = True
    count = 0
    for i in range(n):
        a, x = order[i], order[(i + 1) % n]
        if not np.isfinite(dist[a, x]):  # no path: pred holds no node to follow
            return np.inf, np.inf
        while x != a:
            count += 1
            x = pred[a, x]
    node = np.empty(count, dtype=np.int64)
    when = np.empty(count, dtype=np.float64)
    c = 0
    t = 0.0
    for i in range(n):
        a, b = order[i], order[(i + 1) % n]
        x = b
        while x != a:
            node[c] = x
            when[c] = t + dist[a, x]
            c += 1
            x = pred[a, x]
        t += dist[a, b]
    q = t / k
    if not q > 0.0:
        return np.inf, np.inf
    key = np.empty(count, dtype=np.float64)
    for c in range(count):
        frac = (when[c] % q) / q
        key[c] = node[c] + min(frac, 1.0 - 1e-12)
        when[c] = frac * q
    idx = np.argsort(key)
    area = 0.0
    worst = 0.0
    c = 0
    while c < count:
        x = node[idx[c]]
        first = when[idx[c]]
        prev = first
        s = 0.0
        peak = 0.0
        c += 1
        while c < count and node[idx[c]] == x:
            g = when[idx[c]] - prev
            s += g * g
            peak = max(peak, g)
            prev = when[idx[c]]
            c += 1
        g = first + q - prev
        s += g * g
        peak = max(peak, g)
        if own[x]:
            area += weights[x] * s / (2.0 * q)
            worst = max(worst, peak)
    if worst_first:
        return worst, area
    return area, worst


@_jit
def _better(w0: float, w1: float, v0: float, v1: float) -> bool:
    """Whether (objective, tie-break) (w0, w1) beats (v0, v1)."""
    return w0 < v0 - 1e-9 * abs(v0) or (w0 <= v0 + 1e-9 * abs(v0) and w1 < v1 - 1e-9 * abs(v1))


@_jit
def polish(order: np.ndarray, k: int, pred: np.ndarray, dist: np.ndarray, weights: np.ndarray,
           worst_first: bool, budget: int) -> np.ndarray:
    """First-improvement 2-opt and single-stop moves on :func:`walk_value`, until none improves or the budget ends."""
    best = order.copy()
    n = best.size
    v0, v1 = walk_value(best, k, pred, dist, weights, worst_first)
    spent = 1
    improved = True
    while improved and spent < budget:
        improved = False
        for i in range(n - 1):
            for j in range(i + 2, n if i > 0 else n - 1):
                cand = best.copy()
                cand[i + 1:j + 1] = best[i + 1:j + 1][::-1]
                w0, w1 = walk_value(cand, k, pred, dist, weights, worst_first)
                spent += 1
                if _better(w0, w1, v0, v1):
                    best, v0, v1, improved = cand, w0, w1, True
                if spent >= budget:
                    return best
        for i in range(n):
            for j in range(n - 1):
                if j == i:
                    continue
                rest = np.concatenate((best[:i], best[i + 1:]))
                cand = np.concatenate((rest[:j], best[i:i + 1], rest[j:]))
                w0, w1 = walk_value(cand, k, pred, dist, weights, worst_first)
                spent += 1
                if _better(w0, w1, v0, v1):
                    best, v0, v1, improved = cand, w0, w1, True
                    break
                if spent >= budget:
                    return best
    return best
