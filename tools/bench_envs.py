"""Env steps per second of apfcc2d/Nav-v0 (random actions, autoreset): one env,
gymnasium.vector.AsyncVectorEnv of it with 2 processes, and BatchNavEnv of K copies,
summed over copies, for CrowdNav's circle crossing, crossing.json and a 50-agent circle.

    python tools/bench_envs.py [--seconds 5] [--copies 256] [--write]

``--write`` puts the table in docs/envs.md (its Speed section), with the commit, numba's
thread count and the machine's load average while it ran. Numba runs one thread unless
NUMBA_NUM_THREADS says otherwise (set before numba loads): on 2 cores shared by a vector
env's processes, threads only wait for each other.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402

import apfcc2d.envs  # noqa: E402, F401  (registers apfcc2d/Nav-v0)
from apfcc2d.envs.batch import BatchNavEnv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "envs.md"
START, END = "<!-- bench_envs -->", "<!-- /bench_envs -->"
CIRCLE_50 = {
    "name": "circle_50", "dt": 0.05, "duration": 60, "seed": 0,
    "bounds": {"min": [-25, -25], "max": [25, 25]}, "control": "force",
    "generate": {"type": "circle", "n": 50, "radius": 18, "jitter": 0.05},
}
#: name -> (world, what it is, batched?)
WORLDS = {
    "crowdnav_circle": (str(ROOT / "worlds" / "crowdnav_circle.json"),
                        "robot + 5 ORCA humans", True),
    "crossing": (str(ROOT / "worlds" / "crossing.json"), "4 robots, 3 obstacles", True),
    "circle_50": (CIRCLE_50, "50 robots (generated)", False),
}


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


def bench_vector(env, seconds: float, warmup: int = 3) -> float:
    """Env steps per second of a vector env, summed over its envs (random actions drawn
    before the clock starts)."""
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(64)]
    for k in range(warmup):  # numba's first calls compile or load their cache
        env.step(acts[k])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(acts[steps % len(acts)])
        steps += 1
    rate = steps * env.num_envs / (time.perf_counter() - t0)
    env.close()
    return rate


def commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip() or "unknown"


def table(rows: list[tuple[str, str, int, float, float, float | None]], K: int) -> list[str]:
    out = [f"| world | bodies | single env | AsyncVectorEnv, 2 processes | BatchNavEnv, "
           f"{K} copies |", "|---|---|---|---|---|"]
    for name, what, m, single, vec, batch in rows:
        b = "-" if batch is None else f"{batch:,.0f} steps/s"
        out.append(f"| `{name}` ({what}) | {m} | {single:,.0f} steps/s | {vec:,.0f} steps/s "
                   f"| {b} |")
    return out


def write_page(lines: list[str], note: str) -> None:
    text = PAGE.read_text(encoding="utf-8")
    head, rest = text.split(START)
    tail = rest.split(END)[1]
    block = f"{START}\n{note}\n\n" + "\n".join(lines) + f"\n{END}"
    PAGE.write_text(head + block + tail, encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="per measurement")
    ap.add_argument("--copies", type=int, default=256, help="BatchNavEnv's num_envs")
    ap.add_argument("--write", action="store_true", help="write docs/envs.md's table")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = []
    print(f"{'world':<16} {'bodies':>6} {'single':>10} {'async x2':>10} "
          f"{'batch x' + str(a.copies):>12}  (env steps/s)", flush=True)
    for name, (w, what, batched) in WORLDS.items():
        env = make(w)()
        env.reset()
        m = env.unwrapped.simulation.m
        single = bench_single(w, a.seconds)
        # spawn, not fork: pyrvo's OpenMP runtime cannot be forked once it has run
        vec = bench_vector(gym.vector.AsyncVectorEnv([make(w)] * 2, context="spawn"),
                           a.seconds)
        batch = (bench_vector(BatchNavEnv(w, num_envs=a.copies), a.seconds) if batched
                 else None)
        rows.append((name, what, m, single, vec, batch))
        b = "-" if batch is None else f"{batch:.0f}"
        print(f"{name:<16} {m:>6} {single:>10.0f} {vec:>10.0f} {b:>12}", flush=True)
    load = max(load0, os.getloadavg()[0])
    note = (f"`python tools/bench_envs.py --seconds {a.seconds:g} --copies {a.copies}` at "
            f"commit {commit()} (random actions, autoreset; 2-core machine, numba threads "
            f"{os.environ['NUMBA_NUM_THREADS']}, load average {load:.1f} while it ran):")
    lines = table(rows, a.copies)
    print(note)
    print("\n".join(lines))
    if a.write:
        write_page(lines, note)


if __name__ == "__main__":
    main()
