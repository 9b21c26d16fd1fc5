"""A route robot in a standoff with people (it yields, they wait for it: a lift door with
people stepping out) steps back to let them pass (``sim/standoff.py``); one that makes
progress, or meets people walking, never does."""

import json

import numpy as np

from apfcc2d.sim import standoff as so
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build
from tests.conftest import WORLDS

DT = 0.1


def _aims(person_at, person_vel, steps, robot_step=0.0):
    """Robot 0 at the origin heading for (5, 0), body 1 a person; the robot's aims over
    ``steps`` steps (it moves ``robot_step`` m along x per step)."""
    s = so.Standoffs(1, DT, np.array([False, True]), np.array([0.3, 0.3]), np.array([True]))
    out = []
    for k in range(steps):
        q = np.array([[robot_step * k, 0.0]])
        pos = np.array([q[0], person_at])
        vel = np.array([[0.0, 0.0], person_vel])
        out.append(s.aim(q, pos, vel, np.array([0]), np.array([1]), np.array([[5.0, 0.0]]))[0])
    return np.array(out), s


def test_a_robot_facing_a_waiting_person_steps_back_then_heads_on():
    after, hold = round(so.STANDOFF_AFTER / DT), round(so.RETREAT_FOR / DT)
    aims, s = _aims([1.0, 0.2], [0.05, 0.0], after + hold + 5)
    assert (aims[:after] == [5.0, 0.0]).all()  # the first step sets its best, then waits
    back = aims[after: after + hold]
    assert np.allclose(back, [-so.RETREAT_DIST, 0.0])  # 1 m back, away from its goal
    assert (aims[after + hold:] == [5.0, 0.0]).all() and s.retreats[0] == 1


def test_no_retreat_with_progress_a_walking_person_or_nobody_ahead():
    n = round((so.STANDOFF_AFTER + 1) / DT)
    for person, vel, step in (([1.0, 0.2], [0.0, 0.0], 0.02),  # the robot gets on
                              ([1.0, 0.2], [0.0, 0.8], 0.0),  # the person walks past
                              ([-1.0, 0.0], [0.0, 0.0], 0.0),  # the person is behind
                              ([3.0, 0.0], [0.0, 0.0], 0.0)):  # too far ahead to block
        aims, s = _aims(person, vel, n, step)
        assert s.retreats[0] == 0 and (aims == [5.0, 0.0]).all(), (person, vel, step)


def test_the_lift_standoff_breaks():
    """social_entering_elevator at seed 4: the robot stops in the cab's door as the two
    people inside come to step out, and they wait for it; it steps back, they come out and
    it gets in. Without the retreat it stands there to the end."""
    doc = json.loads((WORLDS / "social_entering_elevator.json").read_text())
    doc["seed"] = 4

    def run(retreat: bool) -> Simulation:
        sim = Simulation(build(doc))
        if not retreat:
            sim.routes.standoffs = None
        while not sim.done and sim.t < doc["duration"]:
            sim.step()
        return sim

    sim = run(True)
    assert sim.arrived.all() and sim.routes.standoffs.retreats[0] >= 1
    assert int(sim.engine.contacts.sum()) == 0
    assert not run(False).arrived.any()


def _pair_aims(q, goals, steps, eligible=(True, True)):
    """Two agents standing at ``q``, heading for ``goals``: their aims over ``steps`` steps
    and the standoff state (no people)."""
    s = so.Standoffs(2, DT, np.array([False, False]), np.array([0.3, 0.3]),
                     np.array(eligible))
    q, goals = np.array(q, float), np.array(goals, float)
    pi, pj = np.array([0, 1]), np.array([1, 0])
    out = [s.aim(q, q, np.zeros((2, 2)), pi, pj, goals) for _ in range(steps)]
    return np.array(out), s


def test_of_two_robots_facing_each_other_the_one_nearer_its_goal_steps_back():
    after, hold = round(so.STANDOFF_AFTER / DT), round(so.RETREAT_FOR / DT)
    # 0 has 5 m to go, 1 has 4.2 m: 1 yields, 0 keeps its place
    aims, s = _pair_aims([[0.0, 0.0], [1.2, 0.0]], [[5.0, 0.0], [-3.0, 0.0]],
                         after + hold + 1)
    assert (aims[:after, 1] == [-3.0, 0.0]).all() and (aims[:, 0] == [5.0, 0.0]).all()
    # back and to its right (it faces -x: its right is +y)
    assert np.allclose(aims[after: after + hold, 1], [1.2 + so.RETREAT_DIST, so.YIELD_ASIDE])
    assert (aims[after + hold:, 1] == [-3.0, 0.0]).all()
    assert s.yields.tolist() == [0, 1] and s.retreats.tolist() == [0, 1]
    # equal distances: the higher index yields; a goal-only agent never does
    _, s = _pair_aims([[0.0, 0.0], [1.2, 0.0]], [[4.0, 0.0], [-2.8, 0.0]], after + 1)
    assert s.yields.tolist() == [0, 1]
    _, s = _pair_aims([[0.0, 0.0], [1.2, 0.0]], [[5.0, 0.0], [-3.0, 0.0]], after + 1,
                      eligible=(True, False))
    assert s.yields.tolist() == [1, 0]


