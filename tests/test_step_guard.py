"""The union escape's step guard: agents that plan cannot touch within one period, at any dt,
whatever the others choose (``guard_reciprocal: "half_gap"``)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from apfcc2d.planners import get_planner
from apfcc2d.planners.contract import PlannerInput, clip_norm


def packed_agents(rng: np.random.Generator, n: int) -> PlannerInput:
    """n agents of radius 1 dropped at random without overlap, gaps 0 to ~0.3 m common,
    moving at random toward antipodal goals."""
    q: list[np.ndarray] = []
    while len(q) < n:
        x = rng.uniform(-12, 12, 2)
        if all(np.hypot(*(x - y)) > 2.0 + rng.uniform(0, 0.3) for y in q):
            q.append(x)
    pos = np.array(q)
    v = rng.normal(0, 1.2, (n, 2))
    r = np.ones(n)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    keep = ii != jj
    return PlannerInput(pos, v, -pos + rng.normal(0, 1, (n, 2)), r, np.full(n, 2.0), pos, v,
                        r, ii[keep], jj[keep], np.arange(n))


def closest_gap(q: np.ndarray, c: np.ndarray, dt: float) -> float:
    """Least surface gap (radius 1) of any pair moving straight at c over [0, dt]."""
    d = q[None] - q[:, None]
    w = c[None] - c[:, None]
    t = np.clip(-np.einsum("ijc,ijc->ij", d, w) / np.maximum(
        np.einsum("ijc,ijc->ij", w, w), 1e-12), 0.0, dt)
    gap = np.hypot(*(d + t[..., None] * w).transpose(2, 0, 1)) - 2.0
    np.fill_diagonal(gap, np.inf)
    return float(gap.min())


@pytest.mark.parametrize("dt", [0.1, 0.25, 0.5])
def test_partners_cannot_touch_within_the_step(dt: float) -> None:
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()}
    for seed in range(40):
        inp = packed_agents(np.random.default_rng(seed), 30)
        inp.dt = dt
        c = clip_norm(info.fn(inp, p).command, inp.max_speed)
        assert closest_gap(inp.q, c, dt) >= -1e-9, seed


def test_predicted_partners_can_touch_at_coarse_steps() -> None:
    """The constant-velocity prediction of a partner is what lets agents touch at dt 0.5."""
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()} | {"guard_reciprocal": "predicted"}
    gaps = []
    for seed in range(40):
        inp = packed_agents(np.random.default_rng(seed), 30)
        inp.dt = 0.5
        gaps.append(closest_gap(inp.q, clip_norm(info.fn(inp, p).command, inp.max_speed), 0.5))
    assert min(gaps) < 0


def test_a_partner_seen_overlapping_may_not_be_closed_on_but_may_be_left():
    """A perceived partner can look overlapping (grown by its uncertainty). The half gap is
    then 0, not negative: standing still and backing off pass the guard, closing does not,
    so the guard never gives up on every candidate and lets the agent drive anywhere."""
    from apfcc2d.planners.apfcc_params import APFCC_PARAMS
    from apfcc2d.planners.escape.common import predict
    from apfcc2d.planners.escape.numpy_path import collision_rate

    p = {k: v.default for k, v in APFCC_PARAMS.items()}
    q = np.array([[0.0, 0.0]])
    body_q = np.array([[0.0, 0.0], [1.9, 0.0]])  # surface gap -0.1 with radii 1
    inp = PlannerInput(q, np.zeros((1, 2)), np.array([[5.0, 0.0]]), np.ones(1),
                       np.full(1, 2.0), body_q, np.zeros((2, 2)), np.ones(2), np.array([0]),
                       np.array([1]), np.arange(1), dt=0.1,
                       body_agent=np.array([True, True]))
    d = body_q[[1]] - q
    pred = predict(inp, np.array([0]), np.array([1]), d, p, np.zeros((1, 2)))
    assert pred.half[0] and pred.room[0] == 0.0
    cx = np.array([[0.0, -1.0, 1.0]])  # stand, back off, close in
    _, hit = collision_rate(np.stack([cx, np.zeros((1, 3))]), pred, p, dt=0.1)
    assert hit[0].tolist() == [False, False, True]


def test_lateral_makes_a_turn_cheaper_than_braking_as_far():
    """``lateral``: a full-speed turn by 30 degrees gives up 1 - cos 30 = 0.13 of the
    progress toward the goal, halving the speed 0.5; |c - v_apf| (lateral 1) rates the two
    alike (0.52 and 0.5); the default (0.5) rates the turn 0.28, the braking 0.5."""
    from apfcc2d.planners.apfcc_params import APFCC_PARAMS
    from apfcc2d.planners.escape.numpy_path import deviation

    p = {k: v.default for k, v in APFCC_PARAMS.items()}
    inp = PlannerInput(np.zeros((1, 2)), np.zeros((1, 2)), np.array([[10.0, 0.0]]),
                       np.ones(1), np.ones(1), np.zeros((1, 2)), np.zeros((1, 2)),
                       np.ones(1), np.zeros(0, int), np.zeros(0, int), np.arange(1))
    a = np.radians(30)
    cand = np.array([[[np.cos(a), np.sin(a)], [0.5, 0.0]]])
    v_apf = np.array([[1.0, 0.0]])
    turn, brake = deviation(inp, cand, v_apf, {**p, "lateral": 1.0})[0]
    assert abs(turn - brake) < 0.03
    turn, brake = deviation(inp, cand, v_apf, p)[0]
    assert turn < 0.6 * brake and brake == 0.5


def test_a_partners_urgency_counts_w_partner_of_a_blind_bodys():
    """``w_partner``: the same approaching body costs less urgency when it plans too (it
    does half of the avoidance) than when it is blind to the agent."""
    from apfcc2d.planners.apfcc_params import APFCC_PARAMS
    from apfcc2d.planners.escape.common import predict
    from apfcc2d.planners.escape.numpy_path import pair_terms_numpy

    p = {k: v.default for k, v in APFCC_PARAMS.items()}
    p["margin_growth_partner"] = None  # both discs grow alike: only w_partner differs
    p["partner_side"] = 0.0  # nor a partner's lean to the right
    q = np.array([[0.0, 0.0]])
    body_q = np.array([[0.0, 0.0], [4.0, 0.0]])
    body_v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    cand = np.array([[[1.0, 0.0]]])
    urg = {}
    for plans in (True, False):
        inp = PlannerInput(q, body_v[:1], np.array([[8.0, 0.0]]), np.full(1, 0.3),
                           np.ones(1), body_q, body_v, np.full(2, 0.3), np.array([0]),
                           np.array([1]), np.arange(1), dt=0.1,
                           body_agent=np.array([True, plans]))
        pred = predict(inp, np.array([0]), np.array([1]), body_q[[1]] - q, p, body_v[:1])
        urg[plans] = pair_terms_numpy(inp, cand, pred, p, True)[1][0, 0]
    assert urg[False] > 0 and urg[True] == pytest.approx(p["w_partner"] * urg[False])


def test_repulsion_is_weighted_by_how_directly_the_agent_closes_in():
    """``rep_closing_only``: a partner's weight is the cosine between the relative velocity
    and the line to it, 0 when not closing, so the push fades as a pass begins instead of
    switching off (and back on, once the push has turned the pair) every step; a body that
    does not plan (a person blind to the agent) keeps the whole push while closing in."""
    from apfcc2d.planners.escape import closing_pairs

    q = np.array([[0.0, 0.0]])
    v = np.array([[1.0, 0.0]])
    ahead, beside, abeam, behind = [2.0, 0.0], [1.0, 1.0], [0.0, 1.0], [-1.0, 0.2]
    body_q = np.array([[0.0, 0.0], ahead, beside, abeam, behind])
    body_v = np.zeros((5, 2))
    body_v[0] = v[0]
    want = {True: [1.0, np.sqrt(0.5), 0.0, 0.0], False: [1.0, 1.0, 0.0, 0.0]}
    for plans, weights in want.items():
        inp = PlannerInput(q, v, np.array([[8.0, 0.0]]), np.full(1, 0.3), np.ones(1),
                           body_q, body_v, np.full(5, 0.3), np.zeros(4, np.intp),
                           np.arange(1, 5), np.arange(1), dt=0.1,
                           body_agent=np.array([True] + [plans] * 4))
        w = closing_pairs(inp, np.zeros(4, np.intp), np.arange(1, 5), body_q[1:] - q)
        assert w == pytest.approx(weights), plans


def boxed_crowd(rng: np.random.Generator, dt: float) -> PlannerInput:
    """12 agents (radius 0.3) among 12 obstacles rushing about at up to ~5 m/s, all dropped
    without overlap in a 6 m box, with random goals: crowds in which every candidate of an
    agent can fail the step guard against some body."""
    q: list[np.ndarray] = []
    while len(q) < 24:
        x = rng.uniform(0.3, 5.7, 2)
        if all(np.hypot(*(x - y)) > 0.6 + rng.uniform(0, 0.1) for y in q):
            q.append(x)
    pos, v = np.array(q), rng.normal(0, 1.0, (24, 2))
    ii, jj = np.meshgrid(np.arange(12), np.arange(24), indexing="ij")
    keep = ii != jj
    body_v = v * np.r_[np.ones(12), np.full(12, 2.5)][:, None]
    return PlannerInput(pos[:12], v[:12], rng.uniform(0.3, 5.7, (12, 2)), np.full(12, 0.3),
                        np.ones(12), pos, body_v, np.full(24, 0.3), ii[keep], jj[keep],
                        np.arange(12), dt=dt, bounds=np.array([[0.0, 0.0], [6.0, 6.0]]),
                        body_agent=np.r_[np.ones(12, bool), np.zeros(12, bool)])


@pytest.mark.parametrize("path", ["0", "1"])
def test_a_crowd_pressing_in_never_buys_a_step_through_a_wall(path: str, monkeypatch) -> None:
    """Where every candidate fails the guard against bodies, the guard gives up on them,
    but not on the walls: standing still crosses none. With the walls' guard dropped as
    well, 10 agents of these 200 crowds (2400 agents) stepped through a wall at dt 0.5."""
    if path == "1":
        pytest.importorskip("numba")
    monkeypatch.setenv("APFCC2D_NUMBA", path)
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()}
    for seed in range(200):
        rng = np.random.default_rng(seed)
        inp = boxed_crowd(rng, float(rng.choice([0.1, 0.25, 0.5])))
        end = inp.q + clip_norm(info.fn(inp, p).command, inp.max_speed) * inp.dt
        gap = [np.minimum(x - 0.3, 5.7 - x).min(axis=1) for x in (inp.q, end)]
        assert not ((gap[1] < 0) & (gap[1] < gap[0])).any(), seed


def fenced_crowd(rng: np.random.Generator, dt: float) -> PlannerInput:
    """12 agents just above a fence of still discs along y = 0 (a body that stands for
    good, as a map wall's pieces do), 12 obstacles above them rushing down at 1-4 m/s."""
    posts = np.array([[x, 0.0] for x in np.arange(0.0, 6.01, 0.4)])
    q: list[np.ndarray] = []
    while len(q) < 24:
        x = rng.uniform([0.3, 0.62], [5.7, 1.6] if len(q) < 12 else [5.7, 3.0])
        if all(np.hypot(*(x - y)) > 0.6 + rng.uniform(0, 0.1) for y in q):
            q.append(x)
    v = np.vstack([rng.normal(0, 1.0, (12, 2)),
                   np.c_[rng.normal(0, 1, 12), rng.uniform(-4, -1, 12)], np.zeros_like(posts)])
    pos, n = np.vstack([q, posts]), 24 + len(posts)
    ii, jj = np.meshgrid(np.arange(12), np.arange(n), indexing="ij")
    keep = ii != jj
    return PlannerInput(pos[:12], v[:12], rng.uniform([0.3, 0.6], [5.7, 5.7], (12, 2)),
                        np.full(12, 0.3), np.ones(12), pos, v, np.full(n, 0.3), ii[keep],
                        jj[keep], np.arange(12), dt=dt,
                        body_agent=np.r_[np.ones(12, bool), np.zeros(n - 12, bool)])


def test_nor_a_step_into_a_body_that_stands_for_good(monkeypatch) -> None:
    """Where every candidate fails the guard, the bodies that stand for good (parked, at
    velocity 0: map walls and shapes become such discs) keep theirs, as the walls do; the
    numba path chooses the same. With only the bounds kept, 22 agents of these 200 crowds
    stepped into the fence."""
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()}
    paths = ["0", "1"] if importlib.util.find_spec("numba") else ["0"]
    for seed in range(200):
        rng = np.random.default_rng(seed)
        inp = fenced_crowd(rng, float(rng.choice([0.1, 0.25, 0.5])))
        got = []
        for path in paths:
            monkeypatch.setenv("APFCC2D_NUMBA", path)
            got.append(clip_norm(info.fn(inp, p).command, inp.max_speed))
        assert all(np.array_equal(g, got[0]) for g in got), seed
        posts = inp.body_q[24:]
        gap = [(np.hypot(*(x[:, None] - posts[None]).transpose(2, 0, 1)) - 0.6).min(axis=1)
               for x in (inp.q, inp.q + got[0] * inp.dt)]
        assert not ((gap[1] < 0) & (gap[1] < gap[0])).any(), seed
