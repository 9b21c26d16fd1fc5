"""The union escape's fused numba kernel makes the numpy path's choices bit for bit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from apfcc2d.planners.escape import numpy_path as escape
from apfcc2d.planners.escape import union
from apfcc2d.planners.escape.common import Choice, body_plans, pinned
from apfcc2d.presets import SENSING_PRESETS
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import build

numba_kernel = pytest.importorskip("apfcc2d.planners.escape.numba_path")
pairwise = pytest.importorskip("apfcc2d.planners.escape.numba_sums")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def numba_wherever_installed(monkeypatch):
    """APFCC2D_NUMBA=1: the kernels on every step, whatever the work (by default numba
    waits until it pays)."""
    monkeypatch.setenv("APFCC2D_NUMBA", "1")
SKIP = {"circle_16_jitter+noisy": 4.0, "jam": 0.0, "crowdnav_circle": 1.0}  # seconds before the agents meet
VARIANTS = [{}, {"ttc_aggregate": "min"}, {"goal_aware": False}, {"margin_growth": 0.0},
            {"step_guard": False}, {"reciprocal": False, "predict": "standing"},
            {"horizon_standing": None, "block": 7}, {"guard_reciprocal": "predicted"},
            {"lateral": 1.0, "w_partner": 1.0, "horizon_walls": None}, {"commit": 0.0},
            {"commit": 1.5, "margin_growth_partner": 0.2}, {"ttc_aggregate_partner": "max"},
            {"partner_growth_fade": False}, {"partner_side": 0.0},
            {"partner_side": 0.6, "partner_side_time": 0.5},
            {"partner_side_keep": False}]


def packed(n: int = 120) -> dict:
    """A small jam: agents packed in a disc, each bound for the antipodal point."""
    g = np.arange(-20.0, 20.0, 3.6)
    pts = np.array([(x, y) for x in g for y in g if x * x + y * y < 400])[:n]
    return {"name": "jam", "dt": 0.1, "duration": 10, "control": "velocity",
            "agents": [{"id": str(k), "start": p.tolist(), "goal": (-p).tolist(),
                        "radius": 1.5, "max_speed": 2.0} for k, p in enumerate(pts)]}


def world(name: str) -> dict:
    """A shipped world by name ("+noisy": under the noisy sensing preset), or the jam."""
    base, _, noisy = name.partition("+")
    doc = packed() if base == "jam" else json.loads(
        (ROOT / "worlds" / f"{base}.json").read_text())
    return {**doc, "sensing": SENSING_PRESETS["noisy"]} if noisy else doc


def choice_calls(doc: dict, params: dict, steps: int, monkeypatch, skip: int = 0
                 ) -> list[tuple]:
    """The arguments of every choice the union escape makes over ``steps`` steps of
    ``doc``, after ``skip`` (every world's agents meet only after a while)."""
    doc = {**doc, "planner": {**doc.get("planner", {"type": "apfcc"}), **params}}
    calls = []

    def spy(*args):
        calls.append(args)
        return numba_kernel.choose_numba(*args)

    sim = Simulation(build(doc))
    for k in range(skip + steps):
        if k == skip:
            monkeypatch.setattr(union, "_fused_kernel", lambda: spy)
        sim.advance(sim.observe())
    return [c for c in calls if len(c[2])]


CASES = [(name, {}) for name in ("jam", "crowd", "circle_32_jitter", "crowdnav_circle",
                                  "door_crowd")] + [(name, v) for v in VARIANTS[1:]
                                                    for name in ("jam", "crowd")]
CASES += [("crowdnav_circle", {"lead": 1.25}), ("turnstile", {})]  # lead and sweep discs
CASES += [("crowd", {"threat_only": False})]  # every agent scored, walls or not
CASES += [("circle_16_jitter+noisy", {})]  # estimated velocities and their spreads
CASES += [("navground_corridor", {}), ("navground_corridor", {"partner_side": 0.0})]  # pins
CASES += [("crowdnav_circle", {"lane": 1.25, "w_lane": 2.0}), ("crowd", {"lane": 1.25})]
CASES += [("crowdnav_circle", {"commit": 0.0, "commit_person": 3.0}),  # persons' commit
          ("crowdnav_circle", {"lane": 1.25, "commit_person": 0.0})]


def _pins(inp, v_apf, i, j, d, p) -> np.ndarray:
    """The partner pairs ``partner_room`` pins to the walls (not shared with)."""
    R = inp.radius[i] + inp.body_r[j] + float(p["margin"])
    D = np.hypot(d[:, 0], d[:, 1])
    return body_plans(inp)[j] & pinned(inp, j, d, D, inp.v[i] - inp.body_v[j], R, p)


@pytest.mark.parametrize(("name", "params"), CASES,
                         ids=[f"{n}-{','.join(v) or 'default'}" for n, v in CASES])
def test_fused_kernel_chooses_bit_identically(name: str, params: dict, monkeypatch) -> None:
    """Every agent's choice, its cone counts and the cones drawn equal the numpy path's."""
    doc = world(name)
    skip = int(round(SKIP.get(name, 8.0) / doc["dt"]))  # until the agents meet
    calls = choice_calls(doc, params, 8, monkeypatch, skip)
    assert calls
    assert name not in ("crowd", "door_crowd") or all(c[0].bounds is not None for c in calls)
    assert "+noisy" not in name or all(c[0].body_vspread.max() > 0 for c in calls)
    assert name != "navground_corridor" or any(_pins(*c[:6]).any() for c in calls)
    for args in calls:
        ref = escape.choose_numpy(*args)
        for threads in (False, True):  # the serial kernels and the parallel ones
            got = numba_kernel._choose_with(*args, threads)
            for field in Choice._fields:  # bit for bit, not allclose
                assert np.array_equal(getattr(got, field), getattr(ref, field)), field


def test_whole_run_equal_with_and_without_numba(monkeypatch) -> None:
    """A jam run to the end the same, bit for bit, on both paths."""
    out = []
    for fused in (True, False):
        with monkeypatch.context() as m:
            if not fused:
                m.setattr(union, "_fused_kernel", lambda: None)
            sim = Simulation(build(packed(60)))
            for _ in range(60):
                step = sim.observe()
                sim.advance(step)
            out.append((step.pos.copy(), step.out.cone_a.copy(), sim.metrics.arrived.copy()))
    for got, ref in zip(out[0], out[1], strict=True):
        assert np.array_equal(got, ref)


@pytest.mark.parametrize("m", [1, 2, 7, 8, 9, 15, 16, 17, 128, 129, 130, 300, 1025, 4099])
def test_pairwise_sum_matches_reduceat(m: int) -> None:
    """numpy's reduceat adds the first row to the pairwise sum of the rest."""
    rng = np.random.default_rng(m)
    u = rng.exponential(size=(m, 5)) * (rng.random((m, 5)) < 0.7)
    out = np.empty(5)
    pairwise._reduce(u, m, True, np.empty((9, 5)), out)
    assert np.array_equal(out, np.add.reduceat(u, [0], axis=0)[0])
    pairwise._reduce(u, m, False, np.empty((9, 5)), out)
    assert np.array_equal(out, u.max(axis=0))
    col = u[:, 0].copy()
    total = col[0] + (pairwise._pairwise(col, 1, m - 1) if m > 1 else 0.0)
    assert total == np.add.reduceat(u, [0], axis=0)[0, 0]


def test_threads_are_used_where_they_cost_less_per_pair(monkeypatch) -> None:
    """Serial below PARALLEL_PAIRS; above, each variant's first (loading) call is not
    counted, then the cheaper per pair runs, and every EXPLORE-th step tries the other."""
    monkeypatch.setattr(numba_kernel.nb, "get_num_threads", lambda: 2)
    pick, big = numba_kernel._Pick(), numba_kernel.PARALLEL_PAIRS
    assert not pick.parallel(big - 1)
    cost = {True: 3e-7, False: 1e-7}  # threads that wait for a busy core: dearer
    seq = []
    for _ in range(3 * pick.EXPLORE):
        par = pick.parallel(big)
        seq.append(par)
        pick.note(par, big, cost[par] * big * (50 if par not in pick.seen else 1))
    assert seq[:4] == [True, True, False, False]  # each tried; its first call not counted
    assert seq.count(True) <= 6 and all(not x for x in seq[4:pick.EXPLORE - 1])
    assert any(seq[pick.EXPLORE:])  # explored again
    cost = {True: 0.5e-7, False: 1e-7}  # an idle machine: the threads win
    for _ in range(2 * pick.EXPLORE):
        par = pick.parallel(big)
        pick.note(par, big, cost[par] * big)
    assert pick.parallel(big)


def test_the_kernels_get_contiguous_pairs_from_the_dense_search(monkeypatch) -> None:
    """The dense neighbour search gives its pairs as strided views (np.nonzero's), which
    numpy's ``seen`` passes on (as in an ``auto`` run's steps before the apf kernels pay);
    the fused kernels get them contiguous, so each loads (or compiles) one version, not
    one per layout."""
    from apfcc2d.planners import apfcc

    seen = []

    def spy(*args):
        seen.append(all(a.flags.c_contiguous for a in args[2:4]))
        return numba_kernel.choose_numba(*args)

    monkeypatch.setattr(apfcc, "_fused", lambda inp: None)  # numpy's seen: views pass
    monkeypatch.setattr(union, "_fused_kernel", lambda: spy)
    sim = Simulation(build(world("circle_16")))
    for _ in range(5):
        sim.advance(sim.observe())
    assert seen and all(seen)
