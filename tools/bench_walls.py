"""Speed of a walled world: 200 wall segments (polylines) and 50 agents, no video.

    python tools/bench_walls.py [--steps 400] [--walls 200] [--agents 50]

Prints steps per second of the step loop (sense -> plan -> act, metrics included) and the
share of the (agent, capsule) search in it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build


def walled_world(walls: int, agents: int, seed: int = 0) -> dict:
    """Walls of 3 m on a jittered grid, agents crossing between them (starts and goals
    kept 1.5 m from every wall)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(walls)))
    span = side * 6.0
    obstacles = []
    for k in range(walls):
        cx, cy = (k % side + 0.5) * 6.0 - span / 2, (k // side + 0.5) * 6.0 - span / 2
        ang = rng.uniform(0, np.pi)
        d = 1.5 * np.array([np.cos(ang), np.sin(ang)])
        obstacles.append({"id": f"w{k}", "shape": "polyline", "radius": 0.1,
                          "points": [[cx - d[0], cy - d[1]], [cx + d[0], cy + d[1]]]})
    segs = np.array([o["points"] for o in obstacles])

    def clear(p):
        a, b = segs[:, 0], segs[:, 1]
        t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a),
                    0, 1)
        return np.hypot(*(p - a - t[:, None] * (b - a)).T).min() > 1.5

    pts: list[np.ndarray] = []
    while len(pts) < 2 * agents:
        p = rng.uniform(-span / 2 + 1, span / 2 - 1, 2)
        if clear(p) and all(np.hypot(*(p - q)) > 1.5 for q in pts):
            pts.append(p)
    ags = [{"id": f"a{i}", "start": pts[2 * i].tolist(), "goal": pts[2 * i + 1].tolist()}
           for i in range(agents)]
    return {"name": "bench_walls", "duration": 1e4, "control": "velocity",
            "bounds": {"min": [-span / 2, -span / 2], "max": [span / 2, span / 2]},
            "agents": ags, "obstacles": obstacles, "stop_when_arrived": False}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--walls", type=int, default=200)
    ap.add_argument("--agents", type=int, default=50)
    args = ap.parse_args()
    sim = Simulation(build(walled_world(args.walls, args.agents)))
    for _ in range(20):  # warm up
        sim.advance(sim.observe())
    search = sim.cap_search.pairs
    spent = [0.0]

    def timed(*a):
        t = time.perf_counter()
        out = search(*a)
        spent[0] += time.perf_counter() - t
        return out

    sim.cap_search.pairs = timed
    t0 = time.perf_counter()
    for _ in range(args.steps):
        sim.advance(sim.observe())
    dt = time.perf_counter() - t0
    print(f"{args.walls} wall segments, {args.agents} agents, substeps "
          f"{sim.world.substeps}: {args.steps / dt:.0f} steps/s "
          f"({1e3 * dt / args.steps:.2f} ms/step, capsule search "
          f"{100 * spent[0] / dt:.0f}%)")


if __name__ == "__main__":
    main()
