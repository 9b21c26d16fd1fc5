"""How robust are the default planner parameters? Re-run the worlds that draw random
numbers (jittered rings, the crowd, the junction) under other seeds and count the runs that
are not clean (an agent short of its goal, or any contact).

    python tools/seed_robustness.py [--seeds 12] [--worlds circle_32_jitter,crowd] [-j 2]
        [--sensing noisy] [--kinematics unicycle] [--set KEY=VALUE ...] [--write]

``--write`` (with the default worlds and seeds) keeps the results as the record
``seeds_exact``, ``seeds_noisy`` or ``seeds_unicycle`` and writes its block of
docs/benchmarks.md (``tools/records.py``).

The seed also seeds the sensors' noise, so under ``--sensing noisy`` each seed is another
draw of the noise too. ``--set horizon=5`` (a JSON value) sets a planner parameter for
every agent whose planner has it, to try a default before changing it (never recorded).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from apfcc2d.apps.sweep.execute import one_thread
from apfcc2d.planners import get_planner
from apfcc2d.recording.runner import run
from apfcc2d.world import build

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
DEFAULT = "circle_8_jitter,circle_16_jitter,circle_32_jitter,circle_32,crowd,junction"


def one(job: tuple[str, int, str | None, str | None, dict]) -> tuple[str, int, int, int, int]:
    from apfcc2d.world.build import with_params
    from apfcc2d.world.robot import with_kinematics, with_sensing

    name, seed, sensing, kinematics, params = job
    doc = json.loads((ROOT / "worlds" / f"{name}.json").read_text())
    doc["seed"] = seed
    w = build(doc)
    if sensing:
        w = with_sensing(w, sensing)
    if kinematics:
        w = with_kinematics(w, kinematics)
    if params:
        w = with_params(w, **params)
    s = run(w, None, video=False, trajectory=False, plots=False).metrics["summary"]
    return name, seed, s["arrived"], s["agents_total"], s["contacts"]


def lines(rec: dict) -> list[str]:
    """Per world, the clean runs and each failure; then the total."""
    res, out = rec["runs"], []
    for name in rec["worlds"]:
        mine = [r for r in res if r[0] == name]
        fails = [f"seed {r[1]}: {r[2]}/{r[3]} arrived, {r[4]} contacts" for r in mine
                 if r[2] < r[3] or r[4] > 0]
        out.append(f"{name:18s} {len(mine) - len(fails):3d}/{len(mine)} clean  "
                   + "; ".join(fails))
    bad = [r for r in res if r[2] < r[3] or r[4] > 0]
    out.append(f"total: {len(res) - len(bad)}/{len(res)} runs clean")
    return out


def section(rec: dict) -> str:
    """The docs block of one record: its lines as a code block."""
    return "\n".join(["```", *(ln.rstrip() for ln in lines(rec)), "```"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--worlds", default=DEFAULT)
    ap.add_argument("-j", type=int, default=2)
    ap.add_argument("--sensing", default=None, help="a sensing preset (as run --sensing)")
    ap.add_argument("--kinematics", default=None, help="as run --kinematics (its defaults)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a planner parameter (JSON value), for a look (never written)")
    ap.add_argument("--write", action="store_true", help="record the results and write "
                    "their block of docs/benchmarks.md (default worlds and seeds only)")
    a = ap.parse_args()
    if a.write and (a.worlds != DEFAULT or a.seeds != 12 or (a.sensing and a.kinematics)
                    or a.set):
        ap.error("--write records the default worlds and 12 seeds at the default "
                 "parameters, one variant at a time")
    params = {}
    for kv in a.set:
        key, sep, val = kv.partition("=")
        if not sep or not key:
            ap.error(f"--set: {kv!r} is not like KEY=VALUE")
        if key not in get_planner("apfcc").params:
            ap.error(f"--set: {key} is not a parameter of apfcc")
        params[key] = json.loads(val)
    import records

    variant = ("noisy" if a.sensing == "noisy" else "unicycle" if a.kinematics == "unicycle"
               else "exact")
    flags = (f" --sensing {a.sensing}" if a.sensing else "") + (
        f" --kinematics {a.kinematics}" if a.kinematics else "")
    rec = records.start(f"python tools/seed_robustness.py{flags} --write")
    worlds = a.worlds.split(",")
    jobs = [(w, s, a.sensing, a.kinematics, params) for w in worlds for s in range(a.seeds)]
    with ProcessPoolExecutor(a.j, initializer=one_thread) as ex:
        res = [list(r) for r in ex.map(one, jobs)]
    rec.update(worlds=worlds, seeds=a.seeds, runs=res)
    print("\n".join(lines(rec)))
    if a.write:
        records.write(f"seeds_{variant}", rec, section)


if __name__ == "__main__":
    main()
