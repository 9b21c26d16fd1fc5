"""Env steps per second of apfcc2d/Nav-v0: crossing.json and a 50-agent circle world, one
env and gymnasium.vector.AsyncVectorEnv with 2 processes (random actions, autoreset).

    PYTHONPATH=. python tools/bench_envs.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym

import apfcc2d.envs  # noqa: F401  (registers apfcc2d/Nav-v0)

ROOT = Path(__file__).resolve().parents[1]
CIRCLE_50 = {
    "name": "circle_50", "dt": 0.05, "duration": 60, "seed": 0,
    "bounds": {"min": [-25, -25], "max": [25, 25]}, "control": "force",
    "generate": {"type": "circle", "n": 50, "radius": 18, "jitter": 0.05},
}
WORLDS = {"crossing": str(ROOT / "worlds" / "crossing.json"), "circle_50": CIRCLE_50}


def make(world):
    return lambda: gym.make("apfcc2d/Nav-v0", world=world, agent=0)


def bench_single(world, seconds: float) -> float:
    env = make(world)()
    env.reset(seed=0)
    env.action_space.seed(0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        steps += 1
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_async(world, seconds: float, n: int = 2) -> float:
    env = gym.vector.AsyncVectorEnv([make(world)] * n)
    env.reset(seed=0)
    env.action_space.seed(0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(env.action_space.sample())
        steps += n
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    print(f"{'world':<10} {'bodies':>6} {'single env':>12} {'async x2':>12}  (env steps/s)")
    for name, w in WORLDS.items():
        env = make(w)()
        env.reset()
        m = env.unwrapped.simulation.m
        single = bench_single(w, a.seconds)
        vec = bench_async(w, a.seconds)
        print(f"{name:<10} {m:>6} {single:>12.0f} {vec:>12.0f}")


if __name__ == "__main__":
    main()
