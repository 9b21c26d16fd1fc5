"""The memo of a pure planner's last call: skipped only for an input equal bit for bit in a
world standing still, with the same output as the call, and never for a stateful planner."""

from __future__ import annotations

import json

import numpy as np

from apfcc2d.planners.contract import PlannerOutput, get_planner
from apfcc2d.sim.plan_memo import PlanMemo
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build
from tests.conftest import WORLDS


def _counted():
    calls = []

    def fn(inp, params):
        calls.append(1)
        z = np.zeros(len(inp), np.int64)
        return PlannerOutput(inp * 2.0, inp, inp, inp, z, z)

    return fn, calls


def test_a_still_world_reuses_the_output_of_an_equal_input_only():
    memo, (fn, calls) = PlanMemo(), _counted()
    pos, vel = np.zeros((2, 2)), np.zeros((2, 2))
    x = np.array([[1.0, 2.0], [3.0, 0.0]])
    memo.sensed(pos, vel)
    memo.call(0, fn, x, {})  # the first step: nothing to compare with
    memo.sensed(pos.copy(), vel.copy())
    first = memo.call(0, fn, x, {})
    again = memo.call(0, fn, x.copy(), {})
    assert len(calls) == 2 and np.array_equal(again.command, first.command)
    assert again.command is not first.command  # its own arrays
    again.command[:] = 7.0  # a reader that changes them changes nothing kept
    assert memo.call(0, fn, x, {}).command[0, 0] == 2.0 and len(calls) == 2
    minus = x.copy()
    minus[1, 1] = -0.0  # equal as numbers, not as bits: called again
    memo.call(0, fn, minus, {})
    assert len(calls) == 3
    memo.sensed(pos + 1.0, vel)  # the world moved: no memo at all
    memo.call(0, fn, x, {})
    memo.call(0, fn, x, {})
    assert len(calls) == 5


def test_a_run_that_stands_still_gives_the_same_bits_with_fewer_planner_calls():
    doc = json.loads((WORLDS / "trap.json").read_text())
    doc["duration"] = 30  # stuck in the trap from about 20 s on

    def run(memo: bool):
        sim = Simulation(build(doc))
        g = sim.groups[0]
        calls, fn = [], g.fn
        sim.groups[0] = type(g)(**{**g.__dict__, "fn": lambda i, p: calls.append(1) or fn(i, p),
                                   "pure": memo})
        out = []
        while sim.k < sim.world.steps:
            s = sim.observe()
            out.append(np.concatenate([s.out.command.ravel(), s.out.f_cc.ravel(),
                                       s.out.cone_a.ravel(), s.pos.ravel()]))
            sim.advance(s)
        return np.concatenate(out), len(calls), sim.k

    with_memo, n_memo, steps = run(True)
    without, n_plain, _ = run(False)
    assert with_memo.tobytes() == without.tobytes()
    assert n_plain == steps and n_memo < steps * 0.6


def test_only_planners_registered_as_functions_are_taken_for_pure():
    doc = json.loads((WORLDS / "head_on.json").read_text())
    assert Simulation(build(doc)).groups[0].pure
    assert get_planner("apfcc").factory is None
    assert get_planner("orca").factory is not None  # keeps RVO2's state: never memoised
