"""Acceleration and angular-acceleration limits (``agents[].max_acceleration``,
``max_angular_acceleration``) in every control mode and kinematic model, read back from the
recorded trajectory."""

import numpy as np
import pytest

from apfcc2d.recording.runner import run
from apfcc2d.runfiles.trajectory import load_trajectory
from apfcc2d.world import WorldError, build

A, ALPHA, DT = 0.4, 1.5, 0.05
TOL = 1e-6  # the trajectory holds velocities and turn rates as float32 (docs/outputs.md)


def _world(control: str, kind: str, **agent) -> dict:
    """One robot that must turn round (its goal is behind it) and speed up, alone."""
    a = {"id": "a", "start": [0, 0], "goal": [-6, 3], "heading": 0.0, **agent}
    if kind != "holonomic":
        a["kinematics"] = {"type": kind}
    return {"name": "acc", "duration": 6, "dt": DT, "control": control, "agents": [a]}


def _recorded(tmp_path, doc) -> dict[str, np.ndarray]:
    run(build(doc), tmp_path, video=False, plots=False)
    tr = load_trajectory(tmp_path / "trajectory.parquet")
    return {k: v[tr["body"] == 0] for k, v in tr.items()}


@pytest.mark.parametrize("control", ["velocity", "force"])
@pytest.mark.parametrize("kind", ["holonomic", "unicycle", "diff_drive", "bicycle"])
def test_the_limits_hold_on_the_recorded_trajectory(tmp_path, control, kind):
    alpha = 0.5 if kind == "bicycle" else ALPHA  # a bicycle turns slowly: its steering
    more = {} if kind == "holonomic" else {"max_angular_acceleration": alpha}
    tr = _recorded(tmp_path, _world(control, kind, max_acceleration=A, **more))
    v = np.stack([tr["vx"], tr["vy"]], 1)
    if kind == "holonomic":  # the velocity vector's change
        dv = np.hypot(*np.diff(v, axis=0).T)
    else:  # the forward speed's change, and the turn rate's
        dv = np.abs(np.diff(np.hypot(*v.T)))
        dw = np.abs(np.diff(tr["turn_rate"]))
        assert dw.max() <= alpha * DT + TOL
        assert dw.max() > 0
    assert dv.max() <= A * DT + TOL
    assert dv.max() > 0.9 * A * DT  # the limit was reached, not just respected
    free = _recorded(tmp_path / "free", _world(control, kind))  # no limits: it would
    fv = np.stack([free["vx"], free["vy"]], 1)
    assert np.hypot(*np.diff(fv, axis=0).T).max() > 2 * A * DT
    if kind != "holonomic":
        assert np.abs(np.diff(free["turn_rate"])).max() > 2 * alpha * DT


def test_the_old_kinematics_spelling_is_the_agent_key(tmp_path):
    old = build(_world("velocity", "unicycle"))
    old_doc = _world("velocity", "unicycle")
    old_doc["agents"][0]["kinematics"]["max_acceleration"] = 1.0
    moved = build(old_doc)
    assert moved.agents[0].max_acceleration == 1.0
    assert "max_acceleration" not in moved.agents[0].kinematics
    assert old.agents[0].max_acceleration is None  # the steered default, 3 m/s^2, as before
    new = build(_world("velocity", "unicycle", max_acceleration=1.0))
    assert moved == new or moved.agents == new.agents
    old_doc["agents"][0]["max_acceleration"] = 1.0
    with pytest.raises(WorldError, match=r"agents\[0\].max_acceleration: given twice"):
        build(old_doc)


def test_angular_acceleration_needs_a_heading():
    with pytest.raises(WorldError, match=r"agents\[0\].max_angular_acceleration: a holonomic"):
        build(_world("velocity", "holonomic", max_angular_acceleration=1.0))
