"""Capsule kernels (closest points, time to collision, cones) against hand-worked values and
against the scalar references; the virtual-disc contract; turning bodies in the engine."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apfcc2d.planners.capsules import (
    capsule_cones,
    capsule_ttc,
    closest_points,
    segment_distance,
)
from tests import reference_capsules as ref

coord = st.floats(-10, 10, allow_nan=False)
pt = st.tuples(coord, coord)


def one(x):
    return np.array([x], float)


def test_closest_point_hand_values():
    c, t, d = closest_points(np.array([[1.0, 3.0], [-2.0, 1.0], [5.0, -4.0]]),
                             np.array([[0.0, 0.0]] * 3), np.array([[4.0, 0.0]] * 3))
    assert c.tolist() == [[1.0, 0.0], [0.0, 0.0], [4.0, 0.0]]
    assert t.tolist() == [0.25, 0.0, 1.0]
    assert d.tolist() == [3.0, math.sqrt(5), math.sqrt(17)]
    # a degenerate segment is its point
    c, t, d = closest_points(one([3.0, 4.0]), one([0.0, 0.0]), one([0.0, 0.0]))
    assert d[0] == 5.0 and t[0] == 0.0


def test_ttc_hand_values():
    a, b = one([0.0, -5.0]), one([0.0, 5.0])  # a wall on x = 0
    # head-on from x = -4 at 2 m/s onto R = 1: reaches x = -1 after 1.5 s
    assert capsule_ttc(one([-4.0, 0.0]), one([2.0, 0.0]), a, b, 1.0)[0] == pytest.approx(1.5)
    # past the end: comes no closer than 1 to the end point (0, 5) when moving along y = 6
    assert capsule_ttc(one([-4.0, 6.0]), one([1.0, 0.0]), a, b, 0.99)[0] == math.inf
    # onto the end disc: along y = 5.5 toward the end point (0, 5), R = 1
    t = capsule_ttc(one([-4.0, 5.5]), one([1.0, 0.0]), a, b, 1.0)[0]
    assert t == pytest.approx(4.0 - math.sqrt(1 - 0.25))
    # moving away and already within R
    assert capsule_ttc(one([-4.0, 0.0]), one([-1.0, 0.0]), a, b, 1.0)[0] == math.inf
    assert capsule_ttc(one([-0.5, 0.0]), one([1.0, 0.0]), a, b, 1.0)[0] == 0.0


def test_cone_hand_values():
    # a wall from (5, -5) to (5, 5) seen from the origin with R = 0: edges at -45, +45 deg
    c = capsule_cones(one([0.0, 0.0]), one([5.0, -5.0]), one([5.0, 5.0]), 1e-12,
                      w=np.array([[1.0, 0.9]]))
    assert math.degrees(math.atan2(*c.right[0][::-1])) == pytest.approx(-45.0)
    assert math.degrees(math.atan2(*c.left[0][::-1])) == pytest.approx(45.0)
    assert c.in_cone[0] and not c.inside[0]
    # R = 1 widens each edge by asin(1 / |end|)
    c = capsule_cones(one([0.0, 0.0]), one([5.0, -5.0]), one([5.0, 5.0]), 1.0)
    grow = math.degrees(math.asin(1 / math.hypot(5, 5)))
    assert math.degrees(math.atan2(*c.left[0][::-1])) == pytest.approx(45.0 + grow)
    assert c.half[0] == pytest.approx(math.radians(45.0 + grow))


def test_segment_distance_hand_values():
    d = segment_distance(np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[2.0, 2.0], [1.0, 0.0]]),
                         np.array([[0.0, 2.0], [3.0, -1.0]]), np.array([[2.0, 0.0], [3.0, 1.0]]))
    assert d.tolist() == [0.0, 2.0]


@settings(max_examples=60, deadline=None)
@given(p=pt, a=pt, b=pt)
def test_closest_point_matches_reference(p, a, b):
    c, _, d = closest_points(one(p), one(a), one(b))
    rc, rd = ref.closest_point(p, a, b)
    assert d[0] == pytest.approx(rd, abs=1e-9)
    assert np.allclose(c[0], rc, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(p=pt, w=pt, a=pt, b=pt, R=st.floats(0.05, 3.0))
def test_ttc_matches_reference(p, w, a, b, R):
    t = capsule_ttc(one(p), one(w), one(a), one(b), R)[0]
    r = ref.ttc(p, w, a, b, R)
    if math.isinf(r):
        # the reference's ternary search resolves "never" only up to grazing rays
        assert math.isinf(t) or ref._dist_at(p, w, a, b, t) == pytest.approx(R, abs=1e-6)
    elif math.isinf(t):
        # a ray that only grazes the capsule (closest approach exactly R, as hypothesis
        # found: p (0, 0), w (5, 0), a (4.17, 0.5), b (0, 1), R 0.5) touches at one instant:
        # either answer is right on that boundary
        assert ref._dist_at(p, w, a, b, r) == pytest.approx(R, abs=1e-6)
    else:
        assert t == pytest.approx(r, abs=1e-5, rel=1e-6)


def test_ttc_of_a_ray_too_slow_for_its_squares():
    """Hypothesis's case: |w| 4e-154, whose squares are subnormal; the side hit is right
    (0.44 m of travel), the end disc's hit at 4.6e146 s was the lost digits'."""
    p, w, a, b, R = (0.0, 0.0), (-2.8190369308212042e-154,) * 2, (0.0, 1.0), (-1.0, -1.0), 0.25
    t = capsule_ttc(one(p), one(w), one(a), one(b), R)[0]
    assert ref._dist_at(p, w, a, b, t) == pytest.approx(R, abs=1e-6)


def test_ttc_of_a_grazing_ray():
    """The counterexample hypothesis found, kept as a plain test: grazing, not crossing."""
    p, w, a, b, R = (0.0, 0.0), (5.0, 0.0), (4.172186358238356, 0.5), (0.0, 1.0), 0.5
    t = capsule_ttc(one(p), one(w), one(a), one(b), R)[0]
    assert math.isinf(t) or t == pytest.approx(ref.ttc(p, w, a, b, R), abs=1e-5)
    assert capsule_ttc(one(p), one(w), one(a), one(b), R + 0.01)[0] == pytest.approx(
        ref.ttc(p, w, a, b, R + 0.01), abs=1e-5)


@settings(max_examples=40, deadline=None)
@given(p=pt, a=pt, b=pt, R=st.floats(0.05, 2.0))
def test_cone_matches_reference(p, a, b, R):
    _, d = ref.closest_point(p, a, b)
    if d <= R * 1.05:
        return  # inside (or grazing): no cone
    c = capsule_cones(one(p), one(a), one(b), R)
    r_right, r_left = ref.cone_edges(p, a, b, R)
    for got, want in ((c.right[0], r_right), (c.left[0], r_left)):
        ang = math.atan2(got[1], got[0])
        assert abs((ang - want + math.pi) % (2 * math.pi) - math.pi) < 1e-6


@settings(max_examples=40, deadline=None)
@given(p0=pt, p1=pt, a=pt, b=pt)
def test_segment_distance_is_symmetric_and_bounded(p0, p1, a, b):
    P0, P1, A, B = (one(x) for x in (p0, p1, a, b))
    d = segment_distance(P0, P1, A, B)[0]
    assert d == pytest.approx(segment_distance(A, B, P0, P1)[0], abs=1e-9)
    # no sample of the first segment is closer than d
    ts = np.linspace(0, 1, 11)[:, None]
    pts = P0 + ts * (P1 - P0)
    _, _, ds = closest_points(pts, np.repeat(A, 11, 0), np.repeat(B, 11, 0))
    assert ds.min() >= d - 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_capsule_pairs_measured_every_one_equal_the_trees_candidates(seed, monkeypatch):
    """Few agents and capsules: every pair measured gives the k-d trees' pairs, in order."""
    from apfcc2d.sim import capsule_table
    from apfcc2d.world import build

    rng = np.random.default_rng(seed)
    walls = [{"id": f"w{k}", "shape": "polyline", "radius": 0.1,
              "points": rng.uniform(-20, 20, (3, 2)).round(1).tolist()} for k in range(6)]
    w = build({"name": "t", "agents": [{"id": "a", "start": [0, 30], "goal": [1, 30]}],
               "obstacles": walls})
    shapes = capsule_table.Shapes.of(w)
    search = capsule_table.CapsuleSearch(shapes, 4.0)
    q = rng.uniform(-22, 22, (12, 2))
    a, b, _, _ = shapes.place(np.zeros((7, 2)), np.zeros((7, 2)), np.zeros(7))
    monkeypatch.setattr(capsule_table, "DENSE_PAIRS", 0)
    tree = search.pairs(q, a, b)
    monkeypatch.setattr(capsule_table, "DENSE_PAIRS", 10**6)
    every = search.pairs(q, a, b)
    assert len(tree[0]) > 0
    for x, y in zip(tree, every, strict=True):
        assert x.dtype == y.dtype and np.array_equal(x, y)
