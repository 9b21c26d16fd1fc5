"""A whole sweep into one folder: check every combination first, resume what finished,
run the rest, keep every row, then summarise."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apfcc2d.apps.sweep.execute import execute
from apfcc2d.apps.sweep.jobs import (
    METRIC_FIELDS,
    ROBOT_KEYS,
    SweepError,
    apply,
    jobs,
    with_robots,
)
from apfcc2d.apps.sweep.results import (
    plot_summary,
    read_results,
    summarize,
    write_results,
    write_summary,
)
from apfcc2d.runfiles.outputs import atomic_write_bytes_from
from apfcc2d.sim.simulation import check_runnable
from apfcc2d.world import WorldError, build


@dataclass
class SweepResult:
    summary: list[dict[str, Any]]
    files: list[str]
    ran: int  # runs made by this call
    resumed: int  # runs found finished in the folder
    errors: int
    wall: float


def check_sweep(worlds: list[str], planners: list[str], seeds: list[int],
                sets: dict[str, list[Any]], scheduler: str | None = None) -> None:
    """Every combination with the first seed must make a runnable world, and a Dask
    scheduler needs Dask, before anything runs or is written (SweepError otherwise)."""
    if len({str(Path(w).resolve()) for w in worlds}) < len(worlds):
        raise SweepError("worlds: the same world file is named twice")
    if scheduler:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise SweepError("--scheduler: Dask is not installed: pip install "
                             "'apfcc2d[dask]'") from None
    for job in jobs(worlds, planners, seeds[:1], sets):
        try:
            check_runnable(build(apply(json.loads(Path(job["world"]).read_text()),
                                       job["planner"], job["seed"], job["set"]), job["world"]))
        except (WorldError, SweepError) as e:
            raise SweepError(f"--set {json.dumps(job['set'])} on {job['world']}: {e}") from None


def _noisy(world) -> bool:
    """Whether a built world draws random numbers while it runs: position noise in any
    sensing block, lidar noise, or random task targets."""
    blocks = [world.sensing, *(a.sensing for a in world.agents)]
    tasks = [a.task for a in world.agents] + [o.behavior.get("task") for o in world.obstacles
                                              if o.behavior is not None]
    return (any(b and b.get("position_noise", 0) > 0 for b in blocks)
            or bool(world.lidar and world.lidar.get("noise", 0) > 0)
            or any(t and t["type"] == "random" for t in tasks))


def seedless(worlds: list[str], planners: list[str], seeds: list[int],
             sets: dict[str, list[Any]]) -> list[str]:
    """The worlds whose runs cannot depend on the seed (nothing generated from it, no
    noise), so that sweeping seeds repeats one run: the CLI says so rather than let a
    user read n identical runs as n samples."""
    if len(seeds) < 2:
        return []
    robots = {k: v for k, v in sets.items() if k in ROBOT_KEYS}
    out = []
    for w in worlds:
        doc = json.loads(Path(w).read_text())
        same = True
        for job in jobs([w], planners[:1], [seeds[0]], robots):
            a, b = (with_robots(build(apply(doc, job["planner"], s, job["set"]), w), job["set"])
                    for s in seeds[:2])
            same = same and not _noisy(a) and dataclasses.replace(a, seed=b.seed) == b
        if same:
            out.append(w)
    return out


def _save_video(out: Path, row: dict[str, Any], set_keys: list[str]) -> None:
    """A worker's video bytes to videos/<world>_<planner>_<seed>_<values>_<tag>.mp4."""
    data = row.pop("_video", None)
    if not data:
        return
    (out / "videos").mkdir(exist_ok=True)
    tag = hashlib.sha1(row["key"].encode()).hexdigest()[:8]  # same stems, other dirs
    values = [str(row[k]).replace("/", "_") for k in set_keys]
    name = "_".join(str(x) for x in (row["world"], row["planner"], row["seed"], *values,
                                      tag)) + ".mp4"
    atomic_write_bytes_from(out / "videos" / name, lambda f: f.write(data))
    row["video"] = f"videos/{name}"


def run_sweep(out: Path, worlds: list[str], planners: list[str], seeds: list[int],
              sets: dict[str, list[Any]], workers: int = 1, scheduler: str | None = None,
              video: bool = False, on_row: Callable[[dict[str, Any]], None] | None = None,
              on_start: Callable[[int, int], None] | None = None,
              say: Callable[[str], None] = print) -> SweepResult:
    """Run the sweep into ``out`` (resumable). ``on_start(total, finished)`` hears the plan,
    ``on_row`` each finished row."""
    out.mkdir(parents=True, exist_ok=True)
    set_keys = list(sets)
    all_jobs = jobs(worlds, planners, seeds, sets, video=video)
    wanted = {j["key"] for j in all_jobs}
    old = read_results(out / "results.csv")  # every earlier row is kept
    done = {r["key"] for r in old if not r.get("error") and r.get("key") in wanted}
    rows: dict[str, dict[str, Any]] = {r["key"]: r for r in old}
    for r in old:  # earlier rows may carry swept columns this sweep does not have
        set_keys += [k for k in r if k not in METRIC_FIELDS and k not in set_keys]
    todo = [j for j in all_jobs if j["key"] not in done]
    if done:
        say(f"resuming {out}: {len(done)} of {len(all_jobs)} runs already finished")
    if on_start is not None:
        on_start(len(all_jobs), len(done))

    def finished(row: dict[str, Any]) -> None:
        _save_video(out, row, set_keys)
        rows[row["key"]] = row
        write_results(out / "results.csv", list(rows.values()), set_keys)
        if on_row is not None:
            on_row(row)

    t0 = time.perf_counter()
    execute(todo, workers, scheduler, finished)
    wall = time.perf_counter() - t0
    ordered = [rows[j["key"]] for j in all_jobs if j["key"] in rows]
    summary = summarize(ordered, set_keys)
    files = ["results.csv", *write_summary(out, summary), *plot_summary(out, summary, set_keys)]
    errors = sum(1 for r in ordered if r.get("error"))
    return SweepResult(summary, files, len(todo), len(done), errors, wall)
