"""The crowdnav generator reproduces CrowdNav's test cases: robot, humans, their order."""

import numpy as np
import pytest

from apfcc2d.world import build

# Starts of CrowdNav's circle-crossing test cases 0-4 (np.random.seed(1000 + k), five
# humans), from a transcription of crowd_sim.py's generate_circle_crossing_human that
# reproduces CrowdNav's published ORCA row (0.43 / 0.57 / 10.86 s) over the 500 cases.
CROWDNAV_STARTS = [[[-2.662555908466, -2.837985290327], [-3.602510721859, 0.15897818499], [3.767053271373, 0.745156303018], [1.887199241037, -3.111198654676], [-3.434022685176, 2.751288189028]],
    [[-1.618984459902, 3.448980401112], [-4.101755541185, 1.387031174456], [-2.684570229124, 3.307647741776], [-3.146109980526, -2.395943618625], [-3.568137288646, -0.09396271135]],
    [[2.717824701854, 2.814563611773], [-3.51228371272, -2.488272469069], [-2.860817395211, 2.848451131599], [-2.444593432099, 3.660515857431], [-1.780408884413, -3.871627295325]],
    [[-3.332239814478, -2.78943469076], [4.399379578744, 0.404157802082], [2.11054332476, 3.403516853668], [-3.444369375441, 1.803816814388], [-3.972678035716, 0.594984821545]],
    [[4.237296935927, 1.215718038794], [2.684960274336, -3.437712030953], [-3.523672916444, -2.567447689031], [-1.878547760029, -3.36874282531], [-3.735047627417, -0.550258810319]]]


@pytest.mark.parametrize("case", range(5))
def test_cases_0_to_4_start_as_crowdnavs(case):
    w = build({"name": "cn", "seed": case, "dt": 0.25, "duration": 25,
               "generate": {"type": "crowdnav"}})
    (robot,) = w.agents
    assert robot.start == (0.0, -4.0) and robot.goal == (0.0, 4.0) and robot.radius == 0.3
    assert robot.max_speed == 1.0
    starts = np.array([o.position for o in w.obstacles])
    goals = np.array([o.behavior["goal"] for o in w.obstacles])
    assert starts == pytest.approx(np.array(CROWDNAV_STARTS[case]), abs=1e-9)
    assert goals == pytest.approx(-starts)  # antipodes
    assert all(o.behavior["type"] == "orca" and o.behavior["sees"] == "obstacles"
               and o.radius == 0.3 for o in w.obstacles)


def test_square_crossing_and_larger_crowds_keep_crowdnavs_spacing():
    for scenario, humans in (("square_crossing", 5), ("circle_crossing", 15)):
        w = build({"name": "cn", "seed": 7, "generate": {"type": "crowdnav",
                                                          "scenario": scenario,
                                                          "humans": humans}})
        p = np.array([w.agents[0].start] + [o.position for o in w.obstacles])
        d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
        assert len(w.obstacles) == humans
        assert d[~np.eye(len(p), dtype=bool)].min() >= 0.3 + 0.3 + 0.2 - 1e-9
        if scenario == "square_crossing":
            xs = np.array([[o.position[0], o.behavior["goal"][0]] for o in w.obstacles])
            assert (np.sign(xs[:, 0]) != np.sign(xs[:, 1])).all()  # cross the y axis


def test_a_short_crowdnav_sweep_with_the_default_planner(tmp_path):
    """Five of CrowdNav's test cases through ``apfcc2d sweep``: every one a success by both
    collision rules, on time (the full 500 is tools/bench_crowdnav.py)."""
    import csv

    from apfcc2d.apps.cli import main
    from tests.conftest import WORLDS

    out = tmp_path / "cn"
    assert main(["sweep", str(WORLDS / "crowdnav_circle.json"), "--seeds", "0-4", "-j", "1",
                 "-o", str(out), "--quiet"]) == 0
    (row,) = list(csv.DictReader(open(out / "summary.csv", newline="")))
    assert float(row["success_rate"]) == 1.0 and float(row["crowdnav_success_rate"]) == 1.0
    assert float(row["collision_rate"]) == 0.0 and float(row["crowdnav_collision_rate"]) == 0.0
    assert float(row["success_time_mean"]) < 12.0


