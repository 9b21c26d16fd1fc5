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
