"""tools/unicycle_bound.py: the searches find a way where one exists, and only there."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import unicycle_bound as ub  # noqa: E402


def _case(human: np.ndarray, steps: int = 60) -> dict:
    """A robot from (0, 0) to (4, 0) and one human standing or walking (``human``: its
    position per step, or one position held)."""
    H = np.broadcast_to(human, (steps, 1, 2)) if human.ndim == 1 else human[:, None, :]
    return {"H": np.array(H, float), "R": np.array([0.6]), "start": np.array([0.0, 0.0]),
            "goal": np.array([4.0, 0.0])}


def test_a_crossing_between_two_steps_counts_as_a_hit():
    # the robot moves 0 -> 1 along x while the human moves (1, 0) -> (0, 0): they pass
    hit = ub.swept_hit(np.array([0.0]), np.array([0.0]), np.array([1.0]), np.array([0.0]),
                       np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]]), np.array([0.2]))
    assert hit[0]
    far = ub.swept_hit(np.array([0.0]), np.array([0.0]), np.array([1.0]), np.array([0.0]),
                       np.array([[1.0, 1.0]]), np.array([[0.0, 1.0]]), np.array([0.2]))
    assert not far[0]


def test_foresight_reaches_a_free_goal_as_fast_as_the_robot_can_drive():
    t = ub.foresight(_case(np.array([50.0, 50.0])), beam=200)
    # 3.4 m (to 0.6 m of the goal) from rest at 0.087 m/s a step of 0.25 s
    v = np.minimum(np.arange(1, 60) * ub.DV, ub.VMAX)
    assert t == (int(np.argmax(np.cumsum(v * ub.DT) >= 3.4)) + 1) * ub.DT


def test_no_way_is_found_to_a_goal_a_human_stands_on():
    assert ub.foresight(_case(np.array([4.0, 0.0])), beam=200) is None


def test_the_receding_search_steps_round_a_human_it_can_predict():
    # a human walking down across the robot's line at x = 2, timed to meet it there
    steps = np.arange(120)
    walk = np.stack([np.full(120, 2.0), 2.0 - 0.5 * steps * ub.DT], 1)
    c = _case(walk, 120)
    assert ub.receding(c, 0, 100, 0.0, True) == "collision"  # no look-ahead: straight on
    assert ub.receding(c, 12, 300, 0.0, True) == "success"
