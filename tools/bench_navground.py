"""navground's scenarios side by side: its HL and ORCA against apfcc2d's planners.

    python tools/bench_navground.py                       # Antipodal, 10 seeds: docs/navground.md
    python tools/bench_navground.py --seeds 3 --no-page   # a look
    python tools/bench_navground.py --navground-python /path/to/venv/bin/python

navground (idsia-robotics/navground, ``pip install navground``) is a tool here, not a
dependency: it runs in its own interpreter (``--navground-python``, default
/work/venv-ng/bin/python or $NAVGROUND_PYTHON), as a subprocess that prints its runs as
JSON. Each seed's starts and targets, as navground's scenario draws them, become an apfcc2d
world (the same agents, radius, speed limit, dt and goal tolerance), run by
``apfcc2d run``. Both simulators' runs are then measured by the same code, from the
recorded positions:

- efficacy (navground's ``Behavior.get_efficacy``: the velocity's projection on the target
  velocity over the optimal speed, navground_core/src/behavior.cpp), per agent the mean over
  its steps until it first reaches its target (after that navground's is 0, a stop, not
  inefficiency), then the mean over agents and seeds;
- contacts: (step, pair) with the two discs overlapping, centre distance < radius sum;
- arrivals within the time limit and the mean arrival time.

navground's own efficacy record (the same steps) and collision events are printed beside
ours as the check that both measure the same thing.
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
PAGE = ROOT / "docs" / "navground.md"
DEFAULT_NG = os.environ.get("NAVGROUND_PYTHON", "/work/venv-ng/bin/python")

# The setting: 20 agents, radius 0.3, 1 m/s, dt 0.1. Antipodal: a circle of radius
# 6 (12 m to cross; navground's example scales a 2 m circle to its 0.1 m Thymios), starts
# jittered (position_noise) so that seeds differ.
SCENARIOS = {
    "Antipodal": {"type": "Antipodal", "radius": 6.0, "tolerance": 0.25,
                  "position_noise": 0.05},
}
AGENTS, RADIUS, SPEED, DT, STEPS = 20, 0.3, 1.0, 0.1, 900
# navground's behaviours at its defaults but for the look-ahead and a safety margin, as its
# example experiments set them (navground_examples_yaml/experiment/antipodal.yaml: horizon
# 10, a small safety margin): with margin 0 its HL aims at touching and piles up.
NG_COMMON = {"horizon": 10.0, "safety_margin": 0.05}
NG_BEHAVIORS = {"HL": {"type": "HL", **NG_COMMON}, "ORCA": {"type": "ORCA", **NG_COMMON}}
NOT_YET = {
    "Cross": "agents loop between two targets: needs apfcc2d loop tasks (branch tasks)",
    "Corridor": "a periodic corridor: needs apfcc2d's periodic world (branch periodic)",
}

# Runs in navground's interpreter: reads {scenario, behaviors, seeds, ...} on stdin, prints
# per behaviour and seed the starts, targets, positions, efficacy record and collisions.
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
        agents = r.world.agents
        targets = [[float(x) for x in a.task.waypoints[0]] for a in agents]
        out.setdefault(name, {})[str(seed)] = {
            "poses": np.asarray(r.poses)[:, :, :2].tolist(),
            "efficacy": np.asarray(r.efficacy).tolist(),
            "collisions": int(np.asarray(r.collisions).shape[0]),
            "targets": targets}
json.dump(out, sys.stdout)
"""


def navground_runs(python: str, scenario: dict, seeds: list[int]) -> dict:
    """navground's runs of one scenario, or SystemExit(2) saying navground is missing."""
    if not Path(python).exists() or subprocess.run(
            [python, "-c", "import navground.sim"], capture_output=True).returncode:
        print(f"bench_navground: navground is not importable by {python}; install it in its "
              "own venv (pip install navground) and pass --navground-python", file=sys.stderr)
        raise SystemExit(2)
    cfg = {"scenario": scenario, "behaviors": NG_BEHAVIORS, "seeds": seeds, "agents": AGENTS,
           "radius": RADIUS, "speed": SPEED, "dt": DT, "steps": STEPS}
    res = subprocess.run([python, "-c", NG_SCRIPT], input=json.dumps(cfg), text=True,
                         capture_output=True)
    if res.returncode:
        last = (res.stderr.strip().splitlines() or ["no message"])[-1]
        print(f"bench_navground: navground's run failed: {last}", file=sys.stderr)
        raise SystemExit(2)
    return json.loads(res.stdout)


