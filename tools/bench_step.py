"""Per-step cost of small worlds, measured so that a busy machine moves it little: the
Python calls a step makes (cProfile's count, exact: the same code makes the same calls)
and the CPU seconds of the step loop alone (``time.process_time``, the least of
``--repeat`` runs in this one process, after a warm-up run), with the path each call site
took (numba loaded or not; where ``auto`` chose it, at which step and after how much of
numpy's CPU time at that site).

    python tools/bench_step.py [--worlds trap,office,path/to/world.json] [--repeat 3]
        [--numba auto|0|1]

Start-up, loading and writing files are not counted: ``tools/bench_paid.py`` measures
the whole command as a user runs it. Compare two checkouts by these columns, not wall time.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SMALL = 16  # agents: the small worlds of issue 23's target 2


def small_worlds() -> list[str]:
    """The shipped worlds with at most ``SMALL`` agents (sorted)."""
    from apfcc2d.world import load

    names = []
    for path in sorted((ROOT / "worlds").glob("*.json")):
        if len(load(path).agents) <= SMALL:
            names.append(path.stem)
    return names


def one_run(world) -> int:
    """Run ``world`` (no recorders, the step loop and its metrics); its steps."""
    from apfcc2d import fastpath
    from apfcc2d.recording.runner import loop
    from apfcc2d.sim.simulation import Simulation

    fastpath._spent["s"] = 0.0  # each run as a fresh process starts it: nothing spent yet
    fastpath._sites.clear()
    fastpath._paid.clear()
    fastpath._chosen.clear()
    fastpath._clock.update(step=0, first=None, left=None)
    sim = Simulation(world)
    loop(sim, [])
    return sim.k + 1


def measure(name: str, repeat: int) -> dict:
    """Steps, Python calls per step and the least CPU ms per step of one world (a shipped
    world's name or a file's path), and where numba was chosen."""
    from apfcc2d import fastpath
    from apfcc2d.world import load

    world = load(Path(name) if name.endswith(".json") else ROOT / "worlds" / f"{name}.json")
    steps = one_run(world)  # warm: caches, first imports
    best, chosen = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        one_run(world)
        best = min(best, time.process_time() - t0)
        chosen = chosen if chosen is not None else fastpath.chosen()
    prof = cProfile.Profile()
    prof.enable()
    one_run(world)
    prof.disable()
    calls = pstats.Stats(prof).total_calls
    return {"world": name, "steps": steps, "calls": calls / steps, "ms": 1e3 * best / steps,
            "numba": "numba" in sys.modules, "chosen": chosen or {}}


def row(r: dict) -> str:
    """A world's row of the table."""
    chosen = "; ".join(f"{site or 'union escape'} at step {k} after {s:.3f} s"
                       for site, (k, s) in sorted(r["chosen"].items())) or "-"
    return (f"| `{r['world']}` | {r['steps']} | {r['calls']:.0f} | {r['ms']:.3f} | "
            f"{'yes' if r['numba'] else 'no'} | {chosen} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", help="comma-separated names (default: every small world)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numba", choices=("auto", "0", "1"), default=None,
                    help="APFCC2D_NUMBA for this process (default: as set)")
    a = ap.parse_args()
    if a.numba is not None:
        os.environ["APFCC2D_NUMBA"] = a.numba
    sys.path.insert(0, str(ROOT))
    names = a.worlds.split(",") if a.worlds else small_worlds()
    import apfcc2d

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores, "
          f"{Path(apfcc2d.__file__).parent}")
    if len(names) > 1:
        print("| world | steps | Python calls / step | CPU ms / step | numba loaded | numba "
              "chosen (auto: step, numpy CPU s at that site) |")
        print("|---|---|---|---|---|---|")
    if len(names) == 1:
        print(row(measure(names[0], a.repeat)), flush=True)
        return
    for name in names:  # each its own process: fastpath's clock and numba start afresh
        r = subprocess.run([sys.executable, __file__, "--worlds", name, "--repeat",
                            str(a.repeat)], capture_output=True, text=True, check=True)
        print(r.stdout.splitlines()[-1], flush=True)


if __name__ == "__main__":
    main()
