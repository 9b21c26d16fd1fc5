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


def _crossing(step: float | None) -> dict:
    """A sluggish unicycle (CrowdNav++'s: 0.24 rad/s, 0.348 m/s^2) at speed on its line, and
    a faster blind walker converging from ahead on its left: braking, as a straight line
    promises, takes 3 s that the robot does not have."""
    return build({"name": "t", "dt": 0.25, "duration": 30, "control": "velocity",
                  "agents": [{"id": "robot", "start": [-8, 0], "goal": [14, 0], "heading": 0.0,
                              "max_acceleration": 0.348,
                              "kinematics": {"type": "unicycle", "max_angular_speed": 0.24},
                              "planner": {"type": "apfcc", "rollout_step": step}}],
                  "obstacles": [{"id": "walker", "position": [11.5, 11.0], "radius": 0.4,
                                 "velocity": [-0.7, -1.1]}]})


def test_rollout_step_is_declared():
    p = get_planner("apfcc").params["rollout_step"]
    assert p.default == 0.5 and "trajectory" in p.doc
