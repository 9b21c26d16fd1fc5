"""The step's gaps kernel (apfcc2d/sim/gap_kernel.py) against the simulation's numpy path, bit
for bit: each agent's least clearance over its pairs and its least swept gap over the step,
on packed states with bodies that stand, pairs that move alike (no relative motion) and
pairs that pass through each other between two samples; and a whole run the same."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("numba")

from apfcc2d import fastpath  # noqa: E402
from apfcc2d.sim.neighbours import dense_pairs  # noqa: E402
from apfcc2d.sim.simulation import GAP_PAIRS, Simulation  # noqa: E402
from apfcc2d.world import build  # noqa: E402


def crowd(n: int = 150, obstacles: int = 30) -> dict:
    """n agents and some posts, packed (radius 0.3 to 0.5 on a 1.2 m grid)."""
    rng = np.random.default_rng(3)
    g = np.arange(-9.0, 9.0, 1.2)
    pts = np.array([(x, y) for x in g for y in g])[: n + obstacles]
    r = rng.uniform(0.3, 0.5, n + obstacles)
    return {"name": "packed", "dt": 0.25, "duration": 10, "control": "velocity",
            "agents": [{"id": str(k), "start": pts[k].tolist(), "goal": (pts[k] + [0.0, 40.0]).tolist(),
                        "radius": float(r[k])} for k in range(n)],
            "obstacles": [{"id": f"o{k}", "position": pts[n + k].tolist(),
                           "radius": float(r[n + k])} for k in range(obstacles)]}


def state(sim: Simulation, seed: int) -> tuple[SimpleNamespace, np.ndarray]:
    """A step's sensed pairs at positions ``pos`` and the positions a step before."""
    rng = np.random.default_rng(seed)
    prev = sim.bodies.start + rng.normal(0, 0.05, (sim.m, 2))
    move = rng.normal(0, 0.3, (sim.m, 2))
    move[:10] = 0.0  # standing bodies
    move[10:20] = move[20]  # moving alike: no relative motion in their pairs
    move[30], move[31] = [1.5, 0.0], [-1.5, 0.0]
    prev[30], prev[31] = [0.0, 12.0], [1.0, 12.0]  # two that swap places: a pass-through
    pos = prev + move
    pi, pj, dist = dense_pairs(pos[: sim.n], pos, 2.5)
    return SimpleNamespace(pos=pos, pi=pi, pj=pj, dist=dist, shift=None, unrolled=None), prev


def gaps(sim: Simulation, s: SimpleNamespace, prev: np.ndarray | None, kernel: bool,
         monkeypatch) -> tuple[np.ndarray, np.ndarray]:
    """(clearance, swept) as the step hands them to the metrics, through the kernel or
    numpy's passes."""
    got = []
    with monkeypatch.context() as m:
        m.setattr(fastpath, "loaded", lambda: kernel)
        m.setattr(sim.metrics, "update_gaps", lambda c, w: got.append((c.copy(), w.copy())))
        sim._prev_pos = prev
        clearance, touch, swept = sim._pair_gaps(s)
        assert (swept is not None) == kernel
        sim._account_gaps(s, touch, clearance, None, swept)
    return got[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("first_step", [False, True])
def test_the_kernel_gives_the_numpy_paths_bits(monkeypatch, seed, first_step):
    monkeypatch.setenv("APFCC2D_NUMBA", "1")
    sim = Simulation(build(crowd()))
    s, prev = state(sim, seed)
    assert len(s.pi) >= GAP_PAIRS
    before = None if first_step else prev
    fast = gaps(sim, s, before, True, monkeypatch)
    slow = gaps(sim, s, before, False, monkeypatch)
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    clearance, swept = slow
    assert np.isfinite(clearance).sum() > 100
    if first_step:  # no step before: nothing swept
        assert np.isinf(swept).all()
    else:  # the pass-through is a collision that neither sample shows
        assert swept[30] < 0 < clearance[30] and np.isfinite(swept).sum() > 20


def test_a_run_is_the_same_with_the_kernel_and_without(monkeypatch):
    """numba on every step (APFCC2D_NUMBA=1, so the kernel runs from the first) against
    numpy: the same metrics, bit for bit."""
    out = []
    for mode in ("1", "0"):
        monkeypatch.setenv("APFCC2D_NUMBA", mode)
        sim = Simulation(build(crowd(60, 10)))
        for _ in range(30):
            sim.advance(sim.observe())
        m = sim.metrics
        out.append([m.min_clearance, m.discomfort_steps, m.swept_collisions, m.steps])
    assert fastpath.loaded() is False  # the last run's was numpy's
    for a, b in zip(*out, strict=True):
        assert a.tobytes() == b.tobytes()
    assert np.isfinite(out[1][0]).all() and out[1][1].sum() > 0
