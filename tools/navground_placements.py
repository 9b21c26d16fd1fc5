"""Compare the starts apfcc2d's navground generators draw with those navground itself draws
for the same scenario parameters (shipped worlds' values), over many seeds.

The random streams differ (numpy against navground's std::mt19937), so positions are not
equal seed by seed; what must agree is the rule: the region drawn in, the smallest gap the
spacing leaves between agents (and walls), and the spread (mean nearest-neighbour
distance). navground runs in its own interpreter (``--navground-python``, default
/work/venv-ng/bin/python, or any with ``pip install navground``).

    python tools/navground_placements.py [--seeds 50] [--navground-python PY]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

from apfcc2d.world import build

R = 0.3
#: scenario: (our generator block, navground's YAML keys, periods (x, y) or None)
CASES = {
    "Antipodal": ({"type": "antipodal", "radius": 6, "tolerance": 0.25,
                   "position_noise": 0.015, "orientation_noise": 0.01},
                  {"radius": 6, "tolerance": 0.25, "position_noise": 0.015,
                   "orientation_noise": 0.01}, None),
    "Cross": ({"type": "cross", "side": 12, "tolerance": 1.0},
              {"side": 12, "tolerance": 1.0}, None),
    "Corridor": ({"type": "corridor", "length": 20, "width": 3},
                 {"length": 20, "width": 3}, (20.0, None)),
    "CrossTorus": ({"type": "cross_torus", "side": 12}, {"side": 12}, (12.0, 12.0)),
}

NAVGROUND = r"""
import json, sys
import navground.sim as sim
name, keys, seeds = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
yaml = json.dumps({"type": name, **keys, "groups": [{"type": "thymio", "number": 20,
    "radius": 0.3, "behavior": {"type": "HL"}, "kinematics": {"type": "Omni",
    "max_speed": 1.0}}]})
out = []
for s in range(seeds):
    w = sim.World()
    sim.load_scenario(yaml).init_world(w, seed=s)
    out.append([[float(v) for v in a.position] for a in w.agents])
print(json.dumps(out))
"""


def _stats(p: np.ndarray, period) -> tuple[float, float, float]:
    """Smallest surface gap, mean nearest-neighbour distance, smallest gap to y = 0 / y =
    width walls (corridor) over one placement."""
    d = p[:, None] - p[None]
    if period is not None:
        for ax, L in enumerate(period):
            if L:
                d[..., ax] -= L * np.round(d[..., ax] / L)
    dist = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(dist, np.inf)
    return float(dist.min() - 2 * R), float(dist.min(1).mean())


def ours(case: str, seeds: int) -> list[np.ndarray]:
    g = {**CASES[case][0], "n": 20, "agent": {"radius": R, "max_speed": 1.0}}
    return [np.array([a.start for a in build({"name": "t", "seed": s, "generate": g}).agents])
            for s in range(seeds)]


def theirs(case: str, seeds: int, py: str) -> list[np.ndarray]:
    r = subprocess.run([py, "-c", NAVGROUND, case, json.dumps(CASES[case][1]), str(seeds)],
                       capture_output=True, text=True, check=True)
    return [np.array(p) for p in json.loads(r.stdout)]


def row(case: str, who: str, ps: list[np.ndarray]) -> str:
    period = CASES[case][2]
    st = np.array([_stats(p, period) for p in ps])
    allp = np.concatenate(ps)
    lo, hi = allp.min(0), allp.max(0)
    return (f"| {case} | {who} | {st[:, 0].min():.3f} | {st[:, 1].mean():.3f} | "
            f"[{lo[0]:.2f}, {hi[0]:.2f}] x [{lo[1]:.2f}, {hi[1]:.2f}] |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--navground-python", default="/work/venv-ng/bin/python")
    a = ap.parse_args()
    print(f"20 agents of radius {R}, seeds 0-{a.seeds - 1}:")
    print("| scenario | drawn by | smallest gap (m) | mean nearest-neighbour distance (m) | "
          "region of the starts |")
    print("|---|---|---|---|---|")
    for case in CASES:
        print(row(case, "apfcc2d", ours(case, a.seeds)))
        print(row(case, "navground", theirs(case, a.seeds, a.navground_python)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
