"""K copies of one world stepped as one simulation (the engine of ``envs.BatchNavEnv``).

Every copy keeps its own coordinates, so each sees the numbers a lone ``Simulation`` of
its world would see; the batch is a leading copy axis on every array:

- engine: the copies share pymunk spaces, 32 to a space (``MAX_LAYERS``), each copy on
  its own collision layer (``Engine(layers=...)``), so copies never touch although they
  overlap; one space step per 32 copies; a copy's next episode gets new bodies
  (``Engine.replace_bodies``);
- sense: positions and velocities of all copies at once, the neighbour pairs of every
  agent within its copy (an (K, n, m) distance test: worlds of a few bodies);
- plan: one planner call over every copy's agents (pairs never cross copies);
- obstacles: scripted motion of all copies' obstacles in one ``ObstacleMotion``; ORCA
  pedestrians one RVO2 simulator per copy (exactly the lone run's), fed by one loop over
  every copy's pedestrians (pyrvo exchanges one agent per call); other behaviours are
  called once per copy.

Worlds of circles only: no polygons or polylines, routes, perception, lidar, steered
kinematics, stateful planners, ``max_neighbors`` or pedestrians that take new goals
(``check_batchable`` says which).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from apfcc2d import fastpath
from apfcc2d.behaviors import Crowd, Walls
from apfcc2d.behaviors.crowd import preferred_velocity
from apfcc2d.planners import PlannerInput, get_planner
from apfcc2d.planners.orca_baseline import add_capsule_obstacles
from apfcc2d.sim.engine import Engine
from apfcc2d.sim.motion import ObstacleMotion
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies

MAX_LAYERS = 32  # pymunk's collision categories: copies per space


def check_batchable(world: World) -> Simulation:
    """A lone Simulation of ``world`` (the batch's template), or ValueError naming the
    feature a batch cannot step yet."""
    sim = Simulation(world)
    why = None
    if sim.shapes is not None:
        why = "polygons and polylines"
    elif sim.routes.active:
        why = "routes and waypoints of agents"
    elif sim.perception is not None or sim.lidar is not None:
        why = "sensing and lidar"
    elif sim.engine.drive is not None:
        why = "steered kinematics"
    elif len(sim.groups) != 1:
        why = "more than one planner configuration"
    elif world.observed_velocity != "this_step":
        why = f"observed_velocity {world.observed_velocity!r}"
    elif sim.groups[0].params.get("max_neighbors") is not None:
        why = "planner.max_neighbors"
    elif any(g.rows.size and (g.ng_kind.any() or g.gc_every.any())
             for g in sim.motion.pedestrians):
        why = "pedestrians that take new goals (new_goal, goal_change)"
    if why is None and get_planner(sim.groups[0].name).factory is not None:
        why = f"planner {sim.groups[0].name!r} (it keeps state between steps)"
    if why is not None:
        raise ValueError(f"world {world.name!r}: a batch cannot step {why} yet")
    return sim


def structure(world: World) -> tuple:
    """What must be equal between the copies of one batch."""
    return (len(world.agents), len(world.obstacles), world.steps, world.dt, world.substeps,
            tuple(a.planner.key for a in world.agents),
            tuple((o.shape, None if o.behavior is None else o.behavior["type"],
                   o.waypoints is not None and len(o.waypoints)) for o in world.obstacles))


@dataclass
class Shard:
    """One pymunk space holding copies ``copies``: engine row r is body ``body[r]`` of
    copy ``copy[r]``; ``agent``/``obstacle``: the flat agent / obstacle index of its rows."""

    engine: Engine
    copies: np.ndarray
    copy: np.ndarray
    body: np.ndarray
    agent: np.ndarray
    obstacle: np.ndarray


class BatchSimulation:
    """K copies of one world (``worlds``: one World per copy, all of one structure)."""

    def __init__(self, worlds: list[World]) -> None:
        self.template = tpl = check_batchable(worlds[0])
        self.world = w = worlds[0]
        self.K, self.n, self.m = len(worlds), tpl.n, tpl.m
        self.ko = self.m - self.n
        self.group = tpl.groups[0]
        self.sensing = tpl.reach - 2 * float(tpl.body_r.max())
        self.bounds = tpl.bounds
        self.plans = np.tile(tpl.plans, self.K)
        self.self_body = (np.arange(self.K)[:, None] * self.m + np.arange(self.n)).ravel()
        self.velocity_output = np.full(self.K * self.n, self.group.velocity_output)
        self._key = structure(w)
        self.worlds = list(worlds)
        bodies = [self._bodies(x) for x in worlds]
        self.radius = np.stack([b.radius for b in bodies])  # (K, m)
        self.goal = np.stack([b.goal for b in bodies])  # (K, n, 2)
        self.tol = np.stack([b.goal_tolerance for b in bodies])
        self.max_speed = np.stack([b.max_speed for b in bodies])  # (K, n)
        self.max_force = np.stack([b.max_force for b in bodies])
        self.arrived = np.zeros((self.K, self.n), bool)
        self.k = np.zeros(self.K, np.int64)
        self.reach = self.sensing + 2 * self.radius.max(axis=1)
        self.shards = [self._shard(np.arange(s, min(s + MAX_LAYERS, self.K)), worlds, bodies)
                       for s in range(0, self.K, MAX_LAYERS)]
        stacked = _stack(w, worlds)
        self.motion = ObstacleMotion(stacked, Bodies.of(stacked))
        self.motion.pedestrians = []  # pedestrians are stepped per copy (``Pedestrians``)
        self.scripted = bool(self.motion.has_wp.any() or self.motion.bounce.any())
        self.peds = [Pedestrians(g, self.K) for g in tpl.motion.pedestrians]
        for c, x in enumerate(worlds):
            self._reset_obstacles(c, x, bodies[c])
        self.pos = np.zeros((self.K, self.m, 2))
        self.vel = np.zeros((self.K, self.m, 2))

    def _bodies(self, world: World) -> Bodies:
        if structure(world) != self._key:
            raise ValueError(f"world seed {world.seed}: the copies of a batch must have the "
                             "same bodies, planners and duration")
        return Bodies.of(world)

    def _shard(self, copies: np.ndarray, worlds: list[World], bodies: list[Bodies]) -> Shard:
        """One space for these copies: their agents first, then their obstacles."""
        nc, n, ko = len(copies), self.n, self.ko
        shard_world = dataclasses.replace(
            self.world, agents=tuple(a for c in copies for a in worlds[c].agents),
            obstacles=tuple(o for c in copies for o in worlds[c].obstacles))
        sb = Bodies.of(shard_world)
        slot = np.arange(nc)
        layers = np.concatenate([np.repeat(slot, n), np.repeat(slot, ko)])
        copy = copies[layers]
        body = np.concatenate([np.tile(np.arange(n), nc), n + np.tile(np.arange(ko), nc)])
        eng = Engine(shard_world, sb, layers=layers)
        agent = (copy * n + body)[: nc * n]
        obstacle = (copy * ko + body - n)[nc * n:]
        return Shard(eng, copies, copy, body, agent, obstacle)

    # -- episodes --------------------------------------------------------------------------
    def reset(self, copies: np.ndarray, worlds: list[World]) -> None:
        """Start copies ``copies`` anew on ``worlds`` (their bodies, goals and pedestrians
        as a new Simulation of each would hold them)."""
        bodies = [self._bodies(x) for x in worlds]
        for c, x, b in zip(copies.tolist(), worlds, bodies, strict=True):  # per new episode
            self.worlds[c] = x
            self.radius[c], self.goal[c], self.tol[c] = b.radius, b.goal, b.goal_tolerance
            self.max_speed[c], self.max_force[c] = b.max_speed, b.max_force
            self._reset_obstacles(c, x, b)
        copies = np.asarray(copies, np.intp)
        self.arrived[copies] = False
        self.k[copies] = 0
        self.reach[copies] = self.sensing + 2 * self.radius[copies].max(axis=1)
        by_copy = dict(zip(copies.tolist(), bodies, strict=True))
        for sh in self.shards:
            mine = np.isin(sh.copy, copies)
            if not mine.any():
                continue
            rows = np.flatnonzero(mine)
            bs = [by_copy[c] for c in sh.copy[rows].tolist()]
            body = sh.body[rows]
            start = np.array([b.start[j] for b, j in zip(bs, body.tolist(), strict=True)])
            radius = np.array([b.radius[j] for b, j in zip(bs, body.tolist(), strict=True)])
            ai = np.flatnonzero(body < self.n)
            mass = np.ones(len(rows))
            mass[ai] = [bs[r].mass[body[r]] for r in ai.tolist()]
            sh.engine.replace_bodies(rows, start, radius, mass)
            ca, ba = sh.copy[rows[ai]], body[ai]
            sh.engine.max_speed[rows[ai]] = self.max_speed[ca, ba]
            sh.engine.max_force[rows[ai]] = self.max_force[ca, ba]

    def _reset_obstacles(self, c: int, world: World, bodies: Bodies) -> None:
        """Copy c's rows of the scripted motion and its pedestrians' state, from the
        motion a lone Simulation of ``world`` starts with."""
        rows = c * self.ko + np.arange(self.ko)
        mo = self.motion
        if not self.scripted and not self.peds:
            mo.vel[rows] = np.array([o.velocity for o in world.obstacles], float).reshape(-1, 2)
            return
        fresh = ObstacleMotion(world, bodies)
        for name in ("vel", "bounce", "has_wp", "speed", "loop", "target", "done", "radius",
                     "nwp"):
            getattr(mo, name)[rows] = getattr(fresh, name)
        if self.scripted:
            if fresh.wp.shape[1] != mo.wp.shape[1]:
                raise ValueError(f"world seed {world.seed}: obstacles' waypoint counts differ "
                                 "between the copies of a batch")
            mo.wp[rows] = fresh.wp
        for p, g in zip(self.peds, fresh.pedestrians, strict=True):
            p.reset(c, g, world, bodies.radius, fresh.walls)

    # -- the step ----------------------------------------------------------------------------
    def sense(self) -> None:
        """Every copy's state now; obstacles' velocities for this step; arrivals."""
        n = self.n
        for sh in self.shards:
            p, v = sh.engine.read()
            self.pos[sh.copy, sh.body] = p
            self.vel[sh.copy, sh.body] = v
        obs_v = self.motion.velocities(self.pos[:, n:].reshape(-1, 2), self.world.dt)
        obs_v = obs_v.reshape(self.K, self.ko, 2)
        for p in self.peds:
            obs_v[:, p.rows] = p.step(self.pos, self.vel, self.radius, n, self.world.dt)
        self.vel[:, n:] = obs_v
        self.obstacle_velocity = obs_v
        d = self.pos[:, :n] - self.goal
        self.goal_dist = np.hypot(d[..., 0], d[..., 1])
        self.arrived |= self.goal_dist <= self.tol

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(agent, body) pairs within reach, flat indices, sorted by (agent, body) as
        ``neighbour_pairs`` sorts them (so sums over pairs run in the lone run's order)."""
        q = self.pos[:, : self.n]
        dx = self.pos[:, None, :, 0] - q[:, :, None, 0]
        dy = self.pos[:, None, :, 1] - q[:, :, None, 1]
        near = dx * dx + dy * dy <= (self.reach * self.reach)[:, None, None]
        near[:, np.arange(self.n), np.arange(self.n)] = False
        c, i, j = np.nonzero(near)
        return c * self.n + i, c * self.m + j

    def plan(self) -> np.ndarray:
        """Every copy's agents' commands (K n, 2): one planner call."""
        n, g = self.n, self.group
        pi, pj = self.pairs()
        inp = PlannerInput(q=self.pos[:, :n].reshape(-1, 2), v=self.vel[:, :n].reshape(-1, 2),
                           goal=self.goal.reshape(-1, 2), radius=self.radius[:, :n].ravel(),
                           max_speed=self.max_speed.ravel(), body_q=self.pos.reshape(-1, 2),
                           body_v=self.vel.reshape(-1, 2), body_r=self.radius.ravel(),
                           pair_i=pi, pair_j=pj, self_body=self.self_body, bounds=self.bounds,
                           dt=self.world.dt, body_agent=self.plans)
        self.command = g.fn(inp, g.params).command
        return self.command

    def observe(self) -> None:
        self.sense()
        self.plan()

    def advance(self, command: np.ndarray) -> None:
        """Act: every copy's commands (K n, 2) to the engine, one dt."""
        ov = self.obstacle_velocity.reshape(-1, 2)
        for sh in self.shards:  # one space step per 32 copies
            sh.engine.step(command[sh.agent], ov[sh.obstacle], self.velocity_output[sh.agent])
        self.k += 1

    @property
    def contacts(self) -> np.ndarray:
        """(K, n) contact begin events of each agent this episode."""
        out = np.zeros(self.K * self.n, np.int64)
        for sh in self.shards:
            out[sh.agent] = sh.engine.contacts
        return out.reshape(self.K, self.n)

    @property
    def t(self) -> np.ndarray:
        return self.k * self.world.dt

    @property
    def done(self) -> np.ndarray:
        """(K,) the copies a run would stop now (every agent arrived, ``stop_when_arrived``)."""
        return self.arrived.all(axis=1) & bool(self.world.stop_when_arrived)


def _stack(world: World, worlds: list[World]) -> World:
    return dataclasses.replace(world, agents=tuple(a for x in worlds for a in x.agents),
                               obstacles=tuple(o for x in worlds for o in x.obstacles))


class Pedestrians:
    """One pedestrian group of every copy: its goals in turn as (K, r) arrays, and its
    behaviour (ORCA: a simulator per copy, one loop over all; others: a call per copy)."""

    def __init__(self, group, K: int) -> None:
        self.rows, self.members = group.rows, group.members
        r = len(self.rows)
        self.goals = np.zeros((K, r) + group.goals.shape[1:])
        self.count = np.zeros((K, r), np.intp)
        self.loop = np.zeros((K, r), bool)
        self.tol = np.zeros((K, r))
        self.at = np.zeros((K, r), np.intp)
        self.controls: list[Any] = [None] * K
        self.walls: list[Walls] = [Walls.none()] * K
        self.orca: BatchOrca | None = None

    def reset(self, c: int, group, world: World, radius: np.ndarray, walls: Walls) -> None:
        """Copy c's state from a fresh group of its world (``ObstacleMotion``)."""
        if group.goals.shape[1:] != self.goals.shape[2:]:
            raise ValueError(f"world seed {world.seed}: pedestrians' goal counts differ "
                             "between the copies of a batch")
        self.goals[c], self.count[c], self.loop[c] = group.goals, group.count, group.loop
        self.tol[c], self.at[c] = group.tol, group.at
        self.controls[c], self.walls[c] = group.control, walls
        params = [world.obstacles[r].behavior for r in self.rows.tolist()]
        if params[0]["type"] == "orca":
            if self.orca is None:
                self.orca = BatchOrca(len(self.controls))
            self.orca.reset(c, params, radius, walls)

    def step(self, pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, n: int,
             dt: float) -> np.ndarray:
        """The members' velocities for this step (K, r, 2), goals advanced as a lone
        run's ``_PedestrianGroup.step`` advances them."""
        K, r = self.at.shape
        ci, ri = np.arange(K)[:, None], np.arange(r)[None, :]
        goal = self.goals[ci, ri, self.at]
        d = pos[:, self.members] - goal
        reached = np.hypot(d[..., 0], d[..., 1]) < self.tol
        more = (self.at + 1 < self.count) | self.loop
        self.at = np.where(reached & more, (self.at + 1) % self.count, self.at)
        goal = self.goals[ci, ri, self.at]
        if self.orca is not None:
            return self.orca.step(pos, vel, goal, self.members, n, dt)
        return np.stack([self.controls[c](Crowd(pos[c], vel[c], radius[c], n, self.members,
                                                goal[c], dt, self.walls[c]))
                         for c in range(K)])  # one call per copy: not batched yet


class BatchOrca:
    """ORCA pedestrians of every copy, each copy's as the ``orca`` behaviour's one RVO2
    simulator computes them (``behaviors.orca_pedestrians``): with numba and without
    walls, all copies in one call of ``behaviors.orca_kernel`` (pyrvo's numbers bit for
    bit); else one pyrvo simulator per copy, fed by one loop over every pedestrian."""

    def __init__(self, K: int) -> None:
        self.sims: list[Any] = [None] * K
        self.spec: list[Any] = [None] * K
        self.speed = np.zeros((K, 0))  # RVO2's max speeds
        self.pref_speed = np.zeros((K, 0))  # the preferred velocities' (``pref_velocity``)
        self.radius = np.zeros((K, 0))  # radii as RVO2 is given them, in simulator order
        self.walls = np.zeros(K, bool)  # copies whose pedestrians see walls
        self.order: np.ndarray | None = None
        self.kernel = fastpath.kernel("apfcc2d.behaviors.orca_kernel", "orca_velocities")

    def reset(self, c: int, params: list, radius: np.ndarray, walls: Walls) -> None:
        speed = np.array([float(p["preferred_speed"]) for p in params])
        if self.speed.shape[1] != len(speed):
            self.speed = np.zeros((len(self.sims), len(speed)))
            self.pref_speed = np.zeros((len(self.sims), len(speed)))
        self.speed[c] = speed
        unit = np.array([p.get("pref_velocity", "speed") == "unit" for p in params])
        self.pref_speed[c] = np.where(unit, 1.0, speed)  # as orca_pedestrians does
        self.sims[c], self.spec[c] = None, (params[0], radius, walls)
        self.walls[c] = len(walls) > 0
        if self.order is not None:
            self.radius[c] = radius[self.order] + 0.01 + self._pad()

    def _pad(self) -> float:
        return float(self.spec[0][0].get("safety_space") or 0.0)

    def _radii(self, m: int, members: np.ndarray, n: int) -> None:
        """The simulators' body order (one structure: every copy's) and their radii."""
        self.order = order = self._order(0, m, members, n)
        self.radius = np.stack([s[1][order] for s in self.spec]) + 0.01 + self._pad()

    def _order(self, c: int, m: int, members: np.ndarray, n: int) -> np.ndarray:
        """The bodies of copy c's simulator: the members, then every other body they see."""
        p0, _, walls = self.spec[c]
        others = np.setdiff1d(np.arange(m), np.union1d(members, walls.owners))
        if p0["sees"] != "all":
            others = others[others >= n]
        return np.concatenate([members, others]).astype(np.intp)

    def _build(self, c: int, pos: np.ndarray, members: np.ndarray, n: int, dt: float) -> None:
        """Copy c's pyrvo simulator, as ``orca_pedestrians._make``'s ``build``."""
        import pyrvo

        p0, radius, walls = self.spec[c]
        speed = self.speed[c]
        pad = float(p0.get("safety_space") or 0.0)
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(float(dt))
        sim.set_agent_defaults(float(p0["neighbor_dist"]), int(p0["max_neighbors"]),
                               float(p0["time_horizon"]), float(p0["time_horizon_obst"]),
                               0.31, float(speed.max()))
        for row, b in enumerate(self._order(c, len(pos), members, n)):  # episode set-up
            sim.add_agent(tuple(map(float, pos[b])))
            sim.set_agent_radius(row, float(radius[b]) + 0.01 + pad)
            sim.set_agent_max_speed(row, float(speed[row]) if row < len(speed) else 1e6)
        if len(walls):
            add_capsule_obstacles(sim, walls.a, walls.b, walls.r)
            sim.process_obstacles()
        self.sims[c] = sim

    def step(self, pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, members: np.ndarray,
             n: int, dt: float) -> np.ndarray:
        K, r = goal.shape[:2]
        if self.order is None:  # the first step
            self._radii(pos.shape[1], members, n)
        order = self.order
        pref = preferred_velocity(pos[:, members].reshape(-1, 2), goal.reshape(-1, 2),
                                  self.pref_speed.ravel()).reshape(K, r, 2)
        want = np.concatenate([pref, vel[:, order[r:]]], axis=1)
        if self.kernel is not None and not self.walls.any():
            return self._kernel(pos[:, order], vel[:, order], want, order, r, dt)
        for c in [c for c in range(K) if self.sims[c] is None]:  # new episodes only
            self._build(c, pos[c], members, n, dt)
        P, V, W = pos[:, order].tolist(), vel[:, order].tolist(), want.tolist()
        rows = range(len(order))
        out = []
        for sim, p, v, w in zip(self.sims, P, V, W, strict=True):  # pyrvo: one agent a call
            for row in rows:
                sim.set_agent_position(row, tuple(p[row]))
                sim.set_agent_velocity(row, tuple(v[row]))
                sim.set_agent_pref_velocity(row, tuple(w[row]))
            sim.do_step()
            out.extend(sim.get_agent_velocity(row).to_tuple() for row in range(r))
        return np.array(out, float).reshape(K, r, 2)

    def _kernel(self, pos: np.ndarray, vel: np.ndarray, want: np.ndarray, order: np.ndarray,
                r: int, dt: float) -> np.ndarray:
        K, A = pos.shape[:2]
        p0 = self.spec[0][0]
        top = np.concatenate([self.speed, np.full((K, A - r), 1e6)], axis=1)
        out = self.kernel(pos.reshape(-1, 2), vel.reshape(-1, 2), want.reshape(-1, 2),
                          self.radius.ravel(), top.ravel(), np.arange(K + 1) * A, r,
                          float(p0["neighbor_dist"]), int(p0["max_neighbors"]),
                          float(p0["time_horizon"]), float(dt))
        return out.reshape(K, r, 2)
