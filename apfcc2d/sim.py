"""The step loop: engine -> neighbours -> planners -> obstacle motion -> engine, recorded.

No Python loop over agents or pairs runs per step; the only per-step loop is over planner
groups (agents that share one planner configuration), normally one.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .engine import Engine
from .metrics import RunMetrics, check_expect, summarize
from .motion import ObstacleMotion
from .neighbours import nearest_pairs, nearest_per_agent, neighbour_pairs
from .outputs import TrajectoryWriter, write_json
from .planners import PlannerInput, PlannerOutput, get_planner
from .world import World, WorldError


@dataclass
class _Group:
    name: str
    fn: Callable[[PlannerInput, Any], PlannerOutput]
    params: dict[str, Any]
    idx: np.ndarray
    velocity_output: bool


@dataclass
class RunResult:
    metrics: dict[str, Any]
    out_dir: Path | None
    files: list[str] = field(default_factory=list)


def check_runnable(world: World) -> None:
    """Refuse (WorldError) what only building the planners finds, e.g. a missing extra,
    before anything is written or replaced."""
    for spec in {a.planner.key: a.planner for a in world.agents}.values():
        try:
            get_planner(spec.type).make(spec.params)
        except RuntimeError as e:
            raise WorldError(f"planner.type: {e}") from None


def _sensing(params: dict[str, Any]) -> float:
    s = params.get("sensing_range")
    return float(s if s is not None else params.get("d_rep", 10.0))


class Simulation:
    """One run of a world; ``step`` may be driven by hand, ``run`` does it all."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.engine = Engine(world)
        self.motion = ObstacleMotion(world)
        n, m = self.engine.n, self.engine.m
        self.n, self.m = n, m
        ag = world.agents
        self.goal = np.array([a.goal for a in ag], float).reshape(n, 2)
        self.radius = np.array([a.radius for a in ag], float)
        self.max_speed = np.array([a.max_speed for a in ag], float)
        self.tol = np.array([a.goal_tolerance for a in ag], float)
        self.body_r = np.concatenate([self.radius, [o.radius for o in world.obstacles]])
        groups: dict[str, list[int]] = {}
        for i, a in enumerate(ag):  # set-up only
            groups.setdefault(a.planner.key, []).append(i)
        self.groups = []
        self.group_of = np.zeros(n, np.intp)
        self.local = np.zeros(n, np.intp)
        for g, (_, members) in enumerate(groups.items()):
            spec = ag[members[0]].planner
            info = get_planner(spec.type)
            idx = np.array(members, np.intp)
            self.group_of[idx] = g
            self.local[idx] = np.arange(len(idx))
            try:
                fn = info.make(spec.params)
            except RuntimeError as e:  # e.g. an optional dependency is missing
                raise WorldError(f"planner.type: {e}") from None
            self.groups.append(_Group(spec.type, fn, spec.params, idx,
                                      info.output == "velocity"))
        self.velocity_output = np.zeros(n, bool)
        for g in self.groups:
            self.velocity_output[g.idx] = g.velocity_output
        sensing = max(_sensing(g.params) for g in self.groups)
        self.reach = sensing + float(self.body_r.max()) * 2
        caps = [g.params.get("max_neighbors") for g in self.groups]
        self.max_neighbors = None if any(c is None for c in caps) else int(max(caps))
        self.bounds = None if world.bounds is None else np.array(world.bounds, float)
        self.arrived = np.zeros(n, bool)
        self.metrics = RunMetrics(n, world.dt, self.engine.mass, world.stuck_window,
                                  world.stuck_progress)
        self.k = 0
        self.t = 0.0

    def plan(self, pos: np.ndarray, vel: np.ndarray, pi: np.ndarray, pj: np.ndarray,
             dist: np.ndarray | None = None) -> PlannerOutput:
        n = self.n
        if len(self.groups) == 1:
            g = self.groups[0]
            inp = PlannerInput(pos[:n], vel[:n], self.goal, self.radius, self.max_speed,
                               pos, vel, self.body_r, pi, pj, np.arange(n), self.bounds,
                               self.world.dt)
            return g.fn(inp, g.params)
        out = PlannerOutput.zeros(n)
        ci, ca, cb = [], [], []
        for gi, g in enumerate(self.groups):  # one vectorised call per planner group
            mask = self.group_of[pi] == gi
            cap = g.params.get("max_neighbors")
            if cap is not None and dist is not None and (
                    self.max_neighbors is None or cap < self.max_neighbors):
                mask &= nearest_per_agent(pi, dist, int(cap))
            idx = g.idx
            inp = PlannerInput(pos[idx], vel[idx], self.goal[idx], self.radius[idx],
                               self.max_speed[idx], pos, vel, self.body_r,
                               self.local[pi[mask]], pj[mask], idx, self.bounds,
                               self.world.dt)
            o = g.fn(inp, g.params)
            out.command[idx], out.f_att[idx], out.f_rep[idx], out.f_cc[idx] = (
                o.command, o.f_att, o.f_rep, o.f_cc)
            out.n_cones[idx], out.n_inside[idx] = o.n_cones, o.n_inside
            ci.append(idx[o.cone_i])
            ca.append(o.cone_a)
            cb.append(o.cone_b)
        out.cone_i, out.cone_a, out.cone_b = (np.concatenate(ci), np.concatenate(ca),
                                              np.concatenate(cb))
        return out

    def observe(self):
        """Read the world at the current time and plan every agent's command."""
        n = self.n
        pos, vel = self.engine.read()
        vel = vel.copy()
        obs_v = self.motion.velocities(pos[n:], self.world.dt)
        vel[n:] = obs_v  # what the sensors see: the obstacles' velocity for this step
        gd = np.hypot(*(pos[:n] - self.goal).T)
        self.arrived |= gd <= self.tol
        if self.max_neighbors is None:
            pi, pj, dist = neighbour_pairs(pos[:n], pos, self.reach)
        else:
            pi, pj, dist = nearest_pairs(pos[:n], pos, self.reach, self.max_neighbors)
        out = self.plan(pos, vel, pi, pj, dist)
        clearance = np.full(n, np.inf)
        np.minimum.at(clearance, pi, dist - self.radius[pi] - self.body_r[pj])
        self.metrics.update(self.t, pos[:n], gd, self.arrived, clearance, out.n_cones,
                            out.n_inside)
        return pos, vel, obs_v, out

    def advance(self, out: PlannerOutput, obs_v: np.ndarray) -> np.ndarray:
        applied = self.engine.step(out.command, obs_v, self.velocity_output)
        self.k += 1
        self.t = self.k * self.world.dt
        return applied

    @property
    def done(self) -> bool:
        return bool(self.world.stop_when_arrived and self.arrived.all())


