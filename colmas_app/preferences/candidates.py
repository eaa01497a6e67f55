"""The alternatives an expert is compared with, and the shared context of one scenario.

:class:`PreferenceContext` holds a world's leg table, feature scales and weighted planner, and
turns cycles into :class:`Candidate` s (features and normalised vector). :func:`generate` produces
the alternatives the project can make: the weighted planner under a family of weight vectors
(:func:`weight_family`: each feature alone, and average idleness plus each other feature at two
strengths; distance flown left out, it is the same for every plan that keeps the UAVs flying), the
shared-tour baseline (``cyclic``: every UAV on one TSP tour, evenly spaced in time), and optionally
the Q-learner's extracted patterns after a headless run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from colmas_app.evaluation.features import (
    FEATURE_NAMES,
    Cycles,
    LegTable,
    SolutionFeatures,
    feature_scales,
    solution_features,
)
from colmas_app.preferences.planner import WeightedPlanner
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.world.world import World

__all__ = ["Candidate", "PreferenceContext", "generate", "weight_family", "preferences_of"]

SEEDS = 2
"""Earlier candidates that seed each planner run of :func:`generate`."""
FAMILY_STRENGTHS = (1.0, 4.0)
"""Weights of each secondary feature next to average idleness 1 in :func:`weight_family`."""


def preferences_of(weights: np.ndarray) -> PreferenceSettings:
    return PreferenceSettings(**{n: round(float(v), 4) for n, v in zip(FEATURE_NAMES, weights, strict=True)})


@dataclass(frozen=True)
class Candidate:
    """One solution with its figures."""

    name: str
    cycles: dict[str, tuple[str, ...]]
    features: SolutionFeatures
    phi: np.ndarray
    """Normalised features (order of FEATURE_NAMES)."""


class PreferenceContext:
    """Everything preference learning needs about one world, built once."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.table = LegTable(world)
        self.scales = feature_scales(self.table)
        self.planner = WeightedPlanner(self.table, self.scales)

    def candidate(self, name: str, cycles: Cycles, *, phases_s: Mapping[str, float] | None = None) -> Candidate:
        f = solution_features(self.table, cycles, phases_s=phases_s)
        return Candidate(name, {u: tuple(w) for u, w in cycles.items()}, f, self.scales.normalise(f))

    def plan(self, weights: np.ndarray, *, name: str = "planned", seeds: Sequence[Cycles] = (),
             seed: int = 0) -> Candidate:
        """The weighted planner's solution under ``weights``."""
        return self.candidate(name, self.planner.plan(weights, seeds=seeds, seed=seed))

    def cyclic(self) -> Candidate:
        """Every UAV on one shared tour, spaced evenly in time (Chevaleyre's single cycle)."""
        from colmas_app.policies.tsp import solve_tour

        ids = self.table.target_ids
        length = self.table.legs(next(iter(self.world.uavs)))[0]
        finite = np.isfinite(length)
        sym = np.where(finite, length, 2.0 * float(length[finite].max()) if finite.any() else 1.0)
        tour = tuple(ids[i] for i in solve_tour(0.5 * (sym + sym.T)))
        n = len(self.world.uavs)
        tour_len = float(sum(length[self.table.index[a], self.table.index[b]]
                             for a, b in zip(tour, (*tour[1:], tour[0]), strict=True)))
        phases = {u: -k * tour_len / spec.speed_mps / n for k, (u, spec) in enumerate(self.world.uavs.items())}
        return self.candidate("cyclic", {u: tour for u in self.world.uavs}, phases_s=phases)

    def learner(self, sim_time_s: float, *, seed: int = 0) -> Candidate:
        """The Q-learner's extracted patterns after a headless run (targets it missed inserted cheaply)."""
        from colmas_app.experiments.headless import run_headless
        from colmas_app.experiments.plans import cover_targets
        from colmas_app.policies.registry import make_policy

        result = run_headless(self.world, make_policy("qlearning", self.world.scenario.settings.learning),
                              strategy="qlearning", sim_time_s=sim_time_s, until_converged=True, seed=seed,
                              evaluate_plan=False)
        cycles = cover_targets(result.cycles, self.table.legs(next(iter(self.world.uavs)))[0], self.table.target_ids)
        return self.candidate("qlearning", cycles)


def weight_family() -> list[tuple[str, np.ndarray]]:
    """Named weight vectors spanning the trade-offs: each feature alone, and idleness + each at two strengths."""
    eye = np.eye(len(FEATURE_NAMES))
    avg = FEATURE_NAMES.index("average_idleness")
    # distance flown is the same for every plan that keeps all UAVs flying: it would only repeat plans
    out = [(f"only {n}", eye[i]) for i, n in enumerate(FEATURE_NAMES) if n not in ("distance", "clearance")]
    for i, n in enumerate(FEATURE_NAMES):
        if i != avg and n != "distance":
            out += [(f"idleness + {k:g}×{n}", eye[avg] + k * eye[i]) for k in FAMILY_STRENGTHS]
    return out


def generate(ctx: PreferenceContext, *, family: Sequence[tuple[str, np.ndarray]] | None = None,
             learner_time_s: float | None = None, seed: int = 0) -> list[Candidate]:
    """The alternatives (see the module docstring); duplicates (same cycles) are kept once."""
    out: list[Candidate] = [ctx.cyclic()]
    for name, w in (family if family is not None else weight_family()):
        # the two best solutions so far under w seed the search: a local search alone gets stuck
        ranked = sorted(out[1:], key=lambda c: float(w @ c.phi))[:SEEDS]
        out.append(ctx.plan(w, name=name, seeds=[c.cycles for c in ranked], seed=seed))
    if learner_time_s:
        out.append(ctx.learner(learner_time_s, seed=seed))
    return unique(out)


def unique(cands: Sequence[Candidate]) -> list[Candidate]:
    seen: set[tuple[tuple[str, tuple[str, ...]], ...]] = set()
    out = []
    for c in cands:
        key = tuple(sorted(c.cycles.items()))
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out
