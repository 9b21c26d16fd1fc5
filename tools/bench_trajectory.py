"""Size and cost per step of trajectory.csv against trajectory.parquet, and of the plots.

    python tools/bench_trajectory.py [--agents 1000] [--steps 200] [--repeat 3]

Simulates a circle world of N agents once (generator ``circle``, radius 200, dt 0.1),
keeping each step's recorded arrays, then feeds the same steps to each trajectory writer
(as the run's recorder does: append every step, close) and times it (best of --repeat);
then reads each file back (``load_trajectory``, best of --repeat) and draws paths.png and
forces.png from it once (``plot_run``: counting rows, reading, drawing). Prints one table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

from apfcc2d.recording.runner import run
from apfcc2d.render.plots import plot_run
from apfcc2d.runfiles.outputs import TrajectoryWriter
from apfcc2d.runfiles.trajectory import ParquetTrajectoryWriter, StepsWriter, load_trajectory
from apfcc2d.world import build


class Keep:
    """Copies of what the trajectory recorders take from each step."""

    def __init__(self) -> None:
        self.steps: list[SimpleNamespace] = []

    def start(self, sim) -> None:
        self.n, self.ids, self.kinds = sim.n, list(sim.bodies.ids), list(sim.bodies.kinds)

    def record(self, step) -> None:
        o = step.out
        self.steps.append(SimpleNamespace(
            t=step.t, pos=step.pos.copy(), vel=step.vel.copy(), cmd=o.command.copy(),
            att=o.f_att.copy(), rep=o.f_rep.copy(), cc=o.f_cc.copy(), cones=o.n_cones.copy(),
            arrived=step.arrived.copy(), contacts=step.contacts, cone_i=o.cone_i.copy(),
            cone_a=o.cone_a.copy(), cone_b=o.cone_b.copy()))

    def close(self, complete: bool = True) -> list[str]:
        return []


def write(cls, path: Path, keep: Keep) -> float:
    t0 = time.perf_counter()
    w = cls(path, keep.ids, keep.kinds)
    for s in keep.steps:
        w.append(s.t, s.pos, s.vel, keep.n, s.cmd, s.att, s.rep, s.cc, s.cones, s.arrived)
    w.close()
    return time.perf_counter() - t0


def write_steps(path: Path, keep: Keep) -> float:
    t0 = time.perf_counter()
    w = StepsWriter(path)
    for s in keep.steps:
        w.append(s.t, s.contacts, s.cone_i, s.cone_a, s.cone_b)
    w.close()
    return time.perf_counter() - t0


def _timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3, help="best of this many writes and reads")
    a = ap.parse_args()
    dt = 0.1
    world = build({"name": "trajectory_bench", "seed": 0, "dt": dt,
                   "duration": a.steps * dt, "stop_when_arrived": False,
                   "generate": {"type": "circle", "n": a.agents, "radius": 200}})
    keep = Keep()
    t0 = time.perf_counter()
    run(world, None, video=False, recorders=[keep])
    sim_s = time.perf_counter() - t0
    steps = len(keep.steps)
    rows = steps * len(keep.ids)
    print(f"{a.agents} agents, {steps} recorded steps, {rows} rows; simulation "
          f"{1000 * sim_s / steps:.1f} ms/step")
    print("| file | size MB | bytes/row | write ms/step | read s | plot_run s (paths.png + "
          "forces.png) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for name, cls in (("trajectory.csv", TrajectoryWriter),
                          ("trajectory.parquet", ParquetTrajectoryWriter)):
            path = d / name
            cost = min(write(cls, path, keep) for _ in range(a.repeat))
            size = path.stat().st_size
            read = min(_timed(load_trajectory, path) for _ in range(a.repeat))
            out = d / name.replace(".", "_")
            out.mkdir()
            t0 = time.perf_counter()
            names = plot_run(path, out, world)
            plot = time.perf_counter() - t0
            assert names == ["paths.png", "forces.png"], names
            print(f"| `{name}` | {size / 1e6:.2f} | {size / rows:.1f} | "
                  f"{1000 * cost / steps:.2f} | {read:.2f} | {plot:.2f} |")
        path = d / "steps.parquet"
        cost = min(write_steps(path, keep) for _ in range(a.repeat))
        cones = sum(len(s.cone_i) for s in keep.steps)
        print(f"| `steps.parquet` ({cones} cones) | {path.stat().st_size / 1e6:.2f} | - | "
              f"{1000 * cost / steps:.2f} | - | - |")


if __name__ == "__main__":
    main()
