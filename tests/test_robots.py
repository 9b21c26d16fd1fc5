"""Issue 14: kinematic models, perception, lidar, their format and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apfcc2d.recording.runner import run
from apfcc2d.sim import kinematics as km
from apfcc2d.sim.sensors.lidar import Lidar
from apfcc2d.sim.sensors.perception import Perception
from apfcc2d.world import WorldError, build


def _world(**agent):
    return build({"name": "t", "duration": 30,
                  "agents": [{"id": "a", "start": [0, 0], "goal": [-5, 0], **agent}]})


def _limits(kind: str, n: int, **params) -> km.Limits:
    w = build({"name": "t", "agents": [
        {"id": f"a{i}", "start": [3 * i, 0], "goal": [3 * i, 5],
         "kinematics": {"type": kind, **params}} for i in range(n)]})
    return km.Limits.of(w, np.full(n, 1.5), np.full(n, 0.5))


# -- the mapping -------------------------------------------------------------------------------

def test_mapping_by_hand():
    lim = _limits("unicycle", 3, max_angular_speed=2.0, max_acceleration=3.0, turn_gain=4.0)
    u = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    heading = np.zeros(3)
    s, w = km.drive(u, heading, np.array([1.0, 1.0, 0.0]), 0.05, lim)
    # ahead: no turn, speed 1 (within 1 +- 0.15); left 90 deg: 4 * pi/2 > 2 -> 2 rad/s,
    # along = cos 90 = 0 -> speed 1 - 0.15; behind: turn at 2, no speed
    assert w[0] == 0.0 and s[0] == pytest.approx(1.0)
    assert w[1] == pytest.approx(2.0) and s[1] == pytest.approx(0.85)
    assert abs(w[2]) == pytest.approx(2.0) and s[2] == 0.0
    # small error: proportional, gain 4, and never past the target in one step
    s, w = km.drive(np.array([[math.cos(0.1), math.sin(0.1)]] * 3), heading, np.ones(3),
                    0.05, lim)
    assert w[0] == pytest.approx(0.4) and s[0] == pytest.approx(math.cos(0.1))


def test_diff_drive_keeps_the_turn():
    lim = _limits("diff_drive", 1, wheel_base=0.5, max_wheel_speed=1.0, max_acceleration=100.0)
    # omega limit 2 W / b = 4; wanting full speed and a 90 deg turn: omega 4 (gain 4 * pi/2
    # > 4), speed W - omega b / 2 = 0, turning on the spot
    s, w = km.drive(np.array([[0.0, 1.5]]), np.zeros(1), np.zeros(1), 0.5, lim)
    assert w[0] == pytest.approx(math.pi / 2 / 0.5 if math.pi / 2 / 0.5 < 4 else 4.0)
    left, right = km.wheel_speeds(s, w, lim.wheel_base)
    assert max(abs(left[0]), abs(right[0])) <= 1.0 + 1e-12
    assert lim.v_max[0] == 1.0 and lim.omega_max[0] == 4.0


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["unicycle", "diff_drive", "bicycle"]),
       st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=1, max_size=20),
       st.floats(-math.pi, math.pi), st.floats(0, 1.5), st.floats(0.01, 0.2))
def test_limits_never_exceeded(kind, cmds, heading, s0, dt):
    lim = _limits(kind, 1)
    h, s_prev = np.array([heading]), np.array([s0])
    for c in cmds:
        u = km.force_to_velocity(np.array([c], float), np.zeros((1, 2)), np.ones(1),
                                 np.full(1, 5.0), 1.0, dt)
        u = u * min(1.0, 1.5 / max(np.hypot(*u[0]), 1e-300))
        s, w = km.drive(u, h, s_prev, dt, lim)
        assert 0.0 <= s[0] <= lim.v_max[0] + 1e-12
        assert abs(s[0] - s_prev[0]) <= lim.a_max[0] * dt + 1e-12
        assert abs(w[0]) <= lim.omega_max[0] + 1e-12
        if kind == "diff_drive":
            left, right = km.wheel_speeds(s, w, lim.wheel_base)
            assert max(abs(left[0]), abs(right[0])) <= lim.wheel_max[0] + 1e-9
        if kind == "bicycle":
            assert abs(km.steering_angle(s, w, lim.wheel_base)[0]) <= lim.steer_max[0] + 1e-9
        h, s_prev = km.wrap(h + w * dt), s


@pytest.mark.parametrize("kind", ["unicycle", "diff_drive", "bicycle"])
@pytest.mark.parametrize("control", ["velocity", "force"])
def test_reaches_a_goal_behind_it(kind, control):
    w = build({"name": "t", "duration": 30, "control": control, "agents": [
        {"id": "a", "start": [0, 0], "goal": [-5, 0], "heading": 0.0,
         "kinematics": {"type": kind}}]})
    m = run(w, None, video=False, trajectory=False, plots=False).metrics
    assert m["summary"]["success"]
    a = m["summary"]["agents"][0]
    if kind == "unicycle":
        assert a["max_turn_rate"] <= 2.0 + 1e-9


def test_holonomic_block_is_today():
    plain = run(_world(), None, video=False).metrics["summary"]
    holo = run(_world(kinematics={"type": "holonomic"}), None, video=False).metrics["summary"]
    assert plain == holo


# -- refusals ----------------------------------------------------------------------------------

@pytest.mark.parametrize("agent, where", [
    ({"kinematics": {"type": "tank"}}, "agents[0].kinematics.type"),
    ({"kinematics": {"type": "unicycle", "max_angular_speed": 0}},
     "agents[0].kinematics.max_angular_speed"),
    ({"kinematics": {"type": "diff_drive", "max_wheel_speed": -1}},
     "agents[0].kinematics.max_wheel_speed"),
    ({"kinematics": {"type": "unicycle", "tracking_margin": -0.1}},
     "agents[0].kinematics.tracking_margin"),
    ({"sensing": {"fov": 0}}, "agents[0].sensing.fov"),
    ({"sensing": {"fov": 361}}, "agents[0].sensing.fov"),
    ({"sensing": {"latency": 0.07}}, "agents[0].sensing.latency"),
])
def test_refusals_name_the_field(agent, where):
    with pytest.raises(WorldError, match=re_escape(where)):
        _world(**agent)


def re_escape(s: str) -> str:
    import re

    return "^" + re.escape(s)


def test_world_latency_refused():
    with pytest.raises(WorldError, match=r"^sensing\.latency"):
        build({"name": "t", "dt": 0.05, "sensing": {"latency": 0.12},
               "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0]}]})


# -- perception --------------------------------------------------------------------------------

def _perception(**cfg):
    base = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.0,
            "velocity": "true", "latency": 0.0}
    return Perception([{**base, **cfg}], 0.1, 0, np.array([0.5, 0.5, 0.5, 0.5]))


def test_fov_and_occlusion():
    p = _perception(fov=90.0, occlusion=True)
    pos = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0], [-3.0, 0.0]])
    # body 1 ahead, body 2 right behind it (hidden), body 3 behind the agent (outside fov)
    got = p.perceive(pos, np.zeros((4, 2)), np.zeros(4), np.zeros(3, np.intp),
                     np.array([1, 2, 3]))
    assert got.seen.tolist() == [True, False, False]
    p2 = _perception(fov=90.0, occlusion=False)
    got = p2.perceive(pos, np.zeros((4, 2)), np.zeros(4), np.zeros(3, np.intp),
                      np.array([1, 2, 3]))
    assert got.seen.tolist() == [True, True, False]


def test_noise_spread():
    p = _perception(position_noise=0.2)
    pos = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    z = np.array([p.perceive(pos, np.zeros((4, 2)), np.zeros(4), np.zeros(1, np.intp),
                             np.array([1])).q[0] for _ in range(4000)])
    assert np.abs(z.mean(0) - [3.0, 0.0]).max() < 0.02
    assert z.std(0) == pytest.approx([0.2, 0.2], rel=0.06)


def test_latency_delays_by_the_steps():
    p = _perception(latency=0.3)  # 3 steps of 0.1
    got = []
    for k in range(8):
        pos = np.array([[0.0, 0.0], [float(k), 5.0], [0, 0], [0, 0]])
        got.append(p.perceive(pos, np.zeros((4, 2)), np.zeros(4), np.zeros(1, np.intp),
                              np.array([1])).q[0, 0])
    assert got == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_estimated_velocity_converges():
    p = _perception(velocity="estimated", position_noise=0.02)
    v_true = np.array([0.8, -0.3])
    est = None
    for k in range(200):
        pos = np.array([[0.0, 0.0], [2.0, 1.0] + v_true * 0.1 * k, [0, 0], [0, 0]])
        vel = np.zeros((4, 2))
        est = p.perceive(pos, vel, np.zeros(4), np.zeros(1, np.intp), np.array([1])).v[0]
    assert np.abs(est - v_true).max() < 0.15
    q = _perception(velocity="estimated")  # noise-free: exact
    for k in range(60):
        pos = np.array([[0.0, 0.0], [2.0, 1.0] + v_true * 0.1 * k, [0, 0], [0, 0]])
        est = q.perceive(pos, np.zeros((4, 2)), np.zeros(4), np.zeros(1, np.intp),
                         np.array([1])).v[0]
    assert np.allclose(est, v_true, atol=1e-9)


# -- lidar -------------------------------------------------------------------------------------

def test_lidar_hand_placed():
    lid = Lidar({"beams": 4, "fov": 360.0, "range": 10.0, "noise": 0.0},
                np.array([0.5, 1.0, 0.5]), 1, [[-20, -20], [20, 20]], 0)
    pos = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, -3.0]])
    # beams at heading + (-180, -90, 0, 90) deg with heading 0: -x, -y, +x, +y
    r = lid.scan(pos, np.zeros(3))
    assert r[0].tolist() == pytest.approx([10.0, 2.5, 4.0, 10.0])
    lid_w = Lidar({"beams": 1, "fov": 10.0, "range": 30.0, "noise": 0.0}, np.array([0.5]), 1,
                  [[-20, -20], [20, 20]], 0)
    assert lid_w.scan(np.array([[0.0, 0.0]]), np.array([math.pi / 2]))[0, 0] == \
        pytest.approx(20.0)


# -- determinism and exactness -----------------------------------------------------------------

NOISY = {"position_noise": 0.05, "velocity": "estimated", "latency": 0.1, "fov": 240,
         "occlusion": True}


def _noisy_world():
    return build({"name": "t", "duration": 15, "seed": 3, "sensing": NOISY,
                  "lidar": {"beams": 8, "noise": 0.05},
                  "agents": [{"id": "a", "start": [0, 0], "goal": [8, 0],
                              "kinematics": {"type": "unicycle"}},
                             {"id": "b", "start": [8, 0.3], "goal": [0, 0]}],
                  "obstacles": [{"id": "o", "position": [4, -3], "velocity": [0, 0.5],
                                 "radius": 0.5}]})


def test_determinism_with_noise(tmp_path):
    a = run(_noisy_world(), tmp_path / "a", video=False, plots=False)
    b = run(_noisy_world(), tmp_path / "b", video=False, plots=False)
    for name in ("trajectory.parquet", "lidar.parquet"):
        import pyarrow.parquet as pq

        assert pq.read_table(tmp_path / "a" / name).equals(pq.read_table(tmp_path / "b" / name))
    assert a.metrics["summary"] == b.metrics["summary"]


def test_exact_sensing_block_changes_nothing():
    """A sensing block that asks for nothing inexact gives the exact run bit for bit."""
    doc = {"name": "t", "duration": 15, "agents": [
        {"id": "a", "start": [0, 0], "goal": [8, 0]},
        {"id": "b", "start": [8, 0.3], "goal": [0, 0]}]}
    plain = run(build(doc), None, video=False).metrics["summary"]
    exact = run(build({**doc, "sensing": {}}), None, video=False).metrics["summary"]
    assert plain == exact


def test_perceived_bodies_are_grown_by_what_the_robot_does_not_know():
    """2 sigma of position noise plus the distance a body moves during the latency."""
    cfg = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.05,
           "velocity": "true", "latency": 0.2}
    p = Perception([cfg, None], 0.1, 0, np.full(3, 0.3))
    v = np.array([[3.0, 4.0], [3.0, 4.0]])
    assert p.uncertainty(np.array([0, 1]), v) == pytest.approx([0.1 + 0.2 * 5.0, 0.0])


# -- tracks: memory, Kalman, latency compensation, reciprocity ---------------------------------

@pytest.mark.parametrize("agents, speed, kept", [(1, 0.5, "BODY_MEMORY"),
                                                 (2, 0.5, "TRACK_MEMORY"),
                                                 (1, 0.1, "TRACK_MEMORY")])
def test_a_body_out_of_sight_is_remembered_on_its_track_then_dropped(agents: int,
                                                                     speed: float,
                                                                     kept: str) -> None:
    """Seen ahead, then behind the agent (outside its fov): coasted at its last velocity,
    with a spread that grows; then forgotten. A walking body that does not plan is kept
    BODY_MEMORY seconds (a person following a robot that cannot see behind it: CrowdNav's
    10 humans under the noisy preset were touched in 10 of 100 cases, 6 with it); another
    agent, which changes course as it avoids, and a body slower than SEE_SPEED, which may
    turn any way, TRACK_MEMORY seconds."""
    from apfcc2d.sim.sensors import perception

    base = {"range": None, "fov": 90.0, "occlusion": False, "position_noise": 0.0,
            "velocity": "true", "latency": 0.0}
    p = Perception([base] * agents, 0.1, 0, np.full(4, 0.5))
    v = np.array([[0.0, 0.0], [speed, 0.0], [0, 0], [0, 0]])
    got = []
    for k in range(100):
        heading = np.zeros(4) if k < 5 else np.full(4, np.pi)  # turns its back at step 5
        pos = np.array([[0.0, 0.0], [3.0 + speed * 0.1 * k, 0.0], [0, 0], [0, 9.0]])
        got.append(p.perceive(pos, v, heading, np.zeros(1, np.intp), np.array([1])))
    assert all(g.seen[0] and g.age[0] == 0 for g in got[:5])
    memory = int(round(getattr(perception, kept) / 0.1))
    coasted = got[5:5 + memory]
    assert all(g.seen[0] for g in coasted)
    want = [3.0 + speed * 0.1 * k for k in range(5, 5 + memory)]
    assert [g.q[0, 0] for g in coasted] == pytest.approx(want)
    assert np.all(np.diff([g.spread[0] for g in coasted]) > 0)
    assert not any(g.seen[0] for g in got[5 + memory:])
    assert perception.BODY_MEMORY > perception.TRACK_MEMORY


def test_latency_is_compensated_along_the_perceived_velocity():
    p = _perception(latency=0.3)
    v = np.array([[0.0, 0.0], [1.0, 0.5], [0, 0], [0, 0]])
    for k in range(10):
        pos = np.array([[0.0, 0.0], [1.0, 2.0] + v[1] * 0.1 * k, [0, 0], [0, 0]])
        got = p.perceive(pos, v, np.zeros(4), np.zeros(1, np.intp), np.array([1]))
    assert got.q[0] == pytest.approx(pos[1])  # the picture is 3 steps old, carried forward


def test_kalman_track_spread_shrinks_and_velocity_noise_is_small():
    """A standing body seen with 5 cm noise at 20 Hz: after 2 s the velocity estimate's
    spread is well under the 0.2 m/s that counts as standing, and the position spread is
    below the sensor's."""
    p = Perception([{"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.05,
                     "velocity": "estimated", "latency": 0.0}], 0.05, 1, np.full(2, 0.3))
    pos = np.array([[0.0, 0.0], [2.0, 0.0]])
    speeds, spreads = [], []
    for k in range(400):
        g = p.perceive(pos, np.zeros((2, 2)), np.zeros(2), np.zeros(1, np.intp), np.array([1]))
        if k >= 40:
            speeds.append(np.hypot(*g.v[0]))
            spreads.append(g.spread[0])
    assert np.percentile(speeds, 95) < 0.2
    assert max(spreads) < 0.05


