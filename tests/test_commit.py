"""``commit``: the union escape keeps the way out it has taken. A robot beside a door jamb,
its goal straight through the jamb's end, has two ways out of nearly equal cost (up round
the end, or down along the wall, which the jamb seen as a disc at its nearest point does
not forbid). Without the term it turns between them every step and stays at the jamb; with
it, it goes round and arrives."""

import numpy as np
import pytest

from apfcc2d.planners.contract import PlannerInput, get_planner
from apfcc2d.planners.escape.common import candidates
from apfcc2d.planners.escape.numpy_path import commitment
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build


def _jamb(start: list[float], commit: float) -> dict:
    return {"name": "jamb", "dt": 0.05, "duration": 20, "control": "velocity",
            "bounds": {"min": [-7, -6], "max": [7, 6]},
            "planner": {"type": "apfcc", "commit": commit},
            "agents": [{"id": "robot", "start": start, "goal": [5, -0.29], "radius": 0.3,
                        "max_speed": 1.0}],
            "obstacles": [
                {"id": "south", "shape": "polyline", "points": [[0, -5], [0, -0.9]],
                 "radius": 0.1},
                {"id": "north", "shape": "polyline", "points": [[0, 0.5], [0, 5]],
                 "radius": 0.1}]}


def _run(start: list[float], commit: float) -> tuple[bool, np.ndarray]:
    sim = Simulation(build(_jamb(start, commit)))
    while not sim.done and sim.k < 300:
        pos = sim.step().pos[0]
    return bool(sim.arrived[0]), pos


@pytest.mark.parametrize("start", [[-0.59, -1.02], [-0.6, -1.3]])
def test_beside_a_jamb_it_commits_to_one_way_round_and_arrives(start):
    arrived, _ = _run(start, 0.2)
    assert arrived


@pytest.mark.parametrize("start", [[-0.59, -1.02], [-0.6, -1.3]])
def test_without_commitment_it_turns_back_and_forth_at_the_jamb(start):
    arrived, at = _run(start, 0.0)
    assert not arrived and -0.8 < at[0] < -0.4  # still beside the jamb after 15 s


@pytest.mark.parametrize("turned", [1.0, -1.0])
def test_without_commitment_it_swaps_to_the_other_side_of_a_body_ahead(turned):
    """The step of that swap: a disc dead ahead, the agent's velocity already 20 degrees to
    one side. Without ``commit`` the tie goes right (so the agent turned left swaps sides),
    with it the agent keeps the side it took. Its repulsion is symmetric (the disc is on its goal's line),
    so nothing else tells the two ways apart."""
    a = turned * np.deg2rad(20.0)
    inp = PlannerInput(q=np.zeros((1, 2)), v=0.8 * np.array([[np.cos(a), np.sin(a)]]),
                       goal=np.array([[10.0, 0.0]]), radius=np.array([0.3]),
                       max_speed=np.array([1.0]), body_q=np.array([[0.0, 0.0], [2.5, 0.0]]),
                       body_v=np.zeros((2, 2)), body_r=np.array([0.3, 0.3]),
                       pair_i=np.array([0]), pair_j=np.array([1]), self_body=np.array([0]),
                       dt=0.1)
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()}
    side = {c: np.sign(info.fn(inp, {**p, "commit": c}).command[0, 1]) for c in (0.0, 0.5)}
    assert side[0.0] == -1.0  # right, the tie-break's side, whichever way it was turned
    assert side[0.5] == turned  # its own side


def test_commitment_charges_the_other_side_alone():
    """An agent turned left of v_apf (v at 30 degrees): candidates on the right pay commit
    * |u x c| * sin 30, those on its own side, v_apf, braking and standing still nothing."""
    p = {k: v.default for k, v in get_planner("apfcc").params.items()}
    z = np.zeros((1, 2))
    v = 0.8 * np.array([[np.cos(np.pi / 6), np.sin(np.pi / 6)]])
    inp = PlannerInput(q=z, v=v, goal=np.array([[5.0, 0.0]]),
                       radius=np.array([0.3]), max_speed=np.array([1.0]), body_q=z,
                       body_v=z, body_r=np.array([0.3]), pair_i=np.zeros(0, np.intp),
                       pair_j=np.zeros(0, np.intp), self_body=np.array([0]))
    v_apf = np.array([[1.0, 0.0]])
    cand = candidates(inp, v_apf, 8, 5)  # v_apf, 0, then headings 0, -45, +45, ... deg
    c = commitment(inp, cand, v_apf, {**p, "commit": 0.5})[0]
    right, left = cand[0, 2:, 1] < -1e-9, cand[0, 2:, 1] > 1e-9
    assert c[0] == 0.0 and c[1] == 0.0 and (c[2:][~right] < 1e-12).all()
    assert left.any() and right.any()
    assert c[2:][right] == pytest.approx(0.5 * 0.5 * -cand[0, 2:, 1][right])


def _ahead(turned: float, partner: bool) -> PlannerInput:
    """An agent turned 20 degrees to one side, a body dead ahead walking toward it: a
    partner that plans too, or a person that does not."""
    a = turned * np.deg2rad(20.0)
    return PlannerInput(q=np.zeros((1, 2)), v=0.8 * np.array([[np.cos(a), np.sin(a)]]),
                        goal=np.array([[10.0, 0.0]]), radius=np.array([0.3]),
                        max_speed=np.array([1.0]), body_q=np.array([[0.0, 0.0], [3.0, 0.0]]),
                        body_v=np.array([[0.0, 0.0], [-0.5, 0.0]]), body_r=np.array([0.3, 0.3]),
                        pair_i=np.array([0]), pair_j=np.array([1]), self_body=np.array([0]),
                        dt=0.1, body_agent=np.array([True, partner]))


@pytest.mark.parametrize("partner", [True, False])
def test_commit_person_weighs_a_walker_that_does_not_plan_alone(partner):
    """``commit_person`` replaces ``commit`` only where a person, who does not reciprocate,
    threatens: turned left toward a person met head-on, at commit_person 0 the agent
    chooses as without any commitment (the tie-break's right), whatever ``commit`` says;
    toward a partner ``commit`` holds and commit_person changes nothing."""
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()} | {"partner_side": 0.0}
    inp = _ahead(1.0, partner)

    def cmd(**kw):
        return info.fn(inp, {**p, **kw}).command[0]

    free, held = cmd(commit=0.0, commit_person=0.0), cmd(commit=2.0, commit_person=2.0)
    assert np.sign(free[1]) == -1.0 and np.sign(held[1]) == 1.0  # the term decides here
    got = cmd(commit=2.0, commit_person=0.0)
    assert np.array_equal(got, held if partner else free)
    assert np.array_equal(cmd(commit=2.0, commit_person=None), held)