# CrowdNav++'s test cases (Shuijing725/CrowdNav_Prediction_AttnGraph, CrowdSimVarNum.reset in
# the test phase, --seed 425): robot [px, py, gx, gy]; humans [px, py, radius, v_pref] (goal:
# the opposite point); the ORCA neighbour distance all its humans share (the last drawn).
# Printed by running its own reset() (crowd_sim/envs/crowd_sim_var_num.py) with gym, rvo2
# and torch stubbed out, as transcribed from config.py's defaults: cases 0-2 (all 20 humans
# of case 0, the first 3 of the others), and case 0 of its ORCA_no_rand setting.
PP_ROBOT = [[-5.591047398192, -0.270915028425, 5.737865261378, -0.139642427841], [5.772950735884,
    3.018005586505, -2.30830214765, 0.58514043508], [-4.746320350949, 2.157072855987,
    2.467984024391, -2.774158117857]]
PP_HUMANS = [[[5.710926794457, 8.312335034906, 0.35680357356, 0.858558405428], [-6.451589317904,
    -3.961121585377, 0.47023436782, 0.791767872364], [-7.305252014254, -0.658756032949,
    0.49517516974, 0.726149879663], [3.358594219962, 8.332916351452, 0.406905473286,
    0.969473154789], [2.142887368828, -7.456810587319, 0.478745483962, 1.057682529373],
    [8.656403065349, 4.044043428526, 0.351884938238, 0.597988357856], [-0.013688747885,
    -7.955069544922, 0.409581284513, 0.675446498806], [7.659479293183, 5.892529842968,
    0.425045903473, 0.989531680231], [-4.494369099718, -5.433797664371, 0.321333703474,
    1.404401859121], [2.135008724705, 10.025849393712, 0.447676065921, 0.992524213389],
    [8.649092144142, -1.600293166263, 0.408046820497, 0.748914564124], [-6.456522613625,
    4.977307093748, 0.470327024652, 1.443030451793], [-5.520016975719, 6.63454703523,
    0.458562240478, 1.034594226352], [-4.259714077996, 7.780702913618, 0.351885635768,
    0.881554225121], [-6.718121809727, 1.53460100275, 0.308738960741, 0.806464232457],
    [-1.085743420299, -8.145402941311, 0.37475718158, 1.35187068966], [9.322651084574,
    2.93728990901, 0.402480820328, 1.070271503188], [-2.404975423559, 8.826136279424,
    0.398407827882, 1.154889120899], [5.940318717595, 6.247773515217, 0.427028999892,
    1.380094654363], [7.170221897037, 7.973790063919, 0.40408776787, 0.974841155752]],
    [[5.58858026752, -6.613809892626, 0.482313008719, 1.447304283964], [2.450836589136,
    -7.344513377688, 0.308635072998, 0.994352793809], [-6.061178600482, -1.994714300908,
    0.36711467546, 1.407458945922]], [[0.875880753778, -7.442736951797, 0.485493905735,
    0.51500248443], [-5.03971898047, 6.67275905381, 0.498813453232, 1.251496192872],
    [-0.890092487598, 10.234008710529, 0.452843855396, 1.412755564061]]]
PP_NEIGHBOR_DIST = [6.756558544415, 9.420723493649, 9.292475380265]
PP_NORAND_ROBOT = [-5.591047398192, -0.270915028425, 5.737865261378, -0.139642427841]
PP_NORAND_HUMANS = [[9.173417345012, -0.132664825301, 0.3, 1], [5.710926794457, 8.312335034906, 0.3, 1],
    [-7.862348823789, 0.885622272036, 0.3, 1]]


def _pp(case, **extra):
    return build({"name": "pp", "seed": case, "dt": 0.25, "duration": 49,
                  "generate": {"type": "crowdnav", "protocol": "crowdnav_pp", **extra}})