@dataclass
class Measure:
    efficacy: float  # mean over agents of the mean efficacy until arrival
    contacts: int  # (step, pair) overlaps
    arrived: float  # share of agents that reached their target
    arrival: float | None  # mean first-arrival time of those that did (s)


def measure(pos: np.ndarray, targets: np.ndarray, tol: float) -> tuple[Measure, np.ndarray]:
    """Efficacy, contacts and arrivals of positions (T, n, 2) sampled every DT; also the
    (T - 1, n) mask of the steps counted (before each agent's first arrival)."""
    e = targets[None] - pos[:-1]
    dist = np.hypot(e[..., 0], e[..., 1])
    reached = np.hypot(*(targets[None] - pos).transpose(2, 0, 1)) <= tol  # (T, n)
    first = np.where(reached.any(axis=0), reached.argmax(axis=0), len(pos))
    active = np.arange(len(pos) - 1)[:, None] < first[None, :]
    v = np.diff(pos, axis=0) / DT
    eff = np.einsum("tnc,tnc->tn", v, e) / np.maximum(dist, 1e-12) / SPEED
    per = (eff * active).sum(axis=0) / np.maximum(active.sum(axis=0), 1)
    d = pos[:, :, None, :] - pos[:, None, :, :]
    gap = np.hypot(d[..., 0], d[..., 1])
    iu = np.triu_indices(pos.shape[1], 1)
    contacts = int((gap[:, iu[0], iu[1]] < 2 * RADIUS - 1e-9).sum())
    ok = first < len(pos)
    return Measure(float(per.mean()), contacts, float(ok.mean()),
                   float(first[ok].mean() * DT) if ok.any() else None), active


def apfcc2d_world(name: str, starts: np.ndarray, targets: np.ndarray, tol: float,
                  planner: str, params: dict | None = None) -> dict:
    """The same agents as navground's run: starts, targets, radius, speed, dt, tolerance."""
    agents = [{"id": f"a{k}", "start": [float(s[0]), float(s[1])],
               "goal": [float(g[0]), float(g[1])], "radius": RADIUS, "max_speed": SPEED,
               "goal_tolerance": tol} for k, (s, g) in enumerate(zip(starts, targets,
                                                                      strict=True))]
    return {"name": name, "dt": DT, "duration": STEPS * DT, "agents": agents,
            "planner": {"type": planner, **(params or {})}}


def apfcc2d_positions(world: dict, folder: Path) -> np.ndarray:
    """(T, n, 2) agent positions of ``apfcc2d run``, held after the run stops (as
    navground's agents stand at their targets)."""
    import pyarrow.parquet as pq

    path = folder / f"{world['name']}.json"
    path.write_text(json.dumps(world))
    out = folder / world["name"]
    subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(path), "-o", str(out),
                    "--quiet", "--force", "--no-video"], check=True, capture_output=True,
                   cwd=ROOT)
    t = pq.read_table(out / "trajectory.parquet", columns=["t", "body", "kind", "x", "y"])
    rows = t.to_pydict()
    agent = np.array([k == "agent" for k in rows["kind"]])
    body = np.asarray(rows["body"])[agent]
    xy = np.stack([np.asarray(rows["x"])[agent], np.asarray(rows["y"])[agent]], axis=1)
    n = len(world["agents"])
    pos = xy.reshape(-1, n, 2)[:, np.argsort(body[:n])]
    pad = STEPS + 1 - len(pos)
    return np.concatenate([pos, np.repeat(pos[-1:], pad, axis=0)]) if pad > 0 else pos


