"""The patrol as a PettingZoo AEC environment: each UAV is an agent that chooses its next target.

``agent_selection`` is the UAV that has just arrived (or is at its start) and must choose; the others
are in flight. Nothing happens between decisions that an agent could change, so the environment
jumps from one decision point of the engine (:meth:`colmas_app.engine.engine.Engine.advance`) to the
next. An episode ends by truncation at the horizon (``horizon_s``, default the scenario's).

Spaces (M targets, in the order of :attr:`PatrolEnv.target_ids`):

``action_space(agent)``
    ``Discrete(M)``: the index of the next target.
``observation_space(agent)``
    ``Dict(observation=Box(-1, inf, (3, M), float32), action_mask=Box(0, 1, (M,), int8))``.
    Row 0: each target's idleness [s] (time since its last visit). Row 1: travel time [s] from where
    the agent decides (its target, its start, or the target it is heading to while in flight) to each
    target, −1 where unreachable. Row 2: 1 where another UAV is heading. ``action_mask`` marks the
    targets the agent may choose (constraints, reachability; :meth:`PatrolContext.allowed_next`);
    choosing another one raises ``ValueError``.

Rewards are the engine's reward object's (``EngineSettings.reward``: ``colmas`` or the paper's
``team``): when an agent decides, it receives the reward of the leg it has just completed; the others
receive 0 for that step. ``render_mode="rgb_array"`` draws a top view with matplotlib
(:mod:`colmas_app.env.render`).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from colmas_app.engine.engine import Engine
from colmas_app.engine.legs import Decision
from colmas_app.engine.space import EngineSettings, Space
from colmas_app.errors import ColmasError
from colmas_app.policies.base import PatrolContext

__all__ = ["PatrolEnv", "observation_of"]


def observation_of(engine: Engine, uav: str) -> dict[str, np.ndarray]:
    """The observation of ``uav`` (see the module docstring) from the engine's context."""
    ctx = engine.ctx
    pending = engine.pending
    deciding = pending is not None and pending.uav == uav
    heading = ctx.heading.get(uav)
    at = pending.at if pending is not None and deciding else heading
    costs = ctx.costs_from(uav, at)  # at None: from where it is (its start, or where an edit re-routed it)
    speed = max(ctx.speed_mps.get(uav, 1.0), 1e-9)
    travel = np.where(np.isfinite(costs), costs / speed, -1.0)
    heads = {h for u, h in ctx.heading.items() if u != uav and h is not None}
    busy = np.array([t in heads for t in ctx.target_ids], dtype=float)
    obs = np.stack([np.maximum(ctx.idleness(), 0.0), travel, busy]).astype(np.float32)
    if pending is not None and deciding:
        mask = pending.mask
    elif heading is not None:  # in flight: only the target it is heading to
        mask = np.zeros(len(ctx.target_ids), dtype=bool)
        mask[ctx.index[heading]] = True
    else:  # not started yet
        mask = ctx.allowed_next(uav, None)
    return {"observation": obs, "action_mask": mask.astype(np.int8)}


class PatrolEnv(AECEnv):  # type: ignore[misc]
    """UAVs patrolling the targets of one space (see the module docstring).

    Build it from a file with :meth:`from_file` (a scenario GeoJSON, a SimPatrol ``.xml`` or a
    patrolling_sim ``.graph``), or from a space and its settings.
    """

    metadata = {"name": "colmas_patrol_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, space: Space, settings: EngineSettings | None = None, *, horizon_s: float | None = None,
                 terrain: Any = None, render_mode: str | None = None) -> None:
        super().__init__()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.engine = Engine(space, None, settings=settings)
        self.horizon_s = float(horizon_s if horizon_s is not None else self.engine.settings.horizon_s)
        if not self.horizon_s > 0:
            raise ValueError(f"horizon_s must be positive, got {horizon_s}")
        self.terrain = terrain
        self.target_ids = list(self.engine.ctx.target_ids)
        if not self.target_ids:
            raise ColmasError("the environment needs at least one target")
        self.possible_agents = list(self.engine.space.uavs)
        m = len(self.target_ids)
        self._obs_space = {a: spaces.Dict({
            "observation": spaces.Box(-1.0, np.inf, (3, m), np.float32),
            "action_mask": spaces.Box(0, 1, (m,), np.int8)}) for a in self.possible_agents}
        self._act_space = {a: spaces.Discrete(m) for a in self.possible_agents}
        self.agents: list[str] = []

    @classmethod
    def from_file(cls, path: str | None, *, uavs: int | None = None, seed: int | None = None,
                  horizon_s: float | None = None, render_mode: str | None = None) -> PatrolEnv:
        """The environment of a scenario file (None: the embedded default) or a classic patrolling map
        (``uavs`` sets the team size of a map)."""
        from colmas_app.experiments.spaces import open_space

        space, settings, terrain = open_space(path, uavs=uavs, seed=seed, sim_time_s=None)
        return cls(space, settings, horizon_s=horizon_s, terrain=terrain, render_mode=render_mode)

    # ------------------------------------------------------------------ PettingZoo API
    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        return self._obs_space[agent]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        return self._act_space[agent]

    @property
    def ctx(self) -> PatrolContext:
        """The engine's context (what the project's own policies decide on)."""
        return self.engine.ctx

    @property
    def decision(self) -> Decision | None:
        """The engine's pending decision point (the selected agent's)."""
        return self.engine.pending

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        decision = self.engine.reset(seed)
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos: dict[str, dict[str, Any]] = {a: {} for a in self.agents}
        self._select(decision)

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        return observation_of(self.engine, agent)

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        decision = self.engine.pending
        assert decision is not None and decision.uav == agent
        a = int(action)
        if not 0 <= a < len(self.target_ids) or not decision.mask[a]:
            raise ValueError(f"{agent} may not fly to target index {action} now: choose where action_mask is 1")
        self._cumulative_rewards[agent] = 0.0
        self.engine.act(self.target_ids[a])
        self._select(self.engine.advance(self.horizon_s))
        self._accumulate_rewards()

    def _select(self, decision: Decision | None) -> None:
        self.rewards = dict.fromkeys(self.agents, 0.0)
        if decision is None:  # the horizon is reached: every agent is truncated
            self.truncations = dict.fromkeys(self.agents, True)
            self.agent_selection = self.agents[0]
            return
        if list(self.engine.ctx.target_ids) != self.target_ids:
            raise ColmasError("targets appeared or disappeared during the episode: the environment needs a fixed set")
        self.agent_selection = decision.uav
        if decision.reward is not None:
            self.rewards[decision.uav] = float(decision.reward)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        from colmas_app.env.render import top_view

        return top_view(self.engine, self.terrain)

    def close(self) -> None:
        """Nothing to release (figures are closed after each render)."""
