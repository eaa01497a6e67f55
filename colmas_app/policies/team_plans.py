"""Team plans: the targets cut into groups, each group patrolled by a team of UAVs sharing one tour.

A :class:`TeamPlan` generalises both tour baselines: one group holding every UAV is ``cyclic``
(Chevaleyre's single cycle), n groups of one UAV each is ``partition``, and anything between (two
UAVs on each of four far clusters) is a plan neither can express. A team of k UAVs on a tour of
length L flies it evenly spaced in time at the pace of its slowest member v_min (faster members
loiter, see :mod:`colmas_app.policies.team_policy`), so every target of the group is revisited every
P = L / (k · v_min) seconds: the plan's objective follows in closed form
(:func:`colmas_app.evaluation.objectives.gap_objective` with one gap P per target):

A team whose slowest member would hold it back more than its fastest alone (k·v_min < v_max) flies
unpaced, each at full speed, and is credited P = L / v_max, an upper bound on its gaps.

* ``average``  Σ_g |g| · P_g / (2 M);   ``worst``  max_g P_g;   ``weighted``  Σ_g W_g · P_g / (2 W).

This is a min-max (``worst``) or min-sum (``average``, ``weighted``) multi-vehicle partition on
**time**, not length: speeds enter through P. :func:`plan_teams` searches it:

1. one TSP tour over every target (:func:`colmas_app.policies.tsp.solve_tour`);
2. for each group count k = 1 … n: the tour cut into k contiguous pieces whose lengths follow their
   teams' capacities (k_g · v_min), UAVs dealt to pieces greedily (fastest first, each to the piece
   whose objective it improves most), cut and deal repeated three times;
3. on the best few group counts, a local search moving single targets to another group's cheapest
   insertion point while the objective improves, UAVs re-dealt, each group's tour re-solved; then the best
   plan refined again from its solved tours while that improves it, and each refined plan kicked (a few
   targets moved at random, refined again, kept when better: an iterated local search, seeded);
4. targets a member may not visit (``no_flight_target``) moved to the cheapest group that may.

The best plan under the chosen objective wins (ties: the lower other objective). ``start`` seeds
the search with a previous plan's groups (re-planning after a change starts from what was flown).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from colmas_app.policies.memo import LruMemo
from colmas_app.policies.tsp import solve_tour

__all__ = ["Group", "TeamPlan", "candidate_plans", "group_length_m", "plan_teams", "plan_value"]

_REFINED = 3
"""Group counts whose plans get the local search (the best after cutting and dealing)."""
_ROUNDS = 3
"""Cut-and-deal rounds per group count."""
_REPEATS = 4
"""At most this many more refinements of the best plan, each from the one before's solved tours (step 3 again,
while the objective improves by more than :data:`_TIE`)."""
_KICKS = 8
"""Kicks per refined plan: :data:`_KICK_TARGETS` targets moved to other groups at random, then refined again
(:meth:`_Problem.kicked`)."""
_KICK_TARGETS = 3
_TIE = 1e-7
"""Plans whose objective differs by less than this fraction are tied; the tie-break (the worst idleness, or
the average under ``worst``) decides. exp2's two plans (a pair each, or one shared tour) differ by 3·10⁻⁶ s in
181 s, float noise: the first came first and flew a worst idleness 1.11 × the other's."""


@dataclass(frozen=True)
class Group:
    """Targets (a closed tour, as indices) and the UAVs sharing it."""

    order: tuple[int, ...]
    uavs: tuple[str, ...]
    length_m: float
    pace_mps: float
    """The slowest member's speed: a paced team flies the tour at this pace to keep its spacing."""
    top_mps: float = 0.0
    """The fastest member's speed (0: the same as ``pace_mps``)."""

    @property
    def paced(self) -> bool:
        """Whether even spacing at the slowest pace, L/(k·v_min), beats every member at full speed, L/v_max."""
        return len(self.uavs) * self.pace_mps >= max(self.top_mps, self.pace_mps)

    @property
    def period_s(self) -> float:
        """Revisit period of every target of the group [s]: min(L/(k·v_min), L/v_max)."""
        if not self.uavs:
            return float("inf")
        return self.length_m / max(len(self.uavs) * self.pace_mps, self.top_mps)


