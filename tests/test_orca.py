"""The ORCA baseline (extra [orca]) inside the same engine, and the vectorised planner
against the scalar reference on a world of a few hundred agents."""

import json
import sys

import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.planners import get_planner
from apfcc2d.recording.runner import run
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import WorldError, build, load, with_planner
from tests import reference_forces as ref
from tests.conftest import WORLDS


def test_orca_runs_in_the_engine_with_the_same_metrics():
    pytest.importorskip("pyrvo")
    m = run(with_planner(load(WORLDS / "crossing.json"), "orca"), None).metrics
    s = m["summary"]
    assert s["success"] and s["contacts"] == 0
    assert m["planners"][0]["type"] == "orca"
    assert all(a["path_length"] > 20 for a in s["agents"])


def test_compare_sets_orca_beside_apf_and_apfcc(tmp_path, capsys):
    pytest.importorskip("pyrvo")
    out = tmp_path / "cmp"
    assert main(["compare", str(WORLDS / "head_on.json"), "--planners", "apf,apfcc,orca",
                 "-o", str(out), "--quiet"]) == 0
    rows = (out / "compare.csv").read_text().splitlines()[1:]
    assert [r.split(",")[1] for r in rows] == ["apf", "apfcc", "orca"]


def _orca_crossing(**params):
    doc = json.loads((WORLDS / "crossing.json").read_text())
    doc["planner"] = {"type": "orca", **params}
    for a in doc["agents"]:
        a.pop("planner", None)
    return run(build(doc), None).metrics["summary"]


def test_orca_parameters_defaults_are_rvo2s_and_a_margin_keeps_clearance():
    pytest.importorskip("pyrvo")
    base = _orca_crossing()
    # the documented defaults, spelled out, are the defaults: the same run, bit for bit
    same = _orca_crossing(neighbor_dist=15.0, max_neighbors=10, time_horizon=10.0,
                          time_horizon_obst=10.0, safety_margin=0.0, walls=False)
    assert same["agents"] == base["agents"]
    wide = _orca_crossing(safety_margin=0.3)
    assert wide["min_clearance"] > base["min_clearance"] + 0.1


def test_orca_body_radius_gives_every_other_body_that_radius():
    """A human of radius 0.3 near the robot's way: told that it is 0.3 in radius, ORCA does
    exactly what it does with the true radius; told 0.6 (as CrowdNav++'s robot sees most
    humans, docs/crowdnav.md), it holds back more and turns further away."""
    pytest.importorskip("pyrvo")

    def first_command(**params):
        doc = {"name": "r", "dt": 0.25, "duration": 5,
               "agents": [{"id": "a", "start": [0, 0], "goal": [10, 0], "radius": 0.3,
                           "max_speed": 1.0,
                           "planner": {"type": "orca", "time_horizon": 5, **params}}],
               "obstacles": [{"id": "h", "position": [3, 0.7], "radius": 0.3}]}
        return Simulation(build(doc)).observe().out.command[0]

    own = first_command()
    assert (first_command(body_radius=0.3) == own).all()
    big = first_command(body_radius=0.6)
    assert big[0] < own[0] - 0.01 and big[1] < own[1] - 0.005


@pytest.mark.parametrize("key,value", [("safety_margin", -0.1), ("body_radius", 0), ("time_horizon_obst", 0),
                                       ("max_neighbors", 0), ("neighbor_dist", "far")])
def test_orca_parameter_refusals_name_the_field(base_doc, key, value):
    base_doc["planner"] = {"type": "orca", key: value}
    with pytest.raises(WorldError, match=rf"planner.{key}") as e:
        build(base_doc)
    assert "\n" not in str(e.value)


def test_orca_without_pyrvo_is_a_clear_refusal(monkeypatch, base_doc):
    monkeypatch.setitem(sys.modules, "pyrvo", None)  # import pyrvo now raises ImportError
    base_doc["planner"] = {"type": "orca"}
    with pytest.raises(WorldError, match=r"planner.type: planner 'orca' needs pyrvo"):
        Simulation(build(base_doc))


def test_vectorised_step_matches_the_scalar_reference_on_300_agents():
    doc = {"name": "big", "seed": 1, "dt": 0.05, "duration": 5,
           "bounds": {"min": [-60, -60], "max": [60, 60]},
           "planner": {"type": "apfcc", "escape": "per_cone", "eta": 1.0, "d_rep": 10,
                       "margin": 0.5, "sensing_range": None},
           "generate": [{"type": "circle", "n": 300, "radius": 50, "jitter": 0.1,
                         "agent": {"radius": 0.4}},
                        {"type": "crowd", "n": 60, "speed": [0.3, 1.0]}]}
    sim = Simulation(build(doc))
    for _ in range(40):  # let the ring move and meet the crowd first
        sim.advance(sim.observe())
    step = sim.observe()
    pos, vel, out = step.pos, step.vel, step.out
    g = sim.groups[0]
    p = g.params
    others_all = [(tuple(pos[j]), tuple(vel[j]), sim.body_r[j]) for j in range(sim.m)]
    assert out.n_cones.sum() > 0 and np.abs(out.f_rep).sum() > 0
    for a in range(sim.n):
        want = ref.apfcc_agent(tuple(pos[a]), tuple(vel[a]), tuple(sim.goal[a]),
                               sim.radius[a], sim.max_speed[a],
                               others_all[:a] + others_all[a + 1:], p,
                               bounds=((-60, -60), (60, 60)))
        assert out.command[a] == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert get_planner("apfcc").fn is g.fn


def test_orca_bound_segments_are_the_walls_and_run_past_a_seam():
    from apfcc2d.planners.orca_baseline import SEAM_REACH, bound_segments
    a, b = bound_segments(np.array([[0.0, 0.0], [10.0, 5.0]]))
    walls = {tuple(sorted([tuple(p), tuple(q)])) for p, q in zip(a, b, strict=True)}
    assert walls == {((0.0, 0.0), (0.0, 5.0)), ((10.0, 0.0), (10.0, 5.0)),
                     ((0.0, 0.0), (10.0, 0.0)), ((0.0, 5.0), (10.0, 5.0))}
    a, b = bound_segments(np.array([[-np.inf, 0.0], [np.inf, 3.0]]))  # periodic in x
    assert sorted(a[:, 1]) == [0.0, 3.0] and np.all(a[:, 1] == b[:, 1])
    assert np.all(a[:, 0] < -SEAM_REACH + 1) and np.all(b[:, 0] > SEAM_REACH - 1)


def test_orca_walls_keep_agents_off_a_corridors_walls():
    """navground's Corridor (20 agents, walls 3 m apart, periodic in x): with ``walls``
    RVO2 sees the bounds as obstacles, so no agent is pressed into a wall (without, ORCA
    does not see them and the engine holds agents against them: 63 contacts in 8 s)."""
    pytest.importorskip("pyrvo")
    doc = json.loads((WORLDS / "navground_corridor.json").read_text())
    doc["planner"] = {"type": "orca", "walls": True}
    sim = Simulation(build(doc))
    for _ in range(80):
        sim.step()
    assert sim.contact_kinds["wall"] == 0
