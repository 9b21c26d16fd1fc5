"""How obstacles move: static, constant velocity, waypoints, or bouncing inside the bounds.

Pure numpy over all obstacles at once; the engine integrates the positions (obstacles are
kinematic bodies), this module only says each step which velocity each obstacle has.
"""

from __future__ import annotations

import numpy as np

from .bodies import Bodies
from .world import World


class ObstacleMotion:
    def __init__(self, world: World, bodies: Bodies | None = None) -> None:
        bodies = bodies if bodies is not None else Bodies.of(world)
        obs = world.obstacles
        k = len(obs)
        self.k = k
        self.radius = bodies.radius[bodies.n:]
        self.vel = np.array([o.velocity for o in obs], float).reshape(k, 2)
        self.bounce = np.array([o.bounce for o in obs], bool).reshape(k)
        self.has_wp = np.array([o.waypoints is not None for o in obs], bool).reshape(k)
        nw = max([len(o.waypoints) for o in obs if o.waypoints] or [1])
        self.wp = np.zeros((k, nw, 2))
        self.nwp = np.ones(k, np.intp)
        for n, o in enumerate(obs):  # once, at set-up
            if o.waypoints:
                self.wp[n, : len(o.waypoints)] = o.waypoints
                self.nwp[n] = len(o.waypoints)
        self.speed = np.array([o.speed for o in obs], float).reshape(k)
        self.loop = np.array([o.loop for o in obs], bool).reshape(k)
        # Start at the first waypoint unless a position was given: then head for waypoint 0.
        at_first = np.array(
            [o.waypoints is not None and tuple(o.position) == tuple(o.waypoints[0]) for o in obs],
            bool,
        ).reshape(k)
        self.target = np.where(at_first, 1 % self.nwp, 0).astype(np.intp)
        self.done = np.zeros(k, bool)
        if world.bounds is not None:
            self.lo = np.array(world.bounds[0], float)
            self.hi = np.array(world.bounds[1], float)
        else:
            self.lo = self.hi = None
        self.rows = np.arange(k)

    def velocities(self, pos: np.ndarray, dt: float) -> np.ndarray:
        """Velocities for this step, given the obstacles' positions at its start."""
        v = self.vel.copy()
        if self.has_wp.any():
            tgt = self.wp[self.rows, self.target]
            to = tgt - pos
            dist = np.hypot(to[:, 0], to[:, 1])
            step = self.speed * dt
            reach = self.has_wp & ~self.done & (dist <= step + 1e-12)
            heading = to * (self.speed / np.maximum(dist, 1e-300))[:, None]
            wv = np.where(reach[:, None], to / dt, heading)
            wv[self.done] = 0.0
            last = self.target == self.nwp - 1
            self.done |= reach & last & ~self.loop
            self.target = np.where(reach & ~(last & ~self.loop), (self.target + 1) % self.nwp,
                                   self.target)
            v = np.where(self.has_wp[:, None], wv, v)
        if self.lo is not None and self.bounce.any():
            nxt = pos + v * dt
            r = self.radius[:, None]
            low = (nxt - r < self.lo) & (v < 0)
            high = (nxt + r > self.hi) & (v > 0)
            flip = (low | high) & self.bounce[:, None]
            self.vel = np.where(flip, -self.vel, self.vel)
            v = np.where(flip, -v, v)
        return v
