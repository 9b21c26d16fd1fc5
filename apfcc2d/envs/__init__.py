"""Gymnasium and PettingZoo environments over apfcc2d worlds (extra ``[rl]``).

    import gymnasium as gym
    import apfcc2d.envs  # registers apfcc2d/Nav-v0
    env = gym.make("apfcc2d/Nav-v0", world="worlds/crossing.json", agent="r1")

(``gym.make("apfcc2d.envs:apfcc2d/Nav-v0", ...)`` imports this module itself.) See
docs/envs.md for the spaces and the reward.
"""

from __future__ import annotations

import gymnasium as gym

from apfcc2d.envs.batch import BatchNavEnv
from apfcc2d.envs.core import Reward
from apfcc2d.envs.nav import NavEnv
from apfcc2d.envs.observation import OWN, SLOT, field_names, obs_size, planner_input
from apfcc2d.envs.parallel import NavParallelEnv
from apfcc2d.envs.policy import PlannerPolicy

ENV_ID = "apfcc2d/Nav-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="apfcc2d.envs.nav:NavEnv")


def parallel_env(world, **kwargs):
    """A PettingZoo ParallelEnv in which every agent of ``world`` is driven by the learner
    (the same observation, action and reward per agent as ``NavEnv``)."""
    return NavParallelEnv(world, **kwargs)


__all__ = ["ENV_ID", "OWN", "SLOT", "BatchNavEnv", "NavEnv", "PlannerPolicy", "Reward",
           "field_names", "obs_size", "parallel_env", "planner_input"]
