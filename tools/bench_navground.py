"""navground's scenarios side by side: its HL and ORCA against apfcc2d's planners.

    python tools/bench_navground.py                       # all three, 10 seeds: docs/navground.md
    python tools/bench_navground.py --scenarios Cross --seeds 3 --no-page   # a look
    python tools/bench_navground.py --navground-python /path/to/venv/bin/python

navground (idsia-robotics/navground, ``pip install navground``) is a tool here, not a
dependency: it runs in its own interpreter (``--navground-python``, default
/work/venv-ng/bin/python or $NAVGROUND_PYTHON), as a subprocess that prints its runs as
JSON. Each seed's starts and tasks, as navground's scenario draws them, become an apfcc2d
world (the same agents, radius, speed limit, dt, tasks, tolerance, corridor and seam), run
by ``apfcc2d run``. Both simulators' runs are then measured by the same code, from the
recorded positions:

- efficacy (navground's ``Behavior.get_efficacy``: the velocity's projection on the target
  velocity over the optimal speed, navground_core/src/behavior.cpp): Antipodal per agent
  the mean over its steps until it first reaches its target (after that navground's is 0,
  a stop, not inefficiency); Cross over every step, toward the target the agent's loop
  heads for at that step (the next one once a target is within the tolerance, as
  navground's WaypointsTask); Corridor over every step, along the agent's direction; then
  the mean over agents and seeds;
- contacts: (step, pair) with the two discs overlapping, centre distance < radius sum, the
  pair seen the short way across a periodic seam; in the corridor also (step, agent)
  overlapping a wall;
- arrivals within the time limit and the mean arrival time (Antipodal), targets reached
  and the mean time from one target to the next (Cross).

Each simulator's own records are printed beside ours as the check: navground's efficacy
record (the same steps) and its collision events, (step, pair) found before it moves
overlapping discs apart within the step (navground's ``World::update_collisions``: so its
recorded poses rarely overlap, and for its rows its own count is the one to read);
apfcc2d's metrics.json ``efficacy_mean`` and ``contacts`` (pymunk's contact begins).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import records  # noqa: E402

DEFAULT_NG = os.environ.get("NAVGROUND_PYTHON", "/work/venv-ng/bin/python")

# The setting: 20 agents, radius 0.3, 1 m/s, dt 0.1. The scenarios at the shipped
# worlds' sizes (worlds/antipodal.json, cross.json, navground_corridor.json; navground's
# examples scaled from its 0.08-0.1 m Thymios): Antipodal a circle of radius 6 (12 m to
# cross), starts jittered (position_noise) so that seeds differ; Cross targets 12 m apart,
# tolerance 1 m; Corridor 3 m wide, wrapping every 20 m, half the agents each way.
#: name: (navground's scenario block, steps, what the agents do: goal | loop | direction)
SCENARIOS = {
    "Antipodal": ({"type": "Antipodal", "radius": 6.0, "tolerance": 0.25,
                   "position_noise": 0.05}, 900, "goal"),
    "Cross": ({"type": "Cross", "side": 12.0, "tolerance": 1.0}, 600, "loop"),
    "Corridor": ({"type": "Corridor", "length": 20.0, "width": 3.0}, 600, "direction"),
}
AGENTS, RADIUS, SPEED, DT = 20, 0.3, 1.0, 0.1
# navground's behaviours at its defaults but for the look-ahead and a safety margin, as its
# example experiments set them (navground_examples_yaml/experiment/antipodal.yaml: horizon
# 10, a small safety margin): with margin 0 its HL aims at touching and piles up.
NG_COMMON = {"horizon": 10.0, "safety_margin": 0.05}
NG_BEHAVIORS = {"HL": {"type": "HL", **NG_COMMON}, "ORCA": {"type": "ORCA", **NG_COMMON}}
# apfcc2d's `orca` (RVO2 through pyrvo) given navground's ORCA's settings, so that its row is
# the same algorithm with the same parameters: neighbours within the horizon (10 m), all of
# them (navground's ORCA sets RVO2's maxNeighbors to 1000), time horizons 10 s (navground's
# time_horizon and static_time_horizon defaults), and the safety margin once per pair:
# navground's ORCA gives each neighbour radius + safety_margin (navground_core/src/behaviors/
# orca.cpp, add_neighbor), while apfcc2d's adds the margin to every robot's own RVO2 radius,
# so that between two robots it counts twice: half of navground's margin makes the same pair.
# The corridor's walls enter RVO2 as obstacles (``walls``), as navground's ORCA sees them.
ORCA_AS_NG = {"walls": True, "neighbor_dist": NG_COMMON["horizon"], "max_neighbors": 1000,
              "time_horizon": 10.0, "time_horizon_obst": 10.0,
              "safety_margin": NG_COMMON["safety_margin"] / 2}
PLANNER_PARAMS = {"orca": ORCA_AS_NG}  # every other apfcc2d planner at its defaults

# Runs in navground's interpreter: reads {scenario, behaviors, seeds, ...} on stdin, prints
# per behaviour and seed the starts, each agent's task, positions, efficacy record and
# collisions.
NG_SCRIPT = r"""
import json, sys
import numpy as np
from navground import sim
cfg = json.load(sys.stdin)
out = {}
for name, beh in cfg["behaviors"].items():
    for seed in cfg["seeds"]:
        group = {"number": cfg["agents"], "radius": cfg["radius"],
                 "control_period": cfg["dt"],
                 "kinematics": {"type": "Omni", "max_speed": cfg["speed"]},
                 "behavior": {**beh, "optimal_speed": cfg["speed"]},
                 "state_estimation": {"type": "Bounded", "range": 10.0}}
        exp = {"steps": cfg["steps"], "time_step": cfg["dt"], "record_pose": True,
               "record_efficacy": True, "record_collisions": True,
               "terminate_when_all_idle": True, "runs": 1, "run_index": seed,
               "scenario": {**cfg["scenario"], "groups": [group]}}
        e = sim.load_experiment(json.dumps(exp))
        e.run()
        r = e.runs[seed]
        tasks = []
        for a in r.world.agents:
            if hasattr(a.task, "direction"):
                tasks.append([[float(x) for x in a.task.direction]])
            else:
                tasks.append([[float(x) for x in p] for p in a.task.waypoints])
        poses = np.asarray(r.poses)
        out.setdefault(name, {})[str(seed)] = {
            "poses": poses[:, :, :2].tolist(), "headings": poses[0, :, 2].tolist(),
            "efficacy": np.asarray(r.efficacy).tolist(),
            "collisions": int(np.asarray(r.collisions).shape[0]), "tasks": tasks}
