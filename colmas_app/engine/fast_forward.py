"""Fast-forward through static stretches: many arrivals in one compiled (numba) call, then written back.

While nothing moves, no timed event falls inside the stretch and the policy gives its state as arrays
(:meth:`colmas_app.policies.qlearning.QLearningPolicy.to_arrays`), the engine's event loop
(arrival → ledger visit → pattern record → learner decision → next leg) runs compiled
(:mod:`colmas_app.engine.fast_kernel`, a driver over the same step functions the plain loop calls) on
arrays: per-UAV target-to-target leg times, lengths and danger-zone crossings of the cached paths, the
learner's arrays, last-visit times and each UAV's current leg. The ``hpcc`` baseline runs the same way
(:meth:`colmas_app.policies.baselines.HpccPolicy.to_arrays`; ``fast_kernel.run_hpcc`` calls the policy's own
compiled step, and plans each UAV's leg between two targets when it first chooses it). Afterwards the Python
objects get the results through their public state: the ledger's :meth:`~colmas_app.evaluation.idleness.IdlenessLedger.extend_visits`,
the tracker's and the learner's ``from_arrays``, the explorers' positions in their blocks, distances,
crossings, ``engine.visits``, legs and the heap. The steps being the same functions, both paths give the
same visits bit for bit (tests/engine/test_fast_forward.py).

Without numba, or when anything else holds (a ``stop`` callback, ``on_visit``, ``check_choices``, a policy
without a kernel, an unsynchronised learner), :meth:`FastForward.advance` does nothing and the slow
loop runs. Compiled code is cached on disk (``cache=True``): the first call on a machine compiles.
"""

from __future__ import annotations

import gc
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from colmas_app.engine.engine import MIN_LEG_S, Leg, Visit
from colmas_app.engine.fast_kernel import CHUNK, FLOAT_STATE, INT_STATE, NUMBA, run_hpcc, run_kernel
from colmas_app.engine.rewards import COMPILED_REWARDS
from colmas_app.policies.base import FastPolicy
from colmas_app.policies.exploration import Explorer
from colmas_app.policies.qlearning import LearnerArrays  # loaded already (fast_kernel compiles its steps)

if TYPE_CHECKING:  # baselines not at run time: it loads the tour solvers (scipy, elkai: ~23 MB) the Q-learner never needs
    from colmas_app.engine.engine import Engine
    from colmas_app.policies.baselines import HpccArrays

__all__ = ["FastForward", "available"]


def available() -> bool:
    """Whether the compiled path can run at all (numba is installed)."""
    return NUMBA


class _Pairs:
    """Per UAV, target and action: leg time, length and danger-zone crossings of the (cached) path."""

    def __init__(self, engine: Engine, arrays: LearnerArrays) -> None:
        space = engine.space
        ids = space.target_ids
        n, m, k = arrays.cand.shape
        self.time = np.zeros((n, m, k))
        self.length = np.zeros((n, m, k))
        self.danger = np.zeros((n, m, k), dtype=np.int64)
        for u, uav in enumerate(space.uavs):
            speed = space.uavs[uav].speed_mps
            for i in range(m):
                for p in range(int(arrays.ncand[u, i])):
                    path = space.plan(uav, space.target_position(ids[i]), ids[int(arrays.cand[u, i, p])],
                                      from_target=ids[i])
                    self.time[u, i, p] = path.length_m / speed
                    self.length[u, i, p] = path.length_m
                    self.danger[u, i, p] = space.danger_crossings(path)
        # planning may leave per-UAV traces (a graph space notes where each UAV's latest leg ends): plan each
        # UAV's current leg target again, which leaves them as the slow loop's latest plan left them
        for uav, leg in engine.legs.items():
            space.plan(uav, space.target_position(leg.target), leg.target, from_target=leg.target)
        self.finite = bool(np.isfinite(self.time).all())


