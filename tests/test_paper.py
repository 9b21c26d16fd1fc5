"""The seed paper's two experiments through the normal engine, and `apfcc2d paper`."""

import json

import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.apps.paper import FIGURES, FORCE_FIGURES, VIDEOS
from apfcc2d.metrics.run_metrics import accumulated_force
from apfcc2d.recording.runner import run
from apfcc2d.runfiles.trajectory import load_trajectory
from apfcc2d.world import load, with_params, with_planner
from tests.conftest import WORLDS


def _run(name, planner, reading="surface", out=None):
    w = with_params(with_planner(load(WORLDS / f"paper_{name}.json"), planner),
                    repulsion=reading)
    return run(w, out, video=False, plots=False).metrics


def test_paper_worlds_are_the_papers_setup():
    for name, obstacle in (("local_minimum", (0.0, 1.0)), ("smoothness", (-2.0, 1.0))):
        w = load(WORLDS / f"paper_{name}.json")
        a, o = w.agents[0], w.obstacles[0]
        p = a.planner.params
        assert (a.start, a.goal, o.position) == ((0.0, -11.0), (0.0, 11.0), obstacle)
        assert (p["k"], p["eta"], p["d_att"], p["d_rep"], p["mu"]) == (0.5, 1.0, 10, 10, 1.0)
        assert a.radius + o.radius + p["margin"] == 4.0  # cone radius
        assert (w.control, w.dt, a.mass) == ("velocity", 0.1, 1.0)


def test_apf_is_trapped_by_the_local_minimum():
    a = _run("local_minimum", "apf")["summary"]["agents"][0]
    assert a["status"] == "stuck"
    assert a["final_goal_distance"] > 9


def test_apfcc_escapes_the_local_minimum_without_touching():
    m = _run("local_minimum", "apfcc")
    a = m["summary"]["agents"][0]
    assert a["status"] == "arrived"
    assert a["time_to_goal"] / m["dt"] < 200
    assert a["contacts"] == 0 and a["min_clearance"] > 0


def test_surface_reading_apfcc_is_smoother():
    e_apf = _run("smoothness", "apf")["summary"]["agents"][0]["E"]
    e_cc = _run("smoothness", "apfcc")["summary"]["agents"][0]["E"]
    assert e_apf / e_cc > 1.2


# Regression values of the literal (centre) reading: a change in them must be seen.
CENTER = {("smoothness", "apf"): 20.823669005408448, ("smoothness", "apfcc"): 12.45601113354093,
          ("local_minimum", "apf"): 20.70713256036958,
          ("local_minimum", "apfcc"): 28.519389510728193}


@pytest.mark.parametrize("key", sorted(CENTER))
def test_center_reading_regression(key):
    m = _run(*key, reading="center")["summary"]["agents"][0]
    assert m["E"] == pytest.approx(CENTER[key], rel=1e-6)


def test_e_of_a_run_is_the_e_of_its_sampled_path(tmp_path):
    m = _run("smoothness", "apfcc", out=tmp_path)
    a = m["summary"]["agents"][0]
    tr = load_trajectory(tmp_path / "trajectory.parquet")
    sel = tr["body"] == 0
    xy = np.stack([tr["x"][sel], tr["y"][sel]], axis=1)
    upto = int(round(a["time_to_goal"] / m["dt"])) + 1
    # trajectory.parquet keeps positions as float32 (2^-24 relative, docs/outputs.md); E
    # sums second differences of them over dt^2, which that rounding moves by about 1e-6
    assert accumulated_force(xy[:upto], m["dt"]) == pytest.approx(a["E"], rel=1e-5)
    assert accumulated_force(np.array([[0, 0], [1, 0], [2, 0]]), 0.5) == pytest.approx(2.0)


def test_e_by_hand():
    # rest -> speed 2 (m|a| dt = 2), then a 90 degree turn at speed 2 (2 * pi/2)
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert accumulated_force(path, 0.5) == pytest.approx(2.0 + 2.0 * np.pi / 2)


def test_paper_command_writes_report_figures_and_videos(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "-o", str(out), "--worlds", str(WORLDS)]) == 0  # the table (--quiet leaves it out)
    for name in ["report.md", "paper.json", *FIGURES.values(), *FORCE_FIGURES.values(),
                 *VIDEOS.values()]:
        assert (out / name).stat().st_size > 1000, name
    report = (out / "report.md").read_text()
    assert "| paper | 26.4324 | 16.6892 | 1.58 |" in report
    table = json.loads((out / "paper.json").read_text())
    assert set(table["smoothness"]) == {"surface", "center"}
    for reading, s in table["smoothness"].items():
        assert f"| {reading} | {s['E_apf']:.4f} | {s['E_apfcc']:.4f} | {s['ratio']:.2f} |" in report
    assert "Where the paper is wrong or silent" in report
    assert len(table["runs"]) == 8
    assert "surface" in capsys.readouterr().out


def test_the_readmes_paper_numbers_are_what_the_code_gives():
    """The README's E table and its sentence on the surface reading, from the runs
    themselves (the same runs `apfcc2d paper` makes): a change in the code that moves them
    fails here, not silently in the README."""
    from tests.conftest import ROOT

    readme = (ROOT / "README.md").read_text()
    for reading, label in (("surface", "`surface`"), ("center", "`center` (literal)")):
        e_apf = _run("smoothness", "apf", reading)["summary"]["agents"][0]["E"]
        e_cc = _run("smoothness", "apfcc", reading)["summary"]["agents"][0]["E"]
        assert f"| {label} | {e_apf:.4f} | {e_cc:.4f} | {e_apf / e_cc:.2f} |" in readme
    m = _run("local_minimum", "apf")
    trapped = m["summary"]["agents"][0]["final_goal_distance"]
    cc = _run("local_minimum", "apfcc")
    steps = round(cc["summary"]["agents"][0]["time_to_goal"] / cc["dt"])
    words = " ".join(readme.split())  # the sentence wraps where the README's lines do
    assert f"APF is trapped {trapped:.1f} from the goal, APF-CC arrives in {steps} steps" in words