@dataclass(frozen=True)
class TeamPlan:
    groups: tuple[Group, ...]

    def owner(self) -> dict[str, int]:
        """UAV id → the index of its group."""
        return {u: g for g, grp in enumerate(self.groups) for u in grp.uavs}

    def covered(self) -> set[int]:
        return {t for g in self.groups for t in g.order}


def group_length_m(cost: np.ndarray, order: Sequence[int]) -> float:
    """Closed length of a tour; a single target is flown as a bounce to its nearest other target."""
    if len(order) == 0:
        return 0.0
    if len(order) == 1:
        row = np.delete(cost[order[0]], order[0])
        return 2.0 * float(row.min()) if row.size and np.isfinite(row.min()) else 0.0
    seq = np.asarray(order, dtype=int)
    return float(cost[seq, _next(seq)].sum())


def _next(seq: np.ndarray) -> np.ndarray:
    """Each stop's successor on the closed tour: ``np.roll(seq, -1)`` without its overhead (the planner's inner
    loop)."""
    return np.concatenate((seq[1:], seq[:1]))


def _score(sizes: np.ndarray, weights: np.ndarray, periods: np.ndarray, objective: str) -> tuple[float, float]:
    """(objective, tie-break) of groups with ``sizes`` targets, total priority ``weights``, periods."""
    avg = float((sizes * periods).sum() / (2.0 * max(sizes.sum(), 1)))
    worst = float(periods.max()) if periods.size else 0.0
    if objective == "worst":
        return worst, avg
    if objective == "weighted":
        return float((weights * periods).sum() / (2.0 * max(weights.sum(), 1e-12))), worst
    return avg, worst


def plan_value(plan: TeamPlan, weights: np.ndarray, objective: str) -> tuple[float, float]:
    """(objective, tie-break) of a plan in closed form (see the module docstring)."""
    sizes = np.array([len(g.order) for g in plan.groups], dtype=float)
    w = np.array([float(weights[list(g.order)].sum()) for g in plan.groups], dtype=float)
    periods = np.array([g.period_s for g in plan.groups], dtype=float)
    return _score(sizes, w, periods, objective)


