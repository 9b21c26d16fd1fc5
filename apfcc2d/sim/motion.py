"""How obstacles move: static, constant velocity, waypoints, bouncing inside the bounds, or
as reactive pedestrians (``behaviors``).

Pure numpy over all obstacles at once (pyrvo's ORCA aside); the engine integrates the
positions (obstacles are kinematic bodies), this module only says each step which velocity
each obstacle has.
"""

from __future__ import annotations

import math

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.behaviors import Crowd, Walls, get_behavior, goal_list
from apfcc2d.behaviors.crowd import CROWDNAV_PP_GOAL
from apfcc2d.behaviors.tasks import TaskTable, ahead_in
from apfcc2d.planners.torus import Torus
from apfcc2d.sim.capsule_table import Shapes
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies


class ObstacleMotion:
    def __init__(self, world: World, bodies: Bodies | None = None) -> None:
        bodies = bodies if bodies is not None else Bodies.of(world)
        obs = world.obstacles
        k = len(obs)
        self.k = k
        self.radius = bodies.radius[bodies.n:]
        if any(o.shape != "circle" for o in obs):  # a shape bounces by its reach
            self.radius = self.radius.copy()
            for n, o in enumerate(obs):
                if o.shape != "circle":
                    self.radius[n] = max(math.hypot(*p) for p in o.outline) + (o.radius or 0)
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
        self.target = npf.where(at_first, 1 % self.nwp, 0).astype(np.intp)
        self.done = np.zeros(k, bool)
        self.torus = Torus.of(world.periodic)
        if world.bounds is not None:
            self.lo = np.array(world.bounds[0], float)
            self.hi = np.array(world.bounds[1], float)
            if self.torus is not None:  # nothing to bounce off across a seam
                self.lo = npf.where(self.torus.axes, -np.inf, self.lo)
                self.hi = npf.where(self.torus.axes, np.inf, self.hi)
        else:
            self.lo = self.hi = None
        self.rows = np.arange(k)
        self.n = bodies.n
        self.all_radius = bodies.radius
        self.pedestrians = _pedestrian_groups(world, bodies)
        self.walls = static_walls(world, bodies) if self.pedestrians else Walls.none()
        #: the smallest surface gap between a pedestrian and a wall so far (m; < 0: inside)
        self.wall_gap = np.inf
        #: this step's pedestrian task events (``_task_events``)
        self.task_events: tuple[np.ndarray, ...] | None = None

    def velocities(self, pos: np.ndarray, dt: float, body_pos: np.ndarray | None = None,
                   body_vel: np.ndarray | None = None) -> np.ndarray:
        """Velocities for this step, given the obstacles' positions at its start (and every
        body's position and velocity, which pedestrians need)."""
        v = self._scripted(pos, dt)
        image_of, radius = None, self.all_radius
        if self.pedestrians and self.torus is not None:
            body_pos, body_vel, image_of = self._images(body_pos, body_vel)
            radius = radius[image_of]
        for g in self.pedestrians:
            v[g.rows] = g.step(body_pos, body_vel, radius, self.n, dt, self.walls, image_of,
                               self.torus)
            if len(self.walls):
                self._account_gap(body_pos[g.members], self.all_radius[g.members])
        self.task_events = self._task_events()
        return v

    @property
    def has_tasks(self) -> bool:
        """Some pedestrian has a ``behavior.task``."""
        return any(g.tasks is not None for g in self.pedestrians)

    def _task_events(self) -> tuple[np.ndarray, ...] | None:
        """This step's pedestrian task events (``TaskTable.update``'s tuple), each row the
        pedestrian's body index; None without pedestrian tasks."""
        parts = [(g.members[g.events[0]], *g.events[1:]) for g in self.pedestrians
                 if g.events is not None]
        if not parts:
            return None
        return tuple(npf.concatenate(c) for c in zip(*parts, strict=True))

    def _images(self, pos: np.ndarray, vel: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every body and, after them, its image across the nearer seam for each lattice
        shift (the engine's ghosts), so a pedestrian sees bodies across the seam."""
        m, shifts = len(pos), self.torus.shifts()
        sign = self.torus.ghost_sign(pos)
        q = npf.concatenate([pos] + [pos + sh * sign for sh in shifts])
        g = len(shifts) + 1
        return q, np.tile(vel, (g, 1)), np.tile(np.arange(m), g)

    def _account_gap(self, q: np.ndarray, radius: np.ndarray) -> None:
        """The pedestrians' smallest gap to the walls now (for metrics.json)."""
        i, _, _, gap = self.walls.gaps(q)
        if len(gap):
            self.wall_gap = min(self.wall_gap, float(np.min(gap - radius[i])))

    def _scripted(self, pos: np.ndarray, dt: float) -> np.ndarray:
        v = self.vel.copy()
        if npf.count_nonzero(self.has_wp):
            tgt = self.wp[self.rows, self.target]
            to = tgt - pos
            dist = np.hypot(to[:, 0], to[:, 1])
            step = self.speed * dt
            reach = self.has_wp & ~self.done & (dist <= step + 1e-12)
            heading = to * (self.speed / np.maximum(dist, 1e-300))[:, None]
            wv = npf.where(reach[:, None], to / dt, heading)
            wv[self.done] = 0.0
            last = self.target == self.nwp - 1
            self.done |= reach & last & ~self.loop
            self.target = npf.where(reach & ~(last & ~self.loop), (self.target + 1) % self.nwp,
                                   self.target)
            v = npf.where(self.has_wp[:, None], wv, v)
        if self.lo is not None and npf.count_nonzero(self.bounce):
            nxt = pos + v * dt
            r = self.radius[:, None]
            low = (nxt - r < self.lo) & (v < 0)
            high = (nxt + r > self.hi) & (v > 0)
            flip = (low | high) & self.bounce[:, None]
            if npf.count_nonzero(flip):  # else np.where would copy both as they are
                self.vel = npf.where(flip, -self.vel, self.vel)
                v = npf.where(flip, -v, v)
        return v


class _PedestrianGroup:
    """Pedestrians that share one behaviour controller, and their goals in turn."""

    def __init__(self, name: str, rows: np.ndarray, n: int, params: list, radius: np.ndarray,
                 seed: int = 0, bodies_start: np.ndarray | None = None):
        info = get_behavior(name)
        self.rows, self.members = rows, n + rows
        self.control = info.make(params, self.members, radius)
        goals = [goal_list(p) or [tuple(p0)] for p, p0 in
                 zip(params, bodies_start[self.members], strict=True)]
        self.goals = np.zeros((len(rows), max(len(g) for g in goals), 2))
        for r, g in enumerate(goals):  # set-up only
            self.goals[r, : len(g)] = g
        self.count = np.array([len(g) for g in goals])
        self.loop = np.array([bool(p["loop"]) for p in params])
        self.tol = np.array([radius[r] if p["goal_tolerance"] is None else p["goal_tolerance"]
                             for r, p in zip(self.members, params, strict=True)], float)
        self.at = np.zeros(len(rows), np.intp)
        self._new_goals(params, seed)
        tasks = [p.get("task") for p in params]
        self.tasks = (None if all(t is None for t in tasks) else
                      TaskTable(tasks, self.tol, bodies_start[self.members], seed,
                                int(self.members[0])))
        #: this step's task events (rows: members), None without tasks
        self.events: tuple[np.ndarray, ...] | None = None

    def _new_goals(self, params: list, seed: int) -> None:
        """Each member's ``new_goal`` rule as arrays (set-up only): kind 0 none, 1 region,
        2 circle; box lo/hi, circle centre/radius/noise, clearance."""
        k = len(self.rows)
        self.ng_kind = np.zeros(k, np.intp)
        self.ng_lo, self.ng_hi, self.ng_c = np.zeros((k, 2)), np.zeros((k, 2)), np.zeros((k, 2))
        self.ng_r, self.ng_noise, self.ng_clear = np.zeros(k), np.zeros(k), np.zeros(k)
        self.ng_speed = np.array([float(p["preferred_speed"]) for p in params])
        for r, p in enumerate(params):
            ng = CROWDNAV_PP_GOAL if p.get("new_goal") == "crowdnav_pp" else p.get("new_goal")
            if not ng:
                continue
            self.ng_clear[r] = float(ng.get("clearance", 0.0))
            if "region" in ng:
                self.ng_kind[r] = 1
                self.ng_lo[r], self.ng_hi[r] = ng["region"]["min"], ng["region"]["max"]
            else:
                self.ng_kind[r] = 2
                c = ng["circle"]
                self.ng_c[r] = c.get("center", (0.0, 0.0))
                self.ng_r[r], self.ng_noise[r] = c["radius"], c.get("noise", 0.0)
        gc = [p.get("goal_change") for p in params]
        self.gc_every = np.array([0.0 if g is None else float(g["every"]) for g in gc])
        self.gc_chance = np.array([0.0 if g is None else float(g["chance"]) for g in gc])
        self.k = 0  # steps taken
        # the run's own stream: the world's seed and this group's first body
        self.rng = np.random.default_rng([int(seed), int(self.members[0]) if k else 0, 27])

    def step(self, pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, n: int,
             dt: float, walls: Walls, image_of: np.ndarray | None = None,
             torus: Torus | None = None) -> np.ndarray:
        rows = np.arange(len(self.rows))
        goal = self.goals[rows, self.at]
        to_goal = pos[self.members] - goal
        if torus is not None:  # goals the short way round
            to_goal = torus.image(to_goal)
        reached = np.hypot(*to_goal.T) < self.tol
        more = (self.at + 1 < self.count) | self.loop
        self.at = npf.where(reached & more, (self.at + 1) % self.count, self.at)
        renew = reached & ~more & (self.ng_kind > 0)
        if self.gc_every.any() and self.k > 0:  # CrowdNav++'s goal changes midway
            t = self.k * dt
            due = (self.gc_every > 0) & (np.abs(t - np.round(t / np.maximum(
                self.gc_every, 1e-12)) * self.gc_every) < 1e-9 * np.maximum(1.0, t))
            if due.any():
                renew |= due & (self.ng_kind > 0) & (self.rng.random(len(due)) <= self.gc_chance)
        self.k += 1
        if renew.any():
            self.goals[rows[renew], self.at[renew]] = self._draw(np.flatnonzero(renew), pos,
                                                                 radius)
        goal = self.goals[rows, self.at]
        if self.tasks is not None:  # the members with a task go for its target
            self.events = self.tasks.update(pos[self.members], vel[self.members],
                                            (self.k - 1) * dt, dt,
                                            None if torus is None else torus.image,
                                            ahead_in(None if torus is None else torus.period))
            goal = npf.where(self.tasks.has[:, None], self.tasks.target, goal)
        if torus is not None:
            q = pos[self.members]
            goal = q + torus.image(goal - q)
        return self.control(Crowd(pos, vel, radius, n, self.members, goal, dt, walls,
                                  image_of))

    def _draw(self, who: np.ndarray, pos: np.ndarray, radius: np.ndarray,
              batch: int = 8, rounds: int = 100) -> np.ndarray:
        """New goals for members ``who`` by their rules, each the first of a batch of draws
        that keeps both radii + clearance from every other body and every other member's
        goal (redrawn up to ``rounds`` times, then the last draw). Arrays, no member loop."""
        out = np.zeros((len(who), 2))
        todo = np.arange(len(who))
        goals = self.goals[np.arange(len(self.rows)), self.at]
        others = npf.concatenate([pos, goals])  # (m + k, 2)
        r_other = npf.concatenate([radius, radius[self.members]])
        me = npf.concatenate([self.members[who][:, None],
                             (len(pos) + who)[:, None]], axis=1)  # the member's own rows
        for _ in range(rounds):
            w = who[todo]
            u = self.rng.random((len(w), batch, 4))
            box = self.ng_lo[w, None] + u[..., :2] * (self.ng_hi[w] - self.ng_lo[w])[:, None]
            ang = u[..., 2] * 2 * np.pi
            noise = (u[..., :2] - 0.5) * (self.ng_noise[w] * self.ng_speed[w])[:, None, None]
            ring = (self.ng_c[w, None] + self.ng_r[w, None, None]
                    * np.stack([np.cos(ang), np.sin(ang)], -1) + noise)
            cand = npf.where((self.ng_kind[w] == 1)[:, None, None], box, ring)  # (t, b, 2)
            d = np.hypot(*(cand[:, :, None] - others[None, None]).transpose(3, 0, 1, 2))
            need = radius[self.members[w]][:, None, None] + r_other + self.ng_clear[w, None, None]
            own = np.zeros((len(w), 1, len(others)), bool)
            own[np.arange(len(w)), 0, me[todo, 0]] = True
            own[np.arange(len(w)), 0, me[todo, 1]] = True
            ok = ((d >= need) | own).all(axis=2)  # (t, b)
            first = np.argmax(ok, axis=1)
            out[todo] = cand[np.arange(len(w)), first]
            todo = todo[~ok.any(axis=1)]
            if not len(todo):
                break
        return out


def _pedestrian_groups(world: World, bodies: Bodies) -> list[_PedestrianGroup]:
    """One group per behaviour type and value of its shared parameters (set-up only)."""
    keys: dict[tuple, list[int]] = {}
    for k, o in enumerate(world.obstacles):
        if o.behavior is not None:
            b = o.behavior
            shared = tuple(b[s] for s in get_behavior(b["type"]).shared)
            keys.setdefault((b["type"], shared), []).append(k)
    return [_PedestrianGroup(key[0], np.array(rows, np.intp), bodies.n,
                             [world.obstacles[r].behavior for r in rows], bodies.radius,
                             world.seed, bodies.start)
            for key, rows in keys.items()]


def static_walls(world: World, bodies: Bodies) -> Walls:
    """The capsules of every obstacle that never moves, where it stands, and the world's
    bounds as four segments: what pedestrians see of the geometry (set-up only)."""
    a, b, r, owners = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros(0)], np.zeros(0, np.intp)
    shapes = Shapes.of(world, bodies)
    if shapes is not None and shapes.static.any():
        st = shapes.static
        ca, cb, _, _ = shapes.place(bodies.start, np.zeros_like(bodies.start), shapes.angle0)
        a, b, r = [ca[st]], [cb[st]], [shapes.radius[st]]
        owners = np.unique(shapes.body[st])
    if world.bounds is not None:
        (x0, y0), (x1, y1) = world.bounds
        box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
        ends = np.roll(box, -1, axis=0)
        torus = Torus.of(world.periodic)
        if torus is not None:  # no wall on a seam; those along a seam's axis outrun it
            along = np.array([0, 1, 0, 1])  # the axis each side runs along
            keep = ~torus.axes[1 - along]
            lx, ly = torus.period
            box = np.array([[x0 - lx, y0], [x1, y0 - ly], [x1 + lx, y1], [x0, y1 + ly]])
            ends = np.array([[x1 + lx, y0], [x1, y1 + ly], [x0 - lx, y1], [x0, y0 - ly]])
            box, ends = box[keep], ends[keep]
        a.append(box)
        b.append(ends)
        r.append(np.zeros(len(box)))
    return Walls(npf.concatenate(a), npf.concatenate(b), npf.concatenate(r), owners)
