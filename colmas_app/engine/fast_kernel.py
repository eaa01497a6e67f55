"""The compiled event loop behind :mod:`colmas_app.engine.fast_forward`: a driver over the shared steps.

The steps are the ones the plain loop runs, written once as plain Python functions over numbers and
sequences in the modules that own them, and compiled here as they are with ``numba.njit``: the
ledger's :func:`~colmas_app.evaluation.idleness.advance_running`, ``visit_value`` and
``running_integral``; the pattern search :func:`~colmas_app.evaluation.patterns.periodic_cycle` and
``settled_since``; the learner's :func:`~colmas_app.policies.qlearning.colmas_values`, ``colmas_td``,
``paper_td`` and ``row_max``; the rewards' :func:`~colmas_app.engine.rewards.arrival`,
``colmas_reward`` and ``team_reward``; the explorer's
:func:`~colmas_app.policies.exploration.select_action` and ``decayed``; the legs'
:func:`~colmas_app.engine.legs.flown_along` and ``arrival_s``. What is left here is the driver: the
order of arrivals, the arrays the steps read and write, and the next leg from the cached per-pair leg
times (``Engine._fly`` on arrays), written once (:func:`_arrive`, :func:`_fly`) for the two drivers:
:func:`run_kernel` (the Q-learner decides) and :func:`run_hpcc` (the ``hpcc`` baseline decides with its own
compiled step, :func:`colmas_app.policies.hpcc_kernel.step`, the one ``HpccPolicy.choose`` calls). This module
is imported only when the compiled path switches on, so numba is too.

State lives in arrays the caller keeps between calls, so a call may stop early (chunk full, or a UAV
needs more exploration draws: status 2) and be resumed. Without numba the functions stay plain Python
(correct, slow; the engine then never calls them).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from colmas_app.engine import legs, rewards
from colmas_app.evaluation import idleness, patterns
from colmas_app.policies import exploration, qlearning

numba: Any
try:
    import numba

    NUMBA = True
except ImportError:  # the engine keeps working without it (slow path only)
    numba = None
    NUMBA = False

hpcc_step: Any = None
if NUMBA:  # already compiled (numba), called from run_hpcc as HpccPolicy.choose calls it
    from colmas_app.policies.hpcc_kernel import step as hpcc_step

__all__ = ["CHUNK", "FLOAT_STATE", "INT_STATE", "NUMBA", "run_hpcc", "run_kernel"]

CHUNK = 1 << 16
"""Decisions per compiled call at most (bounds the output buffers; the caller loops)."""
INT_STATE = 4
"""Integer scalars: [0] the engine's leg sequence counter; [1:4] a leg chosen but not flown yet (UAV, -1: none;
target; choice), see :func:`run_hpcc`."""
FLOAT_STATE = 5
"""Float scalars: ledger time, value, area, number of targets; idleness integral at the last decision."""


def _jit(f: Callable[..., Any]) -> Callable[..., Any]:
    return numba.njit(cache=True, nogil=True)(f) if NUMBA else f


def _inline(f: Callable[..., Any]) -> Callable[..., Any]:
    """A step inlined into the loop (a call with many array arguments costs more than the work inside)."""
    return numba.njit(cache=True, nogil=True, inline="always")(f) if NUMBA else f


# the shared steps, compiled (the plain loop calls the very same functions uncompiled)
(advance_running, visit_value, running_integral, colmas_values, colmas_td, paper_td, row_max, colmas_reward,
 team_reward, select_action, decayed, flown_along, arrival_s) = map(_inline, (  # type: ignore[arg-type]
    idleness.advance_running, idleness.visit_value, idleness.running_integral, qlearning.colmas_values,
    qlearning.colmas_td, qlearning.paper_td, qlearning.row_max, rewards.colmas_reward, rewards.team_reward,
    exploration.select_action, exploration.decayed, legs.flown_along, legs.arrival_s))
arrival = _inline(rewards.arrival)
periodic_cycle = _jit(patterns.periodic_cycle)
settled_since = _inline(patterns.settled_since)
GREEDY = exploration.GREEDY


@_inline
def _choose(u: int, i: int, t: float, integral: float, heads: np.ndarray, design: int, rule: int,
            params: np.ndarray, ncand: np.ndarray, cand: np.ndarray, travel: np.ndarray, legs_s: np.ndarray,
            q: np.ndarray, has_q: np.ndarray, new_q: np.ndarray, counts: np.ndarray, mine: np.ndarray,
            last: np.ndarray, prev: np.ndarray, prev_f: np.ndarray, explore: np.ndarray, ubuf: np.ndarray,
            upos: np.ndarray, w: np.ndarray, busy: np.ndarray, prior: np.ndarray, total: np.ndarray) -> int:
    """``QLearningPolicy.choose`` (with the engine's reward of the leg just ended) for UAV u that has just
    reached target i at t, in the policy's array form (:class:`~colmas_app.policies.qlearning.LearnerArrays`);
    returns the action index. ``heads[j]``: how many UAVs fly to j, this one (still counted at i) included."""
    alpha, gamma, q0, inv, kappa, paper_scale, horizon_s = (params[0], params[1], params[2], params[3], params[4],
                                                            params[5], params[6])
    m = last.shape[0]
    found, own = arrival(last, mine[u], i, t)
    nc = ncand[u, i]
    if not has_q[u, i]:
        for p in range(nc):
            q[u, i, p] = q0
        has_q[u, i] = True
        new_q[counts[0]] = u * m + i
        counts[0] += 1
    ps, pa = prev[u, 0], prev[u, 1]
    if design == 1:
        if ps >= 0:
            r = team_reward(integral - prev_f[u, 2], horizon_s, paper_scale)
            q[u, ps, pa] = paper_td(q[u, ps, pa], r, row_max(q[u, i], nc), alpha, gamma)
        prev_f[u, 2] = integral
        a, pos = select_action(rule, q[u, i], nc, explore[u, 0], explore[u, 3], ubuf[u], upos[u], w)
    else:
        for p in range(nc):
            j = cand[u, i, p]
            busy[p] = (heads[j] - 1 if j == i else heads[j]) > 0
        top = colmas_values(t, nc, cand[u, i], travel[u, i], last, mine[u], busy, q[u, i], inv, prior, total)
        if ps >= 0:
            r = colmas_reward(found, prev_f[u, 1], own, kappa, inv)
            q[u, ps, pa] = colmas_td(q[u, ps, pa], r, top, prev_f[u, 0], alpha, gamma)
        a, pos = select_action(rule, total, nc, explore[u, 0], explore[u, 3], ubuf[u], upos[u], w)
        prev_f[u, 0] = prior[a]
        prev_f[u, 1] = legs_s[u, i, a]
    upos[u] = pos
    explore[u, 0] = decayed(explore[u, 0], explore[u, 2], explore[u, 1])
    prev[u, 0] = i
    prev[u, 1] = a
    return a


@_jit
def _scratch(window: int, symbols: int) -> np.ndarray:
    """Work rows of the pattern search (:func:`~colmas_app.evaluation.patterns.periodic_cycle`) as one array (one
    argument: a tuple of arrays handed through the loop costs reference counting at every arrival), made once
    per call; the search leaves them as it found them."""
    work = np.zeros((9, max(window * window + 1, symbols, window)), dtype=np.int64)
    work[1, :symbols] = -1
    return work


@_inline
def _next_uav(cur_f: np.ndarray, cur_i: np.ndarray, t_end: float, done: int,
              n_max: int) -> tuple[int, float, int]:
    """(u, t, stop): the UAV whose leg ends first (ties: the earlier leg), as the engine's heap orders arrivals,
    and when; ``stop`` is -1 to go on, 0 when that is past ``t_end``, 1 when ``n_max`` decisions are done."""
    u = 0
    for v in range(1, cur_f.shape[0]):
        if cur_f[v, 0] < cur_f[u, 0] or (cur_f[v, 0] == cur_f[u, 0] and cur_i[v, 0] < cur_i[u, 0]):
            u = v
    t = cur_f[u, 0]
    if not t <= t_end:
        return u, t, 0
    if done >= n_max:
        return u, t, 1
    return u, t, -1


@_jit
def _check(u: int, hist: np.ndarray, tint: np.ndarray, cyc: np.ndarray, sup: np.ndarray, rank: np.ndarray,
           min_repeats: int, threshold: float, work: np.ndarray) -> None:
    """``PatternTracker``'s periodic check of UAV u's history (every ``check_every`` records); ``work``: the rows
    :func:`_scratch` made."""
    window = hist.shape[1]
    recent, code_of, syms, codes, best, modes, walk, found = (work[0, :window], work[1, :rank.shape[0]],
                                                              work[2, :window], work[3, :window], work[5, :window],
                                                              work[6, :window], work[7, :window], work[8, :window])
    cnt = work[4, :window * window + 1]
    length, head = tint[u, 0], tint[u, 5]
    for x in range(length):
        recent[x] = hist[u, (head + x) % window]
    flen, fsup = periodic_cycle(recent, length, min_repeats, threshold, rank, code_of, syms, codes, cnt,
                                best, modes, walk, found)
    clen = tint[u, 4]
    same = clen == flen
    if same:
        for x in range(flen):
            if cyc[u, x] != found[x]:
                same = False
                break
    tint[u, 3] = settled_since(clen > 0, flen > 0, same, tint[u, 1], tint[u, 3])
    for x in range(flen):
        cyc[u, x] = found[x]
    tint[u, 4] = flen
    sup[u] = fsup
    tint[u, 2] = tint[u, 1]


@_inline
def _arrive(u: int, i: int, t: float, done: int, cur_f: np.ndarray, cur_i: np.ndarray, dist: np.ndarray,
            danger: np.ndarray, fstate: np.ndarray, led_last: np.ndarray, ctx_last: np.ndarray, hist: np.ndarray,
            tint: np.ndarray, cyc: np.ndarray, sup: np.ndarray, rank: np.ndarray, check_every: int,
            min_repeats: int, threshold: float, out_t: np.ndarray, out_f: np.ndarray, out_i: np.ndarray,
            work: np.ndarray) -> float:
    """UAV u reaches target i at t (visit number ``done``): ``Engine._close_leg``, ``IdlenessLedger.visit``,
    ``PatternTracker.record`` and its periodic check ; returns the
    idleness integral at t (the context's). At most 30 arguments: Python passes more as a tuple, which numba
    does not inline."""
    window = hist.shape[1]
    # Engine._close_leg (t is the leg's arrival time, so the whole path counts for the zones)
    dist[u] += flown_along(cur_f[u, 1], cur_f[u, 3], cur_f[u, 2], t)
    danger[u] += cur_i[u, 1]
    # IdlenessLedger.visit
    value, area = advance_running(fstate[0], fstate[1], fstate[2], fstate[3], t)
    fstate[0] = t
    fstate[1] = visit_value(value, t, led_last[i])
    fstate[2] = area
    led_last[i] = t
    ctx_last[i] = t
    out_t[done] = t
    out_f[done, 0] = fstate[1]
    out_f[done, 1] = fstate[2]
    out_i[done, 0] = u
    out_i[done, 1] = i
    # PatternTracker.record (a ring of the last ``window`` targets) and its periodic check
    length, head = tint[u, 0], tint[u, 5]
    if length < window:
        hist[u, (head + length) % window] = i
        tint[u, 0] = length + 1
    else:
        hist[u, head] = i
        tint[u, 5] = (head + 1) % window
    tint[u, 1] += 1
    if tint[u, 1] % check_every == 0:
        _check(u, hist, tint, cyc, sup, rank, min_repeats, threshold, work)
    # Engine._decide: the context's integral synced to t
    integral = running_integral(fstate[0], fstate[1], fstate[2], fstate[3], t)
    fstate[4] = integral
    return integral


@_inline
def _fly(u: int, i: int, j: int, p: int, t: float, cur_tgt: np.ndarray, cur_f: np.ndarray, cur_i: np.ndarray,
         istate: np.ndarray, ptime: np.ndarray, plen: np.ndarray, pdanger: np.ndarray, min_leg_s: float) -> None:
    """``Engine._fly``: UAV u leaves target i at t for target j, column p of the cached per-pair legs."""
    istate[0] += 1
    depart = t + 0.0
    cur_tgt[u] = j
    cur_f[u, 0] = arrival_s(depart, ptime[u, i, p], min_leg_s if j == i else 0.0)
    cur_f[u, 1] = depart
    cur_f[u, 2] = plen[u, i, p]
    cur_i[u, 0] = istate[0]
    cur_i[u, 1] = pdanger[u, i, p]
    cur_i[u, 2] = i


@_jit
def run_kernel(t_end: float, n_max: int, done: int, cur_tgt: np.ndarray, cur_f: np.ndarray, cur_i: np.ndarray,
               dist: np.ndarray, danger: np.ndarray, istate: np.ndarray, fstate: np.ndarray, min_leg_s: float,
               ptime: np.ndarray, plen: np.ndarray, pdanger: np.ndarray, led_last: np.ndarray,
               ctx_last: np.ndarray, design: int, rule: int, params: np.ndarray, ncand: np.ndarray,
               cand: np.ndarray, travel: np.ndarray, legs_s: np.ndarray, q: np.ndarray, has_q: np.ndarray,
               new_q: np.ndarray, counts: np.ndarray, mine: np.ndarray, last: np.ndarray, prev: np.ndarray,
               prev_f: np.ndarray, explore: np.ndarray, ubuf: np.ndarray, upos: np.ndarray, ulen: np.ndarray,
               hist: np.ndarray, tint: np.ndarray, cyc: np.ndarray, sup: np.ndarray, rank: np.ndarray,
               tparams: np.ndarray, threshold: float, out_t: np.ndarray, out_f: np.ndarray,
               out_i: np.ndarray) -> tuple[int, int, int]:
    """Arrivals in (time, leg sequence) order while they fall at or before ``t_end``.

    Per UAV u: ``cur_tgt`` target of its leg; ``cur_f`` arrival, departure, path length, speed;
    ``cur_i`` leg sequence number, danger crossings of the path, target it left (-1: none). ``tint``:
    history length, decisions, checked_at, since, current cycle length, ring head. Outputs per visit:
    time, (ledger value, area), (UAV, target). Returns (visits so far, status, UAV) with status
    0: next arrival after ``t_end``, 1: ``n_max`` reached, 2: UAV needs more exploration draws.
    """
    n_uav = cur_tgt.shape[0]
    k_max = cand.shape[2]
    w = np.empty(k_max)
    busy = np.zeros(k_max, dtype=np.bool_)
    prior = np.empty(k_max)
    total = np.empty(k_max)
    check_every, min_repeats = tparams[0], tparams[2]
    work = _scratch(hist.shape[1], rank.shape[0])
    heads = np.zeros(last.shape[0], dtype=np.int64)
    for v in range(n_uav):
        heads[cur_tgt[v]] += 1
    while True:
        u, t, stop = _next_uav(cur_f, cur_i, t_end, done, n_max)
        if stop >= 0:
            return done, stop, -1
        i = cur_tgt[u]
        if rule != GREEDY and ncand[u, i] > 1 and upos[u] + 2 > ulen[u]:
            return done, 2, u
        integral = _arrive(u, i, t, done, cur_f, cur_i, dist, danger, fstate, led_last, ctx_last, hist, tint, cyc,
                           sup, rank, check_every, min_repeats, threshold, out_t, out_f, out_i, work)
        # Engine._decide → policy.choose
        a = _choose(u, i, t, integral, heads, design, rule, params, ncand, cand, travel, legs_s, q, has_q,
                    new_q, counts, mine, last, prev, prev_f, explore, ubuf, upos, w, busy, prior, total)
        # Engine._fly from target i
        j = cand[u, i, a]
        heads[i] -= 1
        heads[j] += 1
        _fly(u, i, j, a, t, cur_tgt, cur_f, cur_i, istate, ptime, plen, pdanger, min_leg_s)
        done += 1


@_jit
def run_hpcc(t_end: float, n_max: int, done: int, cur_tgt: np.ndarray, cur_f: np.ndarray, cur_i: np.ndarray,
             dist: np.ndarray, danger: np.ndarray, istate: np.ndarray, fstate: np.ndarray, min_leg_s: float,
             ptime: np.ndarray, plen: np.ndarray, pdanger: np.ndarray, planned: np.ndarray, led_last: np.ndarray,
             ctx_last: np.ndarray, seen: np.ndarray, mine: np.ndarray, came_from: np.ndarray, goal: np.ndarray,
             budget_m: np.ndarray, cost_m: np.ndarray, costs: np.ndarray, allowed: np.ndarray,
             eligible: np.ndarray, denominator: np.ndarray, slack: float, claimed: np.ndarray, hist: np.ndarray,
             tint: np.ndarray, cyc: np.ndarray, sup: np.ndarray, rank: np.ndarray, tparams: np.ndarray,
             threshold: float, out_t: np.ndarray, out_f: np.ndarray, out_i: np.ndarray) -> tuple[int, int, int]:
    """:func:`run_kernel` with the ``hpcc`` baseline deciding (:func:`~colmas_app.policies.hpcc_kernel.step` over
    the policy's arrays, :class:`~colmas_app.policies.baselines.HpccArrays`). Any target may be next, so the
    per-pair legs (U, M, M) are planned on demand: when a UAV chooses a pair not ``planned`` yet, the call
    returns status 3 with the UAV, target and choice in ``istate[1:4]``; the caller plans it and calls again,
    which first flies that leg. The reward book (``seen``, ``mine``, ``came_from``) is kept as
    ``RewardBook.decide`` keeps it; the reward's value is not needed (hpcc does not learn, the rewards are
    pure functions)."""
    check_every, min_repeats = tparams[0], tparams[2]
    work = _scratch(hist.shape[1], rank.shape[0])
    if istate[1] >= 0:  # the leg chosen before the last return
        u, i, j = istate[1], istate[2], istate[3]
        _fly(u, i, j, j, cur_f[u, 0], cur_tgt, cur_f, cur_i, istate, ptime, plen, pdanger, min_leg_s)
        istate[1] = -1
    while True:
        u, t, stop = _next_uav(cur_f, cur_i, t_end, done, n_max)
        if stop >= 0:
            return done, stop, -1
        i = cur_tgt[u]
        _arrive(u, i, t, done, cur_f, cur_i, dist, danger, fstate, led_last, ctx_last, hist, tint, cyc, sup, rank,
                check_every, min_repeats, threshold, out_t, out_f, out_i, work)
        # RewardBook.decide, then Engine._decide → HpccPolicy.choose
        arrival(seen, mine[u], i, t)
        came_from[u] = i
        j = hpcc_step(u, i, t, goal, cur_tgt, budget_m, cost_m, costs[u, i], ctx_last, allowed[u, i],
                      eligible[u, i], denominator[u, i], claimed, slack)
        done += 1
        if not planned[u, i, j]:
            istate[1], istate[2], istate[3] = u, i, j
            return done, 3, u
        _fly(u, i, j, j, t, cur_tgt, cur_f, cur_i, istate, ptime, plen, pdanger, min_leg_s)
