"""Dead ends: a candidate velocity that meets the bounds stops there, and a moving body that
does not plan comes on (``numpy_path.dead_end_rate``, numba's ``_dead_end``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import predict
from apfcc2d.planners.escape.numpy_path import collision_rate
from tests.test_step_guard import boxed_crowd

ROOT = Path(__file__).resolve().parents[1]


def cornered(bounds: np.ndarray | None) -> PlannerInput:
    """A robot 0.2 m from the corner of a 10 m box (radius 0.3), an obstacle 2 m off
    coming straight at it and into the corner at 0.5 m/s."""
    q, b = np.array([[4.5, 4.5]]), np.array([[3.0, 3.0]])
    return PlannerInput(q, np.zeros((1, 2)), q.copy(), np.array([0.3]), np.array([1.0]),
                        np.vstack([q, b]), np.array([[0.0, 0.0], [0.5, 0.5]]),
                        np.array([0.3, 0.3]), np.array([0]), np.array([1]), np.array([0]),
                        dt=0.05, bounds=bounds, body_agent=np.array([True, False]))


def params() -> dict:
    info = get_planner("apfcc")
    return {k: v.default for k, v in info.params.items()}


def test_fleeing_into_the_corner_is_no_longer_free() -> None:
    """Running on into the corner at 0.6 m/s outpaces the obstacle (the cone: no
    collision ever), but the robot meets the walls within 0.33 s and the obstacle then
    reaches it; along a wall, away from the corner, it gets out of the way."""
    p = params()
    into, along = np.array([[0.6, 0.6]]), np.array([[-1.0, 0.0]])
    for bounds, corner_rate in ((None, 0.0), (np.array([[-5.0, -5.0], [5.0, 5.0]]), None)):
        inp = cornered(bounds)
        d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
        q = predict(inp, inp.pair_i, inp.pair_j, d, p, np.zeros((1, 2)))
        r_into = collision_rate(into.T[:, :, None], q, p)[0][0, 0]
        r_along = collision_rate(along.T[:, :, None], q, p)[0][0, 0]
        if corner_rate is not None:
            assert r_into == corner_rate
        else:  # the obstacle's disc reaches the stopped robot within a few seconds
            assert 1.0 / r_into < 4.0
            assert r_along == 0.0


def test_both_paths_choose_the_same_bits_where_bodies_come_on_at_the_walls(
        monkeypatch) -> None:
    """200 walled crowds of fast obstacles (dead ends in most of them): numba's kernels
    give numpy's commands bit for bit."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (the [fast] extra)")
    info, p = get_planner("apfcc"), params()
    for seed in range(200):
        rng = np.random.default_rng(seed)
        inp = boxed_crowd(rng, float(rng.choice([0.1, 0.25, 0.5])))
        got = []
        for path in ("0", "1"):
            monkeypatch.setenv("APFCC2D_NUMBA", path)
            got.append(info.fn(inp, p).command)
        assert np.array_equal(got[0], got[1]), seed


@pytest.mark.parametrize("seed", [3, 13, 20])
def test_robots_parked_in_corners_are_not_run_over(seed: int) -> None:
    """corner_goals: robots parked in the corners of a walled room, obstacles bouncing
    through it. Fleeing an obstacle into the corner ran these seeds' robots over (8, 21
    and 31 contacts, overlaps down to -0.9 m); they now leave along a wall."""
    from apfcc2d.recording.runner import run
    from apfcc2d.world import load

    w = load(ROOT / "worlds" / "corner_goals.json", {"seed": seed})
    s = run(w, None, video=False, trajectory=False, plots=False).metrics["summary"]
    assert (s["contacts"], s["arrived"]) == (0, 4)


def test_dead_rows_alone_give_every_row_its_own_bits() -> None:
    """``dead_end_rate`` works on the dead rows alone when other rows (partners) share
    the block: each row's rates are those of the same row scored alone, and the dead
    ends do move some of them (the test is not vacuous)."""
    p, moved = params(), 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        inp = boxed_crowd(rng, 0.1)
        i, j = inp.pair_i, inp.pair_j
        d = inp.body_q[j] - inp.q[i]
        q = predict(inp, i, j, d, p, np.zeros((inp.n, 2)))
        assert q.dead.any() and not q.dead.all()  # obstacles and partners in one block
        c = rng.uniform(-1.5, 1.5, (2, len(i), 16))  # the x and y planes
        whole = collision_rate(c, q, p)[0]
        for sel in (q.dead, ~q.dead):
            alone = collision_rate(c[:, sel], q.rows(sel), p)[0]
            assert np.array_equal(whole[sel], alone), seed
        q.dead = np.zeros_like(q.dead)
        moved += int(np.count_nonzero(collision_rate(c, q, p)[0] != whole))
    assert moved > 0
