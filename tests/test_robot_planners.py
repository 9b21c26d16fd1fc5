"""The robot planners beside APF-CC and ORCA: HRVO and social force avoid a head-on and a
crossing without contact, keep off walls, refuse a bad parameter in one line, and give the
same run twice."""

import copy

import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.planners import get_planner
from apfcc2d.recording.runner import run
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import WorldError, build

PLANNERS = ["hrvo", "social_force"]


def _doc(planner, agents, obstacles=(), duration=25.0, bounds=((-8, -8), (8, 8))):
    return {"name": "t", "dt": 0.05, "duration": duration, "seed": 0, "control": "velocity",
            "bounds": {"min": list(bounds[0]), "max": list(bounds[1])},
            "planner": {"type": planner},
            "agents": [{"id": f"a{k}", "start": s, "goal": g, "radius": 0.3, "max_speed": 1.0}
                       for k, (s, g) in enumerate(agents)],
            "obstacles": list(obstacles)}


def _summary(doc):
    return run(build(doc), None, video=False, trajectory=False, plots=False).metrics["summary"]


# an exact head-on has no side to pass on under social force (every force lies on the line,
# so the two stand face to face): its head-on is offset by 0.2 m, as any two real ones are
HEAD_ON = {"hrvo": 0.0, "social_force": 0.2}


@pytest.mark.parametrize("planner", PLANNERS)
def test_head_on_and_crossing_without_contact(planner):
    dy = HEAD_ON[planner]
    head_on = _summary(_doc(planner, [([-6, 0], [6, 0]), ([6, dy], [-6, dy])]))
    # the crossing's second agent starts 0.5 m farther: they would meet 0.5 s apart, closer
    # than their radii allow (an exactly mirrored crossing stalls social force the same way)
    crossing = _summary(_doc(planner, [([-6, 0], [6, 0]), ([0, -6.5], [0, 6])]))
    for s in (head_on, crossing):
        assert s["arrived"] == 2 and s["contacts"] == 0 and s["min_clearance"] > 0


@pytest.mark.parametrize("planner", PLANNERS)
def test_walls_and_a_door_are_kept_off(planner):
    """A wall across the way with a door 1.8 m wide (the route leads through it) and a
    standing post beside the line: no contact with either. (Social force at the published
    U0 and R holds a robot of radius 0.3 m off a door of 1.6 m: the walls outpush the drive.)"""
    wall = [{"id": "w1", "shape": "polyline", "points": [[0, -6], [0, -1.0]], "radius": 0.1},
            {"id": "w2", "shape": "polyline", "points": [[0, 1.0], [0, 6]], "radius": 0.1},
            {"id": "post", "position": [3.0, 1.3], "radius": 0.4}]
    doc = _doc(planner, [([-5, 2.0], [5, 1.0])], wall, duration=40)
    doc["agents"][0]["route"] = "visibility"
    s = _summary(doc)
    assert s["arrived"] == 1 and s["contacts"] == 0, s["contacts_by_kind"]


@pytest.mark.parametrize("planner,key,value", [
    ("hrvo", "max_neighbors", 0), ("hrvo", "time_horizon_obst", 0),
    ("hrvo", "reciprocal", "some"), ("social_force", "tau", -1),
    ("social_force", "distance", "edge"), ("social_force", "sight", 200)])
def test_a_bad_parameter_is_refused_in_one_line(base_doc, planner, key, value):
    base_doc["planner"] = {"type": planner, key: value}
    with pytest.raises(WorldError, match=rf"planner.{key}") as e:
        build(base_doc)
    assert "\n" not in str(e.value)


def test_the_command_line_refuses_a_bad_parameter_with_status_2(write_world, base_doc, capsys):
    base_doc["planner"] = {"type": "hrvo", "neighbor_dist": -1}
    assert main(["run", str(write_world(base_doc)), "--quiet", "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "planner.neighbor_dist" in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("planner", PLANNERS)
def test_the_same_world_gives_the_same_run(planner):
    doc = _doc(planner, [([-6, 0.1], [6, 0]), ([6, 0], [-6, 0]), ([0, -5], [0, 5])],
               [{"id": "w", "shape": "polyline", "points": [[-8, 2.5], [8, 2.5]],
                 "radius": 0.1}], duration=6)

    def positions():
        sim = Simulation(build(copy.deepcopy(doc)))
        out = []
        while sim.k < sim.world.steps and not sim.done:
            st = sim.observe()
            out.append(st.pos.copy())
            sim.advance(st)
        return np.array(out)

    assert np.array_equal(positions(), positions())


def test_hrvo_defaults_are_documented_and_velocity_commands():
    info = get_planner("hrvo")
    assert info.output_for({}) == "velocity" and get_planner("social_force").output_for(
        {}) == "velocity"
    assert info.params["max_neighbors"].default == 10
    assert info.params["uncertainty_offset"].default == 0.0  # navground's
