"""Issue 27: a steered robot's candidate is safe only if an escape stays open after it
(``backup``, ``planners/escape/backup.py``)."""

from __future__ import annotations

import math

import numpy as np

from apfcc2d.planners import get_planner
from apfcc2d.planners.escape import backup as bk
from apfcc2d.planners.escape import rollout as ro
from apfcc2d.sim import kinematics as km
from apfcc2d.world import build


def _steering(speed: float, reverse: bool = False):
    w = build({"name": "t", "agents": [
        {"id": "a", "start": [0, 0], "goal": [0, 9], "max_acceleration": 0.348,
         "kinematics": {"type": "unicycle", "max_angular_speed": 0.24, "reverse": reverse}}]})
    lim = km.Limits.of(w, np.ones(1), np.full(1, 0.3))
    return lim.steering(np.full(1, math.pi / 2), np.full(1, speed), np.zeros(1))


def _survival(st, s_eff, body_y: float, vb=(0.0, 0.0), commit: float = 1.0):
    delta = np.zeros_like(s_eff)
    return bk.survival(st, delta, s_eff, ro.rollout, 0.25, np.array([[0.0, body_y]]),
                       np.array([vb]), np.array([0.65]), np.zeros(1, np.intp), commit, 4.0,
                       0.0)[0]


def test_full_speed_at_a_body_beyond_the_stopping_distance_leaves_no_escape():
    """At 1 m/s and 0.348 m/s^2 the robot needs 1.44 m to stop. A body 2.6 m ahead (its
    disc from 1.95 m): a second more at full speed leaves no way out (nor does turning at
    0.24 rad/s), braking now does; driving on hits it within the check."""
    full, brake = _survival(_steering(1.0), np.array([[1.0, 0.0]]), 2.6)
    assert math.isinf(brake)
    assert 1.0 < full < 5.0


def test_far_bodies_leave_every_candidate_safe():
    surv = _survival(_steering(1.0), np.array([[1.0, 0.0, 0.5]]), 12.0)
    assert np.isinf(surv).all()


def test_only_a_robot_that_may_reverse_backs_away_from_a_body_walking_at_it():
    """At rest, a person 3 m ahead walking at it at 0.5 m/s: standing or driving ahead
    collides; backing away at 0.348 m/s^2 keeps ahead of it for the check's 5 s only
    if the robot may reverse."""
    for rev in (False, True):
        st = _steering(0.0, reverse=rev)
        surv = _survival(st, np.array([[0.0]]), 3.0, vb=(0.0, -0.5))
        assert math.isinf(surv[0]) == rev
    d, s = bk.manoeuvres(_steering(0.0))
    assert (s >= 0).all() and d.shape == (1, 9)
    d, s = bk.manoeuvres(_steering(0.0, reverse=True))
    assert (s < 0).sum() == 3


def test_backup_is_declared_and_off_by_default():
    params = get_planner("apfcc").params
    assert params["backup"].default is None  # opt-in: main's runs unchanged
    for k in ("backup_horizon", "backup_margin", "backup_growth"):
        assert params[k].default is not None and params[k].doc