class _LazyPairs:
    """:class:`_Pairs` for a policy that may fly from any target to any other (hpcc): (U, M, M), each pair
    planned when a UAV first chooses it (:func:`~colmas_app.engine.fast_kernel.run_hpcc` asks)."""

    def __init__(self, engine: Engine) -> None:
        self.space = engine.space
        n, m = len(self.space.uavs), len(self.space.target_ids)
        self.time = np.zeros((n, m, m))
        self.length = np.zeros((n, m, m))
        self.danger = np.zeros((n, m, m), dtype=np.int64)
        self.planned = np.zeros((n, m, m), dtype=np.bool_)

    def plan(self, uavs: list[str], u: int, i: int, j: int) -> None:
        """Plan UAV u's leg from target i to j (the leg it flies next: it leaves the space's per-UAV traces
        as the plain loop's plan of that leg does)."""
        space, ids, uav = self.space, self.space.target_ids, uavs[u]
        path = space.plan(uav, space.target_position(ids[i]), ids[j], from_target=ids[i])
        self.time[u, i, j] = path.length_m / space.uavs[uav].speed_mps
        self.length[u, i, j] = path.length_m
        self.danger[u, i, j] = space.danger_crossings(path)
        self.planned[u, i, j] = True


class _Draws:
    """The explorers' unused draws as one array (a row per UAV). When the compiled loop needs more for a UAV,
    its explorer refills itself (:meth:`~colmas_app.policies.exploration.Explorer.refill`, as on the plain
    loop); afterwards each explorer's position in its block is where the compiled loop left it."""

    def __init__(self, explorers: list[Explorer], cached: dict[int, tuple[list[float], np.ndarray]]) -> None:
        self.explorers = explorers
        self.cached = cached
        """Each explorer's block as an array, kept while the block is the same list."""
        self.pos = np.array([e.used for e in explorers], dtype=np.int64)
        self._pack()

    def _row(self, e: Explorer) -> np.ndarray:
        hit = self.cached.get(id(e))
        if hit is None or hit[0] is not e.block:
            hit = self.cached[id(e)] = (e.block, np.array(e.block, dtype=float))
        return hit[1]

    def _pack(self) -> None:
        rows = [self._row(e) for e in self.explorers]
        self.length = np.array([r.size for r in rows], dtype=np.int64)
        self.buf = np.zeros((len(rows), max(1, int(self.length.max()))))
        for u, r in enumerate(rows):
            self.buf[u, : r.size] = r

    def grow(self, u: int) -> None:
        e = self.explorers[u]
        e.used = int(self.pos[u])
        e.refill()
        self.pos[u] = e.used
        self._pack()

    def store(self) -> None:
        for u, e in enumerate(self.explorers):
            e.used = int(self.pos[u])