@dataclass
class _Problem:
    cost: np.ndarray
    nodes: list[int]
    uavs: list[str]
    speed: dict[str, float]
    banned: dict[str, set[int]]
    weights: np.ndarray
    objective: str
    seed: int

    def deal(self, pieces: list[list[int]], lengths: list[float]) -> list[list[str]]:
        """UAVs to pieces: fastest first, each one where the objective improves most (every piece gets one)."""
        k = len(pieces)
        teams: list[list[str]] = [[] for _ in range(k)]
        order = sorted(self.uavs, key=lambda u: (-self.speed[u], self.uavs.index(u)))
        sizes = np.array([len(p) for p in pieces], dtype=float)
        w = np.array([float(self.weights[p].sum()) for p in pieces], dtype=float)
        length = np.asarray(lengths, dtype=float)
        for rank, u in enumerate(order):
            best: tuple[tuple[float, float], int] | None = None
            empty = [g for g in range(k) if not teams[g]]
            options = empty if len(order) - rank <= len(empty) else range(k)
            for g in options:
                if any(t in self.banned.get(u, ()) for t in pieces[g]) and len(options) > 1:
                    continue
                periods = self._periods(teams, length, extra=(g, u))
                value = _score(sizes, w, periods, self.objective)
                if best is None or value < best[0]:
                    best = (value, g)
            g = best[1] if best is not None else int(np.argmax(length))
            teams[g].append(u)
        return teams

    def _periods(self, teams: list[list[str]], length: np.ndarray, extra: tuple[int, str] | None = None
                 ) -> np.ndarray:
        out = np.empty(len(teams))
        for g, team in enumerate(teams):
            members = team + [extra[1]] if extra is not None and extra[0] == g else team
            out[g] = length[g] / self.capacity(members) if members else 1e18
        return out

    def capacity(self, team: Sequence[str]) -> float:
        """Metres of tour per second the team covers: max(k·v_min, v_max) (see :attr:`Group.period_s`)."""
        v = [self.speed[u] for u in team]
        return max(len(v) * min(v), max(v)) if v else 1e-18

    def cut(self, tour: list[int], shares: np.ndarray) -> list[list[int]]:
        """The tour cut into contiguous pieces whose closed lengths follow ``shares`` (best rotation)."""
        n, k = len(tour), len(shares)
        if k >= n:
            return [[t] for t in tour] + [[] for _ in range(k - n)]
        seq = np.asarray(tour, dtype=int)
        target = np.cumsum(shares / shares.sum())[:-1]
        best: tuple[float, list[int], int] | None = None
        for r in range(n):
            rot = np.roll(seq, -r)
            legs = self.cost[rot[:-1], rot[1:]]
            arc = np.concatenate([[0.0], np.cumsum(legs)])
            cuts = [0, *np.searchsorted(arc, target * arc[-1]).tolist(), n]
            for j in range(1, len(cuts)):
                cuts[j] = min(max(cuts[j], cuts[j - 1] + 1), n - (len(cuts) - 1 - j))
            lo, hi = np.asarray(cuts[:-1]), np.asarray(cuts[1:]) - 1
            closed = arc[hi] - arc[lo] + self.cost[rot[hi], rot[lo]]
            spread = float((closed / shares).max())
            if best is None or spread < best[0]:
                best = (spread, cuts, r)
        assert best is not None
        _, cuts, r = best
        rot = np.roll(seq, -r)
        return [rot[a:b].tolist() for a, b in zip(cuts, cuts[1:], strict=False)]

    def improve(self, pieces: list[list[int]], teams: list[list[str]]) -> tuple[list[list[int]], list[list[str]]]:
        """Move single targets to other groups' cheapest insertion while the objective improves."""
        cost = self.cost
        pieces = [list(p) for p in pieces]
        length = np.array([group_length_m(cost, p) for p in pieces])
        cap = np.array([self.capacity(t) for t in teams])
        sizes = np.array([len(p) for p in pieces], dtype=float)
        w = np.array([float(self.weights[p].sum()) for p in pieces], dtype=float)
        current = _score(sizes, w, length / cap, self.objective)
        banned = [set().union(*(self.banned.get(u, set()) for u in t)) if t else set() for t in teams]
        arrays: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * len(pieces)

        def legs(b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """Group b's stops, their successors and the legs between them (kept until the group changes)."""
            got = arrays[b]
            if got is None:
                p = np.asarray(pieces[b], dtype=int)
                nxt = _next(p)
                got = arrays[b] = (p, nxt, cost[p, nxt])
            return got

        for _ in range(4 * len(self.nodes)):
            moved = False
            for a in range(len(pieces)):
                for pos in range(len(pieces[a]) - 1, -1, -1):
                    if len(pieces[a]) <= 1 or pos >= len(pieces[a]):
                        continue
                    t = pieces[a][pos]
                    rest = pieces[a][:pos] + pieces[a][pos + 1:]
                    new_a = group_length_m(cost, rest)
                    for b in range(len(pieces)):
                        if b == a or t in banned[b]:
                            continue
                        p, nxt, leg = legs(b)
                        if p.size >= 2:
                            delta = cost[p, t] + cost[t, nxt] - leg
                            at = int(np.argmin(delta))
                            new_b = length[b] + float(delta[at])
                        else:
                            at, new_b = 0, group_length_m(cost, [*p.tolist(), t])
                        trial_len = length.copy()
                        trial_len[a], trial_len[b] = new_a, new_b
                        s2, w2 = sizes.copy(), w.copy()
                        s2[a] -= 1
                        s2[b] += 1
                        w2[a] -= self.weights[t]
                        w2[b] += self.weights[t]
                        value = _score(s2, w2, trial_len / cap, self.objective)
                        if value < (current[0] * (1 - 1e-9), current[1]) or (
                                value[0] <= current[0] * (1 + 1e-12) and value[1] < current[1] * (1 - 1e-9)):
                            pieces[b].insert(at + 1, t)
                            pieces[a] = rest
                            arrays[a] = arrays[b] = None
                            length, sizes, w, current = trial_len, s2, w2, value
                            moved = True
                            break
            if not moved:
                break
        return pieces, teams

    def refine(self, pieces: list[list[int]], teams: list[list[str]]) -> TeamPlan:
        """Steps 3–4 of the search (module docstring): single-target moves, UAVs re-dealt, moves again, each
        group's tour re-solved, banned targets repaired."""
        pieces, teams = self.improve(pieces, teams)
        pieces, teams = self.improve(pieces, self.deal(pieces, [group_length_m(self.cost, p) for p in pieces]))
        return self.solve(_repair_banned(self, pieces, teams), teams)

    def kicked(self, plan: TeamPlan, rng: np.random.Generator) -> TeamPlan:
        """``plan`` after :data:`_KICKS` rounds of: move :data:`_KICK_TARGETS` random targets to random other groups
        (random places in their tours), :meth:`refine`, keep the result when its objective is lower."""
        best, value = plan, plan_value(plan, self.weights, self.objective)
        for _ in range(_KICKS if len(plan.groups) > 1 else 0):
            pieces = [list(g.order) for g in best.groups]
            for t in rng.permutation([t for p in pieces for t in p])[:_KICK_TARGETS].tolist():
                a = next(i for i, p in enumerate(pieces) if t in p)
                if len(pieces[a]) > 1:
                    b = int(rng.integers(len(pieces) - 1))
                    b += b >= a
                    pieces[a].remove(t)
                    pieces[b].insert(int(rng.integers(len(pieces[b]) + 1)), t)
            again = self.refine(pieces, [list(g.uavs) for g in best.groups])
            if (v := plan_value(again, self.weights, self.objective)) < value:
                best, value = again, v
        return best

    def solve(self, pieces: list[list[int]], teams: list[list[str]]) -> TeamPlan:
        groups = []
        for piece, team in zip(pieces, teams, strict=True):
            if not piece or not team:
                continue
            order = piece
            if len(piece) > 3:
                local = solve_tour(self.cost[np.ix_(piece, piece)], seed=self.seed, time_limit_s=0.02)
                candidate = [piece[i] for i in local]
                if group_length_m(self.cost, candidate) < group_length_m(self.cost, piece):
                    order = candidate
            groups.append(Group(tuple(order), tuple(team), group_length_m(self.cost, order),
                                min(self.speed[u] for u in team), max(self.speed[u] for u in team)))
        return TeamPlan(tuple(groups))


def _repair_banned(prob: _Problem, pieces: list[list[int]], teams: list[list[str]]) -> list[list[int]]:
    """Targets some member may not visit go to the cheapest group none of whose members is banned from them."""
    banned = [set().union(*(prob.banned.get(u, set()) for u in t)) if t else set() for t in teams]
    out = [list(p) for p in pieces]
    for g in range(len(out)):
        for t in [t for t in out[g] if t in banned[g]]:
            ok = [h for h in range(len(out)) if t not in banned[h] and teams[h]]
            if not ok:
                continue
            h = min(ok, key=lambda h: (min((prob.cost[s, t] for s in out[h]), default=np.inf), h))
            out[g].remove(t)
            out[h].append(t)
    return out


def plan_teams(cost_m: np.ndarray, nodes: Sequence[int], uavs: Sequence[str], speed_mps: Mapping[str, float], *,
               weights: np.ndarray | None = None, objective: str = "average",
               banned: Mapping[str, set[int]] | None = None, seed: int = 0,
               start: Sequence[tuple[Sequence[int], Sequence[str]]] | None = None,
               group_counts: Sequence[int] | None = None) -> TeamPlan:
    """The best team plan found for ``nodes`` (target indices of ``cost_m``) and ``uavs`` (module docstring).

    ``group_counts`` restricts the group counts tried (``[1]``: one shared tour; ``[n]``: one tour each).
    """
    return candidate_plans(cost_m, nodes, uavs, speed_mps, weights=weights, objective=objective, banned=banned,
                           seed=seed, start=start, group_counts=group_counts)[0]


def _search(cost_m: np.ndarray, nodes: Sequence[int], uavs: Sequence[str], speed_mps: Mapping[str, float],
            *, weights: np.ndarray | None = None, objective: str = "average",
            banned: Mapping[str, set[int]] | None = None, seed: int = 0,
            start: Sequence[tuple[Sequence[int], Sequence[str]]] | None = None,
            group_counts: Sequence[int] | None = None, refined: int = _REFINED,
            polish: bool = True) -> list[TeamPlan]:
    """:func:`candidate_plans` without its memo."""
    cost = np.asarray(cost_m, dtype=float)
    finite = np.isfinite(cost)
    top = float(cost[finite].max()) if finite.any() else 1.0
    cost = np.where(finite, cost, 10.0 * top + 1.0)
    cost = 0.5 * (cost + cost.T)
    nodes = [int(i) for i in nodes]
    uavs = list(uavs)
    w = np.ones(cost.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    prob = _Problem(cost, nodes, uavs, {u: float(speed_mps[u]) for u in uavs},
                    {u: set(b) for u, b in (banned or {}).items()}, w, objective, seed)
    if not nodes or not uavs:
        return [TeamPlan(())]
    if len(nodes) == 1:
        return [TeamPlan((Group((nodes[0],), tuple(uavs), 0.0, min(prob.speed.values())),))]
    local = solve_tour(cost[np.ix_(nodes, nodes)], seed=seed)
    tour = [nodes[i] for i in local]
    counts = [k for k in (group_counts or range(1, len(uavs) + 1)) if 1 <= k <= min(len(uavs), len(nodes))] or [1]
    rough: list[tuple[tuple[float, float], list[list[int]], list[list[str]]]] = []
    for k in counts:
        shares = np.ones(k)
        best: tuple[tuple[float, float], list[list[int]], list[list[str]]] | None = None
        for _ in range(_ROUNDS):
            pieces = prob.cut(tour, shares)
            lengths = [group_length_m(cost, p) for p in pieces]
            teams = prob.deal(pieces, lengths)
            pieces = _repair_banned(prob, pieces, teams)
            value = plan_value(TeamPlan(tuple(Group(tuple(p), tuple(t), group_length_m(cost, p),
                                                    min(prob.speed[u] for u in t), max(prob.speed[u] for u in t))
                                              for p, t in zip(pieces, teams, strict=True) if p and t)), w, objective)
            if best is None or value < best[0]:
                best = (value, pieces, teams)
            shares = np.array([prob.capacity(t) for t in teams], dtype=float)
        assert best is not None
        rough.append(best)
    if start:
        pieces = [[int(t) for t in p] for p, _ in start]
        teams = [list(t) for _, t in start]
        rough.append(((-np.inf, -np.inf), pieces, teams))  # always refined
    rough.sort(key=lambda r: r[0])
    plans = [prob.refine(pieces, teams) if polish else prob.solve(_repair_banned(prob, pieces, teams), teams)
             for _, pieces, teams in rough[:refined + (1 if start else 0)]]
    ranked = _ranked(plans, w, objective)
    for _ in range(_REPEATS if polish else 0):
        # the best plan refined again from its solved tours, while that improves it: the first pass moved targets
        # by cheapest insertion on tours not yet re-solved, and with mixed speeds the re-dealt teams change
        # which moves pay (mixed-speed layout seed 2: 269.9 s → 256.4 s in one more pass)
        first = ranked[0]
        again = prob.refine([list(g.order) for g in first.groups], [list(g.uavs) for g in first.groups])
        before, after = plan_value(first, w, objective)[0], plan_value(again, w, objective)[0]
        if not after < before - _TIE * abs(before):
            break
        ranked = _ranked([again, *ranked], w, objective)
    if polish:
        # an iterated local search: each refined plan kicked (a few targets moved at random) and refined again, kept
        # when better; deterministic under ``seed`` (benchmarks/bench_planner_search.py, 9 seeds: mixed speeds 0.1-8.2 %
        # better than one pass in 9 of 9, the wall of zones 1.2-2.6 % in 2 of 9, uniform and clusters unchanged)
        rng = np.random.default_rng(seed)
        kicked = [prob.kicked(p, rng) for p in plans]
        ranked = _ranked([*(k for k, p in zip(kicked, plans, strict=True) if k is not p), *ranked], w, objective)
    if group_counts is None and len(counts) > 1:
        # both extreme shapes searched alone too (one shared tour, a tour each: what cyclic_paced and partition_time
        # fly), so that the best plan is never worse than either: the search over every count refines only the best
        # few after cutting, and kicks them from one random stream; on the mixed-speed layout (seed 4, worst) it
        # returned 581.5 s where a tour each searched alone gives 524.8 s
        alone = [candidate_plans(cost_m, nodes, uavs, speed_mps, weights=weights, objective=objective, banned=banned,
                                 seed=seed, group_counts=[k], refined=refined, polish=polish)[0]
                 for k in (counts[0], counts[-1])]
        ranked = _ranked([*ranked, *(a for a in alone if a not in ranked)], w, objective)
    return ranked


_ALONE: LruMemo[tuple[TeamPlan, ...]] = LruMemo()
"""The plans of one group count searched alone, by their exact input (the latest :data:`_ALONE_SIZE`): the search over
every count asks for both extreme shapes, and the planned learner then asks for them again as candidates of its own."""
_ALONE_SIZE = 64


def candidate_plans(cost_m: np.ndarray, nodes: Sequence[int], uavs: Sequence[str], speed_mps: Mapping[str, float],
                    *, weights: np.ndarray | None = None, objective: str = "average",
                    banned: Mapping[str, set[int]] | None = None, seed: int = 0,
                    start: Sequence[tuple[Sequence[int], Sequence[str]]] | None = None,
                    group_counts: Sequence[int] | None = None, refined: int = _REFINED,
                    polish: bool = True) -> list[TeamPlan]:
    """The plans of the ``refined`` best group counts (and of ``start``), best first by the closed form; with every
    group count (``group_counts`` None) both extreme shapes searched alone are among them.

    ``polish=False`` skips the local search (the plans as cut and dealt). The plans of one group count without
    ``start`` are remembered by their exact input (:data:`_ALONE`).
    """
    if start is not None or group_counts is None or len(group_counts) != 1:
        return _search(cost_m, nodes, uavs, speed_mps, weights=weights, objective=objective, banned=banned, seed=seed,
                       start=start, group_counts=group_counts, refined=refined, polish=polish)
    h = hashlib.sha1(np.ascontiguousarray(cost_m, dtype=float).tobytes())
    h.update(repr((list(map(int, nodes)), list(uavs), sorted((u, float(v)) for u, v in speed_mps.items()), objective,
                   sorted((u, sorted(b)) for u, b in (banned or {}).items()), seed, int(group_counts[0]), refined,
                   polish, _ROUNDS, _REPEATS, _KICKS)).encode())  # the search's parameters too (tests change them)
    if weights is not None:
        h.update(np.ascontiguousarray(weights, dtype=float).tobytes())
    key = h.digest()
    known = _ALONE.get(key)
    if known is not None:
        return list(known)
    plans = _search(cost_m, nodes, uavs, speed_mps, weights=weights, objective=objective, banned=banned, seed=seed,
                    group_counts=group_counts, refined=refined, polish=polish)
    _ALONE.put(key, tuple(plans), _ALONE_SIZE)
    return plans


def _ranked(plans: list[TeamPlan], weights: np.ndarray, objective: str) -> list[TeamPlan]:
    """``plans`` best first by the closed form; those tied with the best (within :data:`_TIE`) by the tie-break."""
    values = [plan_value(p, weights, objective) for p in plans]
    order = sorted(range(len(plans)), key=lambda k: values[k])
    best = values[order[0]][0] if order else 0.0
    tied = [k for k in order if values[k][0] <= best + _TIE * abs(best)]
    tied.sort(key=lambda k: values[k][1])
    return [plans[k] for k in tied] + [plans[k] for k in order if k not in tied]
