"""Small worlds' shortcuts (issue 23, target 2) give what the long way gives, bit for bit:
the sums skipped once every agent has arrived, the capsules placed only when their owners
move, the capsule search's distances reused, repulsion without a pair within d_rep, and
``apfcc2d run`` loading only its own command's module."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from apfcc2d.metrics.run_metrics import RunMetrics, run_document
from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc import _numpy_repulsion, seen_pairs
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.capsules import closest_points
from apfcc2d.planners.fields import sum_by_agent
from apfcc2d.recording.runner import loop
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import load
from tests.conftest import ROOT, WORLDS


def _steps(sim: Simulation) -> list[bytes]:
    """Every step's recorded arrays, as bytes, and the run's metrics (wall time left out)."""
    out: list[bytes] = []

    class Keep:
        def start(self, sim):
            pass

        def record(self, s):
            for a in (s.pos, s.vel, s.out.command, s.efficacy, s.safety_violation,
                      s.deadlocked):
                out.append(np.ascontiguousarray(a).tobytes())

        def close(self, complete=True):
            return []

    loop(sim, [Keep()])
    doc = run_document(sim, "x", None, 0.0, None, 0.0)
    doc.pop("wall")
    out.append(json.dumps(doc, sort_keys=True, default=str).encode())
    return out


def test_metrics_once_all_arrived_equal_the_full_sums(monkeypatch):
    """corner_goals parks its four robots for most of its minute: the sums skipped once
    all have arrived (``RunMetrics.over``) leave every record and metric as the full sums."""
    world = load(WORLDS / "corner_goals.json")
    short = Simulation(world)
    fast = _steps(short)
    assert short.metrics.over  # the shortcut was taken
    update = RunMetrics.update

    def never_over(self, *a, **k):
        update(self, *a, **k)
        self.over = False

    monkeypatch.setattr(RunMetrics, "update", never_over)
    assert _steps(Simulation(world)) == fast


def _placements(name: str, monkeypatch) -> int:
    """Steps of world ``name`` whose capsules equal a fresh placement (and whose search's
    distances equal ``closest_points`` of its pairs); how often ``Shapes.place`` ran."""
    sim = Simulation(load(WORLDS / f"{name}.json"))
    calls = []
    place = type(sim.shapes).place
    monkeypatch.setattr(type(sim.shapes), "place",
                        lambda self, *a: calls.append(1) or place(self, *a))
    for _ in range(30):
        s = sim.sense()
        fresh = place(sim.shapes, s.pos, s.vel, sim.engine.angles())
        assert all(x.tobytes() == y.tobytes() for x, y in zip(s.caps, fresh, strict=True))
        assert s.caps[0] is not sim._placed[1][0]  # each step's arrays its own
        _, _, d = closest_points(s.pos[s.ci], s.caps[0][s.cc], s.caps[1][s.cc])
        assert d.tobytes() == s.cap_dist.tobytes()
        sim.step()
    return len(calls)


def test_capsules_are_placed_again_only_when_their_owners_move(monkeypatch):
    """door_crowd's walls stand: placed once in 30 steps; the turnstile's bar turns: placed
    again every step (once: the step's own sensing of the state the test sensed reuses
    it); each step's capsules equal a fresh placement either way."""
    assert _placements("door_crowd", monkeypatch) == 1
    assert _placements("turnstile", monkeypatch) == 30


def test_repulsion_with_no_pair_within_reach_is_the_full_sum_of_zeros():
    """No pair within d_rep: the zeros the weighted sum gives (+0.0 in every bit), also
    where the pushes' directions are negative."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, (4, 2))
    body_q = np.concatenate([q, q + rng.uniform(2.0, 3.0, (4, 2)) * [[-1, 1]]])
    i, j = np.repeat(np.arange(4), 4), np.tile(np.arange(4, 8), 4)
    inp = PlannerInput(q=q, v=rng.normal(size=(4, 2)), goal=q + 1.0, radius=np.full(4, 0.2),
                       max_speed=np.ones(4), body_q=body_q, body_v=np.zeros((8, 2)),
                       body_r=np.full(8, 0.2), pair_i=i, pair_j=j, self_body=np.arange(4))
    p = {k: v.default for k, v in APFCC_PARAMS.items()}
    pairs = seen_pairs(inp, p)
    assert len(pairs.i) and (pairs.D - 0.4 > float(p["d_rep"])).all()
    full = sum_by_agent(inp.n, pairs.i, pairs.u * np.zeros(len(pairs.i))[:, None])
    for closing in (False, True):
        got = _numpy_repulsion(inp, pairs, p, closing)
        assert got.tobytes() == full.tobytes() == bytes(full.nbytes)


def test_a_run_loads_only_the_run_commands_module(tmp_path):
    """``apfcc2d run`` imports ``apps.run_command``, not the other commands' module (the
    sweep, report, viewer and paper), and still runs and writes its folder."""
    probe = ("import json, sys\nfrom apfcc2d.apps.cli import main\ncode = main(sys.argv[1:])\n"
             "print('LOADED', json.dumps(sorted(m for m in sys.modules if m.startswith("
             "'apfcc2d.apps'))), code)")
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", probe, "run", str(WORLDS / "head_on.json"),
                        "--no-video", "--trajectory", "none", "-o", str(out), "--quiet"],
                       cwd=ROOT, capture_output=True, text=True, check=False)
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("LOADED ")]
    loaded, code = line[len("LOADED "):].rsplit(" ", 1)
    mods = json.loads(loaded)
    assert "apfcc2d.apps.run_command" in mods, r.stderr
    assert not {"apfcc2d.apps.commands", "apfcc2d.apps.sweep", "apfcc2d.apps.report",
                "apfcc2d.apps.view", "apfcc2d.apps.paper"} & set(mods)
    assert code == "0" and (out / "metrics.json").exists()
