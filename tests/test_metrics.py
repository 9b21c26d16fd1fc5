"""Metrics of a run: E by its one definition, arrival latching, stuck detection, clearance,
the summary and the expect checks."""

import numpy as np
import pytest

from apfcc2d.metrics.run_metrics import RunMetrics, accumulated_force, check_expect, force_terms


def test_force_terms_by_hand():
    # from rest, one step of length 1 at dt 0.5: speed 2, so m|dv| = 2 (m = 1.5 -> 3)
    e_acc, e_turn, step, speed, heading, has = force_terms(
        np.zeros((1, 2)), np.array([[1.0, 0.0]]), np.zeros(1), np.zeros(1), np.zeros(1, bool),
        0.5, np.array([1.5]))
    assert e_acc[0] == pytest.approx(3.0) and e_turn[0] == 0.0
    assert step[0] == 1.0 and speed[0] == 2.0 and heading[0] == 0.0 and has[0]


def test_e_of_a_right_angle_turn():
    # rest -> 1 m/s east -> 1 m/s north: |dv| terms 1 + 0, turn term 1 * pi/2
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert accumulated_force(path, 1.0) == pytest.approx(1.0 + np.pi / 2)


def test_arrival_latches_and_counts_only_the_path_before_it():
    m = RunMetrics(1, 1.0, np.ones(1))
    for t, (x, d) in enumerate([(0.0, 2.0), (1.0, 1.0), (2.0, 0.0), (5.0, 3.0)]):
        m.update(float(t), np.array([[x, 0.0]]), np.array([d]), np.array([d <= 0.0]))
    assert m.arrived[0] and m.arrival_time[0] == 2.0
    assert m.length[0] == pytest.approx(2.0)  # the step after arrival is not counted
    assert m.status() == ["arrived"]


def test_stuck_after_the_window_without_progress():
    m = RunMetrics(1, 1.0, np.ones(1), stuck_window=3.0, stuck_progress=0.1)
    for t in range(5):
        m.update(float(t), np.zeros((1, 2)), np.array([5.0]), np.zeros(1, bool))
    assert m.status() == ["stuck"]
    m2 = RunMetrics(1, 1.0, np.ones(1), stuck_window=10.0)
    m2.update(0.0, np.zeros((1, 2)), np.array([5.0]), np.zeros(1, bool))
    assert m2.status() == ["timeout"]


def test_clearance_keeps_the_minimum():
    m = RunMetrics(2, 1.0, np.ones(2))
    m.update(0.0, np.zeros((2, 2)), np.ones(2), np.zeros(2, bool), np.array([0.5, np.inf]))
    m.update(1.0, np.zeros((2, 2)), np.ones(2), np.zeros(2, bool), np.array([0.7, -0.1]))
    assert m.min_clearance.tolist() == [0.5, -0.1]


def test_expect_checks_say_what_failed():
    summary = {"success": False, "all_arrived": True, "collision_free": False, "time_all_arrived": 12.0,
               "min_clearance": 0.05}
    r = check_expect({"reach_goal": True, "collision_free": True, "max_time": 10,
                      "min_clearance": 0.0}, summary)
    assert not r["ok"]
    assert [c["key"] for c in r["checks"] if not c["ok"]] == ["collision_free", "max_time"]
