"""Engine and motion: control modes, contacts, batch I/O order, obstacle motion, arrival."""

import numpy as np
import pytest

from apfcc2d.recording.runner import run
from apfcc2d.sim.engine import Engine
from apfcc2d.sim.motion import ObstacleMotion
from apfcc2d.world import build


def _world(doc, **over):
    return build({**doc, **over})


def test_velocity_control_clips_to_max_speed(base_doc):
    eng = Engine(_world(base_doc, control="velocity"))
    cmd = np.array([[10.0, 0.0], [0.3, 0.4]])
    eng.step(cmd, np.zeros((2, 2)))
    _, vel = eng.read()
    assert vel[0] == pytest.approx([1.5, 0.0])  # clipped to max_speed
    assert vel[1] == pytest.approx([0.3, 0.4])  # below it: as commanded


def test_force_control_respects_max_force_and_max_speed(base_doc):
    w = _world(base_doc, control="force", drag=0.0)
    eng = Engine(w)
    eng.step(np.array([[100.0, 0.0], [0.0, 0.0]]), np.zeros((2, 2)))
    _, vel = eng.read()
    assert vel[0, 0] == pytest.approx(5.0 * 0.05)  # max_force / mass * dt
    # 140 steps: both agents at full speed for 7 s, still clear of the walls (a wall
    # contact's outcome in pymunk depends on what the process ran before)
    for _ in range(140):
        eng.step(np.array([[100.0, 0.0], [0.0, -100.0]]), np.zeros((2, 2)))
        _, vel = eng.read()
        assert np.all(np.hypot(vel[:2, 0], vel[:2, 1]) <= 1.5 + 1e-9)


def test_batch_state_matches_each_body(base_doc):
    eng = Engine(_world(base_doc))
    motion = ObstacleMotion(eng.world)
    for _ in range(30):
        pos, _ = eng.read()
        eng.step(np.array([[1.0, 0.3], [-1.0, 0.1]]), motion.velocities(pos[2:], 0.05))
    pos, vel = eng.read()
    for k, b in enumerate(eng._bodies):
        assert pos[k] == pytest.approx(tuple(b.position))
        assert vel[k] == pytest.approx(tuple(b.velocity))


def test_contacts_are_counted(base_doc):
    base_doc["agents"] = [{"id": "a", "start": [-3, 0], "goal": [3, 0]},
                          {"id": "b", "start": [3, 0], "goal": [-3, 0]}]
    base_doc["planner"] = {"type": "apf", "eta": 0.0}  # blind: they must collide
    m = run(build(base_doc), None).metrics["summary"]
    assert m["contacts"] >= 1 and not m["collision_free"]
    assert m["contacts_by_kind"]["agent"] >= 1
    assert [a["contacts"] for a in m["agents"]] == [m["contacts"]] * 2


def test_parked_agent_evades_a_moving_obstacle_and_returns(base_doc):
    base_doc.update(duration=30, stop_when_arrived=False, control="force")
    base_doc["agents"] = [{"id": "a", "start": [0, 0], "goal": [0, 0]}]
    base_doc["obstacles"] = [{"id": "o", "position": [-8, 0], "radius": 1.0,
                              "velocity": [0.8, 0.0]}]
    sim_m = run(build(base_doc), None).metrics
    a = sim_m["summary"]["agents"][0]
    assert a["status"] == "arrived" and a["contacts"] == 0
    assert a["final_goal_distance"] < 0.25
    assert a["min_clearance"] > 0


def test_velocity_control_does_not_sink_into_obstacles(base_doc):
    base_doc.update(control="velocity", duration=10)
    base_doc["agents"] = [{"id": "a", "start": [0, -8], "goal": [0, 8], "max_speed": 5.0}]
    base_doc["obstacles"] = [{"id": "o", "position": [0, 1], "radius": 2.5}]
    base_doc["planner"] = {"type": "apf", "eta": 0.0}  # blind: it drives straight in
    a = run(build(base_doc), None).metrics["summary"]["agents"][0]
    assert a["contacts"] >= 1
    assert a["min_clearance"] >= -(5.0 * 0.05 + 0.11)  # one step's travel + pymunk's slop


