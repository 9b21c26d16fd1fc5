"""Frames per second of drawing plus H.264 encoding for a 1000-body world at 1280x720.

    python tools/bench_render.py [--bodies 1000] [--frames 300] [--no-trails]

Draws recorded-looking states of a 1000-agent ring (moving, with trails and cone lines)
and streams them to the encoder exactly as a run does; prints draw-only, encode-only and
draw+encode frames per second.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from apfcc2d.render.frame import FrameDrawer, FrameState
from apfcc2d.render.video import VideoWriter
from apfcc2d.world import build


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bodies", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--no-trails", action="store_true")
    a = ap.parse_args()
    n_obs = a.bodies // 10
    n = a.bodies - n_obs
    doc = {"name": "render_bench", "seed": 0, "bounds": {"min": [-100, -60], "max": [100, 60]},
           "generate": [{"type": "circle", "n": n, "radius": 55, "agent": {"radius": 0.15}},
                        {"type": "crowd", "n": n_obs, "radius": [0.3, 0.8], "clear": 0.2}]}
    w = build(doc)
    drawer = FrameDrawer(w, 1280, 720)
    rng = np.random.default_rng(0)
    start = np.array([ag.start for ag in w.agents] + [o.position for o in w.obstacles])
    vel = rng.normal(0, 1, start.shape)
    L = 240  # 8 s of trail at 30 frames/s
    states, trails = [], []
    for k in range(a.frames):
        pos = start + vel * 0.03 * k
        states.append(FrameState(k / 30, pos, vel, np.zeros(n, bool), vel[:n],
                                 0, np.arange(0, n, 4), pos[0:n:4] + 1, pos[0:n:4] - 1))
        if not a.no_trails:
            back = np.arange(max(0, k - L), k + 1)
            trails.append(start[None, :n] + vel[None, :n] * 0.03 * back[:, None, None])
        else:
            trails.append(None)
    t0 = time.perf_counter()
    imgs = [drawer.draw(s, tr, True, True) for s, tr in zip(states, trails, strict=True)]
    draw = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        vw = VideoWriter(Path(d) / "v.mp4", 1280, 720, 30)
        t0 = time.perf_counter()
        for img in imgs:
            vw.write(img)
        vw.close()
        enc = time.perf_counter() - t0
        vw = VideoWriter(Path(d) / "w.mp4", 1280, 720, 30)
        t0 = time.perf_counter()
        for s, tr in zip(states, trails, strict=True):
            vw.write(drawer.draw(s, tr, True, True))
        vw.close()
        both = time.perf_counter() - t0
    f = a.frames
    print(f"{a.bodies} bodies, 1280x720, {f} frames, trails {'off' if a.no_trails else 'on'}")
    print(f"draw only       {f / draw:7.1f} frames/s")
    print(f"encode only     {f / enc:7.1f} frames/s")
    print(f"draw + encode   {f / both:7.1f} frames/s (target >= 30)")


if __name__ == "__main__":
    main()
