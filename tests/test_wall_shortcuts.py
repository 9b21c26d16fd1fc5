"""The bounds' shortcuts in the union escape (issue 23, target 2) give the long way's bits:
``wall_costs`` against the arithmetic as first written (every side, every candidate),
``wall_hot``'s no-urgency test, the goal-aware pass skipped for parked agents, the gaps
that APF-CC's wall repulsion measured reused by the escape, and the entry points read once
for both plugin groups."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d import plugins
from apfcc2d.planners import PlannerInput
from apfcc2d.planners.apfcc import apf_terms, apfcc
from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.escape import bounds
from apfcc2d.planners.escape.bounds import wall_costs, wall_gaps, wall_horizon, wall_hot
from apfcc2d.planners.escape.union import union_escape

LO, HI = -3.0, 3.0


def long_way(inp: PlannerInput, cand: np.ndarray, p: dict, guard: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """``wall_costs`` as first written: every side of every candidate, no shortcut."""
    gaps = wall_gaps(inp)[0]
    toward = np.empty((*cand.shape[:2], 4))
    np.negative(cand[..., 0], out=toward[..., 0])
    toward[..., 1] = cand[..., 0]
    np.negative(cand[..., 1], out=toward[..., 2])
    toward[..., 3] = cand[..., 1]
    room = gaps[:, None, :] - float(p["margin"])
    ttc = np.where(toward > 0, np.maximum(room, 0.0) / np.maximum(toward, 1e-12), np.inf)
    if p["goal_aware"]:
        e = inp.goal - inp.q
        to_goal = np.hypot(e[:, 0], e[:, 1])[:, None, None]
        speed = np.hypot(cand[..., 0], cand[..., 1])[..., None]
        finite = np.isfinite(ttc)
        travel = np.where(finite, np.where(finite, ttc, 0.0) * speed, np.inf)
        parked = to_goal <= 0.5 * inp.radius[:, None, None]
        ttc = np.where((to_goal <= travel) & ~parked, np.inf, ttc)
    u = np.maximum(0.0, 1.0 / np.maximum(ttc, 1e-6) - 1.0 / wall_horizon(p))
    urg = u.sum(axis=2) if p["ttc_aggregate"] == "sum" else u.max(axis=2)
    hit = (toward * inp.dt > gaps[:, None, :]).any(axis=2) if guard else np.zeros_like(urg, bool)
    return urg, hit


def params(**kw) -> dict:
    p = {k: v.default for k, v in APFCC_PARAMS.items()}
    p.update(kw)
    return p


def agents(rng: np.random.Generator, n: int, parked: float) -> PlannerInput:
    """n agents in a 6 m room, many at or past a wall's margin, a share ``parked`` at
    their goals (the rest with goals anywhere, some beside a wall)."""
    r = rng.uniform(0.2, 0.5, n)
    side = rng.integers(0, 4, n)
    q = rng.uniform(LO, HI, (n, 2))
    # to the side chosen: overlapping it, touching, a hair past the margin (0 or 0.1), ...
    gap = rng.choice([-0.05, 0.0, 1e-13, 0.1 + 1e-13, 0.02, 0.1, 0.3, 1.0, 4.0], n)
    axis, sign = side // 2, np.where(side % 2 == 0, -1.0, 1.0)
    q[np.arange(n), axis] = sign * (HI - r - gap)
    goal = np.where(rng.random(n)[:, None] < parked, q + rng.normal(0, 0.01, (n, 2)),
                    rng.uniform(LO, HI, (n, 2)))
    z = np.zeros((0, 2))
    return PlannerInput(q=q, v=rng.normal(0, 0.5, (n, 2)), goal=goal, radius=r,
                        max_speed=np.full(n, 1.0), body_q=z, body_v=z, body_r=np.zeros(0),
                        pair_i=np.zeros(0, np.intp), pair_j=np.zeros(0, np.intp),
                        self_body=np.arange(n), bounds=np.array([[LO, LO], [HI, HI]]),
                        dt=0.05)


def candidates(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """(n, k, 2) speeds of every size toward every side: zeros, signed zeros, tiny ones."""
    c = rng.normal(0, 1.0, (n, k, 2)) * rng.choice([0.0, 1e-13, 0.01, 0.3, 1.0], (n, k, 1))
    c[:, :1] = np.where(rng.random((n, 1, 1)) < 0.3, -0.0, c[:, :1])
    return c


CASES = [dict(), dict(goal_aware=False), dict(ttc_aggregate="max"), dict(margin=0.0),
         dict(horizon_walls=3.0)]


@pytest.mark.parametrize("kw", CASES)
@pytest.mark.parametrize("guard", [True, False])
def test_wall_costs_are_the_long_ways_bits(kw, guard):
    rng = np.random.default_rng(7)
    p = params(**kw)
    for trial in range(60):
        n = int(rng.integers(1, 6))
        inp = agents(rng, n, parked=[0.0, 0.5, 1.0][trial % 3])
        cand = candidates(rng, n, int(rng.choice([1, 7, 162])))
        urg, hit = wall_costs(inp, cand, p, guard)
        ref_u, ref_h = long_way(inp, cand, p, guard)
        assert urg.tobytes() == ref_u.tobytes() and hit.tobytes() == ref_h.tobytes()


@pytest.mark.parametrize("guard", [True, False])
def test_wall_hot_is_the_long_ways_answer_and_its_shortcut_is_taken(guard, monkeypatch):
    rng = np.random.default_rng(11)
    p = params()
    taken = []
    beyond = bounds._beyond
    monkeypatch.setattr(bounds, "_beyond", lambda *a: taken.append(beyond(*a)) or taken[-1])
    for _ in range(300):
        n = int(rng.integers(1, 6))
        inp = agents(rng, n, parked=0.5)
        v = candidates(rng, n, 1)[:, 0]
        ref_u, ref_h = long_way(inp, v[:, None, :], p, guard)
        hot = wall_hot(inp, v, p, guard)
        assert hot.tobytes() == ((ref_u[:, 0] > 0) | ref_h[:, 0]).tobytes()
    assert True in taken and False in taken  # both ways were tried


def test_no_urgency_is_read_exactly_at_the_horizon():
    """A v_apf whose room to a side is just over, or just at, what it covers within the
    horizon: the test says no urgency only where the arithmetic gives none."""
    p = params()
    rng = np.random.default_rng(3)
    inp = agents(rng, 1, parked=0.0)
    gaps = wall_gaps(inp)[0]
    k = int(np.argmin(gaps[0]))
    room = gaps[0, k] - p["margin"]
    for speed in (room / wall_horizon(p) * f for f in (0.999, 1 - 1e-12, 1.0, 1 + 1e-12)):
        v = np.zeros((1, 2))
        v[0, k // 2] = speed * (-1.0 if k % 2 == 0 else 1.0)
        ref_u, ref_h = long_way(inp, v[:, None, :], p, True)
        assert wall_hot(inp, v, p, True).tobytes() == ((ref_u[:, 0] > 0) | ref_h[:, 0]).tobytes()


def test_a_speed_under_the_divisors_floor_beside_the_margin_is_urgent():
    """ttc divides by max(speed, 1e-12): a crawl of 1e-14 m/s toward a side 1e-13 m past
    its margin reaches it within the horizon by that arithmetic, and the shortcuts agree
    (a bound by the speed alone said no urgency)."""
    p = params()
    inp = agents(np.random.default_rng(0), 1, parked=0.0)
    inp.q[0] = [HI - inp.radius[0] - p["margin"] - 1e-13, 0.0]
    v = np.array([[1e-14, 0.0]])
    ref_u, ref_h = long_way(inp, v[:, None, :], p, True)
    assert ref_u[0, 0] > 0
    urg, hit = wall_costs(inp, v[:, None, :], p, True)
    assert urg.tobytes() == ref_u.tobytes() and hit.tobytes() == ref_h.tobytes()
    assert wall_hot(inp, v, p, True)[0]


def world_input(rng: np.random.Generator, n: int) -> PlannerInput:
    """n agents among each other and two standing discs, some near the walls."""
    inp = agents(rng, n, parked=0.5)
    body_q = np.concatenate([inp.q, rng.uniform(LO, HI, (2, 2))])
    body_v = np.concatenate([inp.v, np.zeros((2, 2))])
    body_r = np.concatenate([inp.radius, [0.4, 0.3]])
    i, j = np.nonzero(np.arange(n)[:, None] != np.arange(n + 2)[None, :])
    inp.body_q, inp.body_v, inp.body_r = body_q, body_v, body_r
    inp.pair_i, inp.pair_j = i.astype(np.intp), j.astype(np.intp)
    return inp


@pytest.mark.parametrize("repulsion", ["surface", "center"])
def test_the_escape_reads_the_wall_repulsions_gaps_to_the_same_bits(repulsion):
    rng = np.random.default_rng(5)
    p = params(repulsion=repulsion)
    for _ in range(20):
        inp = world_input(rng, int(rng.integers(1, 5)))
        t = apf_terms(inp, p, closing_only=True)
        assert (t.gaps is None) == (repulsion != "surface")
        if t.gaps is not None:
            assert t.gaps.tobytes() == wall_gaps(inp)[0].tobytes()
        from_terms = union_escape(inp, t.f_att, t.f_rep, t.pairs.i, t.pairs.j, t.pairs.d, p,
                                  t.gaps)
        afresh = union_escape(inp, t.f_att, t.f_rep, t.pairs.i, t.pairs.j, t.pairs.d, p)
        for name in ("command", "f_cc", "n_cones", "n_inside", "cone_i", "cone_a"):
            assert getattr(from_terms, name).tobytes() == getattr(afresh, name).tobytes()
        assert apfcc(inp, p).command.shape == (inp.n, 2)


def test_both_plugin_groups_read_the_installed_entry_points_once(monkeypatch):
    reads = []
    real = plugins.entry_points

    def counted(**kw):
        reads.append(kw)
        return real(**kw)

    monkeypatch.setattr(plugins, "entry_points", counted)
    monkeypatch.setattr(plugins, "_INSTALLED", [])
    monkeypatch.setattr(plugins, "_LOADED", set())
    for group in ("apfcc2d.planners", "apfcc2d.behaviors", "apfcc2d.no_such_group"):
        assert list(plugins._entry_points(group)) == list(real(group=group))
        plugins.load_group(group, {}, lambda name, obj: None)
    assert reads == [{}]  # one read, every group selected from it
