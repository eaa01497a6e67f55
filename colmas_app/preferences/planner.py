"""The inner solver of preference learning: per-UAV tours minimising a weighted objective.

:class:`WeightedPlanner` searches partitions of the targets into one closed walk per UAV (each target
in exactly one walk) for the lowest objective Σ wᵢ·φᵢ, φ the normalised features of
:mod:`colmas_app.evaluation.features`. It starts from the partition baseline's structure (one TSP
tour cut into balanced contiguous pieces, pieces given to the nearest UAVs by the Hungarian method),
from the same on a danger-penalised cost, and from any solutions the caller passes (the expert, the
other candidates), then improves each by local search until no move helps:

* *relocate*: take one target out of its walk and insert it next to one of its :data:`NEAREST`
  nearest targets in any walk whose UAV may visit it (no-flight targets and paths are respected);
* *2-opt*: reverse a segment of one walk;

then kicks the best solution (a few targets moved at random) and searches again (iterated local search).

Every move is priced on the true objective (not a surrogate), so whatever the weights, the result is
a local optimum of exactly what was asked. Deterministic under ``seed`` (the order targets are tried).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment

from colmas_app.evaluation.features import (
    FEATURE_NAMES,
    Cycles,
    CycleStats,
    FeatureScales,
    LegTable,
    SolutionFeatures,
    overlap_share,
    plans_of,
    target_idleness,
    team_features,
)
from colmas_app.policies.tours import Tour, split_tour
from colmas_app.policies.tsp import solve_tour

__all__ = ["WeightedPlanner", "DANGER_PENALTY"]

DANGER_PENALTY = 5.0
"""Extra cost per metre inside a danger zone of the danger-avoiding start tour."""
KICKS = 4
"""Perturb-and-search rounds after the starts (iterated local search)."""
KICK_TARGETS = 3
"""Targets moved at random by one kick."""
NEAREST = 6
"""A target is inserted only next to one of its this many nearest targets (neighbour lists, as in Or-opt)."""
_OVERLAP = FEATURE_NAMES.index("overlap")
_EPS = 1e-9


@dataclass
class _State:
    walks: dict[str, list[int]]
    stats: dict[str, CycleStats]
    value: float = math.inf
    hulls: dict[tuple[int, ...], shapely.Geometry | None] = field(default_factory=dict)


class WeightedPlanner:
    """Local search over per-UAV walks for the weighted objective (see the module docstring)."""

    def __init__(self, table: LegTable, scales: FeatureScales) -> None:
        self.table = table
        self.scales = scales
        self.uavs = list(table.world.uavs)
        m = len(table.target_ids)
        self.banned = {u: np.zeros(m, dtype=bool) for u in self.uavs}
        self.forbidden = {u: np.zeros((m, m), dtype=bool) for u in self.uavs}
        for c in table.world.scenario.constraints:
            if c.uav not in self.banned:
                continue
            if c.kind == "no_flight_target" and c.target in table.index:
                self.banned[c.uav][table.index[c.target]] = True
            elif c.kind == "no_flight_path" and c.from_target in table.index and c.to_target in table.index:
                self.forbidden[c.uav][table.index[c.from_target], table.index[c.to_target]] = True
        for u in self.uavs:
            self.forbidden[u] |= ~np.isfinite(table.legs(u)[0])
            np.fill_diagonal(self.forbidden[u], False)
        length = table.legs(self.uavs[0])[0] if self.uavs else np.zeros((m, m))
        near = np.argsort(np.where(np.eye(m, dtype=bool), np.inf, length), axis=1)[:, :NEAREST]
        self.near = [set(row.tolist()) for row in near]
        """Per target, its NEAREST nearest targets: insertions are tried next to them only."""
        self._starts: list[dict[str, list[int]]] | None = None

    # ------------------------------------------------------------------ pricing
    def features(self, walks: dict[str, list[int]], stats: dict[str, CycleStats] | None = None, *,
                 with_overlap: bool = True) -> SolutionFeatures:
        stats = stats if stats is not None else {u: self.table.cycle(u, w) for u, w in walks.items()}
        ordered = list(stats.values())
        flat = [t for w in walks.values() for t in w]
        m = len(self.table.target_ids)
        if len(flat) == m and len(set(flat)) == m:  # a partition: each target every period of its UAV
            period = np.zeros(m)
            for s in ordered:
                period[list(s.walk)] = s.period_s
            avg, worst = period / 2.0, period
        else:
            avg, worst = target_idleness(plans_of(self.table, ordered), self.table.target_ids)
        return team_features(self.table, ordered, avg, worst, with_overlap=with_overlap)

    def objective(self, weights: np.ndarray, features: SolutionFeatures) -> float:
        """Σ wᵢ·φᵢ on the normalised features (inf when a target is never visited)."""
        phi = self.scales.normalise(features)
        keep = weights != 0
        return float(np.dot(weights[keep], phi[keep])) if np.all(np.isfinite(phi[keep])) else math.inf

    def _price(self, weights: np.ndarray, state: _State, walks: dict[str, list[int]],
               stats: dict[str, CycleStats]) -> float:
        need_overlap = bool(weights[_OVERLAP] != 0)
        f = self.features(walks, stats, with_overlap=False)
        value = self.objective(weights, f)
        if need_overlap and math.isfinite(value):
            hulls = []
            for s in stats.values():
                if s.walk not in state.hulls:
                    state.hulls[s.walk] = self.table.territory(s.walk)
                hulls.append(state.hulls[s.walk])
            value += float(weights[_OVERLAP]) * overlap_share(hulls)
        return value

    def _allowed(self, uav: str, walk: Sequence[int]) -> bool:
        if len(walk) < 2:
            return True
        bad, banned = self.forbidden[uav], self.banned[uav]
        return not any(banned[a] or bad[a, b] for a, b in zip(walk, [*walk[1:], walk[0]], strict=True))

    # ------------------------------------------------------------------ starts
    def starts(self) -> list[dict[str, list[int]]]:
        """The partition baseline's structure, on the real cost and on a danger-penalised one."""
        if self._starts is None:
            length, danger, _c = self.table.legs(self.uavs[0])
            self._starts = [self._partition(length)]
            if danger.any():
                self._starts.append(self._partition(length + DANGER_PENALTY * danger))
        return [{u: list(ws) for u, ws in walks.items()} for walks in self._starts]

    def _partition(self, cost: np.ndarray) -> dict[str, list[int]]:
        m, n = len(self.table.target_ids), len(self.uavs)
        if m == 0 or n == 0:
            return {u: [] for u in self.uavs}
        finite = np.isfinite(cost)
        sym = np.where(finite, cost, 2.0 * float(cost[finite].max()) if finite.any() else 1.0)
        sym = 0.5 * (sym + sym.T)
        pieces = split_tour(Tour.of(solve_tour(sym), sym), sym, n)
        starts = np.array([self.table.world.uavs[u].start_xy for u in self.uavs])
        centres = np.array([self.table.points[p].mean(axis=0) for p in pieces])
        dist = np.hypot(*(starts[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
        penalty = np.array([[self.banned[u][p].sum() for p in pieces] for u in self.uavs]) * 1e9
        rows, cols = linear_sum_assignment(dist + penalty)
        walks: dict[str, list[int]] = {u: [] for u in self.uavs}
        for r, c in zip(rows, cols, strict=True):
            walks[self.uavs[r]] = list(pieces[c])
        return self._repair(walks)

    def _repair(self, walks: dict[str, list[int]]) -> dict[str, list[int]]:
        """Targets a UAV may not visit moved to the nearest walk that may take them."""
        for u in self.uavs:
            for t in [t for t in walks[u] if self.banned[u][t]]:
                walks[u].remove(t)
                others = [v for v in self.uavs if not self.banned[v][t]]
                if others:
                    pts = self.table.points
                    best = min(others, key=lambda v: min((float(np.hypot(*(pts[t] - pts[s]))) for s in walks[v]),
                                                          default=math.inf))
                    walks[best].append(t)
        return walks

    # ------------------------------------------------------------------ search
    def plan(self, weights: np.ndarray, *, seeds: Sequence[Cycles] = (), seed: int = 0,
             max_sweeps: int = 60, kicks: int = KICKS) -> dict[str, list[str]]:
        """The best local optimum found from the baseline starts and ``seeds`` (UAV → walk of target ids),
        then ``kicks`` times: move :data:`KICK_TARGETS` random targets to random walks and search again."""
        w = np.asarray(weights, dtype=float)
        starts = self.starts()
        for cycles in seeds:
            walks = {u: [self.table.index[t] for t in cycles.get(u, ())] for u in self.uavs}
            flat = [t for ws in walks.values() for t in ws]
            if len(flat) == len(set(flat)) == len(self.table.target_ids):
                starts.append(walks)
        rng = np.random.default_rng(seed)
        best: _State | None = None
        for walks in starts:
            state = self._search(w, walks, rng, max_sweeps)
            if best is None or state.value < best.value - _EPS:
                best = state
        assert best is not None
        for _ in range(kicks):
            state = self._search(w, self._kick(best.walks, rng), rng, max_sweeps)
            if state.value < best.value - _EPS:
                best = state
        return {u: [self.table.target_ids[t] for t in walk] for u, walk in best.walks.items()}

    def neighbours(self, cycles: Cycles, *, limit: int, seed: int = 0) -> list[dict[str, list[str]]]:
        """Up to ``limit`` solutions one move (relocate or 2-opt) away from a partition ``cycles``, drawn at random."""
        index = self.table.index
        walks = {u: [index[t] for t in cycles.get(u, ())] for u in self.uavs}
        moves: list[dict[str, list[int]]] = []
        for owner, ws in walks.items():
            for t in ws:
                left = [x for x in ws if x != t]
                for v in self.uavs:
                    base = left if v == owner else walks[v]
                    if self.banned[v][t] or not base or (v != owner and len(left) == 1):
                        continue
                    for p in range(len(base)):
                        new = base[:p + 1] + [t] + base[p + 1:]
                        change = {v: new} if v == owner else {owner: left, v: new}
                        if new != ws and all(self._allowed(u, c) for u, c in change.items()):
                            moves.append(change)
            for i in range(1, len(ws) - 1):
                for j in range(i + 1, len(ws)):
                    new = ws[:i] + ws[i:j + 1][::-1] + ws[j + 1:]
                    if self._allowed(owner, new):
                        moves.append({owner: new})
        rng = np.random.default_rng(seed)
        picked = rng.permutation(len(moves))[:limit] if len(moves) > limit else range(len(moves))
        ids = self.table.target_ids
        return [{u: [ids[t] for t in ws] for u, ws in {**walks, **moves[k]}.items()} for k in picked]

    def _kick(self, walks: dict[str, list[int]], rng: np.random.Generator) -> dict[str, list[int]]:
        out = {u: list(ws) for u, ws in walks.items()}
        m = len(self.table.target_ids)
        for t in rng.permutation(m)[:KICK_TARGETS].tolist():
            owner = next(u for u, ws in out.items() if t in ws)
            takers = [v for v in self.uavs if not self.banned[v][t] and out[v] and v != owner]
            if len(out[owner]) <= 2 or not takers:
                continue
            v = takers[int(rng.integers(len(takers)))]
            trial = out[v][:]
            trial.insert(int(rng.integers(len(trial) + 1)), t)
            left = [x for x in out[owner] if x != t]
            if self._allowed(v, trial) and self._allowed(owner, left):
                out[owner], out[v] = left, trial
        return out

    def _search(self, w: np.ndarray, walks: dict[str, list[int]], rng: np.random.Generator,
                max_sweeps: int) -> _State:
        walks = {u: list(ws) for u, ws in walks.items()}
        stats = {u: self.table.cycle(u, ws) for u, ws in walks.items()}
        state = _State(walks, stats)
        state.value = self._price(w, state, walks, stats)
        for _ in range(max_sweeps):
            moved = self._relocate_sweep(w, state, rng)
            moved |= self._two_opt_sweep(w, state)
            if not moved:
                break
        return state

    def _try(self, w: np.ndarray, state: _State, changes: dict[str, list[int]]) -> tuple[float, dict[str, CycleStats]]:
        if not all(self._allowed(u, ws) for u, ws in changes.items()):
            return math.inf, {}
        stats = dict(state.stats)
        for u, ws in changes.items():
            stats[u] = self.table.cycle(u, ws)
        walks = {**state.walks, **changes}
        return self._price(w, state, walks, stats), stats

    def _apply(self, state: _State, changes: dict[str, list[int]], value: float,
               stats: dict[str, CycleStats]) -> None:
        state.walks.update(changes)
        state.stats = stats
        state.value = value

    def _relocate_sweep(self, w: np.ndarray, state: _State, rng: np.random.Generator) -> bool:
        moved = False
        for t in rng.permutation(len(self.table.target_ids)).tolist():
            owner = next((u for u, ws in state.walks.items() if t in ws), None)
            if owner is None:
                continue
            left = [x for x in state.walks[owner] if x != t]
            best: tuple[float, dict[str, list[int]], dict[str, CycleStats]] | None = None
            for v in self.uavs:
                if self.banned[v][t]:
                    continue
                base = left if v == owner else state.walks[v]
                if not base or (v != owner and len(left) == 1):
                    continue  # a walk of one target is a UAV hovering: never create one
                near = self.near[t]
                for p in range(len(base)):
                    if base[p] not in near and base[(p + 1) % len(base)] not in near and len(base) > 2:
                        continue
                    new = base[:p + 1] + [t] + base[p + 1:]
                    changes = {v: new} if v == owner else {owner: left, v: new}
                    value, stats = self._try(w, state, changes)
                    if value < state.value - _EPS and (best is None or value < best[0] - _EPS):
                        best = (value, changes, stats)
            if best is not None:
                self._apply(state, best[1], best[0], best[2])
                moved = True
        return moved

    def _two_opt_sweep(self, w: np.ndarray, state: _State) -> bool:
        moved = False
        for u in self.uavs:
            n = len(state.walks[u])
            for i in range(1, n - 1):
                for j in range(i + 1, n):
                    ws = state.walks[u]
                    new = ws[:i] + ws[i:j + 1][::-1] + ws[j + 1:]
                    value, stats = self._try(w, state, {u: new})
                    if value < state.value - _EPS:
                        self._apply(state, {u: new}, value, stats)
                        moved = True
        return moved
