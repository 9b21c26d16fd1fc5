"""A whole run: the step loop, fed to recorders, then metrics.json.

Every file is complete when it has its final name. ``stop`` is polled once a step: a
non-zero value (a signal number) ends the run there, cleanly, with metrics marked
``interrupted``. A KeyboardInterrupt raised inside the loop is handled the same way and
raised again for the caller.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from apfcc2d.metrics.run_metrics import run_document
from apfcc2d.recording.recorders import Recorder, Video, default_recorders
from apfcc2d.runfiles.outputs import write_json
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import World


@dataclass
class RunResult:
    metrics: dict[str, Any]
    out_dir: Path | None
    files: list[str] = field(default_factory=list)


@dataclass
class Ending:
    by: str = "duration"  # duration, all_arrived or interrupted
    signal: int | None = None
    error: BaseException | None = None
    t_end: float = 0.0  # time of the last recorded step


def loop(sim: Simulation, recorders: list[Recorder],
         stop: Callable[[], int] | None = None) -> Ending:
    """Step until every agent has arrived, the duration is up, or ``stop`` says so."""
    end = Ending()
    try:
        while True:
            step = sim.observe()
            for r in recorders:
                r.record(step)
            end.t_end = step.t
            if stop is not None and (signum := stop()):
                end.by, end.signal = "interrupted", signum
                return end
            if sim.done:
                end.by = "all_arrived"
                return end
            if sim.k >= sim.world.steps:
                return end
            sim.advance(step)
    except KeyboardInterrupt as e:
        end.by, end.signal, end.error = "interrupted", int(signal.SIGINT), e
        return end


# the youngest generation's collection threshold while the loop runs (Python's is 700): a
# step's objects mostly die by their reference counts before a collection sees them
YOUNG = 5000


@contextlib.contextmanager
def start_up_frozen() -> Iterator[None]:
    """The objects alive when the loop starts (modules, numba's types, the world: nearly
    all live to the end) kept out of the cyclic collector's way until the block ends, and
    the young generation collected every YOUNG objects: Circle-250's collections cost
    0.10 s CPU instead of 0.23 (3 full ones walked everything, now none run). Thawed and
    reset after, so that garbage frozen with them is collected later; a freeze made by
    someone else (``gc.freeze`` before a fork) is left alone."""
    own = gc.get_freeze_count() == 0
    old = gc.get_threshold()
    gc.set_threshold(max(old[0], YOUNG), *old[1:])
    if own:
        gc.freeze()
    try:
        yield
    finally:
        gc.set_threshold(*old)
        if own:
            gc.unfreeze()


def run(world: World, out_dir: Path | None = None, video: bool = True,
        trajectory: bool | str = True, plots: bool = True,
        progress: Callable[[float], None] | None = None,
        label: str = "", stop: Callable[[], int] | None = None,
        recorders: list[Recorder] | None = None, cones_every: int = 1) -> RunResult:
    """Run a world to its end and write its outputs into ``out_dir`` (None: no files).

    ``trajectory``: "parquet" (True), "csv" or "none" (False); ``cones_every``: the
    cones in steps.parquet every k-th step (0: none). ``recorders`` replaces the default
    ones (world.json, trajectory, steps, video, plots, progress)."""
    sim = Simulation(world)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    recs = recorders if recorders is not None else default_recorders(
        out_dir, video, trajectory, plots, progress, label, cones_every)
    for r in recs:
        r.start(sim)
    with start_up_frozen():
        t0 = time.perf_counter()
        end = loop(sim, recs, stop)
        wall = time.perf_counter() - t0
        files = [f for r in recs for f in r.close(complete=end.error is None)]
        video_info = next((r.info for r in recs if isinstance(r, Video)), None)
        metrics = run_document(sim, end.by, end.signal, end.t_end, video_info, wall)
        if out_dir is not None:
            write_json(out_dir / "metrics.json", metrics)
            files.append("metrics.json")
    result = RunResult(metrics, out_dir, files)
    if end.error is not None:
        end.error.result = result  # type: ignore[attr-defined]
        raise end.error
    return result
