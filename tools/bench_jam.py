"""Step cost in a packed crowd, where neighbour pairs dominate: 1000 agents of radius 1.5
packed 0.6 apart in a disc, each heading for the antipodal point, with and without
max_neighbors.

    python tools/bench_jam.py [--steps 30] [--profile] [--escape union|per_cone] [--no-numba]

``--escape per_cone`` measures the paper's cone law at its earlier defaults (eta 1, d_rep 10,
margin 0.5, sensing d_rep), for comparison with the union escape (the default).
``--no-numba`` scores the union's candidates with the numpy path even if numba is installed
(the same results, see ``planners/escape/numba_path.py``).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

import numpy as np

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build


def packed(n: int = 1000, spacing: float = 3.6, radius: float = 70.0) -> np.ndarray:
    pts = []
    for x in np.arange(-80, 80, spacing):
        for y in np.arange(-80, 80, spacing * 0.87):
            xx = x + (spacing / 2 if int(round(y / (spacing * 0.87))) % 2 else 0)
            if len(pts) < n and xx * xx + y * y < radius**2:
                pts.append((xx, y))
    return np.array(pts)


PER_CONE = {"escape": "per_cone", "eta": 1.0, "d_rep": 10.0, "margin": 0.5,
            "sensing_range": None}


def simulation(pts: np.ndarray, k: int | None, escape: str = "union") -> Simulation:
    planner = {"type": "apfcc", **(PER_CONE if escape == "per_cone" else {})}
    if k is not None:
        planner["max_neighbors"] = k
    doc = {"name": "jam", "dt": 0.1, "duration": 100, "control": "velocity", "planner": planner,
           "agents": [{"id": str(i), "start": p.tolist(), "goal": (-p).tolist(), "radius": 1.5,
                       "max_speed": 2.0, "goal_tolerance": 1.5} for i, p in enumerate(pts)]}
    return Simulation(build(doc))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--escape", choices=("union", "per_cone"), default="union")
    ap.add_argument("--no-numba", action="store_true", help="the union's numpy path")
    a = ap.parse_args()
    if a.no_numba:
        os.environ["APFCC2D_NUMBA"] = "0"  # read at the first union step
    pts = packed()
    for k in (None, 16, 10):
        sim = simulation(pts, k, a.escape)
        for _ in range(5):
            sim.advance(sim.observe())
        prof = cProfile.Profile() if a.profile else None
        if prof:
            prof.enable()
        t0 = time.perf_counter()
        for _ in range(a.steps):
            sim.advance(sim.observe())
        ms = (time.perf_counter() - t0) / a.steps * 1000
        if prof:
            prof.disable()
            pstats.Stats(prof).sort_stats("tottime").print_stats(6)
        print(f"{len(pts)} agents packed, max_neighbors {k}: {ms:.2f} ms/step")


if __name__ == "__main__":
    main()
