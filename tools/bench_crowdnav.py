"""CrowdNav's test set through apfcc2d's own engine, beside the published rows.

    python tools/bench_crowdnav.py              # everything: writes docs/crowdnav.md
    python tools/bench_crowdnav.py --quick      # 100 cases per row (a look, not the table)
    python tools/bench_crowdnav.py --protocol crowdnav_pp [--cases 250]   # CrowdNav++'s test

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
sys.path.insert(0, str(ROOT / "tools"))
import records  # noqa: E402

WORLD = ROOT / "worlds" / "crowdnav_circle.json"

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


# CrowdNav++ (Liu et al., ICRA 2023; Shuijing725/CrowdNav_Prediction_AttnGraph): its test set,
# the randomised setting (crowd_nav/configs/config.py), 500 episodes of which its evaluation
# (rl/evaluation.py, a vector env that resets twice per episode) runs cases 0, 2, ..., 498
# twice: the collision episodes k and k + 250 of its ORCA log are the same (0/250, 3/253, ...)
PP_PUBLISHED = [  # (method, success, collision, time, path length, ITR %, SD, source)
    ("ORCA (paper; its log)", 0.69, 0.29, 14.77, 17.67, 19.61, 0.38,
     "trained_models/ORCA_no_rand/test/test_00000.pt.log"),
    ("CrowdNav++ (paper, as issue 27 quotes it)", 0.92, 0.07, 15.42, None, None, None,
     "Liu et al. 2023"),
    ("GST_predictor_rand (its released model, log)", 0.88, 0.12, 14.14, 20.08, 8.35, 0.41,
     "trained_models/GST_predictor_rand/test/test_41665.pt.log")]
# CrowdNav++'s unicycle (crowd_sim_var_num.py and srnn.py's clip_action): per 0.25 s step the
# heading turns by at most 0.06 rad and the speed changes by -0.1 .. +0.087 m/s; a goal is
# reached within 0.6 m; and its robot may reverse (v down to -v_pref): ``kinematics.reverse``.
PP_UNICYCLE = ("apfcc, CrowdNav++'s unicycle (0.24 rad/s, 0.35 m/s^2, goal 0.6 m; reverses, "
               "as its robot may)")
PP_UNICYCLE_ROBOT = {"robot": {"kinematics": {"type": "unicycle", "max_angular_speed": 0.24,
                                              "reverse": True},
                               "max_acceleration": 0.348, "goal_tolerance": 0.6}}
# the same robot with the trajectory scoring of steered robots (opt-in parameters of apfcc:
# ``rollout_step`` and the escape check ``backup``, apfcc2d/planners/escape/backup.py)
PP_UNICYCLE_BACKUP = ("apfcc with rollout_step 0.5, backup 1.5 (opt-in), the same unicycle")
PP_BACKUP = ["--planners", "apfcc", "--set", "planner.rollout_step=0.5", "--set",
             "planner.backup=1.5"]
PP_ORCA = ["--planners", "orca", "--set", "planner.neighbor_dist=5.7", "--set",
           "planner.time_horizon=5", "--set", "planner.time_horizon_obst=5", "--set",
           "planner.max_neighbors=20", "--set", "planner.safety_margin=0.16", "--set",
           "planner.body_radius=0.46"]


PP_ROBOTS = [("apfcc (default)", ["--planners", "apfcc"], {}),
             ("ORCA robot", PP_ORCA, {"sensor_range": None}),
             (PP_UNICYCLE, ["--planners", "apfcc"], PP_UNICYCLE_ROBOT),
             (PP_UNICYCLE_BACKUP, PP_BACKUP, PP_UNICYCLE_ROBOT)]


def world_variant(changes: dict, folder: Path, extra: dict | None = None) -> Path:
    doc = json.loads(WORLD.read_text())
    doc["generate"] = {**doc["generate"], **changes}
    doc.update(extra or {})
    doc.pop("expect", None)
    path = folder / f"crowdnav_{abs(hash(json.dumps([changes, extra], sort_keys=True)))}.json"
    path.write_text(json.dumps(doc))
    return path


def sweep(world: Path, seeds: str, robot: list[str], out: Path, jobs: int = 2) -> dict:
    cmd = [sys.executable, "-m", "apfcc2d", "sweep", str(world), "--seeds", seeds, *robot,
           "-o", str(out), "--quiet", "-j", str(jobs)]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    with open(out / "summary.csv", newline="") as f:
        row = next(csv.DictReader(f))
    with open(out / "results.csv", newline="") as f:
        paths = [float(r["total_path_length"]) for r in csv.DictReader(f) if not r["error"]]
    return {**row, "path": sum(paths) / len(paths) if paths else None,
            "wall": time.perf_counter() - t0}


def pp_main(cases: int, jobs: int, write: bool, distinct: int = 0) -> int:
    """CrowdNav++'s test (``--protocol crowdnav_pp``): its published episodes' cases (and
    ``distinct`` cases 0, 1, ...) for the default planner and our ORCA robot (CrowdNav++'s
    ORCA, crowd_nav/policy/orca.py: every radius + 0.01 + safety_space 0.15 in its RVO2
    simulator, the robot's 0.46 and, since that simulator is made once in its test's first
    step, most humans' 0.3 + 0.16 whatever their radius (body_radius); horizons 5 s, 20
    neighbours; it sees the humans within its 5 m sensor range, here neighbor_dist 5.7 m
    centre to centre, since the orca planner reads true states only)."""
    sets = [(f"its episodes' cases 0, 2, ..., {2 * cases - 2}",
             ",".join(str(2 * k) for k in range(cases)))]
    if distinct:
        sets.append((f"distinct cases 0-{distinct - 1}", f"0-{distinct - 1}"))
    cmd = f"python tools/bench_crowdnav.py --protocol crowdnav_pp --cases {cases}" + (
        f" --distinct {distinct}" if distinct else "")
    rec = {**records.start(cmd), "cases": cases, "distinct": distinct, "rows": []}
    with tempfile.TemporaryDirectory() as d:
        base = {"protocol": "crowdnav_pp", "humans": 20, "scenario": "circle_crossing"}
        for label, seeds in sets:
            for robot, opts, changes in PP_ROBOTS:
                if robot in (PP_UNICYCLE, PP_UNICYCLE_BACKUP) and not label.startswith(
                        "its episodes"):
                    continue  # the unicycle on the published episodes' cases only
                world = world_variant({**base, **changes}, Path(d), {"duration": 49})
                r = sweep(world, seeds, opts, Path(d) / f"pp_{len(rec['rows'])}", jobs)
                rec["rows"].append({"label": label, "robot": robot, "summary": r})
                print(" | ".join([label, robot, pp_cells(r)]), flush=True)
    print(pp_section(rec))
    if write:
        records.write("crowdnav_pp", rec, pp_section)
    return 0


def _f(row: dict, key: str) -> float | None:
    v = row.get(key)
    return None if v in (None, "") else float(v)


def pp_cells(r: dict) -> str:
    def fmt(x, spec):
        return "-" if x is None else format(x, spec)
    t = _f(r, "crowdnav_success_time_mean")
    itr, sd = _f(r, "intrusion_time_ratio"), _f(r, "social_distance")
    return " | ".join([fmt(_f(r, "crowdnav_success_rate"), ".3f"),
                       fmt(_f(r, "crowdnav_collision_rate"), ".3f"),
                       fmt(_f(r, "crowdnav_timeout_rate"), ".3f"),
                       "-" if t is None else f"{t:.2f} s", fmt(r["path"], ".2f"),
                       "-" if itr is None else f"{100 * itr:.2f}%", fmt(sd, ".2f"),
                       f"{_f(r, 'success_rate'):.3f} / {_f(r, 'collision_rate'):.3f}",
                       f"{r['wall']:.0f} s"])


def pp_section(rec: dict) -> str:
    """docs/crowdnav.md's CrowdNav++ block: the published rows, then the record's."""
    head = ("| cases | robot | success | collision | timeout | time | path length | ITR | SD | "
            "pymunk contacts: success / collision | wall |")
    out = ["## CrowdNav++'s test (20 humans, randomised, new goals, 5 m sensor range)", "",
           "Published (Liu et al., ICRA 2023, and the logs in its repository):", "",
           "| method | success | collision | time | path length | ITR | SD | source |",
           "|---|---|---|---|---|---|---|---|"]
    for m, s_, c, t, pl, itr, sd, src in PP_PUBLISHED:
        out.append(f"| {m} | {s_:.2f} | {c:.2f} | {t:.2f} s | "
                   f"{'-' if pl is None else f'{pl:.2f}'} | "
                   f"{'-' if itr is None else f'{itr:.2f}%'} | "
                   f"{'-' if sd is None else f'{sd:.2f}'} | {src} |")
    which = "all" if rec["cases"] == 250 else f"the first {rec['cases']} of the"
    out += ["", f"Measured here (cases 0, 2, ...: {which} 250 distinct cases of its published "
            "episodes; success / collision / timeout / time by CrowdNav's swept rule, path "
            "length over all runs up to arrival or the end, ITR and SD as "
            "docs/social-metrics.md; wall: the sweep's, on a machine that may have been "
            "busy):", "", head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    out += [f"| {r['label']} | {r['robot']} | {pp_cells(r['summary'])} |" for r in rec["rows"]]
    return "\n".join(out)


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
    ap.add_argument("--protocol", choices=["crowdnav", "crowdnav_pp"], default="crowdnav",
                    help="crowdnav_pp: CrowdNav++'s test instead (its own table and page part)")
    ap.add_argument("--cases", type=int, default=250,
                    help="crowdnav_pp: how many of its published episodes' distinct cases "
                    "(0, 2, ...; 250 is all of them)")
    ap.add_argument("--distinct", type=int, default=0,
                    help="crowdnav_pp: also this many distinct cases 0, 1, ... (e.g. 500)")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="sweep workers")
    ap.add_argument("--no-page", action="store_true", help="print only")
    ap.add_argument("--extra-robot", action="append", default=[],
                    help="NAME=sweep options for one more robot row, e.g. "
                    "'unicycle=--planners apfcc --set kinematics=...'")
    a = ap.parse_args()
    if a.protocol == "crowdnav_pp":
        if not 1 <= a.cases <= 250:
            ap.error("--cases: from 1 to 250 (its published episodes are 250 distinct cases)")
        if not 0 <= a.distinct <= 500:
            ap.error("--distinct: from 0 to 500 (its test set is cases 0-499)")
        return pp_main(a.cases, a.jobs, not a.no_page, a.distinct)
    robots = dict(ROBOTS)
    for spec in a.extra_robot:
        name, _, opts = spec.partition("=")
        robots[name] = opts.split()
    rec = {**records.start("python tools/bench_crowdnav.py"), "rows": []}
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
                r = sweep(world, seeds, opts, Path(d) / f"s{n}_{len(rec['rows'])}", a.jobs)
                rec["rows"].append({"label": label, "robot": robot, "summary": r})
                print(" | ".join([label, robot, cell(r, "crowdnav_"), cell(r, "")]),
                      flush=True)
    print(section(rec))
    if not (a.quick or a.no_page or a.extra_robot):
        records.write("crowdnav", rec, section, {"crowdnav_readme": readme_section})
    return 0


def section(rec: dict) -> str:
    """docs/crowdnav.md's block: the published rows, then every measured row."""
    pub = ["| method (published, invisible robot) | success | collision | time |",
           "|---|---|---|---|"] + [f"| {m} | {s:.2f} | {c:.2f} | {t:.2f} s |"
                                   for m, s, c, t in PUBLISHED]
    return "\n".join(["## Published (CrowdNav test set)", "", *pub, "", "## Measured here",
                      "", *table([(r["label"], r["robot"], r["summary"])
                                  for r in rec["rows"]])])


