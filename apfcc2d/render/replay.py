"""A video drawn afterwards from a run folder (``apfcc2d render``): world.json, the
trajectory (Parquet or CSV) and steps.parquet (contacts and cones) rebuild each step's
``FrameState``, and the same ``RunVideo`` / ``FrameDrawer`` as a live run draw it, at any
size, frame rate, speed or with cones, without simulating again.

lidar.parquet and perceived.parquet, where the run has them, give the lidar rays and the
perceived bodies that ``render.show_sensing`` draws.

From trajectory.parquet (float64) the rebuilt states are the live ones bit for bit, so a
re-render with the world's own render options gives the live video's frames exactly. From
trajectory.csv (9 significant digits) a body can land one pixel off now and then.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.render.frame import FrameState
from apfcc2d.render.video import RunVideo
from apfcc2d.runfiles.sensed import iter_lidar, iter_perceived
from apfcc2d.runfiles.trajectory import is_parquet, iter_step_info, iter_steps, trajectory_path
from apfcc2d.world import WorldError, build, parse
from apfcc2d.world.bodies import Bodies

COLUMNS = ("t", "x", "y", "vx", "vy", "fx", "fy", "arrived")
RENDER_KEYS = ("width", "height", "fps", "speed", "trails", "trail_seconds", "show_cones",
               "show_forces", "show_sensing")


class RenderError(ValueError):
    """A run folder that cannot be drawn; the message says why."""


def world_of(run_dir: Path, render: dict[str, Any] | None = None):
    """The run's world from its world.json, with these render options on top (validated as
    a world file's ``render`` block is)."""
    path = Path(run_dir) / "world.json"
    if not path.is_file():
        raise RenderError(f"{run_dir}: no world.json (not a run folder, or written by an "
                          "apfcc2d without it)")
    try:
        doc = parse(path.read_text(encoding="utf-8"))
    except (WorldError, UnicodeDecodeError) as e:
        raise RenderError(f"{path}: {e}") from None
    unknown = set(render or {}) - set(RENDER_KEYS)
    if unknown:
        raise RenderError(f"render options: unknown {', '.join(sorted(unknown))}")
    doc["render"] = {**doc.get("render", {}), **(render or {})}
    try:
        return build(doc, source=str(path))
    except WorldError as e:
        raise RenderError(f"{path}: {e}") from None


def recorded_files(run_dir: Path) -> tuple[Path, Path]:
    """The trajectory and steps.parquet a render reads, or RenderError naming the one that
    is missing (asked before a video is opened, so nothing else is printed first)."""
    traj = trajectory_path(run_dir)
    if traj is None:
        raise RenderError(f"{run_dir}: no trajectory.parquet or trajectory.csv (the run was "
                          "made with --trajectory none)")
    steps = Path(run_dir) / "steps.parquet"
    if not steps.is_file():
        raise RenderError(f"{run_dir}: no steps.parquet (the contacts and cones of each step)")
    return traj, steps


def states(run_dir: Path, world, bodies):
    """Every recorded step of the run as a FrameState, in order (streamed)."""
    traj, steps = recorded_files(run_dir)
    n, m = bodies.n, bodies.m
    info = iter_step_info(steps)
    lidar, seen = _sensed(Path(run_dir), n)
    cols = COLUMNS + (("heading",) if _has_heading(traj) else ())
    for k, row in enumerate(iter_steps(traj, m, cols)):
        got = next(info, None)
        if got is None:
            raise RenderError(f"{steps}: ends at step {k}, before {traj.name}")
        t, contacts, cone_i, cone_a, cone_b = got
        t_row = float(row["t"][0])
        if abs(t_row - t) > 1e-5 * max(1.0, abs(t)):  # the CSV keeps t to 6 digits
            raise RenderError(f"{traj.name} and steps.parquet disagree at step {k}: "
                              f"t = {t_row} against {t}")
        yield FrameState(t, np.stack([row["x"], row["y"]], axis=1),
                         np.stack([row["vx"], row["vy"]], axis=1),
                         row["arrived"][:n].astype(bool),
                         np.stack([row["fx"][:n], row["fy"][:n]], axis=1),
                         contacts, cone_i, cone_a, cone_b, row.get("heading"),
                         _at(lidar, t, "lidar.parquet"),
                         *(_at(seen, t, "perceived.parquet") or (None, None)))


def _sensed(run_dir: Path, n: int):
    """Iterators over the run's lidar scans and perceived bodies (None: not recorded)."""
    lid, per = run_dir / "lidar.parquet", run_dir / "perceived.parquet"
    return (iter_lidar(lid, n) if lid.is_file() else None,
            iter_perceived(per) if per.is_file() else None)


def _at(it, t: float, name: str):
    """The next recorded item of ``it``, which must be of step time t."""
    if it is None:
        return None
    got = next(it, None)
    if got is None or abs(got[0] - t) > 1e-9 * max(1.0, abs(t)):
        raise RenderError(f"{name} does not follow the trajectory at t = {t}")
    return got[1]


def _has_heading(traj: Path) -> bool:
    """Runs recorded before headings were columns have none to draw."""
    if is_parquet(traj):
        import pyarrow.parquet as pq

        return "heading" in pq.ParquetFile(traj).schema_arrow.names
    return "heading" in traj.open().readline().strip().split(",")


def render_run(run_dir: Path, out: Path, render: dict[str, Any] | None = None,
               label: str = "") -> dict[str, Any]:
    """Draw the run in ``run_dir`` to the MP4 ``out``; returns the video's description
    (file, frames, fps, codec, width, height, t_end)."""
    world = world_of(run_dir, render)
    recorded_files(run_dir)
    bodies = Bodies.of(world)
    video = RunVideo(Path(out), world, label, bodies)
    t_end = None
    try:
        for s in states(run_dir, world, bodies):
            video.add(s)
            t_end = s.t
        if t_end is None:
            raise RenderError(f"{run_dir}: the trajectory holds no step")
    except BaseException:
        video.writer.discard()  # no half-drawn file under the final name
        raise
    return {**video.close(), "t_end": t_end}

