"""The patrol learner: decentralised tabular Q-learning over "which target next" (paper §3-§4).

Each UAV keeps its own Q table (a dict from state tuples to one value per candidate action), its own
exploration schedule and its own memory of its visits; no UAV reads another's table. What they share
is the central node's knowledge in the :class:`PatrolContext`: last-visit times, the running idleness
integral and the announced headings. Both designs update Q(s,a) ← (1−α)Q(s,a) + α(r + γ max Q(s',a'))
on arrival; actions are the UAV's candidate targets (:mod:`~colmas_app.policies.candidates`).

``paper``
    State s = (last visited target,). Reward over the UAV's k-th transition r = −I(t_k)·Δt_k / T, taken
    exactly as the increase of ∫I dt between this UAV's consecutive decisions, divided by T.
``colmas`` (default)
    The same tabular Q̃(last target, a), plus a fixed prior ("a biased policy exploiting prior
    heuristics knowledge", paper §6): Q(s,a) = h(s,a) + Q̃(last, a), with the state s holding the
    candidates' idleness, whether this UAV was the last to visit each (its territory), the leg times
    and the others' headings:  h = [(1 + b·own)·idle − κ·leg] / S,  b = :data:`TERRITORY_WEIGHT`,
    κ = :data:`TRAVEL_WEIGHT`·M/n; candidates another UAV heads to are avoided unless all are. The reward
    is what h predicts, as it turned out on arrival: r = [(1 + b·own)·(g − leg) − κ·leg] / S, g the
    idleness found (less than the leg when another UAV got there first), so Q̃ learns interceptions
    and look-ahead. Only Q̃ is learned; the TD error is the usual r + γ max Q(s',·) − Q(s,a).

Scales: rewards are divided by their size under a random walk (S = M·c̄/(n·v̄), the idleness of a
target at a visit, c̄ the mean travel cost; the paper's reward by M·(S/2)·(c̄/v̄)/T), so temperatures
mean the same on every scenario and horizon. Initial values: Q₀ = initial_q / (1 − γ) (optimistic) for
``paper``, Q̃₀ = 0 for ``colmas``.

Why this design, and what else was measured (the paper's reward, difference rewards, habit bonuses,
the reactive rules, the territory and travel weights): ``docs/learning.md``. The reward of each
transition is computed by the environment (:mod:`colmas_app.engine.rewards`) and read from
``ctx.rewards``; the learner never computes it.
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence, Sequence
from dataclasses import dataclass, field, replace
from typing import get_args

import numpy as np

from colmas_app.policies.base import PatrolContext
from colmas_app.policies.candidates import CandidateMode, CandidateSets, build_candidates
from colmas_app.policies.exploration import Explorer
from colmas_app.policies.scales import TERRITORY_WEIGHT, TRAVEL_WEIGHT, reward_scales
from colmas_app.scenario.model import LearnerDesign, LearningSettings

__all__ = [
    "BUSY_PENALTY",
    "COLMAS_TEMPERATURE_UNIT",
    "TERRITORY_WEIGHT",
    "TRAVEL_WEIGHT",
    "LearnerArrays",
    "QLearningPolicy",
    "colmas_td",
    "colmas_values",
    "paper_td",
    "row_max",
    "reward_scales",
    "shared_tour",
]

BUSY_PENALTY = 1e6
"""Subtracted from candidates another UAV is heading to (they are chosen only when all are)."""
COLMAS_TEMPERATURE_UNIT = 0.1
"""The ``colmas`` softmax temperature counts in tenths of a typical reward: sensible candidates' values
differ by ~0.1 S, and at the default floor (0.02) a unit of 1 kept small territories switching order
(never converged in 3·10⁶ s on paper_25targets_5uavs); 0.1 converges there in ~10⁶ s."""

State = tuple[str, ...]


def colmas_values(t_s: float, n: int, cand: Sequence[int], travel: Sequence[float], last: Sequence[float],
                  mine: Sequence[float], busy: Sequence[bool], q: Sequence[float], inv_scale: float,
                  prior: MutableSequence[float], total: MutableSequence[float]) -> float:
    """The ``colmas`` step at time ``t_s``: for each of the ``n`` actions (target ``cand[p]``, priced
    ``travel[p]`` = κ·leg) its prior h into ``prior`` and h + Q̃ (less :data:`BUSY_PENALTY` when ``busy[p]``:
    another UAV heads there) into ``total``; returns max(total). ``last``/``mine``: last visits by anyone /
    by this UAV, per target.

    This, :func:`colmas_td` and :func:`paper_td` are the learner's steps, plain functions over numbers and
    sequences (lists here, arrays in the engine's compiled path, which compiles them as they are)."""
    top = -math.inf
    for p in range(n):
        j = cand[p]
        seen = last[j]
        idle = t_s - seen
        h = ((idle + TERRITORY_WEIGHT * idle if mine[j] == seen else idle) - travel[p]) * inv_scale
        prior[p] = h
        v = h + q[p] - BUSY_PENALTY if busy[p] else h + q[p]
        total[p] = v
        if p == 0 or v > top:
            top = v
    return top


def colmas_td(q: float, reward: float, top: float, prior: float, alpha: float, gamma: float) -> float:
    """Q̃(s,a) after the TD step r + γ max Q(s',·) − Q(s,a), with Q(s,a) = ``prior`` + ``q``."""
    return q + alpha * (reward + gamma * top - prior - q)


def paper_td(q: float, reward: float, top: float, alpha: float, gamma: float) -> float:
    """Q(s,a) ← (1−α)Q(s,a) + α(r + γ max Q(s',·)) (the paper's update)."""
    return (1.0 - alpha) * q + alpha * (reward + gamma * top)


def row_max(values: Sequence[float], n: int) -> float:
    """max(values[:n]) (n ≥ 1)."""
    top = values[0]
    for p in range(1, n):
        if values[p] > top:
            top = values[p]
    return top


def shared_tour(cost_m: np.ndarray) -> list[int]:
    """One TSP tour over all targets (unreachable pairs priced far above any real leg)."""
    from colmas_app.policies.tsp import solve_tour

    m = cost_m.shape[0]
    if m < 3:
        return list(range(m))
    finite = np.isfinite(cost_m)
    big = 10.0 * float(cost_m[finite].max()) if finite.any() else 1.0
    return [int(i) for i in solve_tour(np.where(finite, cost_m, big))]


@dataclass(slots=True)
class _Agent:
    """One UAV's private learner state."""

    explorer: Explorer
    sets: CandidateSets | None = None
    cands: tuple[tuple[int, ...], ...] = ()
    cand_ids: tuple[tuple[str, ...], ...] = ()
    legs_s: tuple[tuple[float, ...], ...] = ()
    travel: tuple[tuple[float, ...], ...] = ()
    """Per target, per candidate: κ·leg time, the price of the leg in seconds of idleness."""
    q: dict[State, list[float]] = field(default_factory=dict)
    mine: dict[str, float] = field(default_factory=dict)
    """When this UAV last visited each target (its own memory), by id: kept across world changes."""
    mine_list: list[float] = field(default_factory=list)
    """The same memory by target index (the hot path's copy; saved into ``mine`` on a rebuild)."""
    prev_q: list[float] | None = None
    """The Q row of the previous decision's state (None: none to update on arrival)."""
    prev_a: int = 0
    """The previous decision's action index."""
    prev_h: float = 0.0
    """The prior h of the previous action (``colmas``: Q = h + Q̃)."""
    prev_leg_s: float = 0.0
    """The previous action's leg time as the learner priced it."""
    prev_integral: float = 0.0
    """∫I dt at the previous decision (``paper``: the team reward is its growth)."""


@dataclass(slots=True)
class LearnerArrays:
    """A :class:`QLearningPolicy`'s state as arrays, for a compiled stretch of decisions.

    Made by :meth:`QLearningPolicy.to_arrays`, changed in place by the compiled path
    (:mod:`colmas_app.engine.fast_kernel`, which calls the same steps as :meth:`QLearningPolicy.choose`:
    :func:`colmas_values`, :func:`colmas_td`, :func:`paper_td` and the explorer's
    :func:`~colmas_app.policies.exploration.select_action`), taken back by :meth:`QLearningPolicy.from_arrays`.
    Indices: UAV ``u`` in ``ctx.uav_ids`` order, target ``i``, action ``p``.
    """

    design: int
    """0: ``colmas``, 1: ``paper``."""
    rule: int
    """The explorers' rule (:data:`~colmas_app.policies.exploration.RULES`)."""
    params: np.ndarray
    """α, γ, Q₀, 1/S, κ, the paper's reward scale, T."""
    ncand: np.ndarray
    """(U, M) number of actions from each target."""
    cand: np.ndarray
    """(U, M, K) target index of each action."""
    travel: np.ndarray
    """(U, M, K) κ·leg time of each action [s]."""
    legs_s: np.ndarray
    """(U, M, K) leg time of each action as the learner prices it [s]."""
    q: np.ndarray
    """(U, M, K) the Q table (Q̃ for ``colmas``) of state (i,)."""
    has_q: np.ndarray
    """(U, M) whether state (i,) is in the table yet."""
    new_q: np.ndarray
    """(U·M,) states u·M + i added to the tables during the stretch, in order; ``counts[0]`` of them."""
    mine: np.ndarray
    """(U, M) when each UAV last visited each target."""
    last: np.ndarray
    """(M,) the learner's last-visit mirror."""
    prev: np.ndarray
    """(U, 2) previous state (-1: none) and action."""
    prev_f: np.ndarray
    """(U, 3) previous prior h, leg time, idleness integral."""
    explore: np.ndarray
    """(U, 4) exploration level, floor, decay, value scale."""
    explorers: list[Explorer]
    """The UAVs' explorers (their random blocks are fed to the compiled code by the engine)."""
    counts: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    """[0]: how many entries of ``new_q`` are used."""


class _CandidatePolicy:
    """Shared machinery: per-UAV candidate sets rebuilt when the world changes, and a last-visit mirror."""

    name = "candidates"

    def __init__(self, settings: LearningSettings | None = None, *, candidates: CandidateMode = "nearest+tour",
                 reheat: float = 0.3) -> None:
        self.settings = settings if settings is not None else LearningSettings()
        self.mode: CandidateMode = candidates
        self.reheat = reheat
        """On a world change each explorer goes back to at least this fraction of its start level."""
        self.agents: dict[str, _Agent] = {}
        self._version = -1
        self._ids: list[str] = []
        self._index: dict[str, int] = {}
        self._last: list[float] = []
        self._travel = 0.0
        """κ: the price of one second of flight in seconds of idleness (``TRAVEL_WEIGHT`` × M/n)."""
        self._seed = np.random.SeedSequence(0)

    def reset(self, ctx: PatrolContext, seed: np.random.SeedSequence) -> None:
        self._seed = seed
        self.agents = {}
        self._rebuild(ctx)

    def world_changed(self, ctx: PatrolContext) -> None:
        old = {u: a.cand_ids for u, a in self.agents.items()}
        old_ids = self._ids
        self._rebuild(ctx)
        for u, a in self.agents.items():
            if u in old:
                self._carry_over(a, old[u], old_ids)
                a.explorer.reheat(self.reheat)

    def candidates(self, uav: str, target: str) -> tuple[str, ...]:
        """The UAV's candidate targets from ``target``, in action order (cheapest first)."""
        return self.agents[uav].cand_ids[self._index[target]]

    def _new_agent(self) -> _Agent:
        rng = np.random.default_rng(self._seed.spawn(1)[0])
        return _Agent(Explorer(self.settings.exploration, rng))

    def _rebuild(self, ctx: PatrolContext) -> None:
        for agent in self.agents.values():
            agent.mine = dict(zip(self._ids, agent.mine_list, strict=True))
        self._version = ctx.version
        self._ids = list(ctx.target_ids)
        self._index = dict(ctx.index)
        self._last = [float(v) for v in ctx.last_visit_s]
        self.agents = {u: self.agents[u] if u in self.agents else self._new_agent() for u in ctx.uav_ids}
        cost = np.asarray(ctx.cost_m, dtype=float)
        self._travel = TRAVEL_WEIGHT * len(self._ids) / max(1, len(ctx.uav_ids))
        tour = shared_tour(cost) if self.mode == "nearest+tour" and len(self._ids) > 2 else None
        mode: CandidateMode = self.mode if tour is not None else "nearest"
        for u, a in self.agents.items():
            a.sets = build_candidates(ctx, u, self.settings.actions, mode=mode, tour=tour)
            a.cands = a.sets.actions
            a.cand_ids = tuple(tuple(self._ids[j] for j in row) for row in a.cands)
            speed = max(ctx.speed_mps.get(u, 1.0), 1e-9)
            a.legs_s = tuple(tuple(float(cost[i, j]) / speed for j in row) for i, row in enumerate(a.cands))
            a.travel = tuple(tuple(self._travel * leg for leg in legs) for legs in a.legs_s)
            a.mine_list = [a.mine.get(t, -np.inf) for t in self._ids]
            a.prev_q = None
        self._scales(ctx)

    def _scales(self, ctx: PatrolContext) -> None:
        """Hook: reward scales of the learner."""

    def _carry_over(self, agent: _Agent, old_cands: tuple[tuple[str, ...], ...], old_ids: list[str]) -> None:
        """Hook: keep what was learned for states and actions that still exist."""

    def _sync(self, ctx: PatrolContext) -> None:
        if ctx.version != self._version or len(ctx.target_ids) != len(self._ids):
            self.world_changed(ctx)

    def _arrive(self, agent: _Agent, i: int, t: float) -> None:
        """Record a visit of target i at t in the learner's memory (last visits, and this UAV's own)."""
        self._last[i] = t
        agent.mine_list[i] = t

    def _choose_away(self, uav: str, ctx: PatrolContext) -> str:
        """Away from any target (start, re-routed leg): the most idle of the k nearest allowed targets
        no other UAV is heading to (nearest first on ties)."""
        costs = ctx.costs_from(uav, None)
        ok = ctx.allowed_next(uav, None)
        agent = self.agents[uav]
        if agent.sets is not None:
            visitable = np.array(agent.sets.visitable, dtype=bool)
            if (ok & visitable).any():
                ok &= visitable
        heads = set(ctx.heading.values())
        free = ok & np.array([t not in heads for t in ctx.target_ids], dtype=bool)
        pool = np.flatnonzero(free if free.any() else ok)
        if pool.size == 0:
            raise RuntimeError(f"{uav} has no target it may fly to")
        near = pool[np.argsort(costs[pool], kind="stable")[: max(1, self.settings.actions)]]
        agent.prev_q = None
        return ctx.target_ids[int(near[int(np.argmin(ctx.last_visit_s[near]))])]


class QLearningPolicy(_CandidatePolicy):
    """Decentralised tabular Q-learning (see the module docstring for the two designs).

    ``candidates`` defaults to the paper's k nearest for ``paper`` and to k nearest ∪ tour neighbours
    for ``colmas``; ``reheat`` is the fraction of the start temperature a world change restores.
    """

    compiled = False
    """Its decisions run compiled only in the engine's compiled stretches (:meth:`to_arrays`), which load numba."""

    def __init__(self, settings: LearningSettings | None = None, *, candidates: CandidateMode | None = None,
                 reheat: float = 0.3) -> None:
        settings = settings if settings is not None and settings.learner != "planned" else replace(settings or LearningSettings(), learner="colmas")  # noqa: E501  ("planned" is policies.plan_learner)
        learner = (settings or LearningSettings()).learner
        super().__init__(settings, candidates=candidates or ("nearest" if learner == "paper" else "nearest+tour"),
                         reheat=reheat)
        s = self.settings
        # ranges and options are checked when a scenario is read (colmas_app.scenario.validation)
        assert s.learner in get_args(LearnerDesign) and 0.0 < s.alpha <= 1.0 and 0.0 <= s.gamma < 1.0, s
        self.learner = s.learner
        self.name = f"qlearning-{s.learner}"
        self.q0 = s.initial_q / (1.0 - s.gamma) if s.learner == "paper" else 0.0
        self._unit = 1.0 if s.learner == "paper" else COLMAS_TEMPERATURE_UNIT
        """Initial action value: optimistic for ``paper``; 0 for ``colmas``, whose prior already sends
        UAVs to neglected targets (optimistic values there pull them toward unseen states: 1.24 vs 1.14)."""
        self._inv_scale = 1.0
        self._paper_scale = 1.0
        self._fast_actions_of: tuple[tuple[object, ...], tuple[np.ndarray, ...]] | None = None

    def _new_agent(self) -> _Agent:
        agent = super()._new_agent()
        agent.explorer.value_scale = self._unit
        return agent

    def _scales(self, ctx: PatrolContext) -> None:
        idle_s, leg_s = reward_scales(ctx)
        self._inv_scale = 1.0 / idle_s
        # ∫I dt over one leg under a random walk: M targets at mean idleness S/2 during one leg, over T.
        self._paper_scale = len(ctx.target_ids) * 0.5 * idle_s * leg_s / max(ctx.horizon_s, 1e-9)

    def table(self, uav: str) -> dict[State, list[float]]:
        """The UAV's Q table: state → one value per candidate (the learned part Q̃ for ``colmas``)."""
        return self.agents[uav].q

    def choose(self, uav: str, at: str | None, ctx: PatrolContext) -> str:
        self._sync(ctx)
        i = self._index.get(at) if at is not None else None
        if i is None:
            return self._choose_away(uav, ctx)
        agent = self.agents[uav]
        t = ctx.time_s
        self._arrive(agent, i, t)
        key = (self._ids[i],)
        q = agent.q.get(key)
        if q is None:
            q = agent.q[key] = [self.q0] * len(agent.cands[i])
        s = self.settings
        if self.learner == "paper":
            r = ctx.rewards.get(uav)
            if agent.prev_q is not None and r is not None:
                pq, pa = agent.prev_q, agent.prev_a
                pq[pa] = paper_td(pq[pa], r, row_max(q, len(q)), s.alpha, s.gamma)
            agent.prev_integral = ctx.idleness_integral  # the compiled path computes the team reward from it
            a = agent.explorer.select(q)
        else:
            a = self._choose_colmas(agent, i, t, q, ctx.rewards.get(uav), ctx)
        agent.prev_q = q
        agent.prev_a = a
        return agent.cand_ids[i][a]

    def _choose_colmas(self, agent: _Agent, i: int, t: float, q: list[float], r: float | None,
                       ctx: PatrolContext) -> int:
        heads = set(ctx.heading.values())
        ids = agent.cand_ids[i]
        n = len(ids)
        prior = [0.0] * n
        total = [0.0] * n
        top = colmas_values(t, n, agent.cands[i], agent.travel[i], self._last, agent.mine_list,
                            [tid in heads for tid in ids], q, self._inv_scale, prior, total)
        if agent.prev_q is not None and r is not None:
            pq, pa = agent.prev_q, agent.prev_a
            s = self.settings
            pq[pa] = colmas_td(pq[pa], r, top, agent.prev_h, s.alpha, s.gamma)
        a = agent.explorer.select(total)
        agent.prev_h = prior[a]
        agent.prev_leg_s = agent.legs_s[i][a]  # the compiled path computes the reward from it
        return a

    def _carry_over(self, agent: _Agent, old_cands: tuple[tuple[str, ...], ...], old_ids: list[str]) -> None:
        old_row = {t: k for k, t in enumerate(old_ids)}
        kept: dict[State, list[float]] = {}
        for key, values in agent.q.items():
            at = key[0]
            i = self._index.get(at)
            if i is None:
                continue
            before = dict(zip(old_cands[old_row[at]], values, strict=True))
            kept[key] = [before.get(c, self.q0) for c in agent.cand_ids[i]]
        agent.q = kept

    # ------------------------------------------------------------------ compiled stretches
    def to_arrays(self, ctx: PatrolContext) -> LearnerArrays | None:
        """The learner's state as arrays (None when the policy is not in step with ``ctx``, or its UAVs
        explore by different rules); :meth:`from_arrays` takes it back."""
        ids = self._ids
        agents = list(self.agents.values())
        rules = {a.explorer.code for a in agents}
        if (ctx.version != self._version or list(ctx.target_ids) != ids or list(self.agents) != list(ctx.uav_ids)
                or not ids or len(rules) != 1):
            return None
        ncand, cand, travel, legs = self._fast_actions(agents)
        n, m, k = cand.shape
        q = np.zeros((n, m, k))
        has_q = np.zeros((n, m), dtype=np.bool_)
        prev = np.full((n, 2), -1, dtype=np.int64)
        for u, a in enumerate(agents):
            for (tid,), values in a.q.items():
                i = self._index[tid]
                if a.prev_q is values:
                    prev[u] = (i, a.prev_a)
                q[u, i, : len(values)] = values
                has_q[u, i] = True
            if a.prev_q is not None and prev[u, 0] < 0:
                return None
        s = self.settings
        params = np.array([s.alpha, s.gamma, self.q0, self._inv_scale, self._travel, self._paper_scale,
                           ctx.horizon_s], dtype=float)
        return LearnerArrays(
            design=0 if self.learner == "colmas" else 1, rule=rules.pop(),
            params=params, ncand=ncand, cand=cand, travel=travel, legs_s=legs, q=q, has_q=has_q,
            new_q=np.zeros(n * m, dtype=np.int64), mine=np.array([a.mine_list for a in agents], dtype=float),
            last=np.array(self._last, dtype=float), prev=prev,
            prev_f=np.array([(a.prev_h, a.prev_leg_s, a.prev_integral) for a in agents], dtype=float),
            explore=np.array([(a.explorer.level, a.explorer.floor, a.explorer.decay, a.explorer.value_scale)
                              for a in agents], dtype=float),
            explorers=[a.explorer for a in agents])

    def _fast_actions(self, agents: list[_Agent]) -> tuple[np.ndarray, ...]:
        """(ncand, cand, travel, legs_s) of :class:`LearnerArrays`, kept until the action sets change."""
        key = tuple(a.travel for a in agents)
        if self._fast_actions_of is not None and len(key) == len(self._fast_actions_of[0]) and all(
                x is y for x, y in zip(key, self._fast_actions_of[0], strict=True)):
            return self._fast_actions_of[1]
        n, m = len(agents), len(self._ids)
        k = max(len(row) for a in agents for row in a.cands)
        ncand = np.zeros((n, m), dtype=np.int64)
        cand = np.zeros((n, m, k), dtype=np.int64)
        travel = np.zeros((n, m, k))
        legs = np.zeros((n, m, k))
        for u, a in enumerate(agents):
            for i, row in enumerate(a.cands):
                ncand[u, i] = len(row)
                cand[u, i, : len(row)] = row
                travel[u, i, : len(row)] = a.travel[i]
                legs[u, i, : len(row)] = a.legs_s[i]
        self._fast_actions_of = (key, (ncand, cand, travel, legs))
        return ncand, cand, travel, legs

    def from_arrays(self, arrays: LearnerArrays) -> None:
        """Take back the state :meth:`to_arrays` gave, as changed in place (the explorers' draws are theirs)."""
        ids = self._ids
        m = len(ids)
        new_keys = arrays.new_q[: int(arrays.counts[0])].tolist()
        added = set(new_keys)
        for u, a in enumerate(self.agents.values()):
            for (tid,), values in a.q.items():
                i = self._index[tid]
                if u * m + i not in added:
                    values[:] = arrays.q[u, i, : len(values)].tolist()
            a.mine_list = arrays.mine[u].tolist()
            a.prev_h, a.prev_leg_s, a.prev_integral = (float(x) for x in arrays.prev_f[u])
            a.explorer.level = float(arrays.explore[u, 0])
        agents = list(self.agents.values())
        for code in new_keys:
            u, i = divmod(code, m)
            agents[u].q[(ids[i],)] = arrays.q[u, i, : int(arrays.ncand[u, i])].tolist()
        for u, a in enumerate(agents):
            state, action = (int(x) for x in arrays.prev[u])
            a.prev_q = a.q[(ids[state],)] if state >= 0 else None
            a.prev_a = action if state >= 0 else a.prev_a
        self._last = arrays.last.tolist()
