"""``group_gap``: an agent goes round a group of people standing together instead of cutting
through it (Francis et al. 2023's "leaving group"), and still joins one or leaves one it
stands inside."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.planners.contract import PlannerInput, get_planner
from apfcc2d.planners.escape.groups import detour
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import load
from apfcc2d.world.robot import with_sensing

#: three people standing in a triangle 1.5 m a side (surface gaps 0.9 m), centred at the origin
TRIANGLE = np.array([[0.0, 0.866], [-0.75, -0.433], [0.75, -0.433]])


def params(**kw) -> dict:
    p = {k: v.default for k, v in get_planner("apfcc").params.items()}
    return {**p, **kw}


def scene(agent=(-0.2, -3.0), goal=(0.3, 4.0), people=TRIANGLE, speed=0.0,
          person=True, agent_v=(0.0, 0.0)) -> PlannerInput:
    """Agent 0 (radius 0.3) with the people as bodies 1..k, every one seen."""
    k = len(people)
    q = np.vstack([agent, people])
    v = np.vstack([agent_v, np.tile([speed, 0.0], (k, 1))])
    return PlannerInput(q=q[:1], v=v[:1], goal=np.array([goal], float),
                        radius=np.array([0.3]), max_speed=np.array([1.0]), body_q=q,
                        body_v=v, body_r=np.full(k + 1, 0.3),
                        pair_i=np.zeros(k, np.intp), pair_j=np.arange(1, k + 1),
                        self_body=np.array([0]), dt=0.1,
                        body_agent=np.r_[True, np.zeros(k, bool)],
                        body_person=np.r_[False, np.full(k, person)])


def clear_of(inp: PlannerInput, goal: np.ndarray, people: np.ndarray, grown: float) -> bool:
    """Whether the straight line from the agent to ``goal`` keeps ``grown`` from every
    person's centre."""
    q = inp.q[0]
    e = goal - q
    t = np.clip(((people - q) @ e) / (e @ e), 0.0, 1.0)
    return bool(np.all(np.hypot(*(q + t[:, None] * e - people).T) >= grown - 1e-9))


def test_a_way_through_a_group_turns_to_its_nearer_side() -> None:
    inp, p = scene(), params()
    out = detour(inp, inp.pair_i, inp.pair_j, p)
    goal = out.goal[0]
    assert not np.allclose(goal, inp.goal[0])
    # as far away as the goal, past the group: the line to it clears every grown disc
    assert np.hypot(*(goal - inp.q[0])) == pytest.approx(np.hypot(*(inp.goal[0] - inp.q[0])))
    assert clear_of(inp, goal, TRIANGLE, 0.3 + 0.3 + p["margin"])
    assert goal[0] > inp.goal[0, 0]  # the goal lies right of the middle: round the right


def test_no_group_no_detour() -> None:
    p = params()
    for inp in (scene(person=False),  # standing discs that are not people (pillars)
                scene(speed=1.0),  # people walking by
                scene(people=TRIANGLE * 3.0),  # standing apart: no group
                scene(goal=(-4.0, -3.0))):  # a way that passes the group by
        out = detour(inp, inp.pair_i, inp.pair_j, p)
        assert out is inp
    inp = scene()
    assert detour(inp, inp.pair_i, inp.pair_j, params(group_gap=0.0)) is inp  # off


def test_leaving_from_inside_and_joining_are_free() -> None:
    p = params()
    inside = scene(agent=(0.0, 0.0), goal=(0.0, 5.0))
    assert detour(inside, inside.pair_i, inside.pair_j, p) is inside
    joining = scene(goal=(0.0, -0.55))  # the goal beside the gap of the lower two
    assert detour(joining, joining.pair_i, joining.pair_j, p) is joining


def test_two_people_alone_are_passed_round_either_way() -> None:
    pair = TRIANGLE[1:]
    for agent, goal in (((0.0, -3.0), (0.2, 3.0)), ((0.0, 3.0), (0.2, -3.0))):
        inp = scene(agent=agent, goal=goal, people=pair)
        out = detour(inp, inp.pair_i, inp.pair_j, params())
        assert clear_of(inp, out.goal[0], pair, 0.7)


def test_the_side_taken_is_kept_while_the_other_is_not_much_shorter() -> None:
    """Straight at the group's middle the two sides are equal: the agent's own velocity
    picks one, and keeps it, so that it does not swap sides every step."""
    p = params()
    for vx, sign in ((0.5, 1.0), (-0.5, -1.0)):
        inp = scene(agent=(0.0, -3.0), goal=(0.0, 4.0), agent_v=(vx, 0.5))
        out = detour(inp, inp.pair_i, inp.pair_j, p)
        assert np.sign(out.goal[0, 0]) == sign


@pytest.mark.parametrize("sensing", ["exact", "noisy"])
def test_leaving_group_walks_round_it(sensing) -> None:
    """The shipped world under both sensings (seed 0): the robot arrives without contact and
    never enters the triangle its three people stand in (before this rule it cut through
    its middle with exact sensing, and stayed inside under noisy sensing)."""
    w = load("worlds/social_leaving_group.json")
    if sensing == "noisy":
        w = with_sensing(w, "noisy")
    sim = Simulation(w)
    n = len(w.obstacles)
    while not sim.done and sim.k < w.steps:
        step = sim.step()
        people = step.pos[1:1 + n]
        edges = np.roll(people, -1, axis=0) - people
        to = step.pos[0] - people
        side = edges[:, 0] * to[:, 1] - edges[:, 1] * to[:, 0]
        assert not (np.all(side > 0) or np.all(side < 0)), f"inside the group at {step.t}"
    assert sim.done and not sim.contacts.any()
