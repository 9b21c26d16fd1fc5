"""A robot pushed off its visibility route, back through a door, finds its route's next
point behind the wall: it plans its route again from where it stands and arrives, where
steering on at the old point held it against the wall (issue 27, item 4)."""

import pymunk

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build

DOOR_WORLD = {
    "name": "door_push", "dt": 0.1, "duration": 60, "bounds": {"min": [-10, -10],
                                                              "max": [10, 10]},
    "agents": [{"id": "robot", "start": [-5, 2], "goal": [5, -6], "route": "visibility",
                "max_speed": 1.0}],
    "obstacles": [
        {"id": "south", "shape": "polyline", "points": [[0, -10], [0, -1.3]], "radius": 0.1},
        {"id": "north", "shape": "polyline", "points": [[0, 1.3], [0, 10]], "radius": 0.1}],
}


def _pushed_back(replan: bool):
    """Run until the robot has gone through the door and steers for its goal, shove it back
    through the door to (-1.5, -3), and run on for 40 s."""
    sim = Simulation(build(DOOR_WORLD))
    if not replan:
        sim.routes.replan_steps = 10**9
    r = sim.routes
    while True:
        x = sim.step().pos[0, 0]
        if r.route_at[0] == r.route_len[0] - 1 and x > 0.8:
            break
        assert sim.k < 200
    body = next(b for b in sim.engine.space.bodies if b.body_type == pymunk.Body.DYNAMIC)
    body.position, body.velocity = (-1.5, -3.0), (0.0, 0.0)  # the push-off
    for _ in range(400):
        s = sim.step()
        if sim.done:
            break
    return sim, s.pos[0]


def test_a_robot_pushed_back_through_the_door_plans_again_and_arrives():
    sim, at = _pushed_back(replan=True)
    assert sim.arrived[0] and sim.routes.replans[0] == 1


def test_without_the_new_plan_it_stays_against_the_wall():
    sim, at = _pushed_back(replan=False)
    assert not sim.arrived[0] and at[0] < 0.0  # still on the wrong side of the wall
