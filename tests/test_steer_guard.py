"""Steered robots' step guard on the command they really drive (``escape.steer_guard``): a
unicycle that would curve into a standing body while it turns, or could not brake short of
it, turns on the spot instead."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.steer_guard import TURN_ONLY, brake_to_turn, first_step
from apfcc2d.sim import kinematics as km
from apfcc2d.world import build

P = {"standing_speed": 0.2}
WORLDS = Path(__file__).resolve().parents[1] / "worlds"


def _limits(n: int = 1, **kin) -> km.Limits:
    w = build({"name": "t", "agents": [
        {"id": f"a{i}", "start": [3 * i, 0], "goal": [3 * i, 5],
         "kinematics": kin or {"type": "unicycle", "max_angular_speed": 2.0}}
        for i in range(n)]})
    return km.Limits.of(w, np.full(n, 1.0), np.full(n, 0.3))


@pytest.mark.parametrize("kin", [{}, {"type": "unicycle", "reverse": True},
                                 {"type": "bicycle", "max_steering_angle": 0.6},
                                 {"type": "diff_drive", "max_wheel_speed": 0.6}])
@pytest.mark.parametrize("turning", [False, True])
def test_the_first_step_is_the_drive_and_the_engines_chord(kin, turning):
    rng = np.random.default_rng(5)
    n, dt = 40, 0.05
    lim = _limits(n, **kin)
    heading, speed = rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, 1.0, n)
    u = rng.normal(0, 1, (n, 2))
    w0 = rng.uniform(-2.0, 2.0, n) if turning else np.zeros(n)  # the turn under way
    if turning:  # half of them on the spot, where the way they turn is kept (turn_way)
        speed = np.where(rng.random(n) < 0.5, 0.0, speed)
    w, s, _ = first_step(lim.steering(heading, speed, w0), u, dt)
    s_drive, omega = km.drive(u, heading, speed, dt, lim, w0 if turning else None)
    mid = heading + 0.5 * omega * dt
    np.testing.assert_allclose(s, s_drive, atol=1e-12)
    np.testing.assert_allclose(w, s_drive[:, None] * np.c_[np.cos(mid), np.sin(mid)],
                               atol=1e-12)


def _facing_a_post(gap: float, speed: float, command: list[float],
                   heading: float = -0.5 * math.pi) -> tuple[PlannerInput, np.ndarray]:
    """A unicycle at the origin (heading south at ``speed``, unless told) above a standing
    post whose surface is ``gap`` below its own."""
    lim = _limits()
    st = lim.steering(np.array([heading]), np.array([speed]), np.zeros(1))
    post = np.array([0.0, -(0.3 + 0.5 + gap)])
    return PlannerInput(
        q=np.zeros((1, 2)), v=speed * np.array([[math.cos(heading), math.sin(heading)]]), goal=np.array([[-5.0, 0.0]]),
        radius=np.array([0.3]), max_speed=np.array([1.0]),
        body_q=np.array([[0.0, 0.0], post]), body_v=np.zeros((2, 2)),
        body_r=np.array([0.3, 0.5]), pair_i=np.array([0]), pair_j=np.array([1]),
        self_body=np.array([0]), dt=0.05, steer=st), np.array(command, float)


def _guard(inp: PlannerInput, command: np.ndarray) -> np.ndarray:
    """The guard on one command (its rows, or the very array given if none changes)."""
    d = inp.body_q[inp.pair_j] - inp.q[inp.pair_i]
    return brake_to_turn(inp, command, inp.pair_i, inp.pair_j, d, P)


def test_a_unicycle_curving_toward_a_post_slows_to_what_it_can_stop_from():
    """Heading south-west at 0.6 m/s, 5 cm above a post, told to go west: it would speed up
    along its heading while it turns. The command keeps its direction (it still turns
    toward west) and asks only for the speed from which it can brake short of the post."""
    inp, u = _facing_a_post(0.05, 0.6, [-1.0, 0.0], heading=-0.75 * math.pi)
    out = _guard(inp, u[None, :])
    assert math.atan2(out[0, 1], out[0, 0]) == pytest.approx(math.pi)
    assert np.hypot(*out[0]) < 1.0
    w, s, _ = first_step(inp.steer, out, inp.dt)
    a = float(inp.steer.a_max[0])
    assert s[0] > 0.4  # not a stop: it slows
    assert -w[0, 1] * (inp.dt + 0.5 * s[0] / a) <= 0.05 + 1e-9  # and brakes short of it
    s0, _ = km.drive(u[None, :], inp.steer.heading, inp.steer.speed, inp.dt, _limits())
    assert s0[0] > s[0]


def test_a_unicycle_at_a_post_it_faces_turns_on_the_spot():
    inp, u = _facing_a_post(0.0, 0.0, [-1.0, -0.3], heading=-0.6 * math.pi)
    out = _guard(inp, u[None, :])[0]
    assert np.hypot(*out) == pytest.approx(TURN_ONLY)
    s, omega = km.drive(out[None, :], inp.steer.heading, inp.steer.speed, inp.dt, _limits())
    assert s[0] == pytest.approx(0.0, abs=1e-6) and omega[0] < 0  # turns toward it, standing


def test_far_from_the_post_or_turned_away_the_command_is_kept():
    for gap, u, heading in ((2.0, [-1.0, 0.0], -0.5 * math.pi),  # far
                            (0.05, [1.0, 0.2], 0.0)):  # heading east, along it and away
        inp, cmd = _facing_a_post(gap, 0.6, u, heading)
        c = cmd[None, :]
        assert _guard(inp, c) is c


def test_a_walking_body_is_left_to_the_cones():
    inp, u = _facing_a_post(0.05, 0.6, [-1.0, 0.0])
    inp.body_v[1] = [1.0, 0.0]  # the post walks: not this guard's
    c = u[None, :]
    assert _guard(inp, c) is c


def test_the_bounds_stand_like_a_post():
    """The same unicycle with no post but the world's bounds 5 cm below it: the bounds
    stand for good, so the guard slows it just as it does at the post (corner_goals:
    robots parked by the bounds curved into them while they turned)."""
    inp, u = _facing_a_post(0.05, 0.6, [-1.0, 0.0], heading=-0.75 * math.pi)
    post = _guard(inp, u[None, :])
    inp.pair_i, inp.pair_j = np.zeros(0, np.intp), np.zeros(0, np.intp)
    assert _guard(inp, u[None, :])[0].tolist() == u.tolist()  # no bounds: nothing stands
    inp.bounds = np.array([[-10.0, -0.35], [10.0, 10.0]])  # its surface 5 cm above them
    out = _guard(inp, u[None, :])
    np.testing.assert_allclose(out, post, rtol=1e-12)


def test_a_unicycle_passing_a_person_in_the_narrow_hallway_keeps_off_its_walls(tmp_path):
    """The shipped hallway (2 m wide), a pedestrian passing, sensing noisy: the unicycle,
    pushed toward the wall, curved into it while it turned to back away (seed 4: a
    contact, min clearance -0.01 m). Now it turns on the spot and keeps its margin."""
    from apfcc2d.apps.cli import main

    out = tmp_path / "run"
    code = main(["run", str(WORLDS / "social_narrow_hallway.json"), "--set", "seed=4", "--sensing",
                 "noisy", "--kinematics", "unicycle", "--no-video", "--trajectory", "none",
                 "-o", str(out), "--quiet"])
    s = json.loads((out / "metrics.json").read_text())["summary"]
    assert code == 0 and s["contacts"] == 0 and s["all_arrived"]
    assert s["min_clearance"] > 0.05  # 0.062 m (0.045 m when turn_way kept the way moving)


def test_a_bicycle_keeps_its_command():
    """A bicycle cannot turn standing: held short of the post it would stand there for
    good, so the guard leaves it alone."""
    w = build({"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [-5, 0],
                                         "kinematics": {"type": "bicycle"}}]})
    lim = km.Limits.of(w, np.full(1, 1.0), np.full(1, 0.3))
    inp, u = _facing_a_post(0.05, 0.6, [-1.0, 0.0], heading=-0.75 * math.pi)
    inp.steer = lim.steering(inp.steer.heading, inp.steer.speed, np.zeros(1))
    c = u[None, :]
    assert _guard(inp, c) is c


def test_a_command_near_its_back_is_turned_toward_the_way_it_already_turns():
    from apfcc2d.planners.contract import TURN_KEEP, TURN_ONLY, turn_way

    e = np.array([3.0, 3.0, -3.0, 1.0, 3.0])
    w = np.array([-2.0, 2.0, 2.0, -2.0, 0.0])
    got = turn_way(e, w, np.zeros(5))
    assert got[0] == 3.0 - 2 * math.pi  # turning clockwise: on clockwise, 0.28 rad longer
    assert got[1] == 3.0 and got[3] == 1.0 and got[4] == 3.0  # its own way, far, or still
    assert got[2] == -3.0 + 2 * math.pi
    far = turn_way(np.array([math.pi - 1.2 * TURN_KEEP]), np.array([-2.0]), np.zeros(1))
    assert far[0] == math.pi - 1.2 * TURN_KEEP  # not its back
    spot = turn_way(np.array([3.0]), np.array([-2.0]), np.array([0.5 * TURN_ONLY]))
    assert spot[0] == 3.0 - 2 * math.pi  # a turn-only command's creep is on the spot


@pytest.mark.parametrize("speed", [0.3, -0.3])
def test_a_robot_still_moving_turns_the_short_way(speed):
    # braking, it curves the way it turns: the way kept at 1.2 m/s sent robot d of
    # warehouse seed 1 (noisy unicycle) down another aisle, into a crossing cart
    from apfcc2d.planners.contract import turn_way

    got = turn_way(np.array([3.0, -3.0]), np.array([-2.0, 2.0]), np.full(2, speed))
    assert got.tolist() == [3.0, -3.0]


def test_a_unicycle_turning_toward_its_back_while_it_moves_keeps_off_the_cart():
    """warehouse seed 1, noisy unicycle: with the way kept at any speed, robot d (at 1.2
    m/s, told to go back) turned on round, took the aisle a cart crosses and touched it (3
    contacts, -0.16 m)."""
    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world.robot import with_kinematics, with_sensing

    doc = json.loads((WORLDS / "warehouse.json").read_text())
    world = with_sensing(with_kinematics(build({**doc, "seed": 1}), "unicycle"), "noisy")
    sim = Simulation(world)
    while not sim.done and sim.t < 26.0:
        sim.step()
    assert sim.arrived.all() and sim.engine.contacts.sum() == 0


def test_a_unicycle_facing_the_wall_turns_away_and_arrives():
    # seed 1, noisy: facing the hallway's wall once the person had passed, the robot was
    # told by turns to back away (its back, 171 degrees round one way) and to go on (87
    # degrees the other), and turned 0.1 rad to and fro every step from 9.6 s to the end
    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world.robot import with_kinematics, with_sensing

    doc = json.loads((WORLDS / "social_narrow_hallway.json").read_text())
    world = with_sensing(with_kinematics(build({**doc, "seed": 1}), "unicycle"), "noisy")
    sim = Simulation(world)
    while not sim.done and sim.t < 25.0:
        sim.step()
    assert sim.arrived[0] and sim.engine.contacts.sum() == 0
