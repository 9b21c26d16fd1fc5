"""Train PPO (stable-baselines3) to drive one agent of a small world, then print its
success rate beside APF-CC's (PlannerPolicy) on the same evaluation seeds.

Not run in CI. Needs stable-baselines3 (and torch):

    pip install ".[rl]" stable-baselines3
    python examples/train_ppo.py [--world worlds/head_on.json] [--agent east]
                                 [--steps 100000] [--episodes 20]

The default world is a small generated one: one learner crossing a 12 x 12 box through
four bouncing obstacles, a new crowd every episode (reset re-runs the generator with a
new seed). The action Box is the world's own units (max_speed under velocity control), so
the policy outputs are rescaled from [-1, 1].
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import apfcc2d.envs as E

SMALL = {
    "name": "ppo_small", "dt": 0.1, "duration": 20, "seed": 0, "control": "velocity",
    "bounds": {"min": [-6, -6], "max": [6, 6]},
    "agents": [{"id": "me", "start": [-4.5, 0], "goal": [4.5, 0], "max_speed": 1.5}],
    "generate": {"type": "crowd", "n": 4, "radius": [0.4, 0.6], "speed": [0.3, 0.6],
                 "clear": 1.5},
}


def make_env(world, agent, time_cost):
    env = E.NavEnv(world, agent=agent, k=4, time_cost=time_cost)
    return gym.wrappers.RescaleAction(env, -1.0, 1.0)


def evaluate(env, act, seeds) -> tuple[float, float, float]:
    """(success rate, collision rate, mean time to goal of the successes)."""
    ok, hit, times = 0, 0, []
    for s in seeds:
        obs, _ = env.reset(seed=int(s))
        while True:
            obs, _, term, trunc, info = env.step(act(obs))
            if term or trunc:
                break
        m = info["metrics"]
        ok += m["status"] == "arrived"
        hit += m["contacts"] > 0
        if m["time_to_goal"] is not None:
            times.append(m["time_to_goal"])
    n = len(seeds)
    return ok / n, hit / n, float(np.mean(times)) if times else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default=None, help="a world file (default: a small crowd)")
    ap.add_argument("--agent", default="0")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--time-cost", type=float, default=-0.01)
    a = ap.parse_args()
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    world = a.world or SMALL
    agent = int(a.agent) if a.agent.isdigit() else a.agent
    venv = make_vec_env(lambda: make_env(world, agent, a.time_cost), n_envs=4, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=256, gamma=0.99, verbose=0,
                seed=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=a.steps)
    print(f"trained {a.steps} steps in {time.perf_counter() - t0:.0f} s")

    seeds = np.arange(1000, 1000 + a.episodes)  # crowds not seen in training
    ppo = evaluate(make_env(world, agent, a.time_cost),
                   lambda o: model.predict(o, deterministic=True)[0], seeds)
    # APF-CC on the env without rescaling: its raw command, clipped by the engine as in a run
    base = evaluate(E.NavEnv(world, agent=agent, k=4), E.PlannerPolicy("apfcc"), seeds)
    print(f"{'policy':<8} {'success':>8} {'collision':>10} {'time to goal':>13}")
    for name, (s, c, t) in (("PPO", ppo), ("APF-CC", base)):
        print(f"{name:<8} {s:>8.0%} {c:>10.0%} {t:>12.1f}s")


if __name__ == "__main__":
    main()
