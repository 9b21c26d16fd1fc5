"""``lane``: candidates pay for the time they keep the agent in a walking person's path
ahead (CrowdNav++'s intrusion zone), so the agent passes behind people rather than just
in front of them."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.planners.contract import PlannerInput, get_planner
from apfcc2d.planners.escape.lanes import lane_costs, lane_pairs, time_inside


def params(**kw) -> dict:
    p = {k: v.default for k, v in get_planner("apfcc").params.items()}
    return {**p, **kw}


def a(x: float) -> np.ndarray:
    return np.array([x])


@pytest.mark.parametrize(("start", "w", "horizon", "expected"), [
    ((0.5, -2.0), (0.0, 1.0), 4.0, 1.2),  # across the rectangle: |y| <= 0.6 for 1.2 s
    ((0.5, -2.0), (0.0, 1.0), 2.0, 0.6),  # the horizon cuts it
    ((-1.0, -2.0), (0.0, 1.0), 4.0, 0.0),  # behind the person: never within 0.6
    ((1.85, -2.0), (0.0, 1.0), 4.0, 0.0),  # beyond the path's end (1.25 + 0.6)
    ((1.25, -2.0), (0.0, 1.0), 4.0, 1.2),  # through the end disc's centre
    ((0.5, 0.1), (0.0, 0.0), 2.0, 2.0),  # standing in the path: the whole horizon
    ((0.5, 0.0), (1.0, 0.0), 4.0, 1.35),  # walking ahead along it until 1.85
    ((-3.0, 0.0), (1.0, 0.0), 4.0, 4.0 - 2.4),  # catching up from behind: in at 2.4
])
def test_time_inside_a_persons_path_ahead(start, w, horizon, expected) -> None:
    """A person at the origin walking along +x at 1 m/s; its path ahead for 1.25 s, grown
    by 0.6 m; the agent's point moves relative to it from ``start`` at ``w``."""
    t = time_inside(a(start[0]), a(start[1]), a(w[0]), a(w[1]), a(1.0), a(0.0), a(0.6),
                    1.25, horizon)
    assert t[0] == pytest.approx(expected, abs=1e-9)


def crossing(person_v=(0.0, 1.0), plans=False) -> PlannerInput:
    """Agent 0 at the origin bound for (6, 0); body 1 walks up across its way, 2 m
    ahead, 1.4 m below it: at full speed the agent passes just in front of it."""
    q = np.array([[0.0, 0.0], [2.0, -1.4]])
    v = np.array([[1.0, 0.0], list(person_v)])
    return PlannerInput(q=q[:1], v=v[:1], goal=np.array([[6.0, 0.0]]),
                        radius=np.array([0.3]), max_speed=np.array([1.0]), body_q=q,
                        body_v=v, body_r=np.full(2, 0.3), pair_i=np.zeros(1, np.intp),
                        pair_j=np.array([1]), self_body=np.array([0]), dt=0.25,
                        body_agent=np.array([True, plans]))


def lanes_of(inp: PlannerInput, p: dict):
    d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
    return lane_pairs(inp, inp.pair_i, inp.pair_j, d, p)


def test_only_walking_persons_have_a_lane() -> None:
    p = params(lane=1.25)
    assert lanes_of(crossing(), p) is not None
    assert lanes_of(crossing(plans=True), p) is None  # another agent shares the avoidance
    assert lanes_of(crossing(person_v=(0.0, 0.1)), p) is None  # standing
    assert lanes_of(crossing(), params(lane=None)) is None  # off
    assert lanes_of(crossing(), params(w_lane=0.0)) is None


def test_passing_behind_costs_less_than_just_in_front() -> None:
    inp, p = crossing(), params(lane=1.25, w_lane=1.0)
    cand = np.array([[[1.0, 0.0], [0.6, 0.0], [0.0, 0.0], [0.9, -0.44]]])
    cost = lane_costs(cand, lanes_of(inp, p), 1, p)[0]
    ahead, slower, standing, behind = cost
    assert ahead > 0.0 and behind == 0.0  # toward the person's back: out of its path
    assert standing == 0.0  # the person passes 2 m ahead: its path never reaches q
    assert slower == 0.0  # at 0.6 m/s it reaches the crossing after the person


def test_lane_turns_the_robot_out_of_a_walkers_path() -> None:
    """The person 3.5 m below: its disc passes clear of the agent's straight course (no
    cone, the command goes straight on), but its path ahead does not; with ``lane`` the
    agent turns out of it."""
    planner = get_planner("apfcc").fn
    inp = crossing()
    inp.body_q = np.array([[0.0, 0.0], [2.0, -3.5]])
    off = planner(inp, params(lane=None))
    on = planner(inp, params(lane=1.25))
    assert np.allclose(off.command[0] / np.hypot(*off.command[0]), [1.0, 0.0], atol=1e-6)
    lanes = lanes_of(inp, params(lane=1.25))
    p = params(lane=1.25)
    before = lane_costs(off.command[None], lanes, 1, p)[0, 0]
    after = lane_costs(on.command[None], lanes, 1, p)[0, 0]
    assert before > 0.0 and after < before
