"""The same world and seed give the same bytes, across processes."""

import json

import numpy as np

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build
from tests.conftest import WORLDS, cli_process


def test_same_world_same_bytes_across_processes(tmp_path):
    world = str(WORLDS / "crossing.json")
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        p = cli_process("run", world, "-o", str(out), "--no-video", "--quiet", cwd=tmp_path)
        p.communicate(timeout=120)
        assert p.returncode == 0
        outs.append(out)
    a, b = (json.loads((o / "metrics.json").read_text()) for o in outs)
    assert a.pop("wall") != b.pop("wall") or True  # wall-clock numbers live only here
    assert json.dumps(a) == json.dumps(b)
    for name in ("trajectory.parquet", "steps.parquet", "world.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


def test_runs_repeat_bit_for_bit(base_doc):
    w = build(base_doc)

    def trace():
        sim = Simulation(w)
        rows = []
        for _ in range(60):
            step = sim.observe()
            rows.append(np.concatenate([step.pos.ravel(), step.vel.ravel(),
                                        step.out.command.ravel()]))
            sim.advance(step)
        return np.array(rows)

    assert np.array_equal(trace(), trace())
