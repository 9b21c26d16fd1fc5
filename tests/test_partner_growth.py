"""``partner_growth_fade``: a partner's disc grows only as far as its course is uncertain."""

import numpy as np
import pytest

from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.escape.common import partner_course, predict

P = {k: v.default for k, v in APFCC_PARAMS.items()}


def _pair(partner_v):
    """Agent 0 at the origin bound east at 1 m/s (its top speed); partner 1 at (4, 1.5)
    with velocity partner_v: going west, their present course passes 1.5 m apart, clear of
    the 0.7 m disc (radii 0.3 + margin 0.1) and of its growth until the closest
    approach."""
    q = np.array([[0.0, 0.0], [4.0, 1.5]])
    v = np.array([[1.0, 0.0], partner_v])
    inp = PlannerInput(q=q, v=v, goal=np.array([[20.0, 0.0], [-20.0, 1.5]]),
                       radius=np.full(2, 0.3), max_speed=np.ones(2), body_q=q, body_v=v,
                       body_r=np.full(2, 0.3), pair_i=np.array([0]), pair_j=np.array([1]),
                       self_body=np.arange(2), dt=0.1)
    return inp, predict(inp, np.array([0]), np.array([1]), q[[1]] - q[[0]], P, v[:1])


def test_a_partner_under_way_past_the_agent_grows_no_disc():
    """Oncoming at full speed on a course that passes clear: it has no reason to turn
    toward the agent, so its disc does not grow."""
    inp, pred = _pair([-1.0, 0.0])
    assert partner_course(inp, np.array([0]), np.array([1])) == pytest.approx([1.0])
    assert pred.growth[0] == 0.0


def test_a_partner_held_up_keeps_part_of_its_growth():
    """The same course at half the speed: it may speed up or turn as soon as it can, so
    its disc grows by the half of margin_growth its course does not vouch for."""
    inp, pred = _pair([-0.5, 0.0])
    assert partner_course(inp, np.array([0]), np.array([1])) == pytest.approx([0.5])
    assert pred.growth[0] == pytest.approx(0.5 * P["margin_growth"])


def test_standing_partners_in_a_jam_keep_their_whole_growth():
    """Two partners standing nose to nose (a packed jam): neither closes in, so the fade
    alone would grow no disc and waiting would cost nothing (RVO2's Circle-250 then stood
    for good); standing, neither keeps a course, so both discs grow whole."""
    q = np.array([[0.0, 0.0], [0.65, 0.0]])
    inp = PlannerInput(q=q, v=np.zeros((2, 2)), goal=np.array([[9.0, 0.0], [-9.0, 0.0]]),
                       radius=np.full(2, 0.3), max_speed=np.ones(2), body_q=q,
                       body_v=np.zeros((2, 2)), body_r=np.full(2, 0.3),
                       pair_i=np.array([0, 1]), pair_j=np.array([1, 0]),
                       self_body=np.arange(2), dt=0.1)
    pred = predict(inp, inp.pair_i, inp.pair_j, q[[1, 0]] - q, P, np.zeros((2, 2)))
    assert pred.growth == pytest.approx([P["margin_growth"]] * 2)
