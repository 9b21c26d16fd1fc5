"""Sweep jobs: the cross product of worlds x planners x seeds x swept values, and one run
of one job in a worker (never raising: an error becomes the row's ``error``)."""

from __future__ import annotations

import itertools
import json
import math
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from apfcc2d.planners import get_planner
from apfcc2d.recording.runner import run
from apfcc2d.world import build
from apfcc2d.world.build import set_values
from apfcc2d.world.errors import WorldError
from apfcc2d.world.limits import MAX_JOBS, MAX_SEEDS
from apfcc2d.world.robot import KINEMATICS, SENSING_PRESETS, with_kinematics, with_sensing

METRIC_COLUMNS = ["success", "all_arrived", "arrived", "agents_total", "stuck", "timeout",
                  "contacts", "collision_free", "crowdnav_collision_free", "min_clearance",
                  "time_all_arrived", "mean_time_to_goal", "total_path_length", "E_total",
                  "discomfort_frequency", "legs", "leg_time_mean", "steps", "t_end",
                  "efficacy_mean", "safety_violation_time", "max_safety_violation"]
#: the run's social measures (metrics.json ``summary.social``, docs/social-metrics.md)
SOCIAL_COLUMNS = ["intimate_time", "personal_time", "social_time", "intrusion_steps",
                  "intrusion_time_ratio", "social_distance", "path_irregularity",
                  "path_efficiency", "time_not_moving", "deadlocks"]


class SweepError(ValueError):
    """Bad sweep arguments; the message names the option."""


