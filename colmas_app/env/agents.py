"""A project policy (the Q-learner, a baseline) as an agent of :class:`~colmas_app.env.patrol.PatrolEnv`."""

from __future__ import annotations

from colmas_app.engine.space import run_seeds
from colmas_app.env.patrol import PatrolEnv
from colmas_app.policies.base import Policy

__all__ = ["PolicyAgent"]


class PolicyAgent:
    """Chooses for whichever UAV the environment selects, through ``policy.choose`` on the engine's context.

    The policy learns from the environment's rewards (``ctx.rewards``), as it does inside the engine.
    Call :meth:`reset` after each ``env.reset``.
    """

    def __init__(self, policy: Policy) -> None:
        self.policy = policy

    def reset(self, env: PatrolEnv, seed: int | None = None) -> None:
        """Start afresh on ``env``'s context with the policy seed of ``seed``'s root (default: the env's
        seed), the one the engine would give its own policy: the agent chooses as the engine's policy would."""
        self.policy.reset(env.ctx, run_seeds(env.engine.seed if seed is None else seed)[1])

    def act(self, env: PatrolEnv) -> int:
        """The action (target index) for ``env.agent_selection``."""
        decision = env.decision
        if decision is None:
            raise RuntimeError("no decision is pending: the episode is over")
        return env.target_ids.index(self.policy.choose(decision.uav, decision.at, env.ctx))