def bench(scenario: str, seeds: list[int], planners: list[str], python: str,
          params: dict | None = None) -> list[dict]:
    """One row per navground behaviour and apfcc2d planner: means over the seeds."""
    spec = SCENARIOS[scenario]
    ng = navground_runs(python, spec, seeds)
    tol = float(spec["tolerance"])
    rows: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as d:
        for beh, runs in ng.items():
            for seed in seeds:
                r = runs[str(seed)]
                pos, tg = np.asarray(r["poses"]), np.asarray(r["targets"])
                m, active = measure(pos, tg, tol)
                eff = np.asarray(r["efficacy"])[1:]
                own = ((eff * active).sum(axis=0) / np.maximum(active.sum(axis=0), 1)).mean()
                rows.setdefault(f"navground {beh}", []).append((m, float(own),
                                                                r["collisions"]))
                if beh == next(iter(ng)):
                    for pl in planners:
                        w = apfcc2d_world(f"{scenario.lower()}_{seed}_{pl}", pos[0], tg,
                                          tol, pl, params if pl == "apfcc" else None)
                        mp, _ = measure(apfcc2d_positions(w, Path(d)), tg, tol)
                        rows.setdefault(f"apfcc2d {pl}", []).append((mp, None, None))
    return [summarise(scenario, name, rs) for name, rs in rows.items()]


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
            "arrival": float(np.mean(arr)) if arr else None,
            "ng_efficacy": float(np.mean(own)) if own else None,
            "ng_collisions": int(sum(col)) if col else None}


def table(rows: list[dict]) -> list[str]:
    out = ["| scenario | planner | efficacy (mean; worst seed) | contacts (runs clean) | "
           "arrived | mean arrival | navground's own: efficacy record, collision events |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        arr = "-" if r["arrival"] is None else f"{r['arrival']:.1f} s"
        own = ("-" if r["ng_efficacy"] is None
               else f"{r['ng_efficacy']:.3f}, {r['ng_collisions']}")
        out.append(f"| {r['scenario']} | {r['planner']} | {r['efficacy']:.3f}; "
                   f"{r['efficacy_min']:.3f} | {r['contacts']} ({r['clean']}/{r['seeds']}) | "
                   f"{100 * r['arrived']:.0f}% | {arr} | {own} |")
    return out


def _commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip() or "unknown"


def write_page(lines: list[str], cmd: str) -> None:
    start, end = "<!-- measured -->", "<!-- /measured -->"
    text = PAGE.read_text()
    block = (f"{start}\n`{cmd}` at commit {_commit()} (2-core machine shared with other "
             "work):\n\n" + "\n".join(lines) + "\n\nNot measured yet:\n\n"
             + "\n".join(f"- {k}: {v}" for k, v in NOT_YET.items()) + f"\n{end}")
    PAGE.write_text(text.split(start)[0] + block + text.split(end, 1)[1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="Antipodal",
                    help=f"comma-separated, of {', '.join(SCENARIOS)}")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1")
    ap.add_argument("--planners", default="apfcc,orca", help="apfcc2d planners")
    ap.add_argument("--navground-python", default=DEFAULT_NG,
                    help="an interpreter that imports navground")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an apfcc parameter (JSON value) for a look; the page is not written")
    ap.add_argument("--no-page", action="store_true", help="print only")
    a = ap.parse_args()
    params = {}
    for kv in a.set:
        key, _, val = kv.partition("=")
        params[key] = json.loads(val)
    names = a.scenarios.split(",")
    for s in names:
        if s not in SCENARIOS:
            why = NOT_YET.get(s, f"unknown; known: {', '.join(SCENARIOS)}")
            print(f"bench_navground: --scenarios: {s}: {why}", file=sys.stderr)
            return 2
    rows = []
    for s in names:
        rows += bench(s, list(range(a.seeds)), a.planners.split(","), a.navground_python,
                      params)
    lines = table(rows)
    print("\n".join(lines))
    if not a.no_page and not params:
        write_page(lines, " ".join(["python tools/bench_navground.py", *sys.argv[1:]]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