def test_velocity_spread_is_the_tracks_and_none_for_a_told_velocity():
    """The planners' ``body_vspread``: an estimated velocity's spread starts at the new
    track's prior (2 m/s), shrinks as sightings come, and is the track's sqrt(P_vv); a
    velocity told (``velocity: true``), even under position noise, has none."""
    cfg = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.05,
           "latency": 0.0}
    p = Perception([{**cfg, "velocity": "estimated"}, {**cfg, "velocity": "true"}], 0.1, 1,
                   np.full(3, 0.3))
    pos, vel = np.array([[0.0, 0.0], [0.0, 3.0], [2.0, 0.0]]), np.zeros((3, 2))
    pi, pj = np.array([0, 1]), np.array([2, 2])
    first = p.perceive(pos, vel, np.zeros(3), pi, pj).vspread
    later = [p.perceive(pos, vel, np.zeros(3), pi, pj) for _ in range(30)][-1]
    assert first[0] == pytest.approx(2.0)
    assert 0.0 < later.vspread[0] < 0.3
    at, _ = p.tracks.find(np.array([0 * 3 + 2]))
    assert later.vspread[0] == pytest.approx(np.sqrt(p.tracks.P[at[0], 2]))
    assert first[1] == 0.0 and later.vspread[1] == 0.0


