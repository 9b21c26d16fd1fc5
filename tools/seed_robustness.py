"""How robust are the default planner parameters? Re-run the worlds that draw random
numbers (jittered rings, the crowd, the junction) under other seeds and count the runs that
are not clean (an agent short of its goal, or any contact).

    python tools/seed_robustness.py [--seeds 12] [--worlds circle_32_jitter,crowd] [-j 2]
        [--sensing noisy] [--kinematics unicycle]

The seed also seeds the sensors' noise, so under ``--sensing noisy`` each seed is another
draw of the noise too.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from apfcc2d.apps.sweep.execute import one_thread
from apfcc2d.recording.runner import run
from apfcc2d.world import build

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = "circle_8_jitter,circle_16_jitter,circle_32_jitter,circle_32,crowd,junction"


def one(job: tuple[str, int, str | None, str | None]) -> tuple[str, int, int, int, int]:
    from apfcc2d.world.robot import with_kinematics, with_sensing

    name, seed, sensing, kinematics = job
    doc = json.loads((ROOT / "worlds" / f"{name}.json").read_text())
    doc["seed"] = seed
    w = build(doc)
    if sensing:
        w = with_sensing(w, sensing)
    if kinematics:
        w = with_kinematics(w, kinematics)
    s = run(w, None, video=False, trajectory=False, plots=False).metrics["summary"]
    return name, seed, s["arrived"], s["agents_total"], s["contacts"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--worlds", default=DEFAULT)
    ap.add_argument("-j", type=int, default=2)
    ap.add_argument("--sensing", default=None, help="a sensing preset (as run --sensing)")
    ap.add_argument("--kinematics", default=None, help="as run --kinematics (its defaults)")
    a = ap.parse_args()
    jobs = [(w, s, a.sensing, a.kinematics) for w in a.worlds.split(",") for s in range(a.seeds)]
    with ProcessPoolExecutor(a.j, initializer=one_thread) as ex:
        res = list(ex.map(one, jobs))
    bad = [r for r in res if r[2] < r[3] or r[4] > 0]
    for name in a.worlds.split(","):
        mine = [r for r in res if r[0] == name]
        fails = [f"seed {r[1]}: {r[2]}/{r[3]} arrived, {r[4]} contacts" for r in mine
                 if r[2] < r[3] or r[4] > 0]
        print(f"{name:18s} {len(mine) - len(fails):3d}/{len(mine)} clean  " + "; ".join(fails))
    print(f"total: {len(res) - len(bad)}/{len(res)} runs clean")


if __name__ == "__main__":
    main()
