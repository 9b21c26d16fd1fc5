"""navground's per-step records (efficacy, safety violation, deadlock) in steps.parquet and
their sums in metrics.json."""

import json

import numpy as np
import pyarrow.parquet as pq

from apfcc2d.recording.runner import run
from apfcc2d.runfiles.trajectory import load_trajectory
from apfcc2d.world import build


def _run(tmp_path, doc):
    run(build(doc), tmp_path, video=False, plots=False)
    steps = pq.read_table(tmp_path / "steps.parquet").to_pydict()
    return steps, load_trajectory(tmp_path / "trajectory.parquet"), json.loads(
        (tmp_path / "metrics.json").read_text())


def test_efficacy_is_the_speed_toward_the_goal_over_max_speed(tmp_path):
    doc = {"name": "e", "duration": 10, "stop_when_arrived": False, "agents": [
        {"id": "a", "start": [0, 0], "goal": [6, 2], "max_speed": 1.2}]}
    steps, tr, m = _run(tmp_path, doc)
    eff = np.array([e[0] for e in steps["efficacy"]])
    p, v = np.stack([tr["x"], tr["y"]], 1), np.stack([tr["vx"], tr["vy"]], 1)
    e = np.array([6.0, 2.0]) - p
    want = np.einsum("ij,ij->i", v, e / np.hypot(*e.T)[:, None]) / 1.2
    arrived = tr["arrived"].astype(bool)
    going = ~arrived | (np.cumsum(arrived) == 1)  # up to the step it arrives in
    np.testing.assert_allclose(eff[going], want[going], atol=1e-12)
    assert (~going).any() and (eff[~going] == 0).all()
    assert 0.5 < m["summary"]["agents"][0]["efficacy"] <= 1.0
    assert m["summary"]["efficacy_mean"] == m["summary"]["agents"][0]["efficacy"]


def test_safety_violation_is_the_depth_into_the_planners_margin(tmp_path):
    # an agent starting 0.05 m from a standing disc: 0.05 m inside apfcc's 0.1 margin
    doc = {"name": "s", "duration": 3, "stop_when_arrived": False, "planner": {"type": "apf"},
           "agents": [{"id": "a", "start": [0, 0], "goal": [-3, 0]}],
           "obstacles": [{"id": "o", "position": [1.05, 0], "radius": 0.5}]}
    steps, _, m = _run(tmp_path, doc)
    assert not any(any(v) for v in steps["safety_violation"])  # apf has no margin: none
    doc["planner"] = {"type": "apfcc"}
    steps, _, m = _run(tmp_path / "b", doc)
    viol = np.array(steps["safety_violation"])[:, 0]
    a = m["summary"]["agents"][0]
    assert abs(viol[0] - 0.05) < 1e-12 and viol[-1] == 0  # it moved out of the margin
    assert a["max_safety_violation"] == viol.max() == m["summary"]["max_safety_violation"]
    assert a["safety_violation_time"] == np.count_nonzero(viol > 0) * 0.05 > 0


def test_deadlock_is_no_progress_for_the_stuck_window(tmp_path):
    doc = {"name": "d", "duration": 6, "stuck_window": 2.0, "planner": {"type": "apf"},
           "agents": [{"id": "a", "start": [-4, 0], "goal": [4, 0]}],
           "obstacles": [{"id": "o", "position": [0, 0], "radius": 1.5}]}
    steps, _, m = _run(tmp_path, doc)
    dead = np.array([d[0] for d in steps["deadlocked"]])
    t = np.array(steps["t"])
    assert dead[-1] and not dead[0]
    assert m["summary"]["agents"][0]["status"] == "stuck"
    first = t[np.argmax(dead)]
    assert abs(m["summary"]["agents"][0]["deadlock_time"] - (t[-1] - first + 0.05)) < 0.06