json.dump(out, sys.stdout)
"""


@dataclass
class Task:
    """What every agent of a scenario does, as both simulators are given it."""

    kind: str  # "goal" (one target), "loop" (between its points), "direction"
    points: np.ndarray  # (n, P, 2) the targets in turn; a direction: (n, 1, 2), unit
    tol: float = 0.25  # a target is reached within this distance (m)
    period: float | None = None  # the x period of a periodic world (m)
    walls_y: tuple[float, ...] = ()  # walls y = c along a corridor


def scenario_task(name: str, tasks: list) -> Task:
    """The task of a scenario's agents from navground's draw (its points or directions)."""
    spec, _, kind = SCENARIOS[name]
    pts = np.asarray(tasks, float)
    if kind == "direction":
        pts = pts / np.hypot(pts[..., 0], pts[..., 1])[..., None]
        return Task(kind, pts, period=float(spec["length"]),
                    walls_y=(0.0, float(spec["width"])))
    return Task(kind, pts[:, :1] if kind == "goal" else pts, float(spec["tolerance"]))


def navground_runs(python: str, scenario: dict, steps: int, seeds: list[int]) -> dict:
    """navground's runs of one scenario, or SystemExit(2) saying navground is missing."""
    if not Path(python).exists() or subprocess.run(
            [python, "-c", "import navground.sim"], capture_output=True).returncode:
        print(f"bench_navground: navground is not importable by {python}; install it in its "
              "own venv (pip install navground) and pass --navground-python", file=sys.stderr)
        raise SystemExit(2)
    cfg = {"scenario": scenario, "behaviors": NG_BEHAVIORS, "seeds": seeds, "agents": AGENTS,
           "radius": RADIUS, "speed": SPEED, "dt": DT, "steps": steps}
    res = subprocess.run([python, "-c", NG_SCRIPT], input=json.dumps(cfg), text=True,
                         capture_output=True)
    if res.returncode:
        last = (res.stderr.strip().splitlines() or ["no message"])[-1]
        print(f"bench_navground: navground's run failed: {last}", file=sys.stderr)
        raise SystemExit(2)
    return json.loads(res.stdout)


@dataclass
class Measure:
    efficacy: float  # mean over agents of their mean efficacy over the steps counted
    contacts: int  # (step, pair) overlaps, and (step, agent) wall overlaps
    arrived: float  # share of agents that reached a target
    arrival: float | None  # Antipodal: mean first-arrival time (s); Cross: mean leg time
    legs: float  # targets reached per agent


