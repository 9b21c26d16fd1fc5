"""The smallest gap between a pedestrian and a wall in every shipped world that has both
(metrics.json's ``pedestrian_wall_gap``; negative would be a pedestrian inside a wall),
as a markdown table for the README.

    python tools/pedestrian_walls.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from apfcc2d import load, run
from apfcc2d.sim import Simulation

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    print("| world | pedestrians | smallest pedestrian-wall gap (m) |")
    print("|---|---|---|")
    for path in sorted((ROOT / "worlds").glob("*.json")):
        world = load(path)
        if Simulation(world).pedestrian_wall_gap is None:
            continue
        with tempfile.TemporaryDirectory() as d:
            res = run(world, Path(d) / "r", video=False, trajectory=False, plots=False)
        peds = sum(o.behavior is not None for o in world.obstacles)
        gap = res.metrics["pedestrian_wall_gap"]
        print(f"| `{path.stem}` | {peds} | {gap:.2f} |")


if __name__ == "__main__":
    main()
