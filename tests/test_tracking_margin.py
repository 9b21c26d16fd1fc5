"""A steered robot's tracking margin at the share of its top speed it drives (at least
``STANDING_MARGIN``): the error of following a holonomic command by turning grows with the
speed (``Simulation._plan_radius``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from apfcc2d.apps.cli import main
from apfcc2d.sim.simulation import STANDING_MARGIN

WORLDS = Path(__file__).resolve().parents[1] / "worlds"


def _sim(kin: dict | None):
    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world import build

    agents = [{"id": "a", "start": [0, 0], "goal": [0, 5], **({"kinematics": kin} if kin else {})},
              {"id": "b", "start": [3, 0], "goal": [3, 5]}]
    return Simulation(build({"name": "t", "agents": agents}))


def test_the_margin_follows_the_speed_and_holonomic_radii_stay() -> None:
    sim = _sim({"type": "diff_drive", "tracking_margin": 0.1})
    every = slice(None)
    r = sim._plan_radius(every)  # standing: the floor's share
    assert r[0] == sim.radius[0] + 0.1 * STANDING_MARGIN and r[1] == sim.radius[1]
    top = float(sim.engine.drive.v_max[0])
    sim.engine.speed[:] = [0.75 * top, 0.0]
    assert sim._plan_radius(every)[0] == sim.radius[0] + 0.1 * 0.75
    sim.engine.speed[:] = [3.0 * top, 0.0]  # never beyond the whole margin
    assert sim._plan_radius(every)[0] == sim.radius[0] + 0.1
    plain = _sim(None)
    np.testing.assert_array_equal(plain._plan_radius(every), plain.radius)


def test_a_diff_drive_passes_the_person_standing_in_the_blind_corner(tmp_path) -> None:
    """Seed 1, exact sensing: the person comes round the corner and stops at its goal in
    the 2.5 m corridor, 0.83 m from the wall. At the full margin (0.8 m of disc with the
    planner's) the diff drive, standing beside the person, saw no way past: it fled ahead
    of the person down the corridor and then stood below it for good (0/1 arrived)."""
    out = tmp_path / "run"
    main(["run", str(WORLDS / "social_blind_corner.json"), "--set", "seed=1", "--kinematics",
          "diff_drive", "--no-video", "--trajectory", "none", "-o", str(out), "--quiet"])
    s = json.loads((out / "metrics.json").read_text())["summary"]
    assert s["all_arrived"] and s["contacts"] == 0