def image(d: np.ndarray, period: float | None) -> np.ndarray:
    """Displacements (..., 2) the short way across a seam in x."""
    if period is None:
        return d
    d = d.copy()
    d[..., 0] -= period * np.round(d[..., 0] / period)
    return d


def follow(pos: np.ndarray, task: Task) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The target each agent heads for at each step of positions (T, n, 2): a target
    within the tolerance is reached and the next one taken at once (a loop wraps; a goal
    ends the task). Returns the targets (T, n, 2), whether the task still runs (T, n) and
    the steps a target is reached (T, n)."""
    T, n = pos.shape[:2]
    P, rows = task.points.shape[1], np.arange(n)
    at, done = np.zeros(n, np.intp), np.zeros(n, bool)
    tgt, running, hit = np.empty((T, n, 2)), np.empty((T, n), bool), np.zeros((T, n), bool)
    for t in range(T):  # a tool's pass over a recorded run, not a simulation step
        d = np.hypot(*(pos[t] - task.points[rows, at]).T)
        hit[t] = ~done & (d <= task.tol)
        if task.kind == "loop":
            at = np.where(hit[t], (at + 1) % P, at)
        else:
            last = at + 1 >= P
            done |= hit[t] & last
            at = np.where(hit[t] & ~last, at + 1, at)
        tgt[t], running[t] = task.points[rows, at], ~done
    return tgt, running, hit


def measure(pos: np.ndarray, task: Task) -> tuple[Measure, np.ndarray]:
    """Efficacy, contacts and arrivals of positions (T, n, 2) sampled every DT; also the
    (T - 1, n) mask of the steps counted."""
    v = image(np.diff(pos, axis=0), task.period) / DT
    if task.kind == "direction":
        e, active = task.points[None, :, 0], np.ones(v.shape[:2], bool)
        hit = np.zeros(pos.shape[:2], bool)
    else:
        tgt, running, hit = follow(pos, task)
        e, active = tgt[:-1] - pos[:-1], running[:-1]
    eff = np.einsum("tnc,tnc->tn", v, e) / np.maximum(np.hypot(e[..., 0], e[..., 1]),
                                                      1e-12) / SPEED
    per = (eff * active).sum(axis=0) / np.maximum(active.sum(axis=0), 1)
    d = image(pos[:, :, None, :] - pos[:, None, :, :], task.period)
    gap = np.hypot(d[..., 0], d[..., 1])
    iu = np.triu_indices(pos.shape[1], 1)
    contacts = int((gap[:, iu[0], iu[1]] < 2 * RADIUS - 1e-9).sum())
    for c in task.walls_y:
        contacts += int((np.abs(pos[..., 1] - c) < RADIUS - 1e-9).sum())
    t_hit, who = np.nonzero(hit)
    ok = hit.any(axis=0)
    if task.kind == "loop":  # from one target to the next
        legs = [np.diff(t_hit[who == k]) for k in range(pos.shape[1])]
        gaps = np.concatenate(legs) if legs else np.zeros(0)
        arrival = float(gaps.mean() * DT) if len(gaps) else None
    else:
        first = hit.argmax(axis=0)
        arrival = float(first[ok].mean() * DT) if ok.any() else None
    return Measure(float(per.mean()), contacts, float(ok.mean()), arrival,
                   float(hit.sum() / pos.shape[1])), active


def apfcc2d_world(name: str, starts: np.ndarray, headings: np.ndarray, task: Task,
                  steps: int, planner: str, params: dict | None = None) -> dict:
    """The same agents as navground's run: starts, headings, tasks, radius, speed, dt,
    tolerance; the corridor's walls and seam."""
    agents = []
    for k, (s, h) in enumerate(zip(starts, headings, strict=True)):
        a = {"id": f"a{k}", "start": [float(s[0]), float(s[1])], "heading": float(h),
             "radius": RADIUS, "max_speed": SPEED}
        pts = [[float(x), float(y)] for x, y in task.points[k]]
        if task.kind == "goal":
            a.update(goal=pts[0], goal_tolerance=task.tol)
        elif task.kind == "loop":
            a["task"] = {"type": "waypoints", "points": pts, "loop": True,
                         "tolerance": task.tol}
        else:
            a["task"] = {"type": "direction", "direction": pts[0]}
        agents.append(a)
    w = {"name": name, "dt": DT, "duration": steps * DT, "agents": agents,
         "planner": {"type": planner, **(params or {})}}
    if task.period is not None:
        w["bounds"] = {"min": [0.0, min(task.walls_y)], "max": [task.period,
                                                               max(task.walls_y)]}
        w["periodic"] = {"x": [0.0, task.period]}
    return w


