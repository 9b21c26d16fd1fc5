"""``apfcc2d/Nav-v0``: one agent of a world driven by the action, every other agent by its
own planner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from apfcc2d.envs.core import (
    Episode,
    Frames,
    Reward,
    Worlds,
    action_limits,
    check_action,
    check_agent,
    check_count,
    episode_seed,
    rgb_frame,
)
from apfcc2d.envs.observation import bounds_arrays, field_names


class NavEnv(gym.Env):
    """Drive agent ``agent`` of ``world`` (a world file or document).

    - action: the agent's command in the world's control mode, a Box [-L, L]^2 with L its
      max_speed (velocity control) or max_force (force control); the engine clips it by
      norm, as it clips a planner's (an action outside the Box is clipped the same way);
    - observation: a float64 Box, see ``apfcc2d.envs.observation`` (``k`` nearest bodies;
      ``sense_range``: hide bodies whose surface gap is larger, None: none hidden;
      ``layout``: "nearest" (slots nearest first, relative velocities) or "bodies" (the
      planner's own frame: PlannerPolicy then reproduces a run bit for bit));
    - reward: ``Reward`` (CrowdNav's), its terms given as keyword arguments;
    - terminated: the agent arrived, or (``terminate_on_collision``) it made a new contact;
      with ``episode_end="world"`` the episode instead lasts as ``apfcc2d run`` does (until
      every agent has arrived, if the world stops then), the agent driven after arriving;
    - truncated: the world's duration is up;
    - info at the end: ``metrics`` (the agent's entry of metrics.json), ``summary`` (the
      whole world's), ``ended_by``; every step: ``planner_action`` (what the agent's own
      planner would have commanded), ``t``, ``contacts``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, world: str | Path | dict[str, Any], agent: str | int = 0, k: int = 8,
                 sense_range: float | None = None, layout: str = "nearest",
                 terminate_on_collision: bool = True,
                 episode_end: str = "agent", render_mode: str | None = None,
                 success: float = 1.0, collision: float = -0.25,
                 discomfort_dist: float = 0.2, discomfort_factor: float = 0.5,
                 time_cost: float = 0.0) -> None:
        if episode_end not in ("agent", "world"):
            raise ValueError("episode_end must be 'agent' or 'world'")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported (rgb_array)")
        self.worlds = Worlds(world)
        w = self.worlds.base
        ids = [a.id for a in w.agents]
        self.agent_index = check_agent(agent, ids, w.name)
        self.agent_id = ids[self.agent_index]
        self.k = check_count(k)
        self.sense_range = sense_range
        if layout not in ("nearest", "bodies"):
            raise ValueError("layout must be 'nearest' or 'bodies'")
        self.layout = layout
        self.terminate_on_collision = terminate_on_collision
        self.episode_end = episode_end
        self.render_mode = render_mode
        self.reward_spec = Reward(success, collision, discomfort_dist, discomfort_factor,
                                  time_cost)
        lim = float(action_limits(w)[self.agent_index])
        self.action_space = spaces.Box(-lim, lim, (2,), np.float64)
        lo, hi = bounds_arrays(self.k)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self.obs_names = field_names(self.k)
        self.metadata = {**self.metadata, "render_fps": w.render.fps}
        self._idx = np.array([self.agent_index], np.intp)
        self._first = True
        self._ep: Episode | None = None
        self._frames: Frames | None = None
        self.world_seed: int | None = None

    # -- gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        wseed = episode_seed(seed, self._first, self.np_random, self.worlds.base.seed)
        self._first = False
        self.world_seed = wseed
        world = self.worlds.get(wseed)
        self._ep = Episode(world, self.k, self.sense_range, self.reward_spec, self.layout)
        if self.worlds.generated:
            self._frames = None  # a new crowd: a new drawer (made lazily by render)
        obs, _ = self._ep.observe(self._idx)
        return obs[0], self._info()

    def step(self, action):
        ep = self._ep
        if ep is None:
            raise RuntimeError("call reset() before step()")
        a = check_action(action).reshape(1, 2)
        new = ep.advance(self._idx, a)
        obs, gap = ep.observe(self._idx)
        r, arrived, collided = ep.rewards(self._idx, new, gap)
        done_by = None  # a collision comes first, as in the reward
        if collided[0] and self.terminate_on_collision:
            done_by = "collision"
        elif self.episode_end == "agent" and arrived[0]:
            done_by = "arrived"
        elif self.episode_end == "world" and ep.sim.done:
            done_by = "all_arrived"
        terminated = done_by is not None
        truncated = not terminated and ep.out_of_time
        info = self._info()
        info["collision"] = bool(collided[0])
        if terminated or truncated:
            info["ended_by"] = done_by or "duration"
            summary = ep.summary()
            info["summary"] = summary
            info["metrics"] = summary["agents"][self.agent_index]
        return obs[0], float(r[0]), terminated, truncated, info

    def render(self):
        return rgb_frame(self)

    # -- helpers ---------------------------------------------------------------------------
    def _info(self) -> dict[str, Any]:
        ep = self._ep
        return {"t": ep.step_.t, "seed": self.world_seed,
                "planner_action": ep.planner_action(self._idx)[0],
                "contacts": int(ep.sim.contacts[self.agent_index])}

    @property
    def simulation(self):
        """The running ``Simulation`` (for inspection)."""
        return None if self._ep is None else self._ep.sim
