"""A PettingZoo ParallelEnv: every agent of a world driven by the learner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from apfcc2d.envs.core import (
    Episode,
    Frames,
    Reward,
    Worlds,
    action_limits,
    check_action,
    check_count,
    episode_seed,
    rgb_frame,
)
from apfcc2d.envs.observation import bounds_arrays


class NavParallelEnv(ParallelEnv):
    """Every agent of ``world`` takes its command from ``actions[agent_id]``; spaces,
    reward, termination and the end-of-episode ``info`` are ``NavEnv``'s, per agent.

    An agent that has terminated (arrived, or collided with ``terminate_on_collision``)
    leaves ``agents``; its body stays in the world, driven by its own planner from then on
    (so an arrived agent stays parked at its goal). Every agent still active is truncated
    when the duration is up. ``info[agent]`` carries ``planner_action`` every step and, on
    the agent's last step, ``metrics`` (its entry of metrics.json) and ``ended_by``.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "apfcc2d_nav_v0",
                "is_parallelizable": True, "render_fps": 20}

    def __init__(self, world: str | Path | dict[str, Any], k: int = 8,
                 sense_range: float | None = None, layout: str = "nearest",
                 terminate_on_collision: bool = True, render_mode: str | None = None,
                 success: float = 1.0, collision: float = -0.25,
                 discomfort_dist: float = 0.2, discomfort_factor: float = 0.5,
                 time_cost: float = 0.0) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported (rgb_array)")
        self.worlds = Worlds(world)
        w = self.worlds.base
        self.possible_agents = [a.id for a in w.agents]
        self.agents: list[str] = []
        self.k, self.sense_range, self.layout = check_count(k), sense_range, layout
        self.terminate_on_collision = terminate_on_collision
        self.render_mode = render_mode
        self.reward_spec = Reward(success, collision, discomfort_dist, discomfort_factor,
                                  time_cost)
        lo, hi = bounds_arrays(self.k)
        self._obs_space = spaces.Box(lo, hi, dtype=np.float64)
        lim = action_limits(w)
        self._act_spaces = {aid: spaces.Box(-float(lim[n]), float(lim[n]), (2,), np.float64)
                            for n, aid in enumerate(self.possible_agents)}
        self._index = {aid: n for n, aid in enumerate(self.possible_agents)}
        self._rng = np.random.default_rng()
        self._first = True
        self._ep: Episode | None = None
        self._frames: Frames | None = None
        self.world_seed: int | None = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        wseed = episode_seed(seed, self._first, self._rng, self.worlds.base.seed)
        self._first = False
        self.world_seed = wseed
        self._ep = Episode(self.worlds.get(wseed), self.k, self.sense_range,
                           self.reward_spec, self.layout)
        if self.worlds.generated:
            self._frames = None
        self.agents = list(self.possible_agents)
        idx = np.arange(len(self.agents), dtype=np.intp)
        obs, _ = self._ep.observe(idx)
        pa = self._ep.planner_action(idx)
        return ({a: obs[n] for n, a in enumerate(self.agents)},
                {a: {"planner_action": pa[n]} for n, a in enumerate(self.agents)})

    def step(self, actions: dict[str, Any]):
        ep = self._ep
        if ep is None:
            raise RuntimeError("call reset() before step()")
        live = list(self.agents)
        idx = np.array([self._index[a] for a in live], np.intp)
        act = np.zeros((len(live), 2))
        if not isinstance(actions, dict):
            raise TypeError(f"actions: must be a dict of agent id to action, not "
                            f"{type(actions).__name__}")
        for n, a in enumerate(live):  # one dict lookup per agent: the API's own shape
            if a not in actions:
                raise ValueError(f"actions: no action for agent {a!r}")
            act[n] = check_action(actions[a], f"actions[{a!r}]")
        new = ep.advance(idx, act)
        obs, gap = ep.observe(idx)
        r, arrived, collided = ep.rewards(idx, new, gap)
        term = arrived | (collided & self.terminate_on_collision)
        trunc = ~term & ep.out_of_time
        pa = ep.planner_action(idx)
        ended = term | trunc
        summary = ep.summary() if ended.any() else None
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for n, a in enumerate(live):
            observations[a] = obs[n]
            rewards[a] = float(r[n])
            terminations[a] = bool(term[n])
            truncations[a] = bool(trunc[n])
            info = {"planner_action": pa[n], "collision": bool(collided[n])}
            if ended[n]:
                info["ended_by"] = ("collision" if collided[n] and self.terminate_on_collision
                                    else "arrived" if arrived[n] else "duration")
                info["metrics"] = summary["agents"][idx[n]]
            infos[a] = info
        self.agents = [a for n, a in enumerate(live) if not ended[n]]
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return rgb_frame(self)

    def close(self) -> None:
        pass

    def summary(self) -> dict[str, Any] | None:
        """metrics.json's summary of the episode so far."""
        return None if self._ep is None else self._ep.summary()
