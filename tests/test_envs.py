"""apfcc2d.envs: the Gymnasium env, the PettingZoo parallel env, PlannerPolicy."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from conftest import WORLDS  # noqa: E402

import apfcc2d.envs as E  # noqa: E402
from apfcc2d.recording.runner import run  # noqa: E402
from apfcc2d.runfiles.trajectory import as_recorded  # noqa: E402
from apfcc2d.world import build, load  # noqa: E402

CROSSING = str(WORLDS / "crossing.json")
HEAD_ON = str(WORLDS / "head_on.json")

GENERATED = {
    "name": "gen", "dt": 0.05, "duration": 20, "seed": 3,
    "bounds": {"min": [-10, -10], "max": [10, 10]}, "control": "velocity",
    "generate": [{"type": "circle", "n": 4, "radius": 6, "jitter": 0.2},
                 {"type": "crowd", "n": 6, "radius": [0.3, 0.6], "speed": [0.2, 0.5],
                  "clear": 1.5}],
}


def drive(env, policy, seed=None):
    obs, info = env.reset(seed=seed)
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        if term or trunc:
            return info


@pytest.mark.parametrize("world,agent", [(CROSSING, "r1"), (HEAD_ON, "east"),
                                         (GENERATED, 0)])
def test_check_env(world, agent):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("apfcc2d/Nav-v0", world=world, agent=agent, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Box is not [-1, 1]: the world's own units
        check_env(env.unwrapped, skip_render_check=False)


def test_make_by_module_path():
    env = gym.make("apfcc2d.envs:apfcc2d/Nav-v0", world=HEAD_ON, agent="west")
    assert env.observation_space.shape == (E.obs_size(8),)
    lim = load(HEAD_ON).agents[1].max_force  # force control: [-max_force, max_force]^2
    assert env.action_space.low.tolist() == [-lim, -lim]
    assert env.action_space.high.tolist() == [lim, lim]


def test_parallel_api():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(E.parallel_env(world=HEAD_ON), num_cycles=100)
    parallel_api_test(E.parallel_env(world=GENERATED), num_cycles=50)


def _reference(world):
    return run(load(world), out_dir=None, video=False, trajectory=False,
               plots=False).metrics["summary"]


def test_policy_reproduces_run_bit_for_bit():
    """layout="bodies": the planner's own numbers, so the run is reproduced exactly."""
    env = E.NavEnv(CROSSING, agent="r1", layout="bodies", episode_end="world")
    pol = E.PlannerPolicy("apfcc")
    obs, info = env.reset()
    while True:
        a = pol(obs)
        assert np.array_equal(a, info["planner_action"])
        obs, r, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert info["ended_by"] == "all_arrived"
    assert info["summary"] == _reference(CROSSING)
    assert info["metrics"]["status"] == "arrived" and info["metrics"]["contacts"] == 0


def test_policy_reproduces_run_default_layout():
    """layout="nearest": the same run up to rounding (sums in another order)."""
    ref = _reference(CROSSING)
    env = E.NavEnv(CROSSING, agent="r1")
    info = drive(env, E.PlannerPolicy("apfcc"))
    assert info["ended_by"] == "arrived"
    got, want = info["metrics"], ref["agents"][0]
    assert got["status"] == "arrived" and got["contacts"] == 0
    for key in ("time_to_goal", "path_length", "E", "E_accel", "E_turn"):
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-12), key
    # the episode ended at r1's arrival; the run went on until all had arrived
    assert got["min_clearance"] >= want["min_clearance"] - 1e-9


def test_reward_and_end():
    env = E.NavEnv(HEAD_ON, agent="east", time_cost=-0.01)
    obs, _ = env.reset()
    total, steps = 0.0, 0
    pol = E.PlannerPolicy("apfcc")
    while True:
        obs, r, term, trunc, info = env.step(pol(obs))
        total += r
        steps += 1
        if term or trunc:
            break
    assert term and info["ended_by"] == "arrived"
    assert total == pytest.approx(1.0 - 0.01 * 0.05 * (steps - 1) + 0.0, abs=0.05)
    # drive into a standing obstacle: a collision ends the episode with -0.25
    doc = {"name": "bump", "dt": 0.05, "duration": 10, "control": "velocity",
           "agents": [{"id": "a", "start": [-5, 0], "goal": [5, 0]}],
           "obstacles": [{"id": "o", "position": [0, 0], "radius": 1.0}]}
    env = E.NavEnv(doc, agent="a")
    env.reset()
    for _ in range(400):
        obs, r, term, trunc, info = env.step(np.array([2.0, 0.0]))
        if term or trunc:
            break
    assert term and info["ended_by"] == "collision" and r == -0.25
    assert info["metrics"]["contacts"] >= 1


