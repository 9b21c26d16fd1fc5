"""CrowdNav's test set through apfcc2d's own engine, beside the published rows.

    python tools/bench_crowdnav.py              # everything: writes docs/crowdnav.md
    python tools/bench_crowdnav.py --quick      # 100 cases per row (a look, not the table)

Each row is an ``apfcc2d sweep`` of ``worlds/crowdnav_circle.json`` (or a variant of it:
another case range, scenario, crowd size, circle) with one robot planner. CrowdNav's metrics
are read from the sweep summary under both collision rules: pymunk contacts, and CrowdNav's
own (the closest approach along each step's relative motion). The ORCA robot, with
CrowdNav's parameters, is the check that the benchmark is right.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORLD = ROOT / "worlds" / "crowdnav_circle.json"
PAGE = ROOT / "docs" / "crowdnav.md"

ORCA = ["--planners", "orca", "--set", "planner.neighbor_dist=10", "--set",
        "planner.time_horizon=5", "--set", "planner.max_neighbors=10"]
ROBOTS = {"apfcc (default)": ["--planners", "apfcc"], "apf": ["--planners", "apf"],
          "ORCA robot": ORCA}
SETS = [  # (label, seeds, generator changes)
    ("circle crossing, 5 humans, cases 0-499 (the test set)", "0-499", {}),
    ("hold-out: cases 500-999", "500-999", {}),
    ("hold-out: square crossing, 5 humans", "0-499", {"scenario": "square_crossing"}),
    ("hold-out: circle, 10 humans", "0-499", {"humans": 10}),
    ("hold-out: circle, 15 humans", "0-499", {"humans": 15}),
    ("hold-out: circle radius 6, 15 humans", "0-499", {"humans": 15, "circle_radius": 6}),
    ("unicycle robot (2 rad/s), cases 0-499", "0-499",
     {"robot": {"kinematics": {"type": "unicycle", "max_angular_speed": 2.0}}}),
    ("noisy robot (noise 0.05 m, estimated velocities, latency 0.25 s = one step, fov 240), "
     "cases 0-499", "0-499",
     {"robot": {"sensing": {"position_noise": 0.05, "velocity": "estimated", "latency": 0.25,
                            "fov": 240.0}}}),
]
PUBLISHED = [  # Chen, Liu, Kreiss, Alahi, "Crowd-Robot Interaction", ICRA 2019, invisible
    ("ORCA", 0.43, 0.57, 10.86), ("CADRL", 0.78, 0.22, 10.80),
    ("LSTM-RL", 0.95, 0.03, 11.82), ("SARL", 1.00, 0.00, 10.55),
    ("LM-SARL", 1.00, 0.00, 10.46)]


def world_variant(changes: dict, folder: Path, extra: dict | None = None) -> Path:
    doc = json.loads(WORLD.read_text())
    doc["generate"] = {**doc["generate"], **changes}
    doc.update(extra or {})
    doc.pop("expect", None)
    path = folder / f"crowdnav_{abs(hash(json.dumps([changes, extra], sort_keys=True)))}.json"
    path.write_text(json.dumps(doc))
    return path


def sweep(world: Path, seeds: str, robot: list[str], out: Path) -> dict:
    cmd = [sys.executable, "-m", "apfcc2d", "sweep", str(world), "--seeds", seeds, *robot,
           "-o", str(out), "--quiet", "-j", "2"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    with open(out / "summary.csv", newline="") as f:
        row = next(csv.DictReader(f))
    return {**row, "wall": time.perf_counter() - t0}


def cell(row: dict, rule: str) -> str:
    """success / collision / timeout / time of summary.csv's columns under one rule
    (``crowdnav_``: CrowdNav's swept rule; ``""``: pymunk's contacts)."""
    names = [f"{rule}{k}" for k in ("success_rate", "collision_rate", "timeout_rate",
                                    "success_time_mean")]
    f = [float(row[k]) if row[k] not in ("", None) else None for k in names]
    t = f[3]
    return f"{f[0]:.3f} / {f[1]:.3f} / {f[2]:.3f} / {'-' if t is None else f'{t:.2f} s'}"


def table(rows: list[tuple[str, str, dict]]) -> list[str]:
    out = ["| cases | robot | CrowdNav's rule: success / collision / timeout / time | "
           "pymunk contacts: the same | discomfort | wall |", "|---|---|---|---|---|---|"]
    for label, robot, r in rows:
        out.append(f"| {label} | {robot} | {cell(r, 'crowdnav_')} | {cell(r, '')} | "
                   f"{float(r['discomfort_frequency_mean']):.3f} | {r['wall']:.0f} s |")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="100 cases per row, no page")
    ap.add_argument("--extra-robot", action="append", default=[],
                    help="NAME=sweep options for one more robot row, e.g. "
                    "'unicycle=--planners apfcc --set kinematics=...'")
    a = ap.parse_args()
    robots = dict(ROBOTS)
    for spec in a.extra_robot:
        name, _, opts = spec.partition("=")
        robots[name] = opts.split()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n, (label, seeds, changes) in enumerate(SETS):
            if a.quick:
                lo = int(seeds.split("-")[0])
                seeds = f"{lo}-{lo + 99}"
            world = world_variant(changes, Path(d))
            for robot, opts in robots.items():
                if n > 0 and robot != "apfcc (default)" and robot != "ORCA robot":
                    continue  # the hold-outs: the default planner and the check
                if "sensing" in changes.get("robot", {}) and robot == "ORCA robot":
                    continue  # the ORCA planner reads true states only (it refuses sensing)
                r = sweep(world, seeds, opts, Path(d) / f"s{n}_{len(rows)}")
                rows.append((label, robot, r))
                print(" | ".join([label, robot, cell(r, "crowdnav_"), cell(r, "")]),
                      flush=True)
    lines = table(rows)
    if not a.quick:
        write_page(lines)
    print("\n".join(lines))
    return 0


def write_page(lines: list[str]) -> None:
    pub = ["| method (published, invisible robot) | success | collision | time |",
           "|---|---|---|---|"] + [f"| {m} | {s:.2f} | {c:.2f} | {t:.2f} s |"
                                   for m, s, c, t in PUBLISHED]
    text = PAGE.read_text() if PAGE.exists() else ""
    head = text.split("<!-- generated -->")[0] if "<!-- generated -->" in text else text
    PAGE.write_text(head + "<!-- generated -->\n\n## Published (CrowdNav test set)\n\n"
                    + "\n".join(pub) + "\n\n## Measured here\n\n`python tools/bench_crowdnav.py`"
                    f" at commit {_commit()} (2-core machine):\n\n" + "\n".join(lines) + "\n")


def _commit() -> str:
    """The commit measured, so the page says which code its numbers belong to."""
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip() or "unknown"


if __name__ == "__main__":
    sys.exit(main())
