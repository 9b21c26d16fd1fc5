"""``spread_growth``: under estimated velocities, a moving body that does not plan grows its
disc by its velocity's spread (``PlannerInput.body_vspread``) per second of look-ahead."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import predict
from apfcc2d.planners.escape.numpy_path import collision_rate
from tests.test_step_guard import boxed_crowd


def params(**kw) -> dict:
    """apfcc's defaults (``spread_growth`` 1 sigma per second), at most 0.5 m/s."""
    info = get_planner("apfcc")
    return {**{k: v.default for k, v in info.params.items()}, "spread_growth_max": 0.5, **kw}


def passing(vspread: np.ndarray | None) -> PlannerInput:
    """A standing robot (radius 0.3) at the origin; bodies 1-3 of radius 0.3: an obstacle
    4 m off crossing its path at 0.5 m/s to pass 1.6 m ahead of it, a partner (an agent,
    plans too) likewise, and a parked obstacle."""
    q = np.array([[0.0, 0.0]])
    bq = np.array([[0.0, 0.0], [-4.0, 1.6], [4.0, -1.6], [2.0, 2.0]])
    bv = np.array([[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0], [0.0, 0.0]])
    return PlannerInput(q, np.zeros((1, 2)), np.array([[0.0, 5.0]]), np.array([0.3]),
                        np.array([1.0]), bq, bv, np.full(4, 0.3), np.zeros(3, np.intp),
                        np.array([1, 2, 3]), np.array([0]), dt=0.05,
                        body_agent=np.array([True, False, True, False]),
                        body_vspread=vspread)


def test_growth_is_the_spread_for_moving_bodies_that_do_not_plan_only():
    p = params(margin_growth_partner=0.1, partner_growth_fade=False)
    for vs, want in ((None, 0.1), (np.array([0.0, 0.3, 0.3, 0.3]), 0.4),
                     (np.array([0.0, 2.0, 2.0, 2.0]), 0.6)):  # capped at 0.5
        inp = passing(vs)
        d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
        g = predict(inp, inp.pair_i, inp.pair_j, d, p, np.zeros((1, 2))).growth
        assert g.tolist() == pytest.approx([want, 0.1, 0.0])  # obstacle, partner, parked
    inp = passing(np.array([0.0, 0.3, 0.3, 0.3]))
    d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
    g = predict(inp, inp.pair_i, inp.pair_j, d, params(spread_growth=0.0), np.zeros((1, 2)))
    assert g.growth[0] == pytest.approx(0.1)


def test_an_uncertain_pass_ahead_is_a_collision_course():
    """The obstacle's estimated course passes 1.6 m ahead (its disc, 0.6 m radius sum and
    0.1 m margin grown at 0.1 m/s, never reaches the robot); with its velocity known only
    to 0.3 m/s, standing still may be run into within the horizon (8 s)."""
    still = np.zeros((1, 1))
    for vs, hit in ((None, False), (np.array([0.0, 0.3, 0.0, 0.0]), True)):
        inp = passing(vs)
        i, j = np.array([0]), np.array([1])
        d = inp.body_q[j] - inp.q[i]
        q = predict(inp, i, j, d, params(), np.zeros((1, 2)))
        rate = collision_rate(np.stack([still, still]), q, params())[0][0, 0]
        assert (rate > 1.0 / 8.0) == hit


def test_both_paths_give_the_same_bits_with_spreads(monkeypatch):
    """200 walled crowds with velocity spreads from told (0) to a new track's (2 m/s):
    numba's kernels give numpy's commands bit for bit, and the spreads change choices."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (the [fast] extra)")
    info, p = get_planner("apfcc"), params()
    moved = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        inp = boxed_crowd(rng, float(rng.choice([0.1, 0.25, 0.5])))
        inp.body_vspread = rng.choice([0.0, 0.1, 0.3, 0.7, 2.0], len(inp.body_q))
        got = []
        for path in ("0", "1"):
            monkeypatch.setenv("APFCC2D_NUMBA", path)
            got.append(info.fn(inp, p).command)
        assert np.array_equal(got[0], got[1]), seed
        moved += not np.array_equal(got[0], info.fn(inp, {**p, "spread_growth": 0.0}).command)
    assert moved > 20