def test_an_agent_behind_a_moving_body_does_not_count_on_it():
    p = _perception(fov=240.0)
    q_self = np.zeros((3, 2))
    q = np.array([[2.0, 0.0], [2.0, 0.0], [2.0, 0.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0], [0.05, 0.0]])  # away, toward me, standing
    assert p.seen_by_them(np.zeros(3, np.intp), q_self, q, v).tolist() == [False, True, True]
    full = _perception()
    assert full.seen_by_them(np.zeros(3, np.intp), q_self, q, v).all()


def test_steered_robots_plan_with_their_tracking_margin():
    from apfcc2d.sim.simulation import Simulation

    w = build({"name": "t", "agents": [
        {"id": "a", "start": [0, 0], "goal": [5, 0], "radius": 0.4,
         "kinematics": {"type": "unicycle", "tracking_margin": 0.15}},
        {"id": "b", "start": [0, 3], "goal": [5, 3], "radius": 0.4}]})
    assert Simulation(w).plan_radius.tolist() == pytest.approx([0.55, 0.4])


# -- walls: they block sight and lidar rays ----------------------------------------------------

def _walled_world(occlusion: bool):
    return build({"name": "t", "duration": 5, "sensing": {"occlusion": occlusion},
                  "lidar": {"beams": 4, "fov": 360.0, "range": 10.0, "noise": 0.0},
                  "agents": [{"id": "a", "start": [0, 0], "goal": [0, 5], "heading": 0.0},
                             {"id": "b", "start": [4, 0], "goal": [4, 5]},
                             {"id": "c", "start": [0, -3], "goal": [-1, -3]}],
                  "obstacles": [{"id": "w", "shape": "polyline", "points": [[2, -1], [2, 1]],
                                 "radius": 0.1}]})


