"""``goal_first``: a walking person's cone that a candidate would enter only after its
straight path has covered the agent's goal is no threat (the agent has arrived and stops
there); hits before the goal, partners and an agent already on its goal are as before."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.contract import PlannerInput
from tests.test_step_guard import boxed_crowd


def params(**kw) -> dict:
    info = get_planner("apfcc")
    return {**{k: v.default for k, v in info.params.items()}, **kw}


def crossing(goal_x: float, at: list[float], v: list[float], plans: bool = False
             ) -> PlannerInput:
    """A robot (radius 0.3) at the origin under way at 1 m/s toward (goal_x, 0), and a
    body of radius 0.3 at ``at`` walking at ``v`` (blind to it, or an agent: ``plans``)."""
    return PlannerInput(np.zeros((1, 2)), np.array([[1.0, 0.0]]), np.array([[goal_x, 0.0]]),
                        np.array([0.3]), np.array([1.0]), np.array([[0.0, 0.0], at]),
                        np.array([[0.0, 0.0], v]), np.array([0.3, 0.3]), np.array([0]),
                        np.array([1]), np.array([0]), dt=0.25,
                        body_agent=np.array([True, plans]),
                        body_person=np.array([False, not plans]))


def commands(inp: PlannerInput) -> tuple[np.ndarray, np.ndarray]:
    info = get_planner("apfcc")
    return (info.fn(inp, params(goal_first=None)).command[0],
            info.fn(inp, params()).command[0])


def test_a_person_crossing_behind_the_goal_is_no_reason_to_brake():
    """The goal 1.5 m ahead; a person crosses the line 1 m past it, on the straight path
    2.6 s from now: without the rule the robot turns or brakes, with it it keeps straight
    on at full speed (the APF command: no cone force)."""
    off, on = commands(crossing(1.5, [2.5, -1.6], [0.0, 0.7]))
    assert not np.allclose(off, [1.0, 0.0])
    assert np.allclose(on, [1.0, 0.0])


@pytest.mark.parametrize("goal_x, at, v, plans", [
    (6.0, [2.5, -1.6], [0.0, 0.7], False),  # the crossing comes before the goal
    (1.5, [2.5, -1.6], [0.0, 0.7], True),  # an agent that plans (it avoids as well)
    (3.5, [4.5, -3.15], [0.0, 0.7], False),  # behind a goal reached only in 3.2 s
])
def test_hits_before_the_goal_partners_and_late_goals_are_as_before(goal_x, at, v, plans):
    """A person crossing before the goal, an agent that plans in its place, or a person
    crossing behind a goal the straight path covers only after ``goal_first`` seconds:
    the rule changes nothing, and the robot does not keep straight on."""
    off, on = commands(crossing(goal_x, at, v, plans))
    assert np.array_equal(off, on)
    assert not np.allclose(on, [1.0, 0.0])


def test_an_agent_on_its_goal_still_dodges():
    """An agent whose body covers its goal (held there) keeps every cone: a person walking
    at it is dodged with the rule as without it."""
    inp = crossing(0.1, [1.5, 0.0], [-1.0, 0.0])
    inp.v[:] = 0.0
    off, on = commands(inp)
    assert np.array_equal(off, on)
    assert np.hypot(*on) > 0.1


@pytest.mark.parametrize("walled", [True, False])
def test_both_paths_give_the_same_bits_with_the_rule(walled, monkeypatch):
    """Crowds of agents and walkers with goals near: numba's kernels give numpy's commands
    bit for bit (with bounds every walker's row is a dead end, the kernels' slow path;
    without, the fast one), and the rule changes choices."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (the [fast] extra)")
    info, p = get_planner("apfcc"), params()
    moved = 0
    for seed in range(60):
        inp = boxed_crowd(np.random.default_rng(seed), 0.25)
        inp.goal = inp.q + (inp.goal - inp.q) * 0.3  # goals within about 1.5 m
        inp.body_person = np.r_[np.zeros(12, bool), np.ones(12, bool)]  # walkers: people
        if not walled:
            inp.bounds = None
        got = []
        for path in ("0", "1"):
            monkeypatch.setenv("APFCC2D_NUMBA", path)
            got.append(info.fn(inp, p).command)
        assert np.array_equal(got[0], got[1]), seed
        moved += not np.array_equal(got[0], info.fn(inp, {**p, "goal_first": None}).command)
    assert moved > 5


def test_a_moving_obstacle_that_is_no_person_keeps_its_cone():
    """The same crossing by a moving obstacle that is not a person (``body_person``
    False: a cart, a bouncing disc, a partner's track): its course is not trusted past
    the goal, and the robot does not keep straight on."""
    inp = crossing(1.5, [2.5, -1.6], [0.0, 0.7])
    inp.body_person = np.array([False, False])
    off, on = commands(inp)
    assert np.array_equal(off, on)
    assert not np.allclose(on, [1.0, 0.0])