def test_a_queue_or_robots_passing_is_no_standoff():
    n = round((so.STANDOFF_AFTER + 1) / DT)
    for q, goals in (([[0.0, 0.0], [1.2, 0.0]], [[5.0, 0.0], [6.0, 0.0]]),  # a queue
                     ([[0.0, 0.0], [1.2, 1.2]], [[5.0, 0.0], [1.2, 5.0]]),  # one beside
                     ([[0.0, 0.0], [2.0, 0.0]], [[5.0, 0.0], [-3.0, 0.0]])):  # too far
        aims, s = _pair_aims(q, goals, n)
        assert s.yields.sum() == 0 and (aims == goals).all(), (q, goals)


def _door_doc() -> dict:
    """Two robots (radius 0.5) swap sides through a door 1.4 m wide (one body: two would
    need 2 m) in a wall along x = 0, each by a waypoint in the door. (Lines 0.3 m apart
    the other way, a at 0.2 and b at -0.1, no longer stand off: each already passes on
    one side, and ``partner_side_keep`` lets them keep it.)"""
    wall = {"shape": "polyline", "radius": 0.1}
    return {"name": "robot_door", "dt": DT, "duration": 30, "seed": 0,
            "control": "velocity", "bounds": {"min": [-5, -4], "max": [5, 4]},
            "obstacles": [dict(wall, id="s", points=[[0, -4], [0, -0.8]]),
                          dict(wall, id="n", points=[[0, 0.8], [0, 4]])],
            "agents": [{"id": "a", "start": [-3, 0.0], "goal": [3, 0.3],
                        "waypoints": [[0, 0]]},
                       {"id": "b", "start": [3, 0.1], "goal": [-3, -0.2],
                        "waypoints": [[0, 0]]}]}


def test_two_robots_in_a_doorway_one_yields_and_both_arrive():
    """Without the rule the two wait in front of the door for each other to the end (each
    alone gets through in about 4 s); with it one steps back once and both arrive."""
    doc = _door_doc()

    def run(between_agents: bool) -> Simulation:
        sim = Simulation(build(doc))
        sim.routes.standoffs.between_agents = between_agents
        while not sim.done and sim.t < doc["duration"]:
            sim.step()
        return sim

    stuck = run(False)
    assert not stuck.arrived.any() and stuck.t >= doc["duration"] - DT / 2
    assert (np.abs(stuck.engine.pos[:2, 0]) < 1.0).all()  # both at the door
    sim = run(True)
    assert sim.arrived.all() and sim.routes.standoffs.yields.sum() == 1
    assert int(sim.engine.contacts.sum()) == 0


def test_the_robot_that_yields_steps_aside_and_the_door_clears_at_once():
    """Whichever lines the two come on, one yield is enough: the yielding robot's retreat
    point lies ``YIELD_ASIDE`` to its right of straight back (where the other, once
    through, would find it standing in its way and the standoff would start again)."""
    for ya, yb in ((-0.2, 0.0), (0.0, 0.2), (-0.1, 0.3), (0.1, 0.2)):
        doc = _door_doc()
        doc["agents"][0].update(start=[-3, ya], goal=[3, ya + 0.3])
        doc["agents"][1].update(start=[3, yb], goal=[-3, yb - 0.3])
        sim = Simulation(build(doc))
        backs = []
        while not sim.done and sim.t < doc["duration"]:
            sim.step()
            so = sim.routes.standoffs
            if so.yielding.any():
                backs.append(so.back[so.yielding][0].copy())
        assert sim.arrived.all() and sim.routes.standoffs.yields.sum() == 1, (ya, yb)
        assert int(sim.engine.contacts.sum()) == 0
        assert sim.t < 20.0
        assert abs(backs[0][1]) > 0.6  # off the door's axis (y = 0), not straight back
