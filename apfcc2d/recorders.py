"""Outputs of a run as recorders: each takes every step and says, when closed, which files
it wrote. The step loop knows only this interface (as Gymnasium keeps ``RecordVideo`` out
of ``step``), so a new output is a new recorder, never a branch in the loop.

    rec.start(sim)          before the first step
    rec.record(step)        after each step is sensed and planned
    rec.close(complete)     -> names of the files written (complete: the run was not
                            broken off by an exception)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Protocol

from .outputs import TrajectoryWriter
from .sim import Simulation, Step


class Recorder(Protocol):
    def start(self, sim: Simulation) -> None: ...

    def record(self, step: Step) -> None: ...

    def close(self, complete: bool = True) -> list[str]: ...


class TrajectoryCSV:
    """trajectory.csv: one row per body per step (see ``outputs.TrajectoryWriter``)."""

    name = "trajectory.csv"

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / self.name
        self.writer: TrajectoryWriter | None = None
        self.n = 0

    def start(self, sim: Simulation) -> None:
        self.n = sim.n
        self.writer = TrajectoryWriter(self.path, list(sim.bodies.ids), list(sim.bodies.kinds))

    def record(self, step: Step) -> None:
        o = step.out
        self.writer.append(step.t, step.pos, step.vel, self.n, o.command, o.f_att, o.f_rep,
                           o.f_cc, o.n_cones, step.arrived)

    def close(self, complete: bool = True) -> list[str]:
        self.writer.close()
        return [self.name]


class Video:
    """video.mp4, drawn live from each step (``render.video.RunVideo``)."""

    def __init__(self, out_dir: Path, label: str = "") -> None:
        self.path, self.label = out_dir / "video.mp4", label
        self.video = None
        self.info: dict | None = None

    def start(self, sim: Simulation) -> None:
        from .render.video import RunVideo

        self.video = RunVideo(self.path, sim.world, self.label, sim.bodies)

    def record(self, step: Step) -> None:
        from .render.frame import FrameState

        o = step.out
        self.video.add(FrameState(step.t, step.pos, step.vel, step.arrived, o.command,
                                  step.contacts, o.cone_i, o.cone_a, o.cone_b))

    def close(self, complete: bool = True) -> list[str]:
        self.info = self.video.close()
        return [self.path.name] if self.info["frames"] else []


class Plots:
    """paths.png and forces.png, drawn from the trajectory file once it is closed (put
    this recorder after the trajectory's)."""

    def __init__(self, trajectory: TrajectoryCSV) -> None:
        self.trajectory = trajectory
        self.world = None

    def start(self, sim: Simulation) -> None:
        self.world = sim.world

    def record(self, step: Step) -> None:
        pass

    def close(self, complete: bool = True) -> list[str]:
        if not complete:
            return []
        from .render.plots import plot_run

        return plot_run(self.trajectory.path, self.trajectory.path.parent, self.world)


class Progress:
    """Calls ``fn(t)`` after every step (a progress bar)."""

    def __init__(self, fn: Callable[[float], None]) -> None:
        self.fn = fn

    def start(self, sim: Simulation) -> None:
        pass

    def record(self, step: Step) -> None:
        self.fn(step.t)

    def close(self, complete: bool = True) -> list[str]:
        return []


def default_recorders(out_dir: Path | None, video: bool, trajectory: bool, plots: bool,
                      progress: Callable[[float], None] | None, label: str) -> list[Recorder]:
    """The recorders ``apfcc2d run`` uses, in the order they must close."""
    recs: list[Recorder] = []
    if out_dir is not None:
        traj = TrajectoryCSV(out_dir) if trajectory else None
        if traj is not None:
            recs.append(traj)
        if video:
            recs.append(Video(out_dir, label))
        if traj is not None and plots:
            recs.append(Plots(traj))
    if progress is not None:
        recs.append(Progress(progress))
    return recs