def test_a_wall_hides_the_body_behind_it_and_stops_the_lidar():
    from apfcc2d.sim.simulation import Simulation

    sim = Simulation(_walled_world(occlusion=True))
    s = sim.sense()
    seen = set(zip(s.pi[s.perceived.seen].tolist(), s.pj[s.perceived.seen].tolist(), strict=True))
    assert (0, 1) not in seen and (1, 0) not in seen  # a and b, either side of the wall
    assert (0, 2) in seen and (2, 0) in seen  # c is in the open
    # beams of agent a (heading 0): -x, -y, +x, +y; the +x beam stops at the wall's face
    assert s.lidar[0].tolist() == pytest.approx([10.0, 2.5, 1.9, 10.0])
    s2 = Simulation(_walled_world(occlusion=False)).sense()
    seen2 = set(zip(s2.pi[s2.perceived.seen].tolist(), s2.pj[s2.perceived.seen].tolist(),
                    strict=True))
    assert (0, 1) in seen2  # walls hide only under occlusion


def test_ray_capsule_against_hand_worked_values():
    from apfcc2d.sim.sensors.lidar import ray_capsule

    o = np.zeros((4, 2))
    u = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]])
    a = np.array([[3.0, -1.0], [-1.0, 2.0], [3.0, -1.0], [0.5, -1.0]])
    b = np.array([[3.0, 1.0], [1.0, 2.0], [3.0, 1.0], [0.5, 1.0]])
    r = np.array([0.5, 0.25, 0.5, 0.6])
    # side face at x = 2.5; side face y = 1.75; pointing away: miss; inside: 0
    assert ray_capsule(o, u, a, b, r).tolist() == pytest.approx([2.5, 1.75, np.inf, 0.0])


