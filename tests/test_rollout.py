"""Issue 27: steered robots choose among trajectories their kinematics allow (``rollout_step``,
``planners/escape/rollout.py``), and a unicycle may ``reverse``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.escape import rollout as ro
from apfcc2d.planners.escape.common import candidates
from apfcc2d.sim import kinematics as km
from apfcc2d.world import build


def _limits(n: int = 1, **kin) -> km.Limits:
    w = build({"name": "t", "agents": [
        {"id": f"a{i}", "start": [3 * i, 0], "goal": [3 * i, 5], "max_acceleration": 0.348,
         "kinematics": {"type": "unicycle", "max_angular_speed": 0.24, **kin}}
        for i in range(n)]})
    return km.Limits.of(w, np.full(n, 1.0), np.full(n, 0.3))


def test_a_reversing_unicycle_backs_toward_a_command_behind_it():
    fwd, rev = _limits(), _limits(reverse=True)
    u = np.array([[-1.0, 0.1]])  # behind, a little to the left
    s, w = km.drive(u, np.zeros(1), np.zeros(1), 0.25, fwd)
    assert s[0] == 0.0 and w[0] == pytest.approx(0.24)  # forward only: turns to face it
    s, w = km.drive(u, np.zeros(1), np.zeros(1), 0.25, rev)
    assert s[0] == pytest.approx(-0.087)  # backwards, at its acceleration limit
    assert w[0] < 0  # its back turns toward u (clockwise, from heading 0)
    s, w = km.drive(u, np.zeros(1), np.full(1, -1.0), 0.25, rev)
    assert s[0] == pytest.approx(-1.0)  # and never past -max_speed


@pytest.mark.parametrize(("kin", "why"), [
    ({"type": "unicycle", "reverse": "yes"}, "kinematics.reverse: must be true or false"),
    ({"type": "bicycle", "reverse": True}, "kinematics: unknown key 'reverse'")])
def test_reverse_refusals_name_the_field(kin, why):
    from apfcc2d.world import WorldError

    with pytest.raises(WorldError, match=why):
        build({"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0],
                                        "kinematics": kin}]})


def test_the_command_drives_exactly_the_rollouts_first_step():
    """For every candidate realisation, the velocity commanded is mapped by the drive to the
    rollout's own first turn rate and speed, and the rollout's first displacement is the
    engine's chord for that step: the trajectory scored is the one the robot starts on."""
    rng = np.random.default_rng(3)
    n, dt = 6, 0.25
    lim = _limits(n, reverse=True)
    heading = rng.uniform(-math.pi, math.pi, n)
    speed = rng.uniform(-1.0, 1.0, n)
    st = lim.steering(heading, speed, np.zeros(n))
    v_apf = rng.normal(0, 1, (n, 2))

    class Inp:  # what ``candidates`` reads
        pass
    inp = Inp()
    inp.n, inp.max_speed = n, np.ones(n)
    inp.q, inp.goal = np.zeros((n, 2)), rng.normal(0, 5, (n, 2))
    cand = candidates(inp, v_apf, 16, 3)
    delta, s_t, ok = ro.realisations(st, cand)
    w1, s_eff, e = ro.first_step(st, delta, s_t, dt)
    t = ro.sample_times(dt, 8.0, 0.5)
    D, _, s = ro.rollout(st, delta, s_eff, t)
    K = delta.shape[1]
    for k in range(K):  # the drive is called per realisation here, not in the planner
        u = ro.command(st, w1[:, k], s_eff[:, k], e[:, k])
        u = u * np.minimum(1.0, 1.0 / np.hypot(u[:, 0], u[:, 1]))[:, None]  # engine's clip
        sd, wd = km.drive(u, heading, speed, dt, lim)
        okk = ok[:, k]
        np.testing.assert_allclose(wd[okk], w1[okk, k], atol=1e-9)
        np.testing.assert_allclose(sd[okk], s[okk, k, 1], atol=1e-6)
        chord = km.chord_velocity(sd, heading, wd, dt) * dt
        np.testing.assert_allclose(chord[okk], D[okk, k, 1], atol=1e-6)
    assert t[1] == dt and t[-1] >= 8.0


def test_rollout_step_is_declared():
    p = get_planner("apfcc").params["rollout_step"]
    assert p.default is None and "trajectory" in p.doc  # opt-in: main's runs unchanged


def _pp_case(seed: int, rollout_step: float | None):
    """CrowdNav++'s test case (20 blind ORCA humans who take new goals) with its unicycle."""
    import dataclasses

    from apfcc2d.recording.runner import run

    w = build({"name": "pp", "dt": 0.25, "duration": 49, "seed": seed, "control": "velocity",
               "generate": {"type": "crowdnav", "scenario": "circle_crossing", "humans": 20,
                            "protocol": "crowdnav_pp", "robot": {
                                "kinematics": {"type": "unicycle", "max_angular_speed": 0.24},
                                "max_acceleration": 0.348, "goal_tolerance": 0.6}}})
    a = w.agents[0]
    a = dataclasses.replace(a, planner=dataclasses.replace(
        a.planner, params={**a.planner.params, "rollout_step": rollout_step}))
    w = dataclasses.replace(w, agents=[a, *w.agents[1:]])
    return run(w, None, video=False, trajectory=False, plots=False).metrics["summary"]


def test_the_unicycle_the_straight_lines_let_be_hit_arrives_by_rollouts():
    """CrowdNav++'s case 16: scored as straight velocities, the sluggish unicycle is walked
    into; scored along the trajectories it can drive, it arrives untouched."""
    old, new = _pp_case(16, None), _pp_case(16, 0.5)
    assert old["contacts"] > 0 and not old["success"]
    assert new["contacts"] == 0 and new["success"]