def run(world: World, out_dir: Path | None = None, video: bool = True,
        trajectory: bool = True, plots: bool = True,
        progress: Callable[[float], None] | None = None,
        label: str = "", stop: Callable[[], int] | None = None) -> RunResult:
    """Run a world to its end (all arrived, duration, or an interrupt) and write outputs.

    Every file is complete when it has its final name. ``stop`` is polled once a step: a
    non-zero value (a signal number) ends the run there, cleanly, with metrics marked
    ``interrupted``. A KeyboardInterrupt raised inside the loop is handled the same way and
    raised again for the caller.
    """
    sim = Simulation(world)
    ids = [a.id for a in world.agents] + [o.id for o in world.obstacles]
    kinds = ["agent"] * sim.n + ["obstacle"] * len(world.obstacles)
    traj = vid = None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        if trajectory:
            traj = TrajectoryWriter(out_dir / "trajectory.csv", ids, kinds)
        if video:
            from .render.video import RunVideo

            vid = RunVideo(out_dir / "video.mp4", world, label)
    interrupted: BaseException | None = None
    ended_by = "duration"
    t0 = time.perf_counter()
    steps_total = world.steps
    signum = 0
    recorded_t = 0.0
    try:
        while True:
            pos, vel, obs_v, out = sim.observe()
            if traj is not None:
                traj.append(sim.t, pos, vel, sim.n, out.command, out.f_att, out.f_rep,
                            out.f_cc, out.n_cones, sim.arrived)
            if vid is not None:
                from .render.frame import FrameState

                vid.add(FrameState(sim.t, pos, vel, sim.arrived, out.command,
                                   int(sim.engine.contacts.sum()), out.cone_i, out.cone_a,
                                   out.cone_b))
            recorded_t = sim.t
            if progress is not None:
                progress(sim.t)
            if stop is not None and (signum := stop()):
                ended_by = "interrupted"
                break
            if sim.done:
                ended_by = "all_arrived"
                break
            if sim.k >= steps_total:
                break
            sim.advance(out, obs_v)
    except KeyboardInterrupt as e:
        interrupted = e
        ended_by = "interrupted"
    wall = time.perf_counter() - t0
    files: list[str] = []
    video_info = None
    if traj is not None:
        traj.close()
        files.append("trajectory.csv")
    if vid is not None:
        video_info = vid.close()
        if video_info["frames"]:
            files.append("video.mp4")
    summary = summarize([a.id for a in world.agents], sim.metrics, sim.engine.contacts,
                        sim.engine.contact_kinds)
    expect = check_expect(world.expect, summary)
    metrics = {
        "world": world.name,
        "source": world.source,
        "control": world.control,
        "dt": world.dt,
        "seed": world.seed,
        "substeps": world.substeps,
        "planners": [{"type": g.name, "agents": len(g.idx), "params": g.params}
                     for g in sim.groups],
        "notes": list(world.notes),
        "steps": sim.k,
        "t_end": recorded_t,
        "ended_by": ended_by,
        "interrupted": ended_by == "interrupted",
        "signal": signum or (int(signal.SIGINT) if interrupted is not None else None),
        "summary": summary,
        "expect": expect,
        "video": video_info,
        "wall": {"wall_time_s": wall, "steps_per_s": (sim.k + 1) / wall if wall > 0 else None},
    }
    if out_dir is not None:
        if plots and traj is not None and interrupted is None:
            from .render.plots import plot_run

            files += plot_run(out_dir / "trajectory.csv", out_dir, world)
        write_json(out_dir / "metrics.json", metrics)
        files.append("metrics.json")
    result = RunResult(metrics, out_dir, files)
    if interrupted is not None:
        interrupted.result = result  # type: ignore[attr-defined]
        raise interrupted
    return result


def expected_frames(t_end: float, fps: int, speed: float) -> int:
    """Frames a run's video holds: one per 1/fps of video time, the first at t = 0."""
    return int(math.floor(t_end * fps / speed + 1e-9)) + 1
