"""navground's per-step records and the steps-left estimate as numba kernels
(apfcc2d/metrics/records_kernel.py) against the numpy path, bit for bit: agents at their
target, inside their safety margin or far from everyone, going or arrived; and a run with
safety margins the same with the kernels and without."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from apfcc2d import fastpath  # noqa: E402
from apfcc2d.metrics.records_kernel import (  # noqa: E402
    motion_terms,
    progress_terms,
    records,
    slowest_eta,
    turn_terms,
)
from apfcc2d.metrics.run_metrics import RunMetrics  # noqa: E402
from apfcc2d.sim.simulation import AGENT_KERNELS, Simulation  # noqa: E402
from apfcc2d.world import build  # noqa: E402


def metrics(n: int, seed: int) -> tuple[RunMetrics, dict]:
    """A RunMetrics a few steps in (some arrived) and a step's inputs."""
    rng = np.random.default_rng(seed)
    m = RunMetrics(n, 0.1, np.ones(n))
    m.max_violation = rng.uniform(0, 0.2, n)
    m.efficacy_sum = rng.normal(0, 3, n)
    m.violation_steps = rng.integers(0, 9, n)
    arrived = rng.random(n) < 0.3
    for t in (0.9, 1.0):  # arrived a step before: not going now
        m.update(t, rng.normal(0, 5, (n, 2)), rng.uniform(0, 9, n), arrived)
    e = rng.normal(0, 3, (n, 2))
    e[:5] = 0.0  # at the target
    clearance = rng.uniform(-0.1, 1.0, n)
    clearance[5:10] = np.inf  # nobody in reach
    margin = np.where(rng.random(n) < 0.5, rng.uniform(0.1, 0.5, n), 0.0)
    return m, {"vel": rng.normal(0, 1, (n, 2)), "e": e, "max_speed": rng.uniform(0.5, 2, n),
               "clearance": clearance, "margin": margin}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_records_kernel_gives_update_records_bits(seed):
    fast, x = metrics(200, seed)
    slow, _ = metrics(200, seed)
    d = np.hypot(x["e"][:, 0], x["e"][:, 1])
    toward = x["e"] / np.where(d > 0, d, 1.0)[:, None]
    want = slow.update_records(x["vel"], toward, x["max_speed"], x["clearance"], x["margin"])
    got = fast.records_by(records, x["vel"], x["e"], x["max_speed"], x["clearance"],
                          x["margin"])
    for a, b in zip(got, want, strict=True):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    for name in ("efficacy_sum", "violation_steps", "max_violation"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert (want[1] > 0).sum() > 10 and (want[0] == 0).sum() > 10  # violations, arrivals


def test_the_eta_kernel_gives_the_numpy_paths_value():
    rng = np.random.default_rng(4)
    dist, speed = rng.uniform(0, 50, 300), rng.uniform(0, 2, 300)
    speed[:3] = 0.0  # standing agents: max(speed, 1e-9)
    for arrived in (rng.random(300) < 0.5, np.zeros(300, bool)):
        go = ~arrived
        want = float(np.max(dist[go] / np.maximum(speed[go], 1e-9)))
        assert slowest_eta(dist, speed, arrived) == want
    assert slowest_eta(dist, speed, np.ones(300, bool)) == -1.0  # all arrived


def test_a_run_with_safety_margins_is_the_same_with_the_kernels(monkeypatch):
    """numba on every step (APFCC2D_NUMBA=1) against numpy: the records' sums and the
    steps-left estimates, bit for bit."""
    g = np.arange(-9.0, 9.0, 1.5)
    pts = np.array([(x, y) for x in g for y in g])[: AGENT_KERNELS + 16]
    doc = {"name": "margins", "dt": 0.25, "duration": 10, "control": "velocity",
           "stop_when_arrived": True,
           "planner": {"type": "apfcc", "margin": 0.5},
           "agents": [{"id": str(k), "start": p.tolist(), "goal": (-p).tolist(),
                       "radius": 0.4} for k, p in enumerate(pts)]}
    out = []
    for mode in ("1", "0"):
        monkeypatch.setenv("APFCC2D_NUMBA", mode)
        sim = Simulation(build(doc))
        left = []
        for _ in range(25):
            step = sim.observe()
            left.append(sim._steps_left(sim.metrics.goal_dist))
            sim.advance(step)
        m = sim.metrics
        out.append([m.efficacy_sum, m.violation_steps, m.max_violation, np.array(left), m.E,
                    m.E_acc, m.E_turn, m.length, m.min_clearance, m.cone_steps,
                    m.inside_events, m.best_dist, m.last_progress, m.arrival_time,
                    m.jerk_sq, m.turn_total, m.max_turn_rate])
    assert fastpath.loaded() is False  # the last run's was numpy's
    for a, b in zip(*out, strict=True):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    assert out[1][1].sum() > 0 and out[1][2].max() > 0  # margins were entered


SUMS = ("E", "E_acc", "E_turn", "length", "prev_speed", "prev_heading", "has_heading",
        "arrival_time", "arrived", "best_dist", "last_progress", "min_clearance",
        "cone_steps", "inside_events", "max_turn_rate", "jerk_sq", "jerk_steps",
        "turn_total", "_dir", "_hist")


def test_the_update_kernels_give_the_numpy_paths_bits():
    """``RunMetrics.update`` and ``update_turns`` with ``motion_terms``,
    ``progress_terms`` and ``turn_terms`` against numpy over steps where agents stand,
    turn back, arrive, stall and see nobody: every sum, ``going`` and ``stuck`` the
    same."""
    rng = np.random.default_rng(5)
    n = 120
    mass = rng.uniform(1, 3, n)
    fast, slow = (RunMetrics(n, 0.25, mass, 2.0, 0.1) for _ in range(2))
    pos = rng.uniform(-10, 10, (n, 2))
    arrived = np.zeros(n, bool)
    dist = np.hypot(*pos.T)
    for k in range(20):
        move = rng.normal(0, 0.4, (n, 2))
        move[:10] = 0.0  # standing: no heading
        move[10:20] *= (-1) ** k  # back and forth: turns of pi
        pos = pos + move
        arrived |= rng.random(n) < 0.05
        dist = np.hypot(*pos.T) if k < 4 else dist  # no progress after step 4: stalls
        clearance = np.where(rng.random(n) < 0.2, np.inf, rng.uniform(0, 2, n))
        cones, inside = rng.integers(0, 3, n), rng.integers(0, 2, n)
        t = 0.25 * k
        fast.update(t, pos, dist, arrived, clearance, cones, inside, motion_terms,
                    progress_terms)
        slow.update(t, pos, dist, arrived, clearance, cones, inside)
        omega = rng.normal(0, 1, n)
        fast.update_turns(pos, omega, turn_terms)
        slow.update_turns(pos, omega)
        for name in SUMS:
            a, b = getattr(fast, name), getattr(slow, name)
            if a is None or b is None:
                assert a is b, (k, name)
                continue
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (k, name)
        for a, b in zip(fast._now, slow._now, strict=True):
            assert a.tobytes() == b.tobytes()
        assert fast.over == slow.over
    assert slow.stuck.any() and slow.arrived.any() and slow.E_turn.max() > 0
    assert slow.turn_total.max() > 3 and slow.jerk_sq.min() >= 0


def test_the_social_kernel_gives_the_numpy_paths_bits():
    """``SocialMetrics.update`` with ``social_terms`` against numpy, persons about (the
    zones stay numpy's): steps, irregularity, standing and deadlock the same."""
    from apfcc2d.metrics.records_kernel import social_terms
    from apfcc2d.metrics.social import SocialMetrics

    rng = np.random.default_rng(6)
    n, p = 80, 6
    start, goal = rng.uniform(-10, 10, (n, 2)), rng.uniform(-10, 10, (n, 2))
    fast, slow = (SocialMetrics(n, 0.25, np.full(n, 0.3), np.arange(p), np.full(p, 0.3),
                                None, start, goal) for _ in range(2))
    for _ in range(6):
        pos, vel = rng.uniform(-10, 10, (n, 2)), rng.normal(0, 1, (n, 2))
        vel[:8] = 0.0  # standing still
        heading, omega = rng.uniform(-4, 4, n), rng.normal(0, 0.5, n) * (np.arange(n) > 4)
        going, stalled = rng.random(n) < 0.8, rng.random(n) < 0.3
        people = rng.uniform(-10, 10, (p, 2))
        fast.update(pos, vel, heading, omega, goal, people, going, stalled, social_terms)
        slow.update(pos, vel, heading, omega, goal, people, going, stalled)
    for name in ("steps", "irregularity", "not_moving", "deadlock_steps", "zone_steps"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert slow.not_moving.sum() > 0 and slow.deadlock_steps.sum() > 0