def test_a_standing_holonomic_agent_scans_and_sees_what_is_behind_it():
    """fov 90 facing +x, a body standing behind: a moving agent (looking where it goes)
    never sees it; a standing one sweeps its view round at scan_rate and does, within the
    half turn; with scan_rate 0 it keeps looking ahead."""
    pos = np.array([[0.0, 0.0], [-3.0, 0.0], [0, 0], [0, 0]])

    def seen_steps(rate: float, vel0: tuple[float, float]) -> list[int]:
        p = _perception(fov=90.0, scan_rate=rate)
        vel = np.zeros((4, 2))
        vel[0] = vel0
        return [k for k in range(40) if p.perceive(pos, vel, np.zeros(4), np.zeros(1, np.intp),
                                                   np.array([1])).seen[0]]

    first = seen_steps(1.5, (0.0, 0.0))
    assert first and first[0] * 0.1 <= np.pi / 1.5 + 0.1
    assert seen_steps(0.0, (0.0, 0.0)) == []
    assert seen_steps(1.5, (1.0, 0.0)) == []


@pytest.mark.parametrize("velocity", ["true", "estimated"])
def test_only_an_estimated_velocity_has_a_spread(velocity: str) -> None:
    """A body coasted out of sight: an agent told the velocities reports no velocity spread
    (``spread_growth`` would grow the disc of a velocity it knows: CrowdNav++'s robot,
    told velocities within its 5 m range, touched in 3 of its 250 test cases against 1);
    an agent that estimates them reports the filter's."""
    base = {"range": None, "fov": 90.0, "occlusion": False, "position_noise": 0.05,
            "velocity": velocity, "latency": 0.0}
    p = Perception([base], 0.1, 0, np.full(4, 0.5))
    v = np.array([[0.0, 0.0], [0.5, 0.0], [0, 0], [0, 0]])
    for k in range(10):
        heading = np.zeros(4) if k < 5 else np.full(4, np.pi)  # turns its back at step 5
        pos = np.array([[0.0, 0.0], [3.0 + 0.05 * k, 0.0], [0, 0], [0, 9.0]])
        got = p.perceive(pos, v, heading, np.zeros(1, np.intp), np.array([1]))
    assert got.seen[0] and got.age[0] > 0  # coasted
    assert (got.vspread[0] > 0) == (velocity == "estimated")


