"""The scenario suite under robot variants (issue 14): every world as written (holonomic,
exact), with every agent a unicycle (max turn rate 2 rad/s), and under ``--sensing noisy``.

    python tools/suite_variants.py [worlds/*.json] [-j 2] [--markdown]

A unicycle run *passes* when every agent arrives with zero contacts within 1.5x the
holonomic run's time (time the last agent arrived).
"""

from __future__ import annotations

import argparse
import glob
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from apfcc2d.apps.sweep.execute import one_thread

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("holonomic", "unicycle", "noisy")


def one(job: tuple[str, str]) -> tuple[str, str, dict]:
    from apfcc2d.recording.runner import run
    from apfcc2d.sim.simulation import check_runnable
    from apfcc2d.world import WorldError, load
    from apfcc2d.world.robot import with_kinematics, with_sensing

    path, variant = job
    w = load(path)
    try:
        if variant == "unicycle":
            w = with_kinematics(w, "unicycle", max_angular_speed=2.0)
        elif variant == "noisy":
            w = with_sensing(w, "noisy")
        check_runnable(w)
    except WorldError as e:
        return path, variant, {"refused": str(e)}
    s = run(w, None, video=False, trajectory=False, plots=False).metrics["summary"]
    return path, variant, {"arrived": s["arrived"], "agents": s["agents_total"],
                           "contacts": s["contacts"], "time": s["time_all_arrived"],
                           "success": s["success"]}


def _t(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*")
    ap.add_argument("-j", "--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    worlds = args.worlds or sorted(glob.glob(str(ROOT / "worlds" / "*.json")))
    jobs = [(w, v) for w in worlds for v in VARIANTS]
    res: dict[tuple[str, str], dict] = {}
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs, initializer=one_thread) as ex:
            for path, v, r in ex.map(one, jobs):
                res[path, v] = r
    else:
        for job in jobs:
            path, v, r = one(job)
            res[path, v] = r
    head = ["world", "holonomic", "unicycle", "ratio", "unicycle pass", "noisy"]
    rows = []
    passed = 0
    for w in worlds:
        h, u, n = res[w, "holonomic"], res[w, "unicycle"], res[w, "noisy"]

        def cell(r):
            if "refused" in r:
                return "refused"
            return f"{r['arrived']}/{r['agents']}, {r['contacts']} c, {_t(r['time'])} s"

        ratio = (u["time"] / h["time"]) if u.get("time") and h.get("time") else None
        ok = bool(u.get("success") and u["contacts"] == 0 and ratio is not None
                  and ratio <= 1.5)
        passed += ok
        rows.append([Path(w).stem, cell(h), cell(u), "-" if ratio is None else f"{ratio:.2f}",
                     "yes" if ok else "no", cell(n)])
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    line = "| " + " | ".join(h.ljust(widths[k]) for k, h in enumerate(head)) + " |"
    print(line)
    print("|" + "|".join("-" * (wd + 2) for wd in widths) + "|")
    for r in rows:
        print("| " + " | ".join(str(c).ljust(widths[k]) for k, c in enumerate(r)) + " |")
    noisy_c = sum(res[w, "noisy"].get("contacts", 0) for w in worlds)
    print(f"\nunicycle (2 rad/s): {passed}/{len(worlds)} worlds pass (all arrive, 0 contacts, "
          f"<= 1.5x holonomic time); noisy sensing: {noisy_c} contacts in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
