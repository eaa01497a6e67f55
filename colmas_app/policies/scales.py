"""The scales and weights shared by the learner's prior and the environment's reward objects.

Kept apart from the learner so that the engine's rewards (:mod:`colmas_app.engine.rewards`) import
only numpy and the context, not the learner and its candidate machinery.
"""

from __future__ import annotations

import numpy as np

from colmas_app.policies.base import PatrolContext

__all__ = ["TERRITORY_WEIGHT", "TRAVEL_WEIGHT", "reward_scales"]

TERRITORY_WEIGHT = 1.5
"""b: a candidate this UAV visited last counts (1 + b) times its idleness."""
TRAVEL_WEIGHT = 1.2
"""κ = this × M/n: seconds of idleness one second of flight is worth giving up. A UAV collects about M/n
seconds of idleness per second of flight (each of its visits finds ≈ M·leg/n), so M/n is the price of
its time (the average-reward correction r − ρ·Δt); 1.2 measured best (κ = 6 on 25 targets / 5 UAVs)."""


def reward_scales(ctx: PatrolContext) -> tuple[float, float]:
    """(S, mean leg time): a target's idleness at a visit and one leg's duration under a random walk [s]."""
    m = len(ctx.target_ids)
    n = max(1, len(ctx.uav_ids))
    off = ~np.eye(m, dtype=bool) & np.isfinite(ctx.cost_m)
    mean_cost = float(ctx.cost_m[off].mean()) if off.any() else 1.0
    speeds = [v for v in ctx.speed_mps.values() if v > 0]
    speed = float(np.mean(speeds)) if speeds else 1.0
    leg_s = max(mean_cost / speed, 1e-9)
    return max(m * leg_s / n, 1e-9), leg_s