@pytest.mark.parametrize("case", range(3))
def test_crowdnav_pp_cases_draw_as_crowdnav_pp(case):
    w = _pp(case)
    (robot,) = w.agents
    assert [*robot.start, *robot.goal] == pytest.approx(PP_ROBOT[case], abs=1e-9)
    assert robot.radius == 0.3 and robot.max_speed == 1.0 and robot.goal_tolerance == 0.3
    assert robot.sensing == {"range": 5.0}
    assert len(w.obstacles) == 20
    want = np.array(PP_HUMANS[case])
    got = np.array([[*o.position, o.radius, o.behavior["preferred_speed"]]
                    for o in w.obstacles[: len(want)]])
    assert got == pytest.approx(want, abs=1e-9)
    for o in w.obstacles:
        b = o.behavior
        assert b["goal"] == pytest.approx([-o.position[0], -o.position[1]])
        assert b["type"] == "orca" and b["sees"] == "obstacles" and b["new_goal"] == "crowdnav_pp"
        assert b["goal_change"] == {"every": 5.0, "chance": 0.5}
        assert b["neighbor_dist"] == pytest.approx(PP_NEIGHBOR_DIST[case], abs=1e-9)
        assert (b["max_neighbors"], b["time_horizon"], b["safety_space"]) == (19, 5.0, 0.15)
        assert b["pref_velocity"] == "unit"  # its ORCA policy: a unit vector to the goal


def test_crowdnav_pp_without_randomised_humans_is_its_orca_no_rand_setting():
    w = _pp(0, randomize=False, sensor_range=None, new_goal=False, goal_change=False)
    assert [*w.agents[0].start, *w.agents[0].goal] == pytest.approx(PP_NORAND_ROBOT, abs=1e-9)
    got = np.array([[*o.position, o.radius, o.behavior["preferred_speed"]]
                    for o in w.obstacles[:3]])
    assert got == pytest.approx(np.array(PP_NORAND_HUMANS), abs=1e-9)
    assert w.agents[0].sensing is None and w.obstacles[0].behavior["new_goal"] is None
    assert w.obstacles[0].behavior["neighbor_dist"] == 10.0


# CrowdNav++'s own env (CrowdSimVarNum, config.py with robot.policy "orca", rvo2 over pyrvo;
# the robot's RVO2 simulator made in case 0's first step, as its test makes it) on case 2:
# the robot's position at t = 0.25, 0.5, 0.75, 1.0 s. It acts on the state at t, where a
# human's velocity is that of its last step (0 at the start), so it sets off at full speed.
PP_ORCA_CASE2 = [[-4.539928599, 2.015996828], [-4.333536847, 1.874920799],
                 [-4.127145096, 1.733844771], [-3.920753344, 1.592768743]]
_PP_ORCA = {"type": "orca", "neighbor_dist": 5.7, "time_horizon": 5, "time_horizon_obst": 5,
            "max_neighbors": 20, "safety_margin": 0.32}


@pytest.mark.parametrize("observed", [None, "this_step"])
def test_crowdnav_pp_orca_robot_sees_the_humans_last_velocities(observed):
    pytest.importorskip("pyrvo")
    from apfcc2d.sim.simulation import Simulation

    doc = {"name": "pp", "seed": 2, "dt": 0.25, "duration": 49,
           "generate": {"type": "crowdnav", "protocol": "crowdnav_pp", "sensor_range": None,
                        "robot": {"planner": _PP_ORCA}}}
    if observed:
        doc["observed_velocity"] = observed  # the file's key wins over the generator's
    w = build(doc)
    assert w.observed_velocity == (observed or "last_step")
    sim = Simulation(w)
    steps = [sim.step() for _ in range(5)]
    robot = np.array([s.pos[0] for s in steps[1:]])
    for s in steps:  # the record keeps the velocities the humans move with
        assert (s.vel[1:] == s.obstacle_velocity).all()
    if observed is None:  # CrowdNav++'s robot, to RVO2's float32
        assert robot == pytest.approx(np.array(PP_ORCA_CASE2), abs=1e-6)
    else:  # told the humans' coming velocities, ORCA holds the resting robot back
        assert np.hypot(*(robot[0] - np.array(w.agents[0].start))) < 0.05


def test_only_crowdnav_pp_worlds_see_last_step_velocities():
    assert _pp(0).observed_velocity == "last_step"
    plain = build({"name": "cn", "seed": 0, "generate": {"type": "crowdnav"}})
    assert plain.observed_velocity == "this_step"
