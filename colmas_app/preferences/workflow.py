"""What the ``colmas preferences`` commands and the editor's Preferences tab do, in one place.

:func:`learn_into_scenario` recovers weights from an expert and returns the scenario with them in
``colmas.preferences``; :func:`plan_side_by_side` plans a scenario under its weights and under the
defaults (the transfer view); :func:`learn_side_by_side` runs the Q-learner under the weights (the
``weighted`` reward) and under the defaults and evaluates the patterns each settles on;
:func:`features_table` lays candidates out as aligned text.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from colmas_app.errors import ColmasError
from colmas_app.evaluation.features import FEATURE_NAMES, SolutionFeatures, weight_vector
from colmas_app.preferences.candidates import Candidate, PreferenceContext, generate, preferences_of
from colmas_app.preferences.expert import Expert
from colmas_app.preferences.irl import FitMethod, LearnResult, learn_preferences
from colmas_app.scenario.model import PreferenceSettings, Scenario

__all__ = ["FEATURE_LABELS", "WEIGHT_MEANINGS", "features_table", "learn_into_scenario", "learn_side_by_side",
           "plan_side_by_side"]

WEIGHT_MEANINGS: dict[str, str] = {
    "average_idleness": "keep every target recently visited (mean idleness)",
    "weighted_idleness": "visit high-priority targets more often",
    "worst_idleness": "never leave any target unvisited for long",
    "distance": "fly less (UAVs hovering instead of flying)",
    "danger_time": "stay out of danger zones (time inside)",
    "danger_length": "stay out of danger zones (distance inside)",
    "desired_paths": "fly the desired paths you drew",
    "overlap": "keep each UAV in its own territory",
    "clearance": "fly high above the terrain",
}
"""Each weight's meaning in words (the sliders' labels)."""

FEATURE_LABELS: dict[str, str] = {
    "average_idleness_s": "average idleness [s]",
    "weighted_idleness_s": "priority-weighted idleness [s]",
    "worst_idleness_s": "worst idleness [s]",
    "distance_km_per_h": "distance flown [km/h]",
    "danger_time_s_per_h": "time in danger zones [s/h]",
    "danger_length_km_per_h": "distance in danger zones [km/h]",
    "desired_paths_missed": "desired paths missed [share]",
    "overlap": "territory overlap [share]",
    "clearance_m": "lowest clearance above the DEM [m]",
}
assert tuple(WEIGHT_MEANINGS) == FEATURE_NAMES and len(FEATURE_LABELS) == len(FEATURE_NAMES)


def learn_into_scenario(scenario: Scenario, ctx: PreferenceContext, expert: Expert, *,
                        method: FitMethod = "mmp", learner_time_s: float | None = None,
                        seed: int = 0) -> tuple[Scenario, LearnResult]:
    """The scenario with the weights recovered from ``expert`` (everything else unchanged); with
    ``learner_time_s`` the Q-learner's patterns after a headless run of that long join the alternatives."""
    pool = generate(ctx, learner_time_s=learner_time_s, seed=seed)
    result = learn_preferences(ctx, expert, method=method, candidates=pool, seed=seed)
    settings = replace(scenario.settings, preferences=preferences_of(result.weights))
    return scenario.with_settings(settings), result


def plan_side_by_side(ctx: PreferenceContext, prefs: PreferenceSettings, *, seed: int = 0
                      ) -> tuple[Candidate, Candidate]:
    """(plan under ``prefs``, plan under the default weights) on ``ctx``'s world."""
    w, w0 = weight_vector(prefs), weight_vector(PreferenceSettings())
    if not w.any():
        raise ColmasError("colmas.preferences: every weight is 0, so every plan is equally good; give at least "
                          "one weight a value above 0 (the default is average_idleness: 1)")
    first = ctx.plan(w, name="these weights", seed=seed)
    # each search is seeded with the other's plan, so each is the best known under its own weights
    default = ctx.plan(w0, name="default weights", seeds=[first.cycles], seed=seed)
    mine = ctx.plan(w, name="these weights", seeds=[first.cycles, default.cycles], seed=seed)
    return mine, default


def learn_side_by_side(ctx: PreferenceContext, prefs: PreferenceSettings, *, sim_time_s: float | None = None,
                       seed: int = 0) -> tuple[Candidate, Candidate]:
    """(learner under ``prefs``, learner under the default weights) on ``ctx``'s world: the ``qlearning``
    strategy run headless until it converges or ``sim_time_s`` (default: the scenario's horizon) passes,
    the first with the ``weighted`` reward, the second with the default one (``colmas``); the ``planned``
    learner binds its prior to each run's weights (:meth:`~colmas_app.policies.plan_learner.PlanLearner.bind`:
    the team planner's plan under the default weights, else
    :func:`~colmas_app.preferences.plan_source.preference_plan_source`); each run's
    patterns, with any target they miss inserted where it adds the least length, as a candidate (each UAV's
    phase: when it last began its pattern, so that UAVs sharing one tour are counted apart)."""
    from colmas_app.engine.space import EngineSettings
    from colmas_app.experiments.headless import run_headless
    from colmas_app.experiments.plans import cover_targets
    from colmas_app.policies.registry import make_policy

    if not weight_vector(prefs).any():
        raise ColmasError("colmas.preferences: every weight is 0; give at least one weight a value above 0")
    scenario = ctx.world.scenario
    base = EngineSettings.from_scenario(scenario)
    out = []
    for name, weights, reward in (("learner, these weights", prefs, "weighted"),
                                  ("learner, default weights", PreferenceSettings(), None)):
        settings = replace(base, preferences=weights, reward=reward)
        policy = make_policy("qlearning", scenario.settings.learning)  # planned: binds to these weights
        result = run_headless(ctx.world, policy, strategy="qlearning",
                              settings=settings, sim_time_s=sim_time_s, until_converged=True, seed=seed,
                              evaluate_plan=False)
        cycles = cover_targets(result.cycles, ctx.table.legs(next(iter(ctx.world.uavs)))[0], ctx.table.target_ids)
        phases: dict[str, float] = {}  # when each UAV last began its cycle: UAVs sharing a tour fly apart
        for visit in reversed(result.engine.visits):
            walk = cycles.get(visit.uav)
            if walk and visit.uav not in phases and visit.target == walk[0]:
                phases[visit.uav] = visit.time_s
        out.append(ctx.candidate(name, cycles, phases_s=phases))
    return out[0], out[1]


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "∞"
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:,.3g}"


def features_table(cands: Sequence[Candidate]) -> str:
    """Rows of features (with units), one column per candidate."""
    names = [f for f in FEATURE_LABELS]
    rows = [["feature", *[c.name for c in cands]]]
    for n in names:
        rows.append([FEATURE_LABELS[n], *[_fmt(getattr(c.features, n)) for c in cands]])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)) for r in rows)


def weights_text(weights: np.ndarray) -> str:
    """Non-zero weights with their meaning, largest first."""
    order = np.argsort(-weights)
    return "\n".join(f"  {weights[i]:.3f}  {FEATURE_NAMES[i]}: {WEIGHT_MEANINGS[FEATURE_NAMES[i]]}"
                     for i in order if weights[i] >= 5e-4)


def features_dict(f: SolutionFeatures) -> dict[str, float | None]:
    return {k: (round(v, 4) if np.isfinite(v) else None) for k, v in f.as_dict().items()}
