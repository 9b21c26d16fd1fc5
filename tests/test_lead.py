"""``lead`` and ``sweep``: the union escape also sees where people and turning shapes'
corners will be."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apfcc2d.planners.contract import Capsules, PlannerInput, get_planner
from apfcc2d.planners.escape.lead import lead_pairs
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build


def params(**kw) -> dict:
    p = {k: v.default for k, v in get_planner("apfcc").params.items()}
    return {**p, **kw}


def scene() -> PlannerInput:
    """Agent 0 at the origin; body 1 a walking person, 2 another agent (it plans), 3 a
    standing person."""
    q = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0], [-3.0, 0.0]])
    v = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
    return PlannerInput(q=q[:1], v=v[:1], goal=np.array([[5.0, 0.0]]),
                        radius=np.array([0.3]), max_speed=np.array([1.0]), body_q=q,
                        body_v=v, body_r=np.full(4, 0.3), pair_i=np.zeros(3, np.intp),
                        pair_j=np.arange(1, 4), self_body=np.array([0]), dt=0.1,
                        body_agent=np.array([True, False, True, False]))


def test_lead_discs_lie_on_a_walking_persons_path_ahead_only() -> None:
    inp = scene()
    d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
    out, i, j, dd = lead_pairs(inp, inp.pair_i, inp.pair_j, d, params(lead=1.0, lead_discs=4))
    new = j[j >= 4]
    assert len(new) == 4 and (i == 0).all()
    assert np.allclose(out.body_q[new], [[3.0 - s, 0.0] for s in (0.25, 0.5, 0.75, 1.0)])
    assert np.allclose(out.body_v[new], [-1.0, 0.0]) and np.allclose(out.body_r[new], 0.3)
    assert not out.body_agent[new].any()  # they do not plan: no reciprocal share
    assert np.isnan(out.body_horizon).all()  # a person's path ahead: the planner's horizon
    assert np.allclose(dd, out.body_q[j] - inp.q[i])
    same = lead_pairs(inp, inp.pair_i, inp.pair_j, d, params(lead=None))
    assert same[0] is inp and len(same[1]) == 3


def turning_bar(omega: float, velocity: float = 0.0) -> PlannerInput:
    """A 4 m bar about (0, 3) turning at omega (and moving along x), seen by an agent."""
    a, b = np.array([[-2.0, 3.0]]), np.array([[2.0, 3.0]])
    va = np.array([[velocity, -2.0 * omega]])  # omega x (a - c) + v
    vb = np.array([[velocity, 2.0 * omega]])
    caps = Capsules(a, b, np.array([0.1]), va, vb, np.array([True]), np.array([-1]),
                    np.array([0]), np.array([0]))
    inp = scene()
    return PlannerInput(**{**inp.__dict__, "caps": caps, "pair_i": inp.pair_i[:0],
                           "pair_j": inp.pair_j[:0]})


def test_sweep_turns_a_bars_corners_about_its_centre() -> None:
    inp = turning_bar(0.5)
    none = np.zeros(0, np.intp)
    out, i, j, _ = lead_pairs(inp, none, none, np.zeros((0, 2)),
                              params(sweep=2.0, sweep_discs=4))
    s = np.tile([0.5, 1.0, 1.5, 2.0], 2)
    q = out.body_q[j] + out.body_v[j] * s[:, None]  # where each disc is at its time s
    assert len(j) == 8 and np.allclose(out.body_r[j], 0.1)
    assert np.array_equal(out.body_horizon[j], s)  # each holds until its time s
    assert np.isnan(out.body_horizon[:4]).all()
    assert np.allclose(out.body_q[j][:4], [-2.0, 3.0]) and np.allclose(out.body_q[j][4:],
                                                                        [2.0, 3.0])
    assert np.allclose(np.hypot(q[:, 0], q[:, 1] - 3.0), 2.0)  # on the corners' circle
    # corner b = (2, 3) turned by omega s, s = 0.5 .. 2 s
    assert np.allclose(q[4:], [[2 * math.cos(0.5 * t), 3 + 2 * math.sin(0.5 * t)]
                               for t in s[4:]])
    # a bar that only moves adds nothing: its nearest point says everything
    assert len(lead_pairs(turning_bar(0.0, 1.0), none, none, np.zeros((0, 2)),
                          params())[1]) == 0


@pytest.mark.parametrize("sweep", [None, 2.0])
def test_a_fast_turning_box_that_also_moves(sweep) -> None:
    """A 3.7 m box turning at 0.94 rad/s while drifting: its corners sweep at 1.8 m/s,
    faster than the robot. Without ``sweep`` the robot, seeing only the nearest point,
    gets inside the sweep and is hit; with it, it keeps clear."""
    w = {"name": "spin", "dt": 0.05, "duration": 30,
         "bounds": {"min": [-12, -8], "max": [12, 8]},
         "planner": {"type": "apfcc", "sweep": sweep},
         "agents": [{"id": "robot", "start": [-9, -0.8], "goal": [9, 1.18], "radius": 0.3,
                     "max_speed": 1.0}],
         "obstacles": [{"id": "box", "shape": "polygon", "position": [1.01, 0.07],
                        "vertices": [[-1.85, -0.37], [1.85, -0.37], [1.85, 0.37],
                                     [-1.85, 0.37]], "angle": 2.195,
                        "angular_velocity": 0.944, "velocity": [-0.223, -0.087],
                        "bounce": True}]}
    sim = Simulation(build(w))
    touched = 0
    for _ in range(int(14 / w["dt"])):
        sim.advance(sim.observe())
        touched += int(sim.engine.contacts.sum())
    assert (touched == 0) == (sweep is not None)
