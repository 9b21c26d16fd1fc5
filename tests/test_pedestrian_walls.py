"""Pedestrians see walls: social-force pedestrians feel Helbing and Molnar's border term of
every wall, polygon, polyline and bound, ORCA pedestrians get RVO2's static obstacles, and
a pedestrian whose goal is behind a wall can walk there by a visibility route."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.sim import Simulation
from apfcc2d.world import WorldError, build

ROBOT = {"id": "r", "start": [-9, -9], "goal": [-8, -9], "radius": 0.3}


def wall(wid: str, points, thickness: float = 0.2) -> dict:
    return {"id": wid, "shape": "polyline", "points": points, "radius": thickness / 2}


def walker(wid: str, start, behavior: dict) -> dict:
    return {"id": wid, "position": start, "radius": 0.3, "behavior": behavior}


def run(doc: dict, seconds: float) -> Simulation:
    sim = Simulation(build(doc))
    for _ in range(int(seconds / doc["dt"])):
        sim.step()
    return sim


def room_with_door(behavior: dict, start=(-4.0, 0.0)) -> dict:
    """Two rooms split at x = 0 by a wall with a 2 m door at y in [-1, 1]."""
    return {"name": "door", "dt": 0.05, "duration": 30,
            "bounds": {"min": [-10, -10], "max": [10, 10]}, "agents": [ROBOT],
            "obstacles": [wall("upper", [[0, 1], [0, 10]]),
                          wall("lower", [[0, -10], [0, -1]]),
                          walker("p", list(start), behavior)]}


def position(sim: Simulation, body: str = "p") -> np.ndarray:
    return sim.engine.pos[sim.bodies.ids.index(body)]


@pytest.mark.parametrize("kind", ["social_force", "orca"])
def test_a_pedestrian_walking_along_a_wall_keeps_off_it(kind):
    """Its goal lies just past the end of a wall it walks beside, a little into it: pushed
    by nothing but its goal, it would graze the wall all the way."""
    doc = {"name": "along", "dt": 0.05, "duration": 20, "agents": [ROBOT],
           "obstacles": [wall("w", [[-6, 0], [6, 0]]),
                         walker("p", [-6, 0.45], {"type": kind, "goal": [7, 0.25]})]}
    sim = run(doc, 16)
    assert sim.pedestrian_wall_gap is not None and sim.pedestrian_wall_gap > 0
    assert position(sim)[0] > 6  # it got past


def test_without_the_border_term_the_same_walk_goes_into_the_wall(monkeypatch):
    """The check above could fail: with the pedestrian blind to walls (the old behaviour)
    pymunk's contact alone holds it, inside the wall's capsule."""
    from apfcc2d.behaviors import Walls
    from apfcc2d.sim import motion

    blind = Walls.none()
    monkeypatch.setattr(motion._PedestrianGroup, "step", lambda self, pos, vel, radius, n, dt,
                        walls, *more, _s=motion._PedestrianGroup.step: _s(
                            self, pos, vel, radius, n, dt, blind, *more))
    doc = {"name": "along", "dt": 0.05, "duration": 20, "agents": [ROBOT],
           "obstacles": [wall("w", [[-6, 0], [6, 0]]),
                         walker("p", [-6, 0.45], {"type": "social_force", "goal": [7, 0.25]})]}
    assert run(doc, 16).pedestrian_wall_gap < 0


@pytest.mark.parametrize("kind", ["social_force", "orca"])
def test_a_pedestrian_crossing_a_door_passes_without_contact(kind):
    sim = run(room_with_door({"type": kind, "goal": [4, 0.3]}, start=(-4, -0.4)), 14)
    assert sim.pedestrian_wall_gap > 0
    assert np.hypot(*(position(sim) - [4, 0.3])) < 0.5


def test_a_goal_behind_a_wall_is_reached_by_a_visibility_route():
    """The goal is straight behind the wall, the door 4 m aside: straight at it, the
    pedestrian stands at the wall; by the route, it walks out through the door."""
    behind = {"type": "social_force", "goal": [4, 4]}
    stuck = run(room_with_door(behind, start=(-4, 4)), 25)
    assert position(stuck)[0] < 0
    routed = run(room_with_door({**behind, "route": "visibility"}, start=(-4, 4)), 25)
    assert np.hypot(*(position(routed) - [4, 4])) < 0.5
    assert routed.pedestrian_wall_gap > 0


def test_a_route_that_cannot_exist_or_loop_is_refused_by_field():
    doc = room_with_door({"type": "social_force", "goal": [4, 4], "route": "visibility",
                          "clearance": 1.0})
    with pytest.raises(WorldError, match=r"obstacles\[2\]\.behavior\.route: no route"):
        build(doc)
    doc = room_with_door({"type": "social_force", "goals": [[4, 4], [-4, 4]], "loop": True,
                          "route": "visibility"})
    with pytest.raises(WorldError, match=r"obstacles\[2\]\.behavior\.route: .* does not loop"):
        build(doc)


def test_open_worlds_report_no_wall_gap():
    """CrowdNav's worlds have no walls and no bounds: nothing there changes, nothing is
    reported."""
    doc = {"name": "open", "dt": 0.25, "duration": 5, "agents": [ROBOT],
           "obstacles": [walker("p", [0, 0], {"type": "orca", "goal": [3, 0]})]}
    assert run(doc, 2).pedestrian_wall_gap is None
