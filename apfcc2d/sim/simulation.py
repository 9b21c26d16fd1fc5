"""The step loop: sense -> plan -> act, as three named phases (the shape of RVO2's step).

- ``sense``: the engine's state, the obstacles' velocities for this step, arrivals, and
  the neighbour pairs within each agent's reach;
- ``plan``: one vectorised planner call per planner group (agents that share a planner
  configuration, normally one group), and the run's metrics;
- ``act``: the commands go to the engine, which advances one dt.

No Python loop over agents or pairs runs per step. ``run`` (in ``runner``) drives this loop
and hands each step to the recorders.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from apfcc2d import fastpath
from apfcc2d import npfast as npf
from apfcc2d.behaviors.tasks import TaskTable, ahead_in
from apfcc2d.metrics.run_metrics import RunMetrics, swept_gap
from apfcc2d.metrics.social import SocialMetrics
from apfcc2d.planners import (
    Capsules,
    PlannerInput,
    PlannerOutput,
    Steering,
    get_planner,
    sensing_range,
)
from apfcc2d.planners.capsules import closest_points, with_virtual_discs
from apfcc2d.planners.torus import Torus
from apfcc2d.sim.capsule_table import CapsuleSearch, Shapes
from apfcc2d.sim.engine import Engine
from apfcc2d.sim.kinematics import HeadingTrack, initial_heading
from apfcc2d.sim.motion import ObstacleMotion
from apfcc2d.sim.neighbours import (
    nearest_pairs,
    nearest_per_agent,
    neighbour_pairs,
    periodic_pairs,
)
from apfcc2d.sim.plan_memo import PlanMemo
from apfcc2d.sim.route_follow import Routes
from apfcc2d.sim.sensors.lidar import Lidar, Walls
from apfcc2d.sim.sensors.perception import Perception
from apfcc2d.world import World, WorldError
from apfcc2d.world.bodies import Bodies
from apfcc2d.world.robot import effective_sensing

# pairs in a step from which, numba being in, the gaps kernel runs (``_pair_gaps``); it
# costs its own load once (``fastpath.KERNEL_S``), and numpy's dozen passes are cheap below
GAP_PAIRS = 64


# agents from which, numba being in, the per-agent records run as kernels (``records_kernel``)
AGENT_KERNELS = 64
#: the share of a steered robot's tracking margin it keeps standing (``_plan_radius``): the
#: margin follows its speed, but all of it gone let a noisy unicycle creep onto a wall
STANDING_MARGIN = 0.5


@cache
def _records_kernels() -> tuple | None:
    """``records_kernel``'s (records, slowest_eta, motion_terms, progress_terms,
    turn_terms, social_terms) where ``fastpath`` allows them."""
    k = tuple(fastpath.kernel("apfcc2d.metrics.records_kernel", name)
              for name in ("records", "slowest_eta", "motion_terms", "progress_terms",
                           "turn_terms", "social_terms"))
    return None if any(f is None for f in k) else k


@cache
def _gap_kernel() -> Callable[..., Any] | None:
    """``gap_kernel.pair_gaps`` where ``fastpath`` allows it (the numpy path's bits)."""
    return fastpath.kernel("apfcc2d.sim.gap_kernel", "pair_gaps")


@dataclass
class _Group:
    name: str
    fn: Callable[[PlannerInput, Any], PlannerOutput]
    params: dict[str, Any]
    idx: np.ndarray
    velocity_output: bool
    pure: bool  # registered as a function, not a factory: its input alone decides


@dataclass
class Sensed:
    """What ``sense`` found: every body's state and the pairs each agent sees."""

    pos: np.ndarray  # (m, 2)
    vel: np.ndarray  # (m, 2): obstacles' rows are their velocities for this step
    obstacle_velocity: np.ndarray  # (m - n, 2)
    goal_dist: np.ndarray  # (n,)
    pi: np.ndarray  # (p,) agent of each pair
    pj: np.ndarray  # (p,) body of each pair
    dist: np.ndarray  # (p,) centre distance
    heading: np.ndarray | None = None  # (m,) rad (``kinematics.HeadingTrack``)
    omega: np.ndarray | None = None  # (m,) turn rate (rad/s)
    perceived: Any = None  # ``perception.Perceived``, None under exact perception
    lidar: np.ndarray | None = None  # (n, beams) ranges, None without a lidar
    body_q: np.ndarray | None = None  # the planners' body table, if not pos/vel/body_r
    body_v: np.ndarray | None = None
    body_r: np.ndarray | None = None
    body_plans: np.ndarray | None = None  # which rows of that table plan (agents)
    body_vspread: np.ndarray | None = None  # each row's velocity spread (perception)
    body_person: np.ndarray | None = None  # which rows of that table are people
    # polygons and polylines (None in a world of circles): capsules (a, b, va, vb) in world
    # coordinates, and the (agent, capsule) pairs within reach
    caps: tuple[np.ndarray, ...] | None = None
    ci: np.ndarray | None = None
    cc: np.ndarray | None = None
    #: each (agent, capsule) pair's distance from the agent's centre to the segment (the
    #: capsule search's own measure, so that the gaps are not measured twice)
    cap_dist: np.ndarray | None = None
    #: those pairs' closest points, parameters and distances (``Capsules.near``)
    cap_near: tuple[np.ndarray, ...] | None = None
    #: periodic worlds: (p, 2) where each pair's body is seen, less its position (its
    #: image across the seam); None in a world without a seam
    shift: np.ndarray | None = None
    #: periodic worlds: every body's position unrolled (continuous across the seam)
    unrolled: np.ndarray | None = None
    #: periodic worlds: for each row of the planners' body table, the body it is an image
    #: of across the seam (-1: the body itself); None without images
    body_image: np.ndarray | None = None
    #: ``observed_velocity: "last_step"``: ``vel`` with the obstacles' rows of the step
    #: before, what planners and sensors see (None: ``vel``)
    seen_vel: np.ndarray | None = None


@dataclass
class Step:
    """One recorded step: the state at time t and the plan made from it."""

    k: int
    t: float
    pos: np.ndarray  # (m, 2)
    vel: np.ndarray  # (m, 2)
    obstacle_velocity: np.ndarray  # (m - n, 2)
    arrived: np.ndarray  # (n,) bool
    out: PlannerOutput
    contacts: int  # contact begin events so far, all agents
    heading: np.ndarray | None = None  # (m,) rad
    omega: np.ndarray | None = None  # (m,) turn rate (rad/s)
    lidar: np.ndarray | None = None  # (n, beams) ranges, None without a lidar
    seen: tuple[np.ndarray, np.ndarray] | None = None  # perceived (agent, position) pairs
    view: np.ndarray | None = None  # (n,) where each agent's sensor points (perception)
    #: navground's per-step records (``RunMetrics.update_records``), (n,) each
    efficacy: np.ndarray | None = None
    safety_violation: np.ndarray | None = None
    deadlocked: np.ndarray | None = None
    #: task events of this step (``TaskTable.update``), None in a world without tasks
    task_events: tuple[np.ndarray, ...] | None = None
    #: the pedestrians' task events of this step, rows their body indices (None without)
    pedestrian_task_events: tuple[np.ndarray, ...] | None = None


def check_runnable(world: World) -> None:
    """Refuse (WorldError) what only building the planners finds, e.g. a missing extra,
    before anything is written or replaced."""
    for spec in {a.planner.key: a.planner for a in world.agents}.values():
        _make_planner(spec.type, spec.params)
    _motion(world, Bodies.of(world))

    for n, a in enumerate(world.agents):
        if a.planner.type == "orca" and effective_sensing(world.sensing, a.sensing):
            raise WorldError(f"agents[{n}].sensing: planner 'orca' reads every body, not the "
                             "perceived pairs; it cannot run with sensing")


def _motion(world: World, bodies: Bodies) -> ObstacleMotion:
    try:
        return ObstacleMotion(world, bodies)
    except RuntimeError as e:  # a pedestrian behaviour's optional dependency is missing
        k = next((k for k, o in enumerate(world.obstacles)
                  if o.behavior is not None and f"'{o.behavior['type']}'" in str(e)), 0)
        raise WorldError(f"obstacles[{k}].behavior.type: {e}") from None


def _make_planner(ptype: str, params: dict[str, Any]):
    try:
        return get_planner(ptype).make(params)
    except RuntimeError as e:  # e.g. an optional dependency is missing
        raise WorldError(f"planner.type: {e}") from None


def _groups(world: World) -> list[_Group]:
    """Agents grouped by planner configuration, in order of first appearance."""
    members: dict[str, list[int]] = {}
    for i, a in enumerate(world.agents):  # set-up only
        members.setdefault(a.planner.key, []).append(i)
    out = []
    for idx in members.values():
        spec = world.agents[idx[0]].planner
        info = get_planner(spec.type)
        out.append(_Group(spec.type, _make_planner(spec.type, spec.params), spec.params,
                          np.array(idx, np.intp), info.output_for(spec.params) == "velocity",
                          info.factory is None))
    return out


class Simulation:
    """One run of a world; ``observe`` + ``advance`` is one step, ``runner.run`` does all."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.bodies = b = Bodies.of(world)
        self.engine = Engine(world, b)
        self.motion = _motion(world, b)
        self.n, self.m = b.n, b.m
        self.goal, self.radius, self.max_speed = b.goal, b.radius[: b.n], b.max_speed
        self.tol, self.body_r = b.goal_tolerance, b.radius
        self.groups = _groups(world)
        self.memo = PlanMemo()  # a pure planner's last call while the world stands still
        self._no_caps = Capsules.none()  # every step's empty capsules (frozen, empty arrays)
        #: each agent's safety margin (its planner's ``margin``; 0: none), for the records
        self.safety_margin = np.array([float(a.planner.params.get("margin") or 0.0)
                                       for a in world.agents], float)
        self.own = np.arange(self.n)  # the agents' own body rows (never written)
        self.group_of = np.zeros(self.n, np.intp)
        self.local = np.zeros(self.n, np.intp)
        self.velocity_output = np.zeros(self.n, bool)
        for g, grp in enumerate(self.groups):
            self.group_of[grp.idx] = g
            self.local[grp.idx] = np.arange(len(grp.idx))
            self.velocity_output[grp.idx] = grp.velocity_output
        sensing = max(sensing_range(g.params) for g in self.groups)
        self.reach = sensing + float(self.body_r.max()) * 2
        caps = [g.params.get("max_neighbors") for g in self.groups]
        self.max_neighbors = None if any(c is None for c in caps) else int(max(caps))
        self.bounds = None if world.bounds is None else np.array(world.bounds, float)
        self.torus = Torus.of(world.periodic)
        if self.torus is not None and self.bounds is not None:  # no walls across a seam
            self.bounds = npf.where(self.torus.axes, np.array([[-np.inf], [np.inf]]),
                                   self.bounds)
        self._unrolled: np.ndarray | None = None  # periodic: positions without the wrap
        self._wrapped: np.ndarray | None = None
        self.plans = np.arange(self.m) < self.n  # bodies that avoid too: the agents
        self.shapes = Shapes.of(world, b)
        self.not_shape, self.cap_search = None, None  # set in worlds with shapes
        self._placed: tuple[bytes, tuple] = (b"", ())  # the last placement's key, capsules
        self._last_pairs: tuple[bytes, tuple] | None = None  # ``_pairs``' last key, answer
        self._last_toward: tuple[bytes, np.ndarray] | None = None  # ``_toward``'s
        if self.shapes is not None:  # walls and polygons: capsules, searched on their own
            self.not_shape = ~b.is_shape
            self.cap_search = CapsuleSearch(self.shapes, sensing + float(self.radius.max()))
        self.routes = Routes(world, b, self.shapes)
        #: the agents' tasks (``behaviors.tasks``); None in a world without them
        self.tasks = (None if all(a.task is None for a in world.agents) else
                      TaskTable([a.task for a in world.agents], b.goal_tolerance,
                                b.start[: b.n], world.seed, 0))
        self.task_events: tuple[np.ndarray, ...] | None = None
        self.arrived = np.zeros(self.n, bool)
        self.metrics = RunMetrics(self.n, world.dt, self.engine.mass, world.stuck_window,
                                  world.stuck_progress)
        self.k = 0
        self.t = 0.0
        self._prev_pos: np.ndarray | None = None
        fastpath.new_run()
        self._robots(world, b)
        self._social(b)

    def _social(self, b: Bodies) -> None:
        """The social measures' accumulator: persons are the pedestrians (``behavior``)."""
        members = [g.members for g in self.motion.pedestrians]
        self.persons = (npf.concatenate(members).astype(np.intp) if members
                        else np.zeros(0, np.intp))
        #: (m,) which bodies are people (None: no one is, and planners are told nothing)
        self.is_person = None
        if len(self.persons):
            self.is_person = np.zeros(self.m, bool)
            self.is_person[self.persons] = True
        rng = None if self.perception is None else self.perception.range
        self.metrics.social = SocialMetrics(self.n, self.world.dt, self.radius, self.persons,
                                            self.body_r[self.persons], rng, b.start[: self.n],
                                            self.goal, self.torus)

    def _robots(self, world: World, b: Bodies) -> None:
        """Headings of every body, perception and lidar (``kinematics``, ``perception``,
        ``lidar``); under exact perception and no lidar nothing here changes a run."""
        h0 = np.zeros(self.m)
        h0[: self.n] = initial_heading(world, b.start[: self.n], b.goal)
        self.headings = HeadingTrack(h0, world.dt)
        self.steered = np.zeros(self.m, bool)
        self.plan_radius = self.radius  # what planners avoid with: + a steered robot's margin
        if self.engine.drive is not None:
            self.steered[: self.n] = self.engine.steered
            self.plan_radius = self.radius + self.engine.drive.margin
        self.perception = Perception.of(world, b.radius, self.steered[: self.n])
        if self.perception is not None:
            self.perception.torus = Torus.of(world.periodic)
        self.lidar = (None if world.lidar is None else
                      Lidar(world.lidar, b.radius, self.n, world.bounds, world.seed))
        self.lidar_caps = None  # the capsules within the lidar's range, in worlds with both
        if self.lidar is not None and self.shapes is not None:
            self.lidar_caps = CapsuleSearch(self.shapes, self.lidar.range)

    def _place_shapes(self, pos: np.ndarray, vel: np.ndarray):
        """The capsules now: placed again only when their owners moved (the same owners'
        positions, velocities and angles, bit for bit, place them the same: walls stand),
        each step's arrays its own."""
        ang = self.engine.angles()
        j = self.shapes.body
        key = pos[j].tobytes() + vel[j].tobytes() + ang[j].tobytes()
        if key != self._placed[0]:
            self._placed = (key, self.shapes.place(pos, vel, ang))
        caps = tuple(x.copy() for x in self._placed[1])
        if self.routes.static_caps is None:
            self.routes.static_caps = caps[:2]
        return caps

    # -- phase 1 ---------------------------------------------------------------------------
    def _pairs(self, pos: np.ndarray) -> tuple:
        """Each agent's neighbour pairs within reach: (i, j, distance, the seam shift on a
        torus or None); the last step's again (copies) while every body stands where it
        stood, bit for bit (the search is a function of the positions alone)."""
        key = pos.tobytes()
        if self._last_pairs is None or self._last_pairs[0] != key:
            self._last_pairs = (key, self._search(pos))
        return tuple(None if x is None else x.copy() for x in self._last_pairs[1])

    def _search(self, pos: np.ndarray) -> tuple:
        """``_pairs``' search."""
        n = self.n
        if self.torus is not None:
            return periodic_pairs(pos[:n], pos, self.reach, self.torus, self.max_neighbors)
        if self.max_neighbors is None:
            return (*neighbour_pairs(pos[:n], pos, self.reach), None)
        return (*nearest_pairs(pos[:n], pos, self.reach, self.max_neighbors), None)

    def sense(self) -> Sensed:
        """Read the world at the current time; latch arrivals; find the neighbour pairs."""
        n = self.n
        pos, vel = self.engine.read()
        pos, vel = pos.copy(), vel.copy()  # the engine's buffers change on the next read
        # the engine's obstacle velocities are those of the step before
        last_v = vel[n:].copy() if self.world.observed_velocity == "last_step" else None
        obs_v = self.motion.velocities(pos[n:], self.world.dt, pos, vel)
        vel[n:] = obs_v  # what the sensors see: the obstacles' velocity for this step
        seen_v = vel if last_v is None else npf.concatenate([vel[:n], last_v])
        to_goal = pos[:n] - self.goal
        tg = to_goal if self.torus is None else self.torus.image(to_goal)
        gd = np.hypot(tg[:, 0], tg[:, 1])
        reached = gd <= self.tol
        if self.tasks is not None:  # a task agent arrives when its task ends
            tk = self.tasks
            torus = self.torus
            self.task_events = tk.update(pos[:n], vel[:n], self.t, self.world.dt,
                                         None if torus is None else torus.image,
                                         ahead_in(None if torus is None else torus.period))
            gd = npf.where(tk.has, tk.dist, gd)
            reached = npf.where(tk.has, tk.done, reached)
        self.arrived |= reached
        pi, pj, dist, shift = self._pairs(pos)
        caps = ci = cc = cap_dist = near = None
        if self.shapes is not None:
            keep = self.not_shape[pj]  # shapes are seen as capsules, not as their centre
            pi, pj, dist = pi[keep], pj[keep], dist[keep]
            caps = self._place_shapes(pos, vel)
        if self.routes.active:
            self.routes.advance(pos[:n], pos, vel, pi, pj)
        if self.tasks is not None:  # the planner goes for the task's target
            self.routes.plan_goal = npf.where(self.tasks.has[:, None], self.tasks.target,
                                             self.routes.plan_goal)
        if caps is not None:
            ci, cc, near = self.cap_search.pairs_near(pos[:n], caps[0], caps[1])
            cap_dist = near[2]
        if self.engine.drive is None:  # nobody steered: every heading from its velocity
            heading, omega = self.headings.update(vel)
        else:
            eng_h = np.zeros(self.m)
            eng_h[: n] = self.engine.heading
            heading, omega = self.headings.update(vel, self.steered, eng_h)
        s = Sensed(pos, vel, obs_v, gd, pi, pj, dist, heading, omega, caps=caps, ci=ci, cc=cc,
                   cap_dist=cap_dist, cap_near=near, shift=shift, unrolled=self._unroll(pos),
                   seen_vel=None if last_v is None else seen_v)
        walls = None if caps is None else Walls(ci, cc, caps[0], caps[1], self.shapes.radius,
                                                self.shapes.is_shape)
        if self.perception is not None:  # on a torus, in each body's unrolled frame
            seen_pos = pos if s.unrolled is None else s.unrolled
            s.perceived = self.perception.perceive(seen_pos, seen_v, heading, pi, pj, walls)
            if s.unrolled is not None:  # back to each agent's wrapped frame
                p = s.perceived
                p.q = p.q - (s.unrolled - pos)[pi[p.seen]]
        if self.lidar is not None:
            if walls is not None:  # the capsules within the lidar's range
                walls = Walls(*self.lidar_caps.pairs(pos[:n], caps[0], caps[1]), *walls[2:])
            s.lidar = self.lidar.scan(pos, heading, walls)
        return s

    def _unroll(self, pos: np.ndarray) -> np.ndarray | None:
        """Periodic worlds: every body's path without the wrap (each step's move is its
        shortest image), for metrics and for perception's tracks; None otherwise."""
        if self.torus is None:
            return None
        if self._unrolled is None:
            self._unrolled = pos.copy()
        else:
            self._unrolled = self._unrolled + self.torus.image(pos - self._wrapped)
        self._wrapped = pos
        return self._unrolled

    def _imaged(self, s: Sensed) -> Sensed:
        """The planners' view on a torus: each pair whose body is seen across the seam
        gets a row of its own, at that image, after the m true rows (as ``_perceived``), so
        every planner sees positions unwrapped around each agent, unchanged."""
        across = np.flatnonzero(np.any(s.shift != 0.0, axis=1))
        if not len(across):
            return s
        j = s.pj[across]
        pj = s.pj.copy()
        pj[across] = self.m + np.arange(len(across), dtype=np.intp)
        return dataclasses.replace(
            s, pj=pj, shift=None, body_q=npf.concatenate([s.pos, s.pos[j] + s.shift[across]]),
            body_v=npf.concatenate([s.vel, s.vel[j]]),
            body_r=npf.concatenate([self.body_r, self.body_r[j]]),
            body_plans=npf.concatenate([self.plans, self.plans[j]]),
            body_image=npf.concatenate([np.full(self.m, -1, np.intp), j]),
            body_person=None if self.is_person is None else npf.concatenate(
                [self.is_person, self.is_person[j]]))

    def _perceived(self, s: Sensed) -> Sensed:
        """The planners' view under perception: the seen pairs, each with its own row of a
        virtual body table after the m true rows (``perception``)."""
        p, seen = s.perceived, s.perceived.seen
        rows = self.m + np.arange(int(seen.sum()), dtype=np.intp)
        return dataclasses.replace(
            s, pi=s.pi[seen], pj=rows, dist=s.dist[seen], perceived=None,
            body_q=npf.concatenate([s.pos, p.q]), body_v=npf.concatenate([s.vel, p.v]),
            body_r=npf.concatenate([self.body_r, self.body_r[s.pj[seen]]
                                   + self.perception.uncertainty(s.pi[seen], p.v, p.spread)]),
            body_plans=npf.concatenate([self.plans, self.plans[s.pj[seen]] & self.perception
                                       .seen_by_them(s.pi[seen], s.pos[s.pi[seen]], p.q, p.v)]),
            body_vspread=npf.concatenate([np.zeros(self.m), p.vspread]),
            body_person=None if self.is_person is None else npf.concatenate(
                [self.is_person, self.is_person[s.pj[seen]]]))

    # -- phase 2 ---------------------------------------------------------------------------
    def _input(self, s: Sensed, idx: np.ndarray | None, pi: np.ndarray,
               pj: np.ndarray) -> PlannerInput:
        sel = slice(None) if idx is None else idx
        own = self.own if idx is None else idx
        goal = self.routes.plan_goal[sel]
        if self.torus is not None:  # the goal's image nearest the agent: the short way
            goal = s.pos[:self.n][sel] + self.torus.image(goal - s.pos[:self.n][sel])
        inp = PlannerInput(q=s.pos[:self.n][sel], v=s.vel[:self.n][sel],
                           goal=goal, radius=self._plan_radius(sel),
                           max_speed=self.max_speed[sel],
                           body_q=s.pos if s.body_q is None else s.body_q,
                           body_v=s.vel if s.body_v is None else s.body_v,
                           body_r=self.body_r if s.body_r is None else s.body_r, pair_i=pi,
                           pair_j=pj, self_body=own, bounds=self.bounds, dt=self.world.dt,
                           body_agent=self.plans if s.body_plans is None else s.body_plans,
                           body_image_of=s.body_image, steer=self._steering(sel),
                           caps=self._no_caps, body_vspread=s.body_vspread,
                           body_person=(self.is_person if s.body_person is None
                                        else s.body_person))
        if s.caps is None:
            return inp
        # The one hook for shapes: capsules in, and each (agent, capsule) pair appended as a
        # virtual disc, so every disc-based planner avoids them unchanged.
        ci, cc, near = s.ci, s.cc, s.cap_near
        if idx is not None:
            mask = self.group_of[ci] == self.group_of[idx[0]]
            ci, cc = self.local[ci[mask]], cc[mask]
            near = None if near is None else tuple(x[mask] for x in near)
        a, b, va, vb = s.caps
        sh = self.shapes
        inp.caps = Capsules(a, b, sh.radius, va, vb, sh.own_b, sh.prev, ci, cc, near)
        inp.body_is_shape = sh.is_shape
        return with_virtual_discs(inp)

    def _plan_radius(self, sel) -> np.ndarray:
        """What the planners avoid with: a steered robot's radius plus its tracking margin
        at the share of its top speed it drives now (at least ``STANDING_MARGIN``). The
        margin is room for the error of following a holonomic command by turning, which
        grows with the speed. At the full margin a diff drive beside a person standing in
        ``social_blind_corner``'s 2.5 m corridor saw no way past (0.83 m free, 0.8 m of
        disc with the planner's margin) and stood there or fled ahead of the person;
        holonomic agents (margin 0) keep their radius, bit for bit."""
        e = self.engine
        if e.drive is None:
            return self.plan_radius[sel]
        share = np.clip(np.abs(e.speed) / np.maximum(e.drive.v_max, 1e-300),
                        STANDING_MARGIN, 1.0)
        return (self.radius + e.drive.margin * share)[sel]

    def _steering(self, sel) -> Steering | None:
        """The steered agents' heading, speed and limits (None: all holonomic)."""
        e = self.engine
        if e.drive is None:
            return None
        return e.drive.steering(e.heading, e.speed, e.omega).rows(sel)

    def plan(self, s: Sensed) -> PlannerOutput:
        """Every agent's command: one vectorised call per planner group."""
        self.memo.sensed(s.pos, s.vel)
        if s.seen_vel is not None:
            s = dataclasses.replace(s, vel=s.seen_vel, seen_vel=None)
        if s.perceived is not None:
            s = self._perceived(s)
        elif s.shift is not None:
            s = self._imaged(s)
        if len(self.groups) == 1:
            return self._call(0, self._input(s, None, s.pi, s.pj))
        out = PlannerOutput.zeros(self.n)
        parts = []
        for gi, g in enumerate(self.groups):  # one vectorised call per planner group
            mask = self.group_of[s.pi] == gi
            cap = g.params.get("max_neighbors")
            if cap is not None and (self.max_neighbors is None or cap < self.max_neighbors):
                mask &= nearest_per_agent(s.pi, s.dist, int(cap))
            o = self._call(gi, self._input(s, g.idx, self.local[s.pi[mask]], s.pj[mask]))
            out.put(g.idx, o)
            parts.append((g.idx, o))
        out.cone_i = npf.concatenate([idx[o.cone_i] for idx, o in parts])
        out.cone_a = npf.concatenate([o.cone_a for _, o in parts])
        out.cone_b = npf.concatenate([o.cone_b for _, o in parts])
        return out

    def _call(self, gi: int, inp: PlannerInput) -> PlannerOutput:
        """Group gi's planner on ``inp`` (a pure one through ``memo``: the same output)."""
        g = self.groups[gi]
        return self.memo.call(gi, g.fn, inp, g.params) if g.pure else g.fn(inp, g.params)

    def observe(self) -> Step:
        """Sense and plan at the current time, and account the step in the metrics."""
        s = self.sense()
        fastpath.horizon(self._steps_left(s.goal_dist) if fastpath.counting() else None)
        out = self.plan(s)
        n = self.n
        clearance, touch, swept = self._pair_gaps(s)
        cap_gaps = self._cap_gaps(s) if s.caps is not None and len(s.ci) else None
        if cap_gaps is not None:
            np.minimum.at(clearance, s.ci, cap_gaps)
        if self.tasks is not None:  # a new target, or standing at one: progress restarts
            self.metrics.restart_progress(self.tasks.renew, self.t)
        path = s.pos if s.unrolled is None else s.unrolled  # lengths across the seam
        k = self._agent_kernels()
        self.metrics.update(self.t, path[:n], s.goal_dist, self.arrived, clearance,
                            out.n_cones, out.n_inside, *(() if k is None else k[2:4]))
        self.metrics.update_turns(path[:n], s.omega[:n], None if k is None else k[4])
        self._account_gaps(s, touch, clearance, cap_gaps, swept)
        records = self._records(s, clearance)
        m = self.metrics
        goal = self.goal if self.tasks is None else npf.where(
            self.tasks.has[:, None], self.tasks.target, self.goal)
        m.social.update(s.pos[:n], s.vel[:n], s.heading[:n], s.omega[:n], goal,
                        s.pos[self.persons], m.going, m.stuck, None if k is None else k[5])
        seen = None if s.perceived is None else (s.pi[s.perceived.seen], s.perceived.q)
        view = None if self.perception is None else self.perception.view.copy()
        return Step(self.k, self.t, s.pos, s.vel, s.obstacle_velocity, self.arrived.copy(), out,
                    int(self.engine.contacts.sum()), s.heading, s.omega, s.lidar, seen, view,
                    *records, self.task_events, self.motion.task_events)

    def _steps_left(self, goal_dist: np.ndarray) -> int:
        """About how many steps the run has left (for ``fastpath``: whether numba can pay
        its load back): its duration's, or, when it stops once all have arrived, the
        slowest agent's straight way to its goal at full speed, whichever is fewer."""
        left = self.world.steps - self.k
        if not self.world.stop_when_arrived:
            return left
        k = self._agent_kernels()
        if k is not None:  # the same value in one pass
            eta = float(k[1](goal_dist, self.max_speed, self.arrived))
            return 0 if eta < 0 else min(left, int(eta / self.world.dt) + 1)
        go = ~self.arrived
        if not npf.count_nonzero(go):
            return 0
        eta = float(np.max(goal_dist[go] / np.maximum(self.max_speed[go], 1e-9)))
        return min(left, int(eta / self.world.dt) + 1)

    def _agent_kernels(self) -> tuple | None:
        """``records_kernel``'s kernels (``_records_kernels``) once numba is in and the
        crowd is large enough (``AGENT_KERNELS``, site ``"records"``), else None."""
        if not (fastpath.loaded() and fastpath.pays(self.n, AGENT_KERNELS, "records")):
            return None
        return _records_kernels()

    def _records(self, s: Sensed, clearance: np.ndarray) -> tuple[np.ndarray, ...]:
        """Efficacy, safety violation and deadlock of this step (navground's records):
        toward each agent's current target (the short way on a torus), with the safety
        margin of its planner (its ``margin``; 0 for a planner without one)."""
        n = self.n
        if self.metrics.over:  # nobody counts: efficacy 0, no direction needed
            return self.metrics.update_records(s.vel[:n], None, self.max_speed, clearance,
                                               self.safety_margin)
        e = self.routes.plan_goal - s.pos[:n]
        if self.torus is not None:
            e = self.torus.image(e)
        k = self._agent_kernels()
        if k is not None:
            return self.metrics.records_by(k[0], s.vel[:n], e, self.max_speed, clearance,
                                           self.safety_margin)
        return self.metrics.update_records(s.vel[:n], self._toward(e), self.max_speed,
                                           clearance, self.safety_margin)

    def _toward(self, e: np.ndarray) -> np.ndarray:
        """The unit vectors along ``e`` (0 where it is 0): the last step's again while every
        agent's vector to its target is the same, bit for bit (one standing still)."""
        key = e.tobytes()
        if self._last_toward is None or self._last_toward[0] != key:
            d = np.hypot(e[:, 0], e[:, 1])
            self._last_toward = (key, e / npf.where(d > 0, d, 1.0)[:, None])
        return self._last_toward[1]

    def _pair_gaps(self, s: Sensed) -> tuple[np.ndarray, np.ndarray | None,
                                             np.ndarray | None]:
        """(clearance, touch, swept): each agent's least surface gap over its pairs now,
        with each pair's radius sum (None where the kernel ran) and its least swept gap
        over the step (None: ``_account_gaps`` measures it). Once numba is in
        (``fastpath.loaded``), in a world without a seam, one kernel does both
        (``gap_kernel``: the same bits)."""
        kernel = None
        if s.shift is None and s.unrolled is None and fastpath.loaded() and fastpath.pays(
                len(s.pi), GAP_PAIRS, "gaps"):
            kernel = _gap_kernel()
        if kernel is not None:
            on = self._prev_pos is not None and not self.metrics.over
            prev = self._prev_pos if on else s.pos
            c = np.ascontiguousarray  # one layout and type (the dense pairs are views):
            f = float  # one signature to load, never one to compile mid-run
            clearance, swept = kernel(self.n, c(s.pi, np.intp), c(s.pj, np.intp),
                                      c(s.dist, f), c(self.radius, f), c(self.body_r, f),
                                      c(prev, f), c(s.pos, f), on)
            return clearance, None, swept
        clearance = np.full(self.n, np.inf)
        touch = self.radius[s.pi] + self.body_r[s.pj]
        np.minimum.at(clearance, s.pi, s.dist - touch)
        return clearance, touch, None

    def _account_gaps(self, s: Sensed, touch: np.ndarray | None, clearance: np.ndarray,
                      cap_gaps: np.ndarray | None = None,
                      swept: np.ndarray | None = None) -> None:
        """Discomfort and CrowdNav's swept collisions over the step that led here
        (``cap_gaps``: each (agent, capsule) pair's gap now, None without capsules;
        ``swept``: the pairs' swept gaps, if ``_pair_gaps``' kernel measured them)."""
        now = s.pos if s.unrolled is None else s.unrolled
        counted = self._prev_pos is not None and not self.metrics.over  # over: swept unread
        if swept is None:
            swept = np.full(self.n, np.inf)
            if counted:
                self._swept_pairs(s, touch, now, swept)
        if counted and cap_gaps is not None:  # capsules: the gap now
            np.minimum.at(swept, s.ci, cap_gaps)
        self.metrics.update_gaps(clearance, swept)
        self._prev_pos = now

    def _swept_pairs(self, s: Sensed, touch: np.ndarray, now: np.ndarray,
                     swept: np.ndarray) -> None:
        """The pairs' swept gaps into ``swept``: only pairs that could have met, whose gap
        now is under the most any two bodies moved toward each other this step (the others
        cannot be collisions)."""
        prev = self._prev_pos
        moved = now - prev
        step = np.hypot(moved[:, 0], moved[:, 1]).max() if len(prev) else 0.0
        c = s.dist - touch < 2.0 * step
        if npf.count_nonzero(c):  # else no pair could have met: every swept gap stays inf
            self._swept(s, c, prev, now, touch, swept)

    def _swept(self, s: Sensed, c: np.ndarray, prev: np.ndarray, now: np.ndarray,
               touch: np.ndarray, swept: np.ndarray) -> None:
        """CrowdNav's swept gap of the pairs ``c`` over the step, into ``swept`` (the least
        per agent)."""
        pi, pj = s.pi[c], s.pj[c]
        d_prev, d_now = prev[pj] - prev[pi], s.pos[pj] - s.pos[pi]
        if s.shift is not None:  # the image seen now, and where it was a step before
            d_now = d_now + s.shift[c]
            d_prev = d_now - ((now[pj] - prev[pj]) - (now[pi] - prev[pi]))
        np.minimum.at(swept, pi, swept_gap(d_prev, d_now, touch[c]))

    def _cap_gaps(self, s: Sensed) -> np.ndarray:
        """Surface gap of each (agent, capsule) pair (from the search's distances, which
        are these very rows' ``closest_points``)."""
        d = s.cap_dist
        if d is None:
            a, b = s.caps[0][s.cc], s.caps[1][s.cc]
            _, _, d = closest_points(s.pos[s.ci], a, b)
        return d - self.radius[s.ci] - self.shapes.radius[s.cc]

    # -- phase 3 ---------------------------------------------------------------------------
    def advance(self, step: Step, command: np.ndarray | None = None) -> np.ndarray:
        """Act: apply the step's commands (or ``command``, e.g. a learner's) and advance
        one dt. Returns the force applied to each agent (zero under velocity control)."""
        cmd = step.out.command if command is None else command
        applied = self.engine.step(cmd, step.obstacle_velocity, self.velocity_output)
        self.k += 1
        self.t = self.k * self.world.dt
        return applied

    def step(self, command: np.ndarray | None = None) -> Step:
        """One whole step (RVO2's doStep): observe, then advance. Returns the step observed,
        the state before the move and the plan that made it."""
        s = self.observe()
        self.advance(s, command)
        return s

    @property
    def contacts(self) -> np.ndarray:
        """(n,) contact begin events of each agent so far (the engine's live counts)."""
        return self.engine.contacts

    @property
    def contact_kinds(self) -> dict[str, int]:
        """Contact begin events so far by what the agent touched: agent, obstacle, wall."""
        return self.engine.contact_kinds

    @property
    def pedestrian_wall_gap(self) -> float | None:
        """The smallest surface gap between a pedestrian and a wall, bound or standing shape
        so far (m; negative: that deep inside); None in a world without both."""
        m = self.motion
        return m.wall_gap if m.pedestrians and len(m.walls) else None

    def planner_groups(self) -> list[dict[str, Any]]:
        """Each planner group as metrics.json lists it: type, agent count, parameters."""
        return [{"type": g.name, "agents": len(g.idx), "params": g.params}
                for g in self.groups]

    @property
    def done(self) -> bool:
        return bool(self.world.stop_when_arrived
                    and npf.count_nonzero(self.arrived) == self.n)
