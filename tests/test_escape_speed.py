"""The union escape's fused numba kernel gives the numpy path's output bit for bit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from apfcc2d.planners import escape
from apfcc2d.sim import Simulation
from apfcc2d.world import build

numba_kernel = pytest.importorskip("apfcc2d.planners.escape_numba")

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"jam": 0.0, "crowdnav_circle": 1.0}  # seconds before the agents meet
VARIANTS = [{}, {"ttc_aggregate": "min"}, {"goal_aware": False}, {"margin_growth": 0.0},
            {"step_guard": False}, {"reciprocal": False, "predict": "standing"},
            {"horizon_standing": None, "block": 7}, {"guard_reciprocal": "predicted"}]


def packed(n: int = 120) -> dict:
    """A small jam: agents packed in a disc, each bound for the antipodal point."""
    g = np.arange(-20.0, 20.0, 3.6)
    pts = np.array([(x, y) for x in g for y in g if x * x + y * y < 400])[:n]
    return {"name": "jam", "dt": 0.1, "duration": 10, "control": "velocity",
            "agents": [{"id": str(k), "start": p.tolist(), "goal": (-p).tolist(),
                        "radius": 1.5, "max_speed": 2.0} for k, p in enumerate(pts)]}


def world(name: str) -> dict:
    return packed() if name == "jam" else json.loads((ROOT / "worlds" / f"{name}.json").read_text())


def scored_calls(doc: dict, params: dict, steps: int, monkeypatch, skip: int = 0
                 ) -> list[tuple]:
    """The arguments of every ``candidate_costs`` call over ``steps`` steps of ``doc``,
    after ``skip`` (every world's agents meet only after a while)."""
    doc = {**doc, "planner": {**doc.get("planner", {"type": "apfcc"}), **params}}
    calls = []
    real = escape.candidate_costs

    def spy(inp, cand, v_apf, q, p, guard):
        calls.append((inp, cand, v_apf, q, p, guard))
        return real(inp, cand, v_apf, q, p, guard)

    sim = Simulation(build(doc))
    for k in range(skip + steps):
        if k == skip:
            monkeypatch.setattr(escape, "candidate_costs", spy)
        sim.advance(sim.observe())
    return [c for c in calls if len(c[3].i)]


CASES = [(name, {}) for name in ("jam", "crowd", "circle_32_jitter", "crowdnav_circle",
                                  "door_crowd")] + [(name, v) for v in VARIANTS[1:]
                                                    for name in ("jam", "crowd")]


@pytest.mark.parametrize(("name", "params"), CASES,
                         ids=[f"{n}-{','.join(v) or 'default'}" for n, v in CASES])
def test_fused_kernel_is_bit_identical(name: str, params: dict, monkeypatch) -> None:
    doc = world(name)
    skip = int(round(SKIP.get(name, 8.0) / doc["dt"]))  # until the agents meet
    calls = scored_calls(doc, params, 8, monkeypatch, skip)
    assert calls
    for inp, cand, _, q, p, guard in calls:
        ref = escape.pair_terms_numpy(inp, cand, q, p, guard)
        got = numba_kernel.pair_terms_numba(inp, cand, q, p, guard)
        assert np.array_equal(ref[0], got[0])
        assert np.array_equal(ref[1], got[1])  # bit for bit, not allclose
        assert (ref[2] is None) == (got[2] is None)
        assert ref[2] is None or np.array_equal(ref[2], got[2])


def test_costs_equal_with_and_without_numba(monkeypatch) -> None:
    costs = escape.candidate_costs
    assert escape._fused_kernel() is numba_kernel.pair_terms_numba
    for inp, cand, v_apf, q, p, guard in scored_calls(world("jam"), {}, 6, monkeypatch):
        got = costs(inp, cand, v_apf, q, p, guard)
        with monkeypatch.context() as m:
            m.setattr(escape, "_fused_kernel", lambda: None)  # the numpy path
            ref = costs(inp, cand, v_apf, q, p, guard)
        assert np.array_equal(ref, got)


@pytest.mark.parametrize("m", [1, 2, 7, 8, 9, 15, 16, 17, 128, 129, 130, 300, 1025, 4099])
def test_pairwise_sum_matches_reduceat(m: int) -> None:
    """numpy's reduceat adds the first row to the pairwise sum of the rest."""
    rng = np.random.default_rng(m)
    u = rng.exponential(size=(m, 5)) * (rng.random((m, 5)) < 0.7)
    out = np.empty(5)
    numba_kernel._reduce(u, m, True, np.empty((9, 5)), out)
    assert np.array_equal(out, np.add.reduceat(u, [0], axis=0)[0])
    numba_kernel._reduce(u, m, False, np.empty((9, 5)), out)
    assert np.array_equal(out, u.max(axis=0))
