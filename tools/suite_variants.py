"""The scenario suite under robot variants (issue 14): every world as written (holonomic,
exact), with every agent a unicycle (max turn rate 2 rad/s), and under ``--sensing noisy``.

    python tools/suite_variants.py [worlds/*.json] [-j 2] [--write]

A unicycle run *passes* when it has zero contacts, holds the world's own ``expect`` block
(what the suite's tests ask of the world as written: arrival, legs, times), and, where the
holonomic run arrives, ends within 1.5x its time (the time the last agent arrived). A
world made not to arrive (a trap, agents looping between targets) is judged on its
``expect`` alone: counting it as a failure of the unicycle said nothing of the unicycle.
``--write`` (all worlds) keeps the results as the record ``variants`` and writes its
block of docs/benchmarks.md (``tools/records.py``).
"""

from __future__ import annotations

import argparse
import glob
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from apfcc2d.apps.sweep.execute import one_thread

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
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
    m = run(w, None, video=False, trajectory=False, plots=False).metrics
    s = m["summary"]
    return path, variant, {"arrived": s["arrived"], "agents": s["agents_total"],
                           "contacts": s["contacts"], "time": s["time_all_arrived"],
                           "success": s["success"], "expect": m["expect"]["ok"]}


def _t(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def section(rec: dict) -> str:
    """The table and its summary line, from a record's results alone."""
    res = {(w, v): r for w, v, r in rec["results"]}
    head = ["world", "holonomic", "unicycle", "ratio", "unicycle pass", "noisy"]
    rows, passed = [], 0
    for w in rec["worlds"]:
        h, u, n = res[w, "holonomic"], res[w, "unicycle"], res[w, "noisy"]
        ratio = (u["time"] / h["time"]) if u.get("time") and h.get("time") else None
        ok = unicycle_pass(h, u, ratio)
        passed += ok
        rows.append([w, _cell(h), _cell(u), "-" if ratio is None else f"{ratio:.2f}",
                     "yes" if ok else "no", _cell(n)])
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    out = ["| " + " | ".join(h.ljust(widths[k]) for k, h in enumerate(head)) + " |",
           "|" + "|".join("-" * (wd + 2) for wd in widths) + "|"]
    out += ["| " + " | ".join(str(c).ljust(widths[k]) for k, c in enumerate(r)) + " |"
            for r in rows]
    noisy_c = sum(res[w, "noisy"].get("contacts", 0) for w in rec["worlds"])
    out += ["", f"unicycle (2 rad/s): {passed}/{len(rec['worlds'])} worlds pass (0 contacts, "
            "the world's expect block, <= 1.5x holonomic time where it arrives); noisy "
            f"sensing: {noisy_c} contacts in all"]
    return "\n".join(out)


def unicycle_pass(h: dict, u: dict, ratio: float | None) -> bool:
    """No contact, the world's ``expect`` held, and within 1.5x the holonomic time where
    the holonomic run arrives (``success``: every agent arrived)."""
    if "refused" in u or u["contacts"] or not u.get("expect", u.get("success")):
        return False
    if not h.get("success"):
        return True
    return bool(u.get("success") and ratio is not None and ratio <= 1.5)


def _cell(r: dict) -> str:
    if "refused" in r:
        return "refused"
    return f"{r['arrived']}/{r['agents']}, {r['contacts']} c, {_t(r['time'])} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*")
    ap.add_argument("-j", "--jobs", type=int, default=1)
    ap.add_argument("--write", action="store_true", help="record the results (all worlds) "
                    "and write their block of docs/benchmarks.md")
    args = ap.parse_args(argv)
    if args.write and args.worlds:
        ap.error("--write records every world of worlds/")
    import records

    rec = records.start(f"python tools/suite_variants.py -j {args.jobs} --write")
    worlds = args.worlds or sorted(glob.glob(str(ROOT / "worlds" / "*.json")))
    jobs = [(w, v) for w in worlds for v in VARIANTS]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs, initializer=one_thread) as ex:
            out = list(ex.map(one, jobs))
    else:
        out = [one(job) for job in jobs]
    rec.update(worlds=[Path(w).stem for w in worlds],
               results=[[Path(w).stem, v, r] for w, v, r in out])
    print(section(rec))
    if args.write:
        records.write("variants", rec, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
