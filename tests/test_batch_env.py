"""BatchNavEnv: every copy of the batch is the NavEnv that SyncVectorEnv holds in its slot,
bit for bit, autoreset included; the ORCA kernel is pyrvo's step; fast worlds are built
worlds."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("pyrvo")

from apfcc2d.envs import NavEnv  # noqa: E402
from apfcc2d.envs.batch import BatchNavEnv, SeededWorlds  # noqa: E402
from apfcc2d.world import build  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _doc(name: str, duration: float) -> dict:
    doc = json.loads((ROOT / "worlds" / f"{name}.json").read_text())
    doc["duration"] = duration  # short episodes: autoreset happens within the test
    return doc


def _compare(doc: dict, K: int, steps: int, seed: int, **kw) -> int:
    """Step BatchNavEnv and SyncVectorEnv of NavEnv with the same actions; every array
    equal bit for bit. Returns the number of episodes that ended."""
    batch = BatchNavEnv(doc, num_envs=K, **kw)
    sync = gym.vector.SyncVectorEnv([lambda: NavEnv(doc, **kw)] * K)
    ob, ib = batch.reset(seed=seed)
    os_, is_ = sync.reset(seed=seed)
    assert np.array_equal(ob, os_)
    rng = np.random.default_rng(seed)
    lim = batch.single_action_space.high
    ended = 0
    for _ in range(steps):
        a = rng.uniform(-1.2, 1.2, (K, 2)) * lim
        b, s = batch.step(a), sync.step(a)
        for x, y in zip(b[:4], s[:4], strict=True):
            assert np.array_equal(x, y)
        ib, is_ = b[4], s[4]
        for key in ("t", "seed", "contacts", "planner_action", "collision", "ended_by"):
            if key in is_:
                mask = is_[f"_{key}"]
                assert np.array_equal(ib[f"_{key}"], mask), key
                assert np.array_equal(ib[key][mask], is_[key][mask]), key
            else:
                assert key not in ib or not ib[f"_{key}"].any(), key
        assert batch.observation_space.contains(b[0])
        ended += int((b[2] | b[3]).sum())
    sync.close()
    return ended


def test_crowdnav_copies_are_navenv_bit_for_bit():
    # ORCA pedestrians, velocity control, collisions and timeouts, autoreset
    assert _compare(_doc("crowdnav_circle", 3.0), K=3, steps=40, seed=7) >= 6


def test_crossing_copies_are_navenv_bit_for_bit():
    # force control, walls, scripted obstacles, planned agents, the "bodies" layout
    assert _compare(_doc("crossing", 1.5), K=2, steps=70, seed=3, layout="bodies") >= 2


def test_copies_in_a_second_space_are_navenv():
    # 34 copies: two pymunk spaces (32 layers each); copies 0, 32 and 33 replayed alone
    doc = _doc("crowdnav_circle", 2.0)
    K, steps = 34, 20
    batch = BatchNavEnv(doc, num_envs=K)
    assert len(batch.reset(seed=4)[0]) == K and len(batch.sim.shards) == 2
    acts = np.random.default_rng(0).uniform(-1, 1, (steps, K, 2))
    got = [batch.step(a)[:4] for a in acts]
    for c in (0, 32, 33):
        env = NavEnv(doc)
        env.reset(seed=4 + c)
        done = False
        for k in range(steps):
            if done:
                obs, r, term, trunc = env.reset()[0], 0.0, False, False
            else:
                obs, r, term, trunc, _ = env.step(acts[k, c])
            done = term or trunc
            o, rb, tb, trb = (x[c] for x in got[k])
            assert np.array_equal(obs, o) and r == rb and term == tb and trunc == trb


def test_episode_end_world_and_time_cost():
    assert _compare(_doc("crowdnav_circle", 3.0), K=2, steps=30, seed=1,
                    episode_end="world", time_cost=-0.01, terminate_on_collision=False) >= 2


def test_a_goal_reached_at_the_start_pays_every_episode():
    # no obstacles; the agent arrives in its first step: success paid in each new episode
    doc = {"name": "t", "dt": 0.1, "duration": 1.0,
           "agents": [{"id": "a", "start": [0, 0], "goal": [0.05, 0]}]}
    assert _compare(doc, K=2, steps=6, seed=0) >= 6


def test_next_step_autoreset():
    env = BatchNavEnv(_doc("crowdnav_circle", 1.0), num_envs=2)  # 4 steps an episode
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    first, info = env.reset(seed=0)
    for _ in range(4):
        _, r, term, trunc, info = env.step(np.zeros((2, 2)))
    assert (term | trunc).all() and info["_ended_by"].all()
    obs, r, term, trunc, info = env.step(np.ones((2, 2)))  # ignored: the copies reset
    assert not (term | trunc).any() and (r == 0).all() and (info["t"] == 0).all()
    assert not np.array_equal(info["seed"], [0, 1])  # new crowds, from each copy's generator


def test_gymnasium_vector_wrappers():
    from gymnasium.wrappers.vector import ClipAction, NormalizeObservation, RecordEpisodeStatistics

    base = BatchNavEnv(_doc("crowdnav_circle", 2.0), num_envs=4)  # 8 steps at most
    env = ClipAction(NormalizeObservation(RecordEpisodeStatistics(base)))
    obs, _ = env.reset(seed=0)
    lengths = []
    for _ in range(20):
        obs, _, _, _, info = env.step(np.full((4, 2), 3.0))
        if "episode" in info:
            lengths += info["episode"]["l"][info["_episode"]].tolist()
    assert obs.shape == env.observation_space.shape == (4, base.single_observation_space.shape[0])
    assert len(lengths) >= 8 and all(1 <= n <= 8 for n in lengths)


def test_numpy_ped_path_is_the_kernel(monkeypatch):
    doc = _doc("crowdnav_circle", 2.0)
    a, b = BatchNavEnv(doc, num_envs=3), BatchNavEnv(doc, num_envs=3)
    oa, _ = a.reset(seed=5)
    monkeypatch.setenv("APFCC2D_NUMBA", "0")  # pyrvo, one simulator per copy
    ob, _ = b.reset(seed=5)
    assert np.array_equal(oa, ob)
    assert a.sim.peds[0].orca.kernel is not None and b.sim.peds[0].orca.kernel is None
    for _ in range(12):
        act = np.full((3, 2), 0.3)
        assert np.array_equal(a.step(act)[0], b.step(act)[0])


def test_orca_kernel_is_pyrvo():
    pyrvo = pytest.importorskip("pyrvo")
    from apfcc2d.behaviors.orca_kernel import orca_velocities

    rng = np.random.default_rng(1)
    for _ in range(60):  # dense crowds: overlaps, infeasible programs (linearProgram3)
        A = int(rng.integers(2, 12))
        r = int(rng.integers(1, A + 1))
        pos, vel = rng.uniform(-2, 2, (A, 2)), rng.uniform(-1, 1, (A, 2))
        pref, rad = rng.uniform(-1.5, 1.5, (A, 2)), rng.uniform(0.2, 0.5, A)
        top = np.where(np.arange(A) < r, rng.uniform(0.5, 1.5, A), 1e6)
        mn, th = int(rng.integers(1, 12)), float(rng.uniform(1, 6))
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(0.25)
        sim.set_agent_defaults(10.0, mn, th, 5.0, 0.31, 1.0)
        for k in range(A):
            sim.add_agent(tuple(pos[k]))
            sim.set_agent_radius(k, float(rad[k]))
            sim.set_agent_max_speed(k, float(top[k]))
            sim.set_agent_velocity(k, tuple(vel[k]))
            sim.set_agent_pref_velocity(k, tuple(pref[k]))
        sim.do_step()
        want = np.array([sim.get_agent_velocity(k).to_tuple() for k in range(r)])
        got = orca_velocities(pos, vel, pref, rad, top, np.array([0, A]), r, 10.0, mn, th,
                              0.25)
        assert np.array_equal(got, want)


def test_fast_worlds_are_built_worlds():
    doc = json.loads((ROOT / "worlds" / "crowdnav_circle.json").read_text())
    worlds = SeededWorlds(doc)
    for seed in (1, 2, 99, 12345):
        d = dict(doc, seed=seed)
        assert worlds.get(seed) == build(d)


def test_refusals():
    poly = {"name": "p", "agents": [{"id": "a", "start": [0, 0], "goal": [4, 0]}],
            "obstacles": [{"id": "w", "shape": "polygon", "vertices": [[1, 1], [2, 1], [2, 2]]}]}
    with pytest.raises(ValueError, match="a batch cannot step polygons and polylines"):
        BatchNavEnv(poly, num_envs=2)
    late = dict(_doc("crowdnav_circle", 2.0), observed_velocity="last_step")
    with pytest.raises(ValueError, match="a batch cannot step observed_velocity 'last_step'"):
        BatchNavEnv(late, num_envs=2)
    env = BatchNavEnv(_doc("crowdnav_circle", 2.0), num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: must have shape \(2, 2\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="actions: must be finite"):
        env.step(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="num_envs: must be at least 1"):
        BatchNavEnv(_doc("crowdnav_circle", 2.0), num_envs=0)


def test_the_speed_table_is_the_tools():
    """docs/envs.md's speed numbers are the table tools/bench_envs.py --write last wrote
    (it names its commit, numba's threads and the load it ran under)."""
    page = (ROOT / "docs" / "envs.md").read_text()
    block = page.split("<!-- bench_envs -->")[1].split("<!-- /bench_envs -->")[0]
    assert "`python tools/bench_envs.py --seconds " in block and " at commit " in block
    assert "load average " in block
    rows = [line for line in block.splitlines() if line.startswith("| `")]
    assert [r.split("`")[1] for r in rows] == ["crowdnav_circle", "crossing", "circle_50"]
    for r in rows[:2]:
        assert r.rstrip(" |").endswith("steps/s")  # a batch number, not "-"
