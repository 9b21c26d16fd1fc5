"""Lidar ray casting: the vectorised numpy ray-circle test (``apfcc2d.sim.sensors.lidar``) against
pymunk segment queries on the same space, on worlds/circle_32.json (32 agents, 36 beams).

    python tools/bench_lidar.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pymunk

from apfcc2d.sim.engine import Engine
from apfcc2d.sim.sensors.lidar import Lidar
from apfcc2d.world import load

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    w = load(ROOT / "worlds" / "circle_32.json")
    eng = Engine(w)
    pos, _ = eng.read()
    cfg = {"beams": 36, "fov": 360.0, "range": 10.0, "noise": 0.0}
    lid = Lidar(cfg, np.array([s.radius for s in eng._index]), eng.n, w.bounds, 0)
    heading = np.zeros(eng.m)
    reps = 50
    t0 = time.perf_counter()
    for _ in range(reps):
        a = lid.scan(pos, heading)
    t_np = (time.perf_counter() - t0) / reps
    ang = lid.angles(heading[: eng.n])
    own = list(eng._index)
    t0 = time.perf_counter()
    for _ in range(5):
        b = np.full_like(a, 10.0)
        for i in range(eng.n):
            flt = pymunk.ShapeFilter()
            p = tuple(pos[i])
            for k, th in enumerate(ang[i]):
                q = (p[0] + 10 * np.cos(th), p[1] + 10 * np.sin(th))
                hits = [h for h in eng.space.segment_query(p, q, 0.0, flt)
                        if h.shape is not own[i]]
                if hits:
                    b[i, k] = min(h.alpha for h in hits) * 10.0
    t_pm = (time.perf_counter() - t0) / 5
    print(f"numpy: {t_np * 1e3:.2f} ms per scan; pymunk segment queries: {t_pm * 1e3:.2f} ms; "
          f"largest difference {np.abs(a - b).max():.2e} m")


if __name__ == "__main__":
    main()
