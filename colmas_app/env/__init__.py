"""The PettingZoo face of the engine (optional extra ``rl``: ``pip install colmas-studio[rl]``).

:class:`PatrolEnv` is an AEC environment whose ``agent_selection`` is the UAV that must choose its
next target; :func:`parallel_env` wraps it as a ``ParallelEnv``; :class:`PolicyAgent` lets a project
policy (the Q-learner, a baseline) act in it. No simulation logic lives here.
"""

from colmas_app.env.agents import PolicyAgent
from colmas_app.env.parallel import PatrolParallelEnv, parallel_env
from colmas_app.env.patrol import PatrolEnv, observation_of

__all__ = ["PatrolEnv", "PatrolParallelEnv", "PolicyAgent", "observation_of", "parallel_env"]
