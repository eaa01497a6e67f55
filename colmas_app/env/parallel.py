"""The patrol as a PettingZoo ``ParallelEnv``: every live agent passes an action at every step.

Decisions are asynchronous (a UAV decides when it arrives), so one parallel step is one decision
point: only the deciding UAV's action is applied. The others are in flight, and their ``action_mask``
allows only the target they are heading to; their actions are ignored. (PettingZoo's
``aec_to_parallel`` needs agents that act in a fixed cycle, which arrivals do not follow.)
"""

from __future__ import annotations

from typing import Any

from gymnasium import spaces
from pettingzoo import ParallelEnv

from colmas_app.env.patrol import PatrolEnv

__all__ = ["PatrolParallelEnv", "parallel_env"]


class PatrolParallelEnv(ParallelEnv):  # type: ignore[misc]
    """A :class:`PatrolEnv` stepped one decision point at a time with every agent's action (see above)."""

    metadata = PatrolEnv.metadata

    def __init__(self, env: PatrolEnv) -> None:
        self.aec = env
        self.possible_agents = list(env.possible_agents)
        self.agents: list[str] = []
        self.render_mode = env.render_mode

    def observation_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        return self.aec.observation_space(agent)

    def action_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        return self.aec.action_space(agent)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        self.aec.reset(seed=seed, options=options)
        self.agents = list(self.aec.agents)
        return {a: self.aec.observe(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        agent = self.aec.agent_selection
        if agent not in actions:
            raise ValueError(f"{agent} must decide now: give it an action")
        self.aec.step(actions[agent])
        live = list(self.agents)
        obs = {a: self.aec.observe(a) for a in live}
        rewards = {a: float(self.aec.rewards.get(a, 0.0)) for a in live}
        truncated = {a: bool(self.aec.truncations.get(a, False)) for a in live}
        terminated = dict.fromkeys(live, False)
        self.agents = [a for a in live if not truncated[a]]
        return obs, rewards, terminated, truncated, {a: {} for a in live}

    def render(self) -> Any:
        return self.aec.render()

    def close(self) -> None:
        self.aec.close()


def parallel_env(env: PatrolEnv) -> PatrolParallelEnv:
    return PatrolParallelEnv(env)