class Refused(Exception):
    """apfcc2d refused the world (exit status 2): its one line says why."""


def apfcc2d_positions(world: dict, folder: Path) -> tuple[np.ndarray, float, int]:
    """(T, n, 2) agent positions of ``apfcc2d run``, held after the run stops (as
    navground's agents stand at their targets), and its own records (metrics.json's
    ``efficacy_mean`` and ``contacts``, pymunk's contact begins); Refused if apfcc2d refuses
    the world."""
    import pyarrow.parquet as pq

    path = folder / f"{world['name']}.json"
    path.write_text(json.dumps(world))
    out = folder / world["name"]
    res = subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(path), "-o", str(out),
                          "--quiet", "--force", "--no-video"], capture_output=True,
                         text=True, cwd=ROOT)
    if res.returncode == 2:
        raise Refused((res.stderr.strip().splitlines() or ["refused"])[-1])
    res.check_returncode()
    t = pq.read_table(out / "trajectory.parquet", columns=["t", "body", "kind", "x", "y"])
    rows = t.to_pydict()
    agent = np.array([k == "agent" for k in rows["kind"]])
    body = np.asarray(rows["body"])[agent]
    xy = np.stack([np.asarray(rows["x"])[agent], np.asarray(rows["y"])[agent]], axis=1)
    n = len(world["agents"])
    pos = xy.reshape(-1, n, 2)[:, np.argsort(body[:n])]
    pad = int(round(world["duration"] / DT)) + 1 - len(pos)
    if pad > 0:
        pos = np.concatenate([pos, np.repeat(pos[-1:], pad, axis=0)])
    own = json.loads((out / "metrics.json").read_text())["summary"]
    return pos, float(own["efficacy_mean"]), int(own["contacts"])


def bench(scenario: str, seeds: list[int], planners: list[str], python: str,
          params: dict[str, dict] | None = None) -> list[dict]:
    """One row per navground behaviour and apfcc2d planner: means over the seeds
    (``params``: per planner, the parameters it is given beyond its defaults)."""
    params = params or {}
    spec, steps, _ = SCENARIOS[scenario]
    ng = navground_runs(python, spec, steps, seeds)
    rows: dict[str, list] = {}
    refused: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as d:
        for beh, runs in ng.items():
            for seed in seeds:
                r = runs[str(seed)]
                pos, task = np.asarray(r["poses"]), scenario_task(scenario, r["tasks"])
                m, active = measure(pos, task)
                eff = np.asarray(r["efficacy"])[1:]
                own = ((eff * active).sum(axis=0) / np.maximum(active.sum(axis=0), 1)).mean()
                rows.setdefault(f"navground {beh}", []).append((m, float(own),
                                                                r["collisions"]))
                if beh != next(iter(ng)):
                    continue
                for pl in planners:
                    if pl in refused:
                        continue
                    w = apfcc2d_world(f"{scenario.lower()}_{seed}_{pl}", pos[0],
                                      np.asarray(r["headings"]), task, steps, pl,
                                      {**PLANNER_PARAMS.get(pl, {}), **params.get(pl, {})})
                    try:
                        ap, eff_own, contacts_own = apfcc2d_positions(w, Path(d))
                    except Refused as e:
                        refused[pl] = str(e).split(": ", 2)[-1]  # the line, not the path
                        continue
                    rows.setdefault(f"apfcc2d {pl}", []).append(
                        (measure(ap, task)[0], eff_own, contacts_own))
    out = [summarise(scenario, name, rs) for name, rs in rows.items()]
    return out + [{"scenario": scenario, "planner": f"apfcc2d {pl}", "refused": why}
                  for pl, why in refused.items()]


def summarise(scenario: str, name: str, rs: list) -> dict:
    ms = [m for m, _, _ in rs]
    arr = [m.arrival for m in ms if m.arrival is not None]
    own = [o for _, o, _ in rs if o is not None]
    col = [c for _, _, c in rs if c is not None]
    return {"scenario": scenario, "planner": name, "seeds": len(ms),
            "efficacy": float(np.mean([m.efficacy for m in ms])),
            "efficacy_min": float(np.min([m.efficacy for m in ms])),
            "contacts": int(sum(m.contacts for m in ms)),
            "clean": sum(m.contacts == 0 for m in ms),
            "arrived": float(np.mean([m.arrived for m in ms])),
            "legs": float(np.mean([m.legs for m in ms])),
            "arrival": float(np.mean(arr)) if arr else None,
            "own_efficacy": float(np.mean(own)) if own else None,
            "own_collisions": int(sum(col)) if col else None}


