"""Generators, the failure modes reactive planners are known for, and `apfcc2d compare`."""

import json

import numpy as np

from apfcc2d.apps.cli import main
from apfcc2d.recording.runner import run
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import load, with_planner
from tests.conftest import WORLDS


def _headings(sim_world, steps):
    sim = Simulation(sim_world)
    trace = []
    for _ in range(steps):
        step = sim.observe()
        trace.append(step.pos[: sim.n].copy())
        if sim.done:
            break
        sim.advance(step)
    return np.array(trace)


def test_exact_symmetry_resolves_deterministically():
    w = load(WORLDS / "circle_8.json")
    a = run(w, None).metrics
    b = run(w, None).metrics
    assert a["summary"]["success"] and a["summary"]["contacts"] == 0
    assert json.dumps(a["summary"]) == json.dumps(b["summary"])
    # the tie-break keeps right: every robot passes the centre on its own right-hand side
    tr = _headings(w, 400)
    start = tr[0]
    mid = tr[len(tr) // 3]
    heading = -start / np.linalg.norm(start, axis=1)[:, None]
    side = heading[:, 0] * (mid - start)[:, 1] - heading[:, 1] * (mid - start)[:, 0]
    assert np.all(side < 0)  # displaced to the right of its heading, all the same way


def test_no_oscillation_on_head_on():
    tr = _headings(load(WORLDS / "head_on.json"), 1200)
    for k in range(tr.shape[1]):
        d = np.diff(tr[:, k], axis=0)
        moving = np.hypot(d[:, 0], d[:, 1]) > 1e-3
        theta = np.unwrap(np.arctan2(d[moving, 1], d[moving, 0]))
        dtheta = np.diff(theta)
        assert np.max(np.abs(dtheta)) < 0.2  # no step turns more than ~11 degrees
        assert np.sum(np.abs(dtheta)) < np.pi  # one swerve out and back, no zig-zag
        flips = np.sum(np.diff(np.sign(dtheta[np.abs(dtheta) > 1e-3])) != 0)
        assert flips <= 6


def test_stuck_detection_fires_on_the_trap_with_apf():
    w = with_planner(load(WORLDS / "trap.json"), "apf")
    m = run(w, None).metrics
    a = m["summary"]["agents"][0]
    assert a["status"] == "stuck" and a["final_goal_distance"] > 5
    assert m["summary"]["stuck"] == 1


def test_compare_writes_table_csv_and_markdown(tmp_path, capsys):
    out = tmp_path / "cmp"
    worlds = [str(WORLDS / "head_on.json"), str(WORLDS / "paper_local_minimum.json")]
    assert main(["compare", *worlds, "--planners", "apf,apfcc", "-o", str(out)]) == 0
    text = capsys.readouterr().out  # the table (--quiet leaves it out)
    assert "head_on" in text and "paper_local_minimum" in text
    csv = (out / "compare.csv").read_text().splitlines()
    assert csv[0].startswith("world,planner,success")
    assert len(csv) == 1 + 4
    rows = {tuple(r.split(",")[:2]): r for r in csv[1:]}
    assert rows[("paper_local_minimum", "apf")].split(",")[2] == "False"
    assert rows[("paper_local_minimum", "apfcc")].split(",")[2] == "True"
    md = (out / "compare.md").read_text()
    assert md.startswith("| world | planner |") and md.count("\n") == 2 + 4
    assert main(["compare", worlds[0], "--planners", "nope", "-o", str(out)]) == 2
