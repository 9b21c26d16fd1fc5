"""``partner_side``: a side convention among partners (both keep right)."""

import numpy as np
import pytest

from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.escape.common import predict
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build

P = {k: v.default for k, v in APFCC_PARAMS.items()}


def _meeting(side: float, offset: float) -> tuple[float, int]:
    """Two agents met head-on, b's line ``offset`` m to a's right (so the geometry alone
    favours a's passing on the left): a's lateral position when they are level (> 0: on
    the left of its line) and the contacts."""
    doc = {"name": "meet", "dt": 0.1, "duration": 20, "control": "velocity",
           "planner": {"type": "apfcc", "partner_side": side},
           "agents": [{"id": "a", "start": [0, 0], "goal": [12, 0], "radius": 0.3},
                      {"id": "b", "start": [12, -offset], "goal": [0, -offset],
                       "radius": 0.3}]}
    sim = Simulation(build(doc))
    for _ in range(200):
        s = sim.observe()
        if s.pos[0, 0] >= s.pos[1, 0]:  # level with each other
            return float(s.pos[0, 1]), s.contacts
        sim.advance(s)
    raise AssertionError("they never met")


def test_oncoming_partners_both_pass_on_the_right():
    """Without the convention a takes the geometry's side, the left; with it both keep
    right (a below its line, b, mirrored, above its own), without contact."""
    left, _ = _meeting(0.0, 0.4)
    right, contacts = _meeting(P["partner_side"], 0.4)
    assert P["partner_side"] > 0
    assert left > 0.0
    assert right < -0.4 and contacts == 0


def _pair(d, va, vb, side=0.3):
    q = np.array([[0.0, 0.0], d])
    v = np.array([va, vb])
    inp = PlannerInput(q=q, v=v, goal=np.array([[20.0, 0.0], [-20.0, 0.0]]),
                       radius=np.full(2, 0.3), max_speed=np.ones(2), body_q=q, body_v=v,
                       body_r=np.full(2, 0.3), pair_i=np.array([0, 1]),
                       pair_j=np.array([1, 0]), self_body=np.arange(2), dt=0.1)
    p = P | {"partner_side": side}
    return predict(inp, inp.pair_i, inp.pair_j, q[[1, 0]] - q, p, v)


def test_the_lean_is_the_same_relative_motion_for_both_and_fades():
    """Head-on 6 m apart (3 s from the discs): each one's offset leans by 0.3 m/s to the
    left of its line of sight, opposite vectors, so both predict one relative motion;
    across the line of sight (a crossing, cos 0) or 0.5 s from contact it is smaller,
    and a pair moving apart gets none."""
    base = _pair([6.0, 0.0], [1.0, 0.0], [-1.0, 0.0], side=0.0).offset
    lean = _pair([6.0, 0.0], [1.0, 0.0], [-1.0, 0.0]).offset - base
    assert lean.ravel() == pytest.approx([0.0, 0.3, 0.0, -0.3])
    near = _pair([1.7, 0.0], [1.0, 0.0], [-1.0, 0.0])
    near_base = _pair([1.7, 0.0], [1.0, 0.0], [-1.0, 0.0], side=0.0)
    assert near.offset[0, 1] - near_base.offset[0, 1] == pytest.approx(0.3 * 0.5 / 2.0)
    cross = _pair([3.0, 3.0], [1.0, 0.0], [0.0, -1.0])
    cross_base = _pair([3.0, 3.0], [1.0, 0.0], [0.0, -1.0], side=0.0)
    tilt = np.abs(cross.offset - cross_base.offset).max()
    assert 0.0 < tilt < 0.3
    apart = _pair([6.0, 0.0], [-1.0, 0.0], [1.0, 0.0])
    assert apart.offset.ravel() == pytest.approx(_pair([6.0, 0.0], [-1.0, 0.0], [1.0, 0.0],
                                                       side=0.0).offset.ravel())