# README rows: (its robot cell, the docs row's set label's start, robot)
README_ROWS = [
    ("`apfcc` (default parameters)", "circle crossing", "apfcc (default)"),
    ("`apfcc`, unicycle (2 rad/s)", "unicycle robot", "apfcc (default)"),
    ("`apfcc`, noisy robot (noise 0.05 m, estimated velocities, latency 0.25 s = one "
     "CrowdNav step, not the `--sensing noisy` preset's 0.1 s; fov 240)", "noisy robot",
     "apfcc (default)"),
    ("`apf`", "circle crossing", "apf"),
    ("ORCA robot (the check: published {orca})", "circle crossing", "ORCA robot"),
]


def _row(rec: dict, label: str, robot: str) -> dict:
    (r,) = [r["summary"] for r in rec["rows"]
            if r["label"].startswith(label) and r["robot"] == robot]
    return r


def readme_section(rec: dict) -> str:
    """The README's CrowdNav block, drawn from the same record as docs/crowdnav.md's:
    the test set's rows, the published learned ones, and the hold-out crowds in a line."""
    pub = {m: (s, c, t) for m, s, c, t in PUBLISHED}
    orca = " / ".join([f"{pub['ORCA'][0]:.2f}", f"{pub['ORCA'][1]:.2f}",
                       f"{pub['ORCA'][2]:.2f} s"])
    out = ["| robot | success | collision | timeout | time of successes |",
           "|---|---|---|---|---|"]
    for name, label, robot in README_ROWS:
        cells = cell(_row(rec, label, robot), "crowdnav_").split(" / ")
        out.append(f"| {name.format(orca=orca)} | " + " | ".join(cells) + " |")
    (s1, c1, t1), (s2, c2, t2) = pub["SARL"], pub["LM-SARL"]
    out.append(f"| published SARL / LM-SARL (learned) | {s1:.2f} / {s2:.2f} | {c1:.2f} / "
               f"{c2:.2f} | - | {t1:.2f} / {t2:.2f} s |")
    test = _row(rec, "circle crossing", "apfcc (default)")
    same = "the same" if cell(test, "") == cell(test, "crowdnav_") else "another"
    held = [(r["label"].removeprefix("hold-out: "), r["summary"]) for r in rec["rows"]
            if r["label"].startswith("hold-out") and r["robot"] == "apfcc (default)"]
    parts = [f"{name} " + " / ".join(cell(r, "crowdnav_").split(" / ")[:3])
             for name, r in held]
    return "\n".join([*out, "", f"(CrowdNav's collision rule; pymunk's contacts give {same} "
                       "`apfcc` row.) Held-out crowds, not used to choose the defaults "
                       "(success / collision / timeout): " + "; ".join(parts) + "."])


#: the blocks this tool writes (tools/records.py), each from its record
SECTIONS = {"crowdnav": section, "crowdnav_readme": readme_section, "crowdnav_pp": pp_section}


if __name__ == "__main__":
    sys.exit(main())
