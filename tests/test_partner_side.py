"""``partner_side``: a side convention among partners (both keep right)."""

import numpy as np
import pytest

from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.escape.common import predict
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build

P = {k: v.default for k, v in APFCC_PARAMS.items()}


def _head_on(offset: float, **planner) -> Simulation:
    """a bound for +x and b for -x, 12 m apart, b's line ``offset`` m to a's right."""
    doc = {"name": "meet", "dt": 0.1, "duration": 20, "control": "velocity",
           "planner": {"type": "apfcc", **planner},
           "agents": [{"id": "a", "start": [0, 0], "goal": [12, 0], "radius": 0.3},
                      {"id": "b", "start": [12, -offset], "goal": [0, -offset],
                       "radius": 0.3}]}
    return Simulation(build(doc))


def _meeting(side: float, offset: float) -> tuple[float, int]:
    """Two agents met head-on, b's line ``offset`` m to a's right (so the geometry alone
    favours a's passing on the left): a's lateral position when they are level (> 0: on
    the left of its line) and the contacts."""
    sim = _head_on(offset, partner_side=side)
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


def _lean(d, va, vb, keep=True, vspread=None):
    """a's apex shift by the lean (its offset less the offset without it)."""
    def pair(side):
        q = np.array([[0.0, 0.0], d])
        v = np.array([va, vb])
        inp = PlannerInput(q=q, v=v, goal=np.array([[20.0, 0.0], [-20.0, 0.0]]),
                           radius=np.full(2, 0.3), max_speed=np.ones(2), body_q=q, body_v=v,
                           body_r=np.full(2, 0.3), pair_i=np.array([0, 1]),
                           pair_j=np.array([1, 0]), self_body=np.arange(2), dt=0.1,
                           body_vspread=vspread)
        p = P | {"partner_side": side, "partner_side_keep": keep}
        return predict(inp, inp.pair_i, inp.pair_j, q[[1, 0]] - q, p, v).offset
    return (pair(0.3) - pair(0.0))[0]


def test_the_kept_side_follows_the_present_miss():
    """Head-on 10 m apart, b's line m to a's right (a passes it on the left, against the
    convention): the lean is whole for m = 0, 0 for m = R (0.7 m) and reversed (pointing
    the other way, at its full size) for m >= 2 R; with a velocity spread the miss it
    leaves in doubt counts as none."""
    def at(m, **kw):
        return _lean([10.0, -m], [1.0, 0.0], [-1.0, 0.0], **kw)
    whole = at(0.0)
    assert whole[1] > 0.25
    assert np.abs(at(0.7)).max() == pytest.approx(0.0, abs=1e-12)
    assert at(1.6)[1] < -0.25
    assert at(1.6, keep=False)[1] > 0.25
    # 2 D sigma / |w0| (|w0| = 2 m/s, sigma 0.1 m/s) of the 1.6 m miss is doubt
    doubt = at(1.6, vspread=np.array([0.0, 0.1]))
    counts = 1.6 - 2 * np.hypot(10.0, 1.6) * 0.1 / 2.0
    assert doubt[1] == pytest.approx(at(1.6, keep=False)[1] * (1 - counts / 0.7), rel=1e-9)


def _sway(keep: bool, offset: float) -> float:
    """How far a strays sideways (max - min of its lateral position) passing b."""
    sim = _head_on(offset, partner_side_keep=keep)
    ys = []
    for _ in range(100):
        s = sim.observe()
        ys.append(float(s.pos[0, 1]))
        assert s.contacts == 0
        sim.advance(s)
    return max(ys) - min(ys)


def test_a_pass_already_clear_on_the_left_is_not_swung_to_the_right():
    """b's line 0.8 m to a's right: they already pass clear (0.6 m of radii) on the
    left. Without keeping that side the convention swings a left and right across its
    line; with it a keeps its line."""
    assert P["partner_side_keep"]
    assert _sway(True, 0.8) < 0.02
    assert _sway(False, 0.8) > 0.1