def test_reset_deterministic():
    env = E.NavEnv(GENERATED, agent=0)
    a, _ = env.reset(seed=5)
    env.step(env.action_space.sample())
    b, _ = env.reset(seed=5)
    assert np.array_equal(a, b)
    first, _ = env.reset()  # seed None: the next one from np_random, deterministic too
    env2 = E.NavEnv(GENERATED, agent=0)
    env2.reset(seed=5)
    again, _ = env2.reset()
    assert np.array_equal(first, again)


def test_new_seed_new_crowd():
    env = E.NavEnv(GENERATED, agent=0)
    env.reset()
    assert env.world_seed == 3  # the world's own seed the first time
    p3 = env.simulation.bodies.start.copy()
    env.reset(seed=4)
    p4 = env.simulation.bodies.start.copy()
    assert p3.shape == p4.shape and not np.array_equal(p3, p4)
    doc = dict(GENERATED, seed=4)
    assert np.array_equal(p4[:4], np.array([a.start for a in build(doc).agents]))


def test_render_is_the_video_frame():
    from apfcc2d.render.frame import FrameDrawer, FrameState

    env = E.NavEnv(CROSSING, agent="r1", render_mode="rgb_array")
    env.reset()
    env.step(np.zeros(2))
    frame = env.render()
    w, s = load(CROSSING), env.unwrapped._ep.step_
    drawer = FrameDrawer(w, w.render.width + w.render.width % 2,
                         w.render.height + w.render.height % 2, "")
    bgr = drawer.draw(FrameState.of(s), None, w.render.show_cones, w.render.show_forces)
    assert frame.dtype == np.uint8 and np.array_equal(frame, bgr[..., ::-1])
    # the video's frame shows headings too (the env's frame once dropped them)
    assert s.heading is not None and np.array_equal(FrameState.of(s).heading,
                                                    as_recorded(s.heading, "heading"))


def test_observation_layout():
    env = E.NavEnv(CROSSING, agent="r1", k=3)
    obs, _ = env.reset()
    names = E.field_names(3)
    o = dict(zip(names, obs, strict=True))
    assert (o["goal_dx"], o["goal_dy"]) == (24.0, 0.0)
    assert o["radius"] == 0.5 and o["bounded"] == 1.0 and o["force_control"] == 1.0
    assert o["wall_xmin"] == 3.0 and o["wall_xmax"] == 27.0
    gaps = [o[f"slot{s}.gap"] for s in range(3)]
    assert gaps == sorted(gaps) and all(o[f"slot{s}.present"] == 1 for s in range(3))
    # padding: k larger than the other bodies (6)
    env = E.NavEnv(CROSSING, agent="r1", k=10)
    obs, _ = env.reset()
    o = dict(zip(E.field_names(10), obs, strict=True))
    assert [o[f"slot{s}.present"] for s in range(10)] == [1] * 6 + [0] * 4
    assert sum(o[f"slot{s}.is_obstacle"] for s in range(10)) == 3


def test_parallel_policy_matches_run():
    env = E.parallel_env(world=HEAD_ON, layout="bodies")
    pol = E.PlannerPolicy("apfcc")
    obs, _ = env.reset()
    metrics = {}
    while env.agents:
        obs, r, te, tr, infos = env.step({a: pol(obs[a]) for a in env.agents})
        metrics.update({a: i["metrics"] for a, i in infos.items() if "metrics" in i})
    ref = _reference(HEAD_ON)
    assert [metrics[a["id"]]["time_to_goal"] for a in ref["agents"]] == \
        [a["time_to_goal"] for a in ref["agents"]]
