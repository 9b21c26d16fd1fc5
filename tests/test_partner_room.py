"""``partner_room``: a partner pinned to the bounds is not expected to take half."""

import itertools

import numpy as np

from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.escape.common import predict
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build

P = {k: v.default for k, v in APFCC_PARAMS.items()}
CORRIDOR = np.array([[0.0, 0.0], [20.0, 3.0]])  # 3 m wide, as navground's Corridor


def _predict(ya: float, yb: float, bounds=CORRIDOR, **params):
    """The prediction of a (at y = ya, bound for +x) toward b (6 m ahead at yb, bound
    for -x), and of b toward a."""
    q = np.array([[4.0, ya], [10.0, yb]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    inp = PlannerInput(q=q, v=v, goal=np.array([[20.0, ya], [0.0, yb]]),
                       radius=np.full(2, 0.3), max_speed=np.ones(2), body_q=q, body_v=v,
                       body_r=np.full(2, 0.3), pair_i=np.array([0, 1]),
                       pair_j=np.array([1, 0]), self_body=np.arange(2), dt=0.1,
                       bounds=bounds)
    return predict(inp, inp.pair_i, inp.pair_j, q[[1, 0]] - q, P | params, v)


def _scales(ya: float, yb: float, bounds=CORRIDOR, **params) -> np.ndarray:
    """The reciprocity scales of ``_predict``'s two pairs (2: shared, 1: whole)."""
    return _predict(ya, yb, bounds, **params).scale


def test_a_partner_against_the_wall_on_its_side_is_avoided_whole():
    """b hugs the lower wall, 1.15 m to a's right: they pass with b on the wall side,
    where b has 0.05 m left (under half of R = 0.7 m), so a takes the whole avoidance
    (scale 1) while b still shares with a (scale 2), which has room; b's urgency stays a
    partner's (it plans: ``w_partner``). With b 0.7 m off the wall, or no walls, or the
    rule off, both share."""
    assert P["partner_room"] == 0.5
    q = _predict(1.5, 0.35)
    assert list(q.scale) == [1.0, 2.0] and list(q.partner) == [True, True]
    assert not q.half[0] and q.half[1]  # the step guard's half gap: only where shared
    assert list(_scales(1.5, 1.0)) == [2.0, 2.0]
    assert list(_scales(1.5, 0.35, bounds=None)) == [2.0, 2.0]
    assert list(_scales(1.5, 0.35, partner_room=None)) == [2.0, 2.0]
    periodic_y = np.array([[0.0, -np.inf], [20.0, np.inf]])  # no walls across y
    assert list(_scales(1.5, 0.35, bounds=periodic_y)) == [2.0, 2.0]


def test_the_side_is_the_lean_s_until_the_course_misses_the_other_way():
    """a at the lower wall, b 0.25 m to its left: b passes on a's left (up), where it has
    room, so a shares; b sees a pass on its own left, down into the wall, and takes the
    whole. b 0.35 m to a's right: the lean still sends b up across a's line and a down,
    where a has 0.4 m (over half of R, 0.35 m), so both share; without the lean the side
    is the miss's: b's way is down into the wall and a takes the whole."""
    assert list(_scales(0.35, 0.6)) == [2.0, 1.0]
    assert list(_scales(0.35, 0.6, partner_side=0.0)) == [2.0, 1.0]
    assert list(_scales(0.7, 0.35)) == [2.0, 2.0]
    assert list(_scales(0.7, 0.35, partner_side=0.0)) == [1.0, 2.0]


def _backing(ys: tuple[float, float, float], dx: float, room) -> tuple[float, int]:
    """A 3 m corridor: agent 0 for -x along the lower wall at ys[0]; agents 1 and 2 for
    +x at ys[1] and ys[2], 2 ``dx`` m ahead. Agent 0's fastest backward speed over 15 s,
    and the contacts."""
    starts = [[15.0, ys[0]], [1.0, ys[1]], [1.0 + dx, ys[2]]]
    goals = [[1.0, ys[0]], [15.0, ys[1]], [15.0 + dx, ys[2]]]
    doc = {"name": "wall", "dt": 0.1, "duration": 15, "bounds": {"min": [0, 0],
                                                                 "max": [17.5, 3]},
           "planner": {"type": "apfcc", "partner_room": room},
           "agents": [{"id": f"a{k}", "start": s, "goal": g, "radius": 0.3, "max_speed": 1.0}
                      for k, (s, g) in enumerate(zip(starts, goals, strict=True))]}
    sim = Simulation(build(doc))
    back, x, contacts = 0.0, 15.0, 0
    for _ in range(150):
        s = sim.observe()
        back, x = max(back, (float(s.pos[0, 0]) - x) / 0.1), float(s.pos[0, 0])
        contacts = max(contacts, s.contacts)
        sim.advance(s)
    return back, contacts


def test_agents_at_the_wall_are_pushed_back_less():
    """Agent 0 at the wall meets agent 1 just inside it, with agent 2 beside agent 1 (the
    lean would have 1 pass between 0 and the wall), over 16 such layouts. Sharing with a
    partner that cannot move aside, 1 drives on and 0 backs away in front of it, faster
    than 0.5 m/s in 3 of them (6 with ``commit`` 0.5, its default until round 17); with
    ``partner_room`` in 2, and the fastest backing speeds sum to under 0.6 of theirs,
    without a contact."""
    layouts = list(itertools.product((0.4, 0.45), (0.6, 0.7), (1.3, 1.45), (0.5, 1.5)))
    pushed = [_backing(ys, dx, None)[0] for *ys, dx in layouts]
    runs = [_backing(ys, dx, P["partner_room"]) for *ys, dx in layouts]
    assert sum(b > 0.5 for b in pushed) >= 3
    assert sum(b > 0.5 for b, _ in runs) <= 2
    assert sum(b for b, _ in runs) < 0.6 * sum(pushed)
    assert all(c == 0 for _, c in runs)
