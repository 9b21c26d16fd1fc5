"""Obstacle motion: constant velocity, waypoints (looped or not), bounce."""

import numpy as np
import pytest

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build


def test_obstacle_motions(base_doc):
    base_doc["duration"] = 20
    base_doc["obstacles"] = [
        {"id": "cv", "position": [0, -8], "radius": 0.5, "velocity": [0.5, 0.0]},
        {"id": "loop", "radius": 0.5, "waypoints": [[-4, 6], [4, 6], [4, 8]], "speed": 2.0,
         "loop": True},
        {"id": "once", "radius": 0.5, "waypoints": [[-8, -3], [-6, -3]], "speed": 1.0},
        {"id": "bb", "position": [7, 7], "radius": 1.0, "velocity": [3.0, 2.1], "bounce": True},
    ]
    base_doc["agents"] = [{"id": "a", "start": [-8, 8], "goal": [-8, 8]}]
    base_doc["stop_when_arrived"] = False
    sim = Simulation(build(base_doc))
    seen_loop = []
    for _ in range(400):
        step = sim.observe()
        pos = step.pos
        seen_loop.append(pos[2].copy())
        lo, hi = np.array([-10, -10]) + 1.0, np.array([10, 10]) - 1.0
        assert np.all(pos[4] >= lo - 0.2) and np.all(pos[4] <= hi + 0.2)  # bounces in bounds
        sim.advance(step)
    pos, _ = sim.engine.read()
    assert pos[1] == pytest.approx([0 + 0.5 * 20, -8])
    assert pos[3] == pytest.approx([-6, -3])  # stops at its last waypoint
    loop = np.array(seen_loop)
    for wp in ([-4, 6], [4, 6], [4, 8]):
        assert np.min(np.hypot(*(loop - wp).T)) < 1e-6  # visits every waypoint exactly
    assert np.max(np.hypot(*np.diff(loop, axis=0).T)) <= 2.0 * 0.05 + 1e-9
