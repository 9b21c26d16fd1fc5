"""``PlannerPolicy``: a registered planner as a policy over observations (the baseline,
and the expert for imitation)."""

from __future__ import annotations

from typing import Any

import numpy as np

from apfcc2d.envs.observation import BOUNDED, OWN, planner_input
from apfcc2d.planners import get_planner


class PlannerPolicy:
    """``PlannerPolicy("apfcc", **params)(obs)`` -> the command the planner would give the
    observed agent; a batch of observations (a, size) gives (a, 2).

    Parameters not given take the planner's defaults (those of a world that names no
    parameters). The command is the planner's own, not clipped: the engine clips it, as it
    clips the planner's in a run, so driving an env with this policy reproduces the run;
    ``clip=True`` returns it clipped by norm to ``limit`` (default: the agent's max_force
    under force control, else its max_speed; e.g. for an imitation target in the Box).
    Stateless planners only (not ``orca``).
    """

    def __init__(self, planner: str = "apfcc", *, dt: float = 0.0, clip: bool = False,
                 limit: float | None = None, **params: Any) -> None:
        info = get_planner(planner)
        unknown = set(params) - set(info.params)
        if unknown:
            raise ValueError(f"unknown parameter(s) of planner {planner!r}: "
                             f"{', '.join(sorted(unknown))}")
        if info.factory is not None:
            raise ValueError(f"planner {planner!r} keeps state between steps; a policy over "
                             "single observations cannot run it")
        self.name = planner
        self.params = {**{k: p.default for k, p in info.params.items()}, **params}
        self.fn = info.fn
        self.dt, self.clip, self.limit = dt, clip, limit

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, float)
        if obs.ndim == 1:
            return self._batch(obs[None])[0]
        walls = obs[:, BOUNDED] > 0.5 if obs.shape[0] else np.zeros(0, bool)
        if not walls.any():
            return self._batch(obs)
        # bounds are one (2, 2) box per PlannerInput, so agents with walls go one by one
        return np.concatenate([self._batch(o[None]) for o in obs]).reshape(-1, 2)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """stable-baselines3's interface: (actions, state)."""
        return self(obs), state

    def _batch(self, obs: np.ndarray) -> np.ndarray:
        out = self.fn(planner_input(obs, self.dt), self.params).command
        if self.clip:
            force = obs[:, OWN.index("force_control")] > 0.5
            own_lim = np.where(force, obs[:, OWN.index("max_force")],
                               obs[:, OWN.index("max_speed")])
            lim = self.limit if self.limit is not None else own_lim
            n = np.hypot(out[:, 0], out[:, 1])
            out = out * np.minimum(1.0, np.asarray(lim) / np.maximum(n, 1e-300))[:, None]
        return out