@pytest.mark.parametrize("rate", [1.5, 0.0])
def test_a_moving_holonomic_agent_glances_back_at_a_walker_it_remembers(rate: float) -> None:
    """fov 240: a person walks 2 m behind an agent at its speed. Seen while the agent faces
    it, it is lost once the agent faces its course (its back is blind); a holonomic agent
    that may turn its view (scan_rate > 0) then looks back, no further than keeps ahead in
    view, and sees the person again; with scan_rate 0 it only remembers it."""
    p = _perception(fov=240.0, scan_rate=rate)
    vel = np.zeros((4, 2))
    vel[:2] = [1.0, 0.0]
    ages, views = [], []
    for k in range(20):
        pos = np.array([[0.1 * k, 0.0], [0.1 * k - 2.0, 0.0], [0, 9.0], [9.0, 9.0]])
        heading = np.full(4, np.pi if k < 5 else 0.0)
        got = p.perceive(pos, vel, heading, np.zeros(1, np.intp), np.array([1]))
        ages.append(float(got.age[0]) if got.seen[0] else None)
        views.append(float(p.view[0]))
    later = ages[8:]
    if rate:
        assert all(a == 0.0 for a in later)  # seen again, step after step
        assert max(abs(v) for v in views[5:]) <= np.radians(60.0) + 1e-9  # ahead in view
    else:
        assert all(a is not None and a > 0 for a in later)  # coasted only
        assert all(v == 0.0 for v in views[5:])
