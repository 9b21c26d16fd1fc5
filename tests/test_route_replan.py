"""A robot pushed off its visibility route, back through a door, finds its route's next
point behind the wall: it plans its route again from where it stands and arrives, where
steering on at the old point held it against the wall (issue 27, item 4). Coming no closer
along its route (back through the door) for ``REPLAN_AFTER`` is what starts the new plan."""

import pymunk

from apfcc2d.sim.route_follow import REPLAN_AFTER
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


def _through_the_door(world: dict, replan_steps: int | None) -> Simulation:
    """The robot run until it has gone through the door and steers for its last point."""
    sim = Simulation(build(world))
    r = sim.routes
    if replan_steps is not None:
        r.replan_steps = replan_steps
    while True:
        x = sim.step().pos[0, 0]
        if r.route_at[0] == r.route_len[0] - 1 and x > 0.8:
            return sim
        assert sim.k < 200


def _shove(sim: Simulation, to: tuple[float, float]) -> None:
    body = next(b for b in sim.engine.space.bodies if b.body_type == pymunk.Body.DYNAMIC)
    body.position, body.velocity = to, (0.0, 0.0)


def _pushed_back(replan: bool):
    """Run until the robot has gone through the door and steers for its goal, shove it back
    through the door to (-1.5, -3), and run on for 40 s."""
    sim = _through_the_door(DOOR_WORLD, None if replan else 10**9)
    _shove(sim, (-1.5, -3.0))  # the push-off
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


def _shoved_beside_the_wall(replan_after: float) -> tuple[bool, float]:
    """Through the door toward a goal up beyond the wall, then shoved back beside the wall
    above the door: whether it arrives, and how long after the shove."""
    world = {**DOOR_WORLD, "agents": [{**DOOR_WORLD["agents"][0], "start": [-5, -2],
                                       "goal": [5, 6]}]}
    sim = _through_the_door(world, max(1, int(round(replan_after / DOOR_WORLD["dt"]))))
    _shove(sim, (-0.6, 2.0))  # beside the wall, its goal beyond it
    t0 = sim.t
    while not sim.done and sim.k < sim.world.steps:
        sim.step()
    return bool(sim.arrived[0]), sim.t - t0


def test_pushed_beside_the_wall_it_plans_again_before_sliding_away_from_the_door():
    # the goal's pull slides it up the wall, away from the door, coming closer to the goal
    # for a while; REPLAN_AFTER's short window has it plan again sooner than 10 s did
    arrived, took = _shoved_beside_the_wall(REPLAN_AFTER)
    arrived_old, took_old = _shoved_beside_the_wall(10.0)
    assert arrived and arrived_old
    assert took < took_old - 5.0


def test_sight_lines_measured_within_their_boxes_block_as_every_pair_measured_would():
    import numpy as np

    from apfcc2d.planners.capsules import closest_points, segment_distance
    from apfcc2d.world import load

    sim = Simulation(load("worlds/office.json"))
    sim.step()  # the static capsules placed
    r, rng = sim.routes, np.random.default_rng(5)
    p, q = rng.uniform(-13, 13, (400, 2)), rng.uniform(-13, 13, (400, 2))
    q[:100] = p[:100] + rng.normal(0, 1.5, (100, 2))  # short lines, most of them free
    rad = rng.uniform(0, 1.5, 400)
    caps = np.flatnonzero(r.shapes.static)
    (a, b), sr = r.static_caps, r.shapes.radius
    every = (segment_distance(np.repeat(p, len(caps), 0), np.repeat(q, len(caps), 0),
                              np.tile(a[caps], (400, 1)), np.tile(b[caps], (400, 1)))
             - np.tile(sr[caps], 400) - np.repeat(rad, len(caps))).reshape(400, -1)
    want = ~(every <= 0).any(axis=1)
    circ = r._static_circles
    if len(circ):
        _, _, dc = closest_points(np.tile(r.bodies.start[circ], (400, 1)),
                                  np.repeat(p, len(circ), 0), np.repeat(q, len(circ), 0))
        want &= ~((dc - np.tile(r.body_r[circ], 400) - np.repeat(rad, len(circ))) <= 0
                  ).reshape(400, -1).any(axis=1)
    got = r._in_sight(p, q, rad)
    assert (got == want).all() and 0 < got.sum() < 400  # some lines free, some blocked
    # the fused measure (one closest_points call) is four separate calls', bit for bit
    p0, p1, s0, s1 = (rng.normal(0, 5, (300, 2)) for _ in range(4))
    s1[:50] = s0[:50]  # segments that are points
    four = np.minimum.reduce([closest_points(p0, s0, s1)[2], closest_points(p1, s0, s1)[2],
                              closest_points(s0, p0, p1)[2], closest_points(s1, p0, p1)[2]])
    fused = segment_distance(p0, p1, s0, s1)
    assert (fused == 0).any()  # some cross
    assert fused.tobytes() == np.where(fused == 0, 0.0, four).tobytes()


def test_the_sight_tests_segment_distance_is_the_planners_bit_for_bit():
    import numpy as np

    from apfcc2d.planners.capsules import segment_distance
    from apfcc2d.sim.route_follow import _segment_distance

    rng = np.random.default_rng(3)
    p0, p1, s0, s1 = (rng.normal(0, 5, (300, 2)) for _ in range(4))
    s1[:50] = s0[:50]  # segments that are points
    p1[50:80] = p0[50:80]
    p0[80:100], s0[80:100] = 0.0, -0.0  # signed zeros
    got = _segment_distance(p0, p1, s0, s1)
    assert (got == 0).any()  # some cross
    assert got.tobytes() == segment_distance(p0, p1, s0, s1).tobytes()


def _shoved_back_beside_the_door() -> tuple[bool, float]:
    """Through the door toward its goal, then shoved back to (-1, -0.5), its goal beyond
    the wall below: whether it arrives, and how long after the shove."""
    sim = _through_the_door(DOOR_WORLD, None)
    _shove(sim, (-1.0, -0.5))
    t0 = sim.t
    while not sim.done and sim.k < sim.world.steps:
        sim.step()
    return bool(sim.arrived[0]), sim.t - t0


def test_sliding_down_the_wall_toward_the_goal_beyond_is_no_progress(monkeypatch):
    # the goal's pull slides it down the wall, nearer the goal in a straight line but
    # away from the door it must go back through: progress is counted along the route
    from apfcc2d.sim.route_follow import Routes

    arrived, took = _shoved_back_beside_the_door()
    monkeypatch.setattr(Routes, "_way_left", lambda self, pos, d: d)  # the straight line
    arrived_old, took_old = _shoved_back_beside_the_door()
    assert arrived and arrived_old
    assert took < took_old - 5.0  # 10.1 against 20.6 s