def test_commands_reach_the_right_bodies_when_pymunk_reorders_them(base_doc):
    base_doc["control"] = "velocity"
    eng = Engine(build(base_doc))
    # chipmunk deletes by swapping in the last body: removing and re-adding two bodies
    # makes a 4-cycle ([3, 2, 0, 1]), not a swap, so a wrong inverse would show
    moved = [(b, next(iter(b.shapes))) for b in eng._bodies[:2]]
    for b, shape in moved:
        eng.space.remove(b, shape)
    for b, shape in moved:
        eng.space.add(b, shape)
    pos, _ = eng.read()
    perm = eng._perm
    assert not np.array_equal(perm[perm], np.arange(eng.m))  # not its own inverse
    assert pos[0] == pytest.approx(tuple(eng._bodies[0].position))
    cmd = np.array([[1.0, 0.0], [0.0, -1.0]])
    obs_v = np.array([[0.0, 0.0], [0.3, 0.0]])
    eng.step(cmd, obs_v)
    assert tuple(eng._bodies[0].velocity) == pytest.approx((1.0, 0.0))
    assert tuple(eng._bodies[1].velocity) == pytest.approx((0.0, -1.0))
    assert tuple(eng._bodies[3].velocity) == pytest.approx((0.3, 0.0))
    _, vel = eng.read()
    assert vel[0] == pytest.approx([1.0, 0.0]) and vel[1] == pytest.approx([0.0, -1.0])


def test_touching_agents_under_velocity_control_stop_not_bounce(base_doc):
    from apfcc2d.sim.engine import Engine

    base_doc["agents"] = [{"id": "a", "start": [-0.5, 0], "goal": [5, 0]},
                          {"id": "b", "start": [0.51, 0], "goal": [-5, 0]}]
    base_doc["obstacles"] = []
    eng = Engine(build(base_doc))
    eng.step(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.zeros((0, 2)))  # make them touch
    v = eng.respect_contacts(np.array([[1.0, 0.0], [-1.0, 0.0]]))
    assert v == pytest.approx(np.zeros((2, 2)))


def test_contact_corrections_do_not_depend_on_the_order_of_the_contacts():
    """Agents touching several bodies at once: the same velocities, bit for bit, whatever
    order the contacts come in and whichever body of a pair is listed first."""
    from apfcc2d.sim.engine import contact_stops

    rng = np.random.default_rng(3)
    n, m, k = 4, 7, 40
    v = rng.normal(size=(m, 2))
    a = rng.integers(0, n, k)  # every contact has an agent
    b = rng.integers(-1, 2 * m, k)  # a wall, a body or a ghost
    b[b == a] = -1
    ang = rng.uniform(0, 2 * np.pi, k)
    nrm = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    want = contact_stops(v, a, b, nrm, n, m)
    assert not np.array_equal(want[:n], v[:n])  # the contacts change the velocities
    assert np.bincount(a, minlength=n).min() >= 5  # each agent sums many corrections
    for _ in range(20):
        p = rng.permutation(k)
        flip = rng.random(k) < 0.5
        aa, bb = np.where(flip, b[p], a[p]), np.where(flip, a[p], b[p])
        nn = np.where(flip[:, None], -nrm[p], nrm[p])
        got = contact_stops(v, aa, bb, nn, n, m)
        assert got.tobytes() == want.tobytes()


def test_batch_writes_leave_static_bodies_at_rest_where_they_are(base_doc):
    # a batch write visits every body of the space, static ones too: with rows only for
    # the moving bodies, static walls took whatever memory lay past the buffer as their
    # velocity and position (seen: NaN, denormals, pointers), and contacts with them
    # differed between processes
    base_doc["obstacles"] = base_doc["obstacles"] + [
        {"id": "w1", "shape": "polyline", "points": [[0, -9], [0, -6]], "radius": 0.1},
        {"id": "w2", "shape": "polygon", "vertices": [[5, 5], [6, 5], [6, 6]]}]
    eng = Engine(build(base_doc))
    static = [b for b in eng.space.bodies if b.body_type == b.STATIC]
    assert len(static) == 2
    where = [tuple(b.position) for b in static]
    for _ in range(5):
        pos, _ = eng.read()
        eng.step(np.array([[1.0, 0.3], [-1.0, 0.1]]), np.ones((eng.k, 2)))
        eng._keep_inside()
    for b, p in zip(static, where, strict=True):
        assert tuple(b.velocity) == (0.0, 0.0) and tuple(b.force) == (0.0, 0.0)
        assert tuple(b.position) == p
