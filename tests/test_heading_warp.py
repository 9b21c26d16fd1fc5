"""``heading_warp``: against people who walk without planning, the union escape's headings
lie finer near the APF command's direction; against partners they stay evenly spread."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import heading_order, rotations
from tests.test_step_guard import boxed_crowd


def params(**kw) -> dict:
    info = get_planner("apfcc")
    return {**{k: v.default for k, v in info.params.items()}, **kw}


def test_even_at_one_finer_ahead_above():
    cos, sin = rotations(32, 1.0)
    th = 2 * np.pi * heading_order(32) / 32
    assert np.array_equal(cos, np.cos(th)) and np.array_equal(sin, np.sin(th))
    cos, sin = rotations(32, 1.25)
    ang, order = np.arctan2(sin, cos), heading_order(32)
    left = ang[np.argsort(order)][17:]  # steps 1 .. 15 to the left, in order
    right = ang[np.argsort(-order)][16:31]  # steps -1 .. -15
    assert np.allclose(right, -left)  # symmetric: ties still go right
    assert 0 < left[0] < 0.6 * 2 * np.pi / 32  # the first turn finer than even spacing
    assert np.all(np.diff(left) > 0)
    even = 2 * np.pi * order / 32
    back = np.abs(order) >= 8  # from 90 degrees on: the even headings, bit for bit
    assert np.array_equal(cos[back], np.cos(even[back]))
    assert np.array_equal(sin[back], np.sin(even[back]))


def meeting(plans: bool, at: list[float], v: list[float]) -> PlannerInput:
    """A robot at the origin heading for (10, 0) at 1 m/s and a body of radius 0.3 at
    ``at`` walking at ``v``: an agent that plans too (``plans``) or a person blind to the
    robot."""
    return PlannerInput(np.zeros((1, 2)), np.array([[1.0, 0.0]]), np.array([[10.0, 0.0]]),
                        np.array([0.3]), np.array([1.0]), np.array([[0.0, 0.0], at]),
                        np.array([[0.0, 0.0], v]), np.array([0.3, 0.3]), np.array([0]),
                        np.array([1]), np.array([0]), dt=0.25,
                        body_agent=np.array([True, plans]))


@pytest.mark.parametrize("at, v", [([2.5, 0.1], [-1.0, 0.0]), ([1.5, -0.8], [0.0, 0.8])])
def test_the_warp_turns_past_a_person_not_a_partner(at, v):
    """Met head-on or crossed, a person is passed at another heading with the warp; a
    partner (which, warped as well, was passed at another heading too) is not."""
    info = get_planner("apfcc")
    even, warped = params(heading_warp=1.0), params(heading_warp=1.5)
    partner = meeting(True, at, v)
    assert np.array_equal(info.fn(partner, even).command, info.fn(partner, warped).command)
    person = meeting(False, at, v)
    a, b = info.fn(person, even).command[0], info.fn(person, warped).command[0]
    assert not np.allclose(a, b)


@pytest.mark.parametrize("warp", [1.25, 2.0])
def test_both_paths_give_the_same_bits_with_the_warp(warp, monkeypatch):
    """Walled crowds of agents and obstacles (walkers that do not plan): numba's kernels give
    numpy's commands bit for bit, and the warp changes choices."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (the [fast] extra)")
    info, p = get_planner("apfcc"), params(heading_warp=warp)
    moved = 0
    for seed in range(60):
        inp = boxed_crowd(np.random.default_rng(seed), 0.25)
        got = []
        for path in ("0", "1"):
            monkeypatch.setenv("APFCC2D_NUMBA", path)
            got.append(info.fn(inp, p).command)
        assert np.array_equal(got[0], got[1]), seed
        moved += not np.array_equal(got[0], info.fn(inp, {**p, "heading_warp": 1.0}).command)
    assert moved > 10