def parse_seeds(text: str) -> list[int]:
    """'0-99', '3', '1,4,7' or '0-4,10' to a sorted list of seeds."""
    seeds: set[int] = set()
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
                if b - a + 1 + len(seeds) > MAX_SEEDS:  # counted before a list is made
                    raise SweepError(f"--seeds: {text!r} names more than {MAX_SEEDS} seeds")
                seeds.update(range(a, b + 1))
            elif part:
                seeds.add(int(part))
                if len(seeds) > MAX_SEEDS:
                    raise SweepError(f"--seeds: names more than {MAX_SEEDS} seeds")
    except SweepError:
        raise
    except ValueError:
        raise SweepError(f"--seeds: {text!r} is not like 0-99 or 1,2,5") from None
    if not seeds or min(seeds) < 0:
        raise SweepError(f"--seeds: {text!r} names no seed >= 0")
    return sorted(seeds)


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_sets(items: Iterable[str]) -> dict[str, list[Any]]:
    """['planner.mu=0.5,1,2', 'dt=0.05,0.1'] to {'planner.mu': [0.5, 1, 2], ...}."""
    out: dict[str, list[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key or not values.strip() or "" in key.split("."):
            raise SweepError(f"--set: {item!r} is not like planner.mu=0.5,1,2")
        if key.split(".")[0] in ("seed", "name", "agents", "obstacles", "generate"):
            raise SweepError(f"--set: {key} cannot be swept this way")
        vals = [_value(v.strip()) for v in values.split(",")]
        for v in vals:
            if isinstance(v, float) and not math.isfinite(v):
                raise SweepError(f"--set: {key}: {v} is not a finite number")
        out[key] = vals
    return out


NA = "n/a"
ROBOT_KEYS = ("kinematics", "sensing")  # swept as whole presets, applied to the built world


def parse_robot_sets(kinematics: str | None, sensing: str | None) -> dict[str, list[str]]:
    """--kinematics holonomic,unicycle and --sensing exact,noisy to swept values."""
    out: dict[str, list[str]] = {}
    for key, text, known in (("kinematics", kinematics, KINEMATICS),
                             ("sensing", sensing, SENSING_PRESETS)):
        if text is None:
            continue
        names = [v.strip() for v in text.split(",") if v.strip()]
        bad = [v for v in names if v not in known]
        if bad or not names:
            raise SweepError(f"--{key}: unknown {', '.join(bad) or 'nothing'}; known: "
                             f"{', '.join(known)}")
        out[key] = names
    return out


def with_robots(world, values: dict[str, Any]):
    """The built world under the job's swept kinematics model and sensing preset."""
    if values.get("kinematics", NA) != NA:
        world = with_kinematics(world, values["kinematics"])
    if values.get("sensing", NA) != NA:
        world = with_sensing(world, values["sensing"])
    return world


def jobs(worlds: list[str], planners: list[str], seeds: list[int],
         sets: dict[str, list[Any]], video: bool = False) -> list[dict[str, Any]]:
    """The cross product. A swept planner parameter applies to the planners that have it;
    for the others its column says n/a and the run is not repeated. Refused (SweepError)
    from the counts alone if the product is too large to hold."""
    count = len(worlds) * len(planners) * len(seeds) * math.prod(len(v) for v in sets.values())
    if count > MAX_JOBS:
        raise SweepError(f"--seeds, --set: {count} runs (worlds x planners x seeds x values); "
                         f"at most {MAX_JOBS}")
    out = []
    for p in planners:
        params = get_planner(p).params
        own = {k: v if not k.startswith("planner.") or k.split(".", 1)[1] in params else [NA]
               for k, v in sets.items()}
        for w, s, combo in itertools.product(worlds, seeds, itertools.product(*own.values())):
            values = dict(zip(own, combo, strict=True))
            key = json.dumps([str(Path(w).resolve()), p, s, values], sort_keys=True)
            out.append({"world": w, "planner": p, "seed": s, "set": values, "key": key,
                        "video": video})
    return out


def apply(doc: dict[str, Any], planner: str, seed: int, values: dict[str, Any]
          ) -> dict[str, Any]:
    """A world document with the job's planner, seed and swept values set."""
    doc = json.loads(json.dumps(doc))
    doc["seed"] = seed
    doc["planner"] = {**({} if doc.get("planner", {}).get("type", "apfcc") != planner
                         else doc.get("planner", {})), "type": planner}
    for agent in doc.get("agents", []):
        agent.pop("planner", None)  # one planner per run: the swept one
    try:
        return set_values(doc, {k: v for k, v in values.items()
                                if v != NA and k not in ROBOT_KEYS})
    except WorldError as e:
        raise SweepError(f"--set: {e}") from None


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """One run, in a worker. Never raises: an error becomes the row's ``error``."""
    row: dict[str, Any] = {"world": Path(job["world"]).stem, "planner": job["planner"],
                           "seed": job["seed"], **job["set"], "key": job["key"]}
    t0 = time.perf_counter()
    try:
        doc = json.loads(Path(job["world"]).read_text()) if isinstance(job["world"], str) \
            else job["world"]
        world = with_robots(build(apply(doc, job["planner"], job["seed"], job["set"]),
                                  job["world"]), job["set"])
        if job.get("video"):
            with tempfile.TemporaryDirectory() as d:
                res = run(world, Path(d), video=True, trajectory=False, plots=False)
                v = Path(d) / "video.mp4"
                row["_video"] = v.read_bytes() if v.exists() else None
        else:
            res = run(world, None, video=False)
        m = res.metrics
        row.update({k: m["summary"].get(k, m.get(k)) for k in METRIC_COLUMNS})
        row.update({k: m["summary"].get("social", {}).get(k) for k in SOCIAL_COLUMNS})
        row["expect_ok"] = m["expect"]["ok"]
        row["error"] = ""
    except Exception as e:  # a failed run is a row, never a lost sweep
        row["error"] = f"{type(e).__name__}: {e}".replace("\n", " ")
    row["wall_s"] = time.perf_counter() - t0
    return row


METRIC_FIELDS = {"world", "planner", "seed", *METRIC_COLUMNS, *SOCIAL_COLUMNS, "expect_ok",
                 "error", "wall_s", "key", "video"}


RESULT_COLUMNS = {  # results.csv, one row per run: what each column holds
    "world": "the world file's name without .json",
    "planner": "the planner every agent used",
    "seed": "the world's seed (generators, sensing and lidar noise draw from it)",
    "KEY": "one column per swept value (`--set KEY=...`, `kinematics`, `sensing`); `n/a` "
           "where the planner has no such parameter",
    "success": "every agent arrived and nothing ever touched (no contact): CrowdNav's success",
    "all_arrived": "every agent reached its goal, contacts or not",
    "arrived": "how many agents reached their goal",
    "agents_total": "how many agents the world has",
    "stuck": "agents not arrived that made no progress toward their goal over the last "
             "stuck window (the world's `stuck_window`)",
    "timeout": "agents not arrived, still making progress when the run ended",
    "contacts": "contact begins between an agent and anything (agent, obstacle, wall), from "
                "pymunk",
    "collision_free": "no contact in the whole run (pymunk's contacts)",
    "crowdnav_collision_free": "no collision by CrowdNav's rule: no agent's straight-line "
                               "motion over a step comes closer than touching",
    "min_clearance": "the smallest surface gap of any agent to any body or wall (m); below 0 "
                     "an overlap",
    "time_all_arrived": "time when the last agent arrived (s); empty unless all arrived",
    "mean_time_to_goal": "mean arrival time over the agents that arrived (s)",
    "total_path_length": "summed path length of the agents up to their first arrival (m)",
    "E_total": "summed accumulated force E of the agents (the paper's eq. 9)",
    "discomfort_frequency": "share of agent-steps with a surface gap under 0.2 m "
                            "(CrowdNav's discomfort)",
    "legs": "targets the agents' tasks reached (task legs), all agents together; empty "
            "without tasks",
    "leg_time_mean": "mean time of a task leg, from leaving a target (or the start) to "
                     "reaching the next (s); empty without legs",
    "steps": "steps simulated",
    "t_end": "simulated time when the run ended (s)",
    "efficacy_mean": "mean over agent-steps up to arrival of the speed toward the target over "
                     "max_speed (navground's efficacy)",
    "safety_violation_time": "summed time agents spent with a body inside their safety "
                             "margin (the planner's `margin`; navground's safety violation) (s)",
    "max_safety_violation": "the deepest a body reached into an agent's safety margin (m)",
    "intimate_time": "time a robot spent within 0.45 m of a person (s; HuNavSim; "
                     "docs/social-metrics.md)",
    "personal_time": "time within 0.45-1.2 m of a person (s; HuNavSim)",
    "social_time": "time within 1.2-3.6 m of a person (s; HuNavSim)",
    "intrusion_steps": "steps in which a robot intruded on a person's future path "
                       "(CrowdNav++)",
    "intrusion_time_ratio": "intrusion steps over all steps (CrowdNav++'s ITR)",
    "social_distance": "mean distance to the intruded person during intrusions (m; "
                       "CrowdNav++'s SD)",
    "path_irregularity": "mean angle between heading and the goal direction (rad; "
                         "SocNavBench)",
    "path_efficiency": "straight-line distance over path length (SEAN)",
    "time_not_moving": "time a robot stood still before arriving (s; HuNavSim)",
    "deadlocks": "deadlocked time: no progress for the stuck window while not arrived (s)",
    "expect_ok": "the world's expect block holds",
    "error": "why the run failed (empty: it ran); a failed run is retried on resume",
    "wall_s": "wall-clock time of the run (s)",
    "video": "the run's video under videos/ (with --video)",
    "key": "the run's identity (world path, planner, seed, values): a resumed sweep skips "
           "keys already finished",
}


def _columns(set_keys: list[str]) -> list[str]:
    return ["world", "planner", "seed", *set_keys, *METRIC_COLUMNS, *SOCIAL_COLUMNS,
            "expect_ok", "error",
            "wall_s", "video", "key"]