class FastForward:
    """The compiled fast path of one engine (created by the engine on first use)."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._pairs: tuple[tuple[Any, ...], _Pairs] | None = None
        self._lazy: tuple[tuple[Any, ...], _LazyPairs] | None = None
        self._buffers: dict[int, tuple[list[float], np.ndarray]] = {}
        self.batches = 0
        """Compiled calls made (for tests and benchmarks)."""
        self.decisions = 0
        """Decisions the compiled path made."""

    # ------------------------------------------------------------------ entry
    def advance(self, t_end: float) -> int:
        """Process every arrival up to ``t_end`` in compiled chunks when the fast path applies; returns the
        number of decisions made (0: the slow loop does all the work)."""
        total = 0
        while True:
            arrays = self._arrays()
            if arrays is None:
                return total
            done = self._chunk(arrays, t_end)
            total += done
            self.decisions += done
            self.engine.watchdog.tick(self.engine.time_s, "compiled path", decisions=done)
            if done < CHUNK:
                return total

    def _arrays(self) -> LearnerArrays | HpccArrays | None:
        e = self.engine
        space, ctx = e.space, e.ctx
        if (not NUMBA or not isinstance(e.policy, FastPolicy) or e.on_visit is not None or e.check_choices or space.moving()
                or ctx.hold_s or not e.heap or e.passes or space.passes_nodes or e.pending is not None
                or list(space.uavs) != list(ctx.uav_ids)):
            return None
        live = set(e.heap)
        for u in space.uavs:
            leg = e.legs.get(u)
            if leg is None or leg.target not in ctx.index or ctx.heading.get(u) != leg.target \
                    or (leg.arrive_s, leg.seq, u) not in live:
                return None
        if set(e.ledger.target_ids) != set(ctx.target_ids) or len(e.ledger.target_ids) != len(ctx.target_ids):
            return None
        arrays = e.policy.to_arrays(ctx)
        if arrays is None:
            return None
        if not isinstance(arrays, LearnerArrays):  # hpcc's: the reward's value is not needed, only its book
            return arrays if type(e.reward) in COMPILED_REWARDS else None
        if type(e.reward) is not COMPILED_REWARDS[arrays.design]:
            return None
        return arrays if self._pairs_for(arrays).finite else None

    def _pairs_for(self, arrays: LearnerArrays) -> _Pairs:
        key = (self.engine.space.version, id(self.engine.space), arrays.cand.tobytes(), arrays.ncand.tobytes())
        if self._pairs is None or self._pairs[0] != key:
            self._pairs = (key, _Pairs(self.engine, arrays))
        return self._pairs[1]

    # ------------------------------------------------------------------ one compiled chunk
    def _chunk(self, arrays: LearnerArrays | HpccArrays, t_end: float) -> int:
        e = self.engine
        space, ctx, ledger, tracker = e.space, e.ctx, e.ledger, e.tracker
        uavs = list(space.uavs)
        index = ctx.index
        legs = [e.legs[u] for u in uavs]
        cur_tgt = np.array([index[leg.target] for leg in legs], dtype=np.int64)
        cur_f = np.array([(leg.arrive_s, leg.depart_s, leg.path.length_m, leg.speed_mps) for leg in legs], dtype=float)
        cur_i = np.array([(leg.seq, space.danger_crossings(leg.path), -1) for leg in legs], dtype=np.int64)
        dist = np.array([e.distance_m[u] for u in uavs], dtype=float)
        danger = np.array([e.danger_crossings[u] for u in uavs], dtype=np.int64)
        led_last = np.array([ledger.last_visit(t) for t in ctx.target_ids], dtype=float)
        istate = np.zeros(INT_STATE, dtype=np.int64)
        istate[0], istate[1] = e._seq, -1
        fstate = np.zeros(FLOAT_STATE)
        fstate[:4] = (*ledger.running(), float(len(ledger.target_ids)))
        ctx_last = np.array(ctx.last_visit_s, dtype=float)

        tracks = tracker.to_arrays(uavs, ctx.target_ids)
        out_t = np.empty(CHUNK)
        out_f = np.empty((CHUNK, 2))
        out_i = np.empty((CHUNK, 2), dtype=np.int64)
        done = 0
        if not isinstance(arrays, LearnerArrays):  # hpcc's
            book = e.reward_state
            seen = np.array(book.seen, dtype=float)
            mine = np.array([book.mine.get(u, [-math.inf] * len(seen)) for u in uavs], dtype=float).reshape(len(uavs), -1)
            came_from = np.array([book.came_from.get(u, -1) for u in uavs], dtype=np.int64)
            pairs = self._hpcc_pairs()
            claimed = np.zeros(len(ctx.target_ids), dtype=np.uint8)
            while True:
                done, status, who = run_hpcc(
                    t_end, CHUNK, done, cur_tgt, cur_f, cur_i, dist, danger, istate, fstate, MIN_LEG_S,
                    pairs.time, pairs.length, pairs.danger, pairs.planned, led_last, ctx_last, seen, mine, came_from,
                    arrays.goal, arrays.budget_m, arrays.cost_m, arrays.costs, arrays.allowed, arrays.eligible,
                    arrays.denominator, arrays.slack, claimed,
                    tracks.hist, tracks.counts, tracks.cycle, tracks.support, tracks.rank, tracks.params,
                    tracks.threshold, out_t, out_f, out_i)
                if status != 3:
                    break
                pairs.plan(uavs, who, int(istate[2]), int(istate[3]))
        else:
            learner_pairs = self._pairs_for(arrays)
            draws = _Draws(arrays.explorers, self._buffers)
            while True:
                done, status, who = run_kernel(
                    t_end, CHUNK, done, cur_tgt, cur_f, cur_i, dist, danger, istate, fstate, MIN_LEG_S,
                    learner_pairs.time, learner_pairs.length, learner_pairs.danger, led_last, ctx_last,
                    arrays.design, arrays.rule, arrays.params, arrays.ncand, arrays.cand, arrays.travel,
                    arrays.legs_s, arrays.q, arrays.has_q, arrays.new_q, arrays.counts, arrays.mine, arrays.last,
                    arrays.prev, arrays.prev_f, arrays.explore, draws.buf, draws.pos, draws.length,
                    tracks.hist, tracks.counts, tracks.cycle, tracks.support, tracks.rank, tracks.params,
                    tracks.threshold, out_t, out_f, out_i)
                if status != 2:
                    break
                draws.grow(who)
            draws.store()
            seen, mine, came_from = arrays.last, arrays.mine, arrays.prev[:, 0]
        self.batches += 1
        if done == 0:
            return 0
        assert isinstance(e.policy, FastPolicy)
        e.policy.from_arrays(arrays)
        self._store_ledger(out_t[:done], out_f[:done], out_i[:done], uavs, fstate)
        firsts = np.unique(out_i[:done, 0], return_index=True)[1]
        tracker.from_arrays(tracks, uavs, out_i[np.sort(firsts), 0].tolist())  # new tracks in order of first record
        self._store_engine(done, out_t[:done], out_i[:done], uavs, cur_tgt, cur_f, cur_i, dist, danger,
                           istate, fstate, ctx_last)
        self._store_rewards(seen, mine, came_from, uavs, [leg.seq for leg in legs])
        return done

    def _hpcc_pairs(self) -> _LazyPairs:
        key = (self.engine.space.version, id(self.engine.space))
        if self._lazy is None or self._lazy[0] != key:
            self._lazy = (key, _LazyPairs(self.engine))
        return self._lazy[1]

    def _store_rewards(self, seen: np.ndarray, mine: np.ndarray, came_from: np.ndarray, uavs: list[str],
                       seq_before: list[int]) -> None:
        """The engine's reward book-keeping as the decisions of the stretch left it (the compiled loop kept the
        same book: the learner's copy of it, or hpcc's)."""
        e = self.engine
        state = e.reward_state
        state.seen = seen.tolist()
        for u, uav in enumerate(uavs):
            state.mine[uav] = mine[u].tolist()
            at = int(came_from[u])
            if at >= 0:
                state.came_from[uav] = at
            else:
                state.came_from.pop(uav, None)
            if e.legs[uav].seq != seq_before[u]:  # it decided in the stretch, last when its leg departed
                state.integral_at[uav] = e.ledger.integral(e.legs[uav].depart_s)

    # ------------------------------------------------------------------ write-back
    def _store_ledger(self, times: np.ndarray, vals: np.ndarray, who: np.ndarray, uavs: list[str],
                      fstate: np.ndarray) -> None:
        ledger = self.engine.ledger
        ledger.extend_visits(times, who[:, 1], self.engine.ctx.target_ids, who[:, 0], uavs, vals[:, 0], vals[:, 1])
        assert ledger.running() == tuple(float(x) for x in fstate[:3]), "the compiled ledger state differs"

    def _store_engine(self, done: int, times: np.ndarray, who: np.ndarray, uavs: list[str],
                      cur_tgt: np.ndarray, cur_f: np.ndarray, cur_i: np.ndarray, dist: np.ndarray,
                      danger: np.ndarray, istate: np.ndarray, fstate: np.ndarray, ctx_last: np.ndarray) -> None:
        e = self.engine
        space, ctx = e.space, e.ctx
        ids = ctx.target_ids
        # the cyclic collector would walk the growing heap again and again while tens of thousands of visits
        # (which hold no cycles) are made: pausing it makes this 2-4x faster
        collecting = gc.isenabled()
        gc.disable()
        try:
            keep = -e.visits.maxlen if e.visits.maxlen is not None else 0  # only the latest are kept anyway
            e.visits.extend(map(Visit, times[keep:].tolist(), map(uavs.__getitem__, who[keep:, 0].tolist()),
                                map(ids.__getitem__, who[keep:, 1].tolist())))
            e.visit_count += done
        finally:
            if collecting:
                gc.enable()
        for u, uav in enumerate(uavs):
            e.distance_m[uav] = float(dist[u])
            e.danger_crossings[uav] = int(danger[u])
            seq = int(cur_i[u, 0])
            if seq == e.legs[uav].seq:
                continue
            at = ids[int(cur_i[u, 2])]
            target = ids[int(cur_tgt[u])]
            path = space.plan(uav, space.target_position(at), target, from_target=at)
            e.legs[uav] = Leg(target, path, float(cur_f[u, 1]), space.uavs[uav].speed_mps, seq,
                              space.target_position(target), MIN_LEG_S if target == at else 0.0)
            e.last_target[uav] = at
            ctx.heading[uav] = target
        e.heap = [(leg.arrive_s, leg.seq, u) for u, leg in e.legs.items()]
        e.heap.sort()
        e._seq = int(istate[0])
        e.decisions += done
        e.time_s = float(times[-1])
        ctx.last_visit_s[:] = ctx_last
        ctx.time_s = e.time_s
        ctx.idleness_integral = float(fstate[4])
        assert all(e.legs[u].arrive_s == float(cur_f[k, 0]) for k, u in enumerate(uavs)), \
            "a rebuilt leg arrives at another time than the compiled one"