def _reached(r: dict) -> str:
    kind = SCENARIOS[r["scenario"]][2]
    t = "-" if r["arrival"] is None else f"{r['arrival']:.1f} s"
    if kind == "goal":
        return f"{100 * r['arrived']:.0f}% arrived, mean arrival {t}"
    if kind == "loop":
        return f"{r['legs']:.1f} targets per agent, {t} from one to the next"
    return "-"


def table(rows: list[dict]) -> list[str]:
    out = ["| scenario | planner | efficacy (mean; worst seed) | contacts (runs clean) | "
           "targets reached | the simulator's own: efficacy record, collisions |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        if "refused" in r:
            out.append(f"| {r['scenario']} | {r['planner']} | not run: {r['refused']} "
                       "| | | |")
            continue
        unit = ("(step, pair) collisions" if r["planner"].startswith("navground")
                else "contact begins")
        own = ("-" if r["own_efficacy"] is None
               else f"{r['own_efficacy']:.3f}, {r['own_collisions']} {unit}")
        out.append(f"| {r['scenario']} | {r['planner']} | {r['efficacy']:.3f}; "
                   f"{r['efficacy_min']:.3f} | {r['contacts']} ({r['clean']}/{r['seeds']}) | "
                   f"{_reached(r)} | {own} |")
    return out


def targets(rows: list[dict]) -> list[str]:
    """Per scenario the issue's target (the better efficacy of navground's HL and ORCA, and
    no contact) and whether apfcc2d's ``apfcc`` meets it."""
    out = ["| scenario | target: efficacy of the better of navground HL and ORCA, 0 contacts "
           "| apfcc2d apfcc | met |", "|---|---|---|---|"]
    for s in dict.fromkeys(r["scenario"] for r in rows):
        ng = [r for r in rows if r["scenario"] == s and r["planner"].startswith("navground")
              and "refused" not in r]
        me = [r for r in rows if r["scenario"] == s and r["planner"] == "apfcc2d apfcc"
              and "refused" not in r]
        if not ng or not me:
            continue
        best = max(ng, key=lambda r: r["efficacy"])
        a = me[0]
        met = a["efficacy"] >= best["efficacy"] and a["contacts"] == a["own_collisions"] == 0
        out.append(f"| {s} | {best['efficacy']:.3f} ({best['planner']}) | "
                   f"{a['efficacy']:.3f}, {a['contacts']} contacts, {a['own_collisions']} "
                   f"contact begins | {'yes' if met else 'no'} |")
    return out


def section(rec: dict) -> str:
    """docs/navground.md's block: both tables, from the record's rows."""
    return "\n".join([*table(rec["rows"]), "", *targets(rec["rows"])])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(SCENARIOS),
                    help=f"comma-separated, of {', '.join(SCENARIOS)}")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1")
    ap.add_argument("--planners", default="apfcc,orca", help="apfcc2d planners")
    ap.add_argument("--navground-python", default=DEFAULT_NG,
                    help="an interpreter that imports navground")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a planner parameter (JSON value) for a look, KEY for apfcc's or "
                    "PLANNER.KEY for another's (orca.safety_margin=0.05); the page is not "
                    "written")
    ap.add_argument("--no-page", action="store_true", help="print only")
    a = ap.parse_args()
    params: dict[str, dict] = {}
    for kv in a.set:
        key, _, val = kv.partition("=")
        pl, _, key = key.rpartition(".")
        params.setdefault(pl or "apfcc", {})[key] = json.loads(val)
    names = a.scenarios.split(",")
    for s in names:
        if s not in SCENARIOS:
            print(f"bench_navground: --scenarios: {s}: unknown; known: {', '.join(SCENARIOS)}",
                  file=sys.stderr)
            return 2
    rec = {**records.start(" ".join(["python tools/bench_navground.py", *sys.argv[1:]])),
           "rows": []}  # the commit at the start: the tree may move on while they run
    for s in names:
        rec["rows"] += bench(s, list(range(a.seeds)), a.planners.split(","),
                             a.navground_python, params)
    print(section(rec))
    if not a.no_page and not params:
        records.write("navground", rec, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
