"""Why ``auto`` keeps numpy in a world (issue 23): what ``fastpath``'s early choice sees.

    python tools/fastpath_choice.py worlds/crowd.json [worlds/warehouse.json ...]

Steps each world in a process of its own (``fastpath`` keeps its account per process;
``auto``; numba's load is not timed here) and prints, at some steps, what the early
choice weighs: the steps left as the simulation estimates them against those the run
really had, the call sites' recent numpy CPU time a step, and the saving they predict
(``SAVED`` x recent x steps left) against what loading numba early asks (``EARLY`` x
``LOAD_S``). A prediction short of the ask keeps numpy.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from apfcc2d import fastpath as fp
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import load

AT = (5, 10, 20, 40, 80, 160, 240, 320, 400)


def weighed(path: str) -> tuple[list[tuple], bool]:
    """(step, estimated steps left, recent numpy s a step) each step, and whether numba
    was loaded by the end."""
    sim, log = Simulation(load(path)), []
    while True:
        step = sim.observe()
        recent = sum(at[3] for at in fp._sites.values()
                     if fp._clock["step"] - at[1] >= fp.MIN_STEPS)
        log.append((sim.k, fp._clock["left"], recent))
        if sim.done or sim.k >= sim.world.steps:
            return log, fp.loaded()
        sim.advance(step)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="+")
    args = ap.parse_args(argv)
    if len(args.worlds) > 1:
        for path in args.worlds:
            subprocess.run([sys.executable, __file__, path], check=True)
        return 0
    ask = fp.EARLY * fp.LOAD_S
    for path in args.worlds:
        log, loaded = weighed(path)
        print(f"{path}: {len(log)} steps, numba loaded: {'yes' if loaded else 'no'}")
        for k, left, recent in (log[k] for k in AT if k < len(log)):
            pred = fp.SAVED * recent * (left or 0)
            print(f"  step {k}: steps left {left} (really {len(log) - k}), recent "
                  f"{recent * 1e3:.3f} ms, predicted saving {pred:.3f} s (asks {ask:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
