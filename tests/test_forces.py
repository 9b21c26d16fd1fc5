"""Force laws against values worked out by hand, cone geometry, and the vectorised
planners against the scalar reference."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apfcc2d.planners import PlannerInput, clip_norm, get_planner
from apfcc2d.planners.cones import collision_cones
from apfcc2d.planners.fields import attraction, repulsion_magnitude
from tests import reference_forces as ref


def test_attraction_near_and_far_by_hand():
    F = attraction(np.array([[3.0, 4.0], [30.0, 40.0]]), np.zeros((2, 2)), 0.5, 10.0)
    assert F[0] == pytest.approx([-1.5, -2.0])  # -k (q - q_g)
    assert F[1] == pytest.approx([-3.0, -4.0])  # -d_att k (q - q_g)/|q - q_g|: points home
    assert np.hypot(*F[1]) == pytest.approx(5.0)


def test_attraction_is_continuous_at_d_att():
    q = np.array([[0.0, 10.0 - 1e-9], [0.0, 10.0 + 1e-9]])
    F = attraction(q, np.zeros((2, 2)), 0.5, 10.0)
    assert F[0] == pytest.approx(F[1], abs=1e-6)


def test_repulsion_by_hand():
    # eta (1/rho - 1/d_rep) / rho^2 = (0.5 - 0.1) / 4 = 0.1 at rho = 2
    assert repulsion_magnitude(np.array([2.0]), 1.0, 10.0, 1e-3)[0] == pytest.approx(0.1)
    # the paper's literal push at rho = 4 is tiny: (0.25 - 0.1) / 16
    assert repulsion_magnitude(np.array([4.0]), 1.0, 10.0, 1e-3)[0] == pytest.approx(0.009375)
    assert repulsion_magnitude(np.array([10.0, 12.0]), 1.0, 10.0, 1e-3).tolist() == [0.0, 0.0]
    at_zero = repulsion_magnitude(np.array([0.0, -1.0]), 1.0, 10.0, 1e-3)
    assert np.all(np.isfinite(at_zero)) and at_zero[0] == at_zero[1] > 0


def _one(d, w, R):
    return collision_cones(np.array([d], float), np.array([w], float), np.array([R], float))


def test_cone_membership_by_hand():
    # obstacle 10 ahead, R = 5: half-angle asin(0.5) = 30 degrees
    inside_angle = _one((10, 0), (1, math.tan(math.radians(29))), 5)
    outside_angle = _one((10, 0), (1, math.tan(math.radians(31))), 5)
    away = _one((10, 0), (-1, 0), 5)
    still = _one((10, 0), (0, 0), 5)
    assert inside_angle.in_cone[0] and not outside_angle.in_cone[0]
    assert not away.in_cone[0] and not still.in_cone[0]


def test_tangent_points_and_cone_force_by_hand():
    # beta = acos(R/D) = 60 deg, u = (-1, 0): left tangent normal (-1/2, +sqrt(3)/2)
    c = _one((10, 0), (1, 0.1), 5)  # w slightly left of the line of sight
    assert c.in_cone[0]
    assert c.normal[0] == pytest.approx([-0.5, math.sqrt(3) / 2])
    t = np.array([10.0, 0.0]) + 5 * c.normal[0]
    assert t == pytest.approx([7.5, 5 * math.sqrt(3) / 2])
    assert np.dot(t - [0, 0], t - [10, 0]) == pytest.approx(0.0, abs=1e-9)  # tangent
    # the scalar reference gives the same point and the outward force mu (q_CC - q_o)/R
    kind, q_cc = ref.cone((0, 0), (10, 0), (1, 0.1), 5)
    assert kind == "in" and q_cc == pytest.approx(tuple(t))
    assert ref.f_cc((0, 0), (10, 0), (1, 0.1), 5, 2.0) == pytest.approx((-1.0, math.sqrt(3)))


def test_tie_on_the_line_of_sight_keeps_right():
    c = _one((10, 0), (1, 0), 5)
    assert c.in_cone[0]
    assert c.normal[0] == pytest.approx([-0.5, -math.sqrt(3) / 2])  # heading +x, right is -y
    c2 = _one((-10, 0), (-1, 0), 5)  # the other agent of a head-on meeting: right is +y
    assert c2.normal[0] == pytest.approx([0.5, math.sqrt(3) / 2])


def test_inside_gives_a_finite_radial_push():
    c = _one((3, 0), (1, 0), 5)
    assert c.inside[0] and not c.in_cone[0]
    assert c.normal[0] == pytest.approx([-1.0, 0.0])
    coincident = _one((0, 0), (1, 0), 5)
    assert np.all(np.isfinite(coincident.normal)) and np.hypot(*coincident.normal[0]) == 1.0


coord = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(dx=coord, dy=coord, wx=coord, wy=coord, R=st.floats(0.1, 10))
def test_cone_properties(dx, dy, wx, wy, R):
    d, w = np.array([[dx, dy]]), np.array([[wx, wy]])
    c = collision_cones(d, w, np.array([R]))
    D = math.hypot(dx, dy)
    assert np.all(np.isfinite(c.normal)) and abs(np.hypot(*c.normal[0]) - 1) < 1e-9
    if D > R * 1.0001:
        for n in (c.left[0], c.right[0]):  # tangent points: on the circle, sight line tangent
            t = d[0] + R * n
            assert abs(np.dot(t, t - d[0])) < 1e-6 * max(1.0, D * D)
    wn = math.hypot(wx, wy)
    if D > R * 1.001 and wn > 1e-6:
        # in the cone <=> the ray along w passes within R of the obstacle centre
        along = (dx * wx + dy * wy) / wn
        miss = abs(dx * wy - dy * wx) / wn
        hits = along > 0 and miss < R
        margin = abs(miss - R) > 1e-6 * D
        if margin:
            assert bool(c.in_cone[0]) == hits
        if c.in_cone[0]:  # the chosen tangent point lies on w's side (or the right on a tie)
            cross = dx * wy - dy * wx
            side = dx * c.normal[0][1] - dy * c.normal[0][0]
            assert (side > 0) == (cross > 0)
            kind, q_cc = ref.cone((0, 0), (dx, dy), (wx, wy), R)
            if margin:
                assert kind == "in"
                assert np.allclose(q_cc, d[0] + R * c.normal[0], atol=1e-7 * max(1, D))


def _random_scene(rng, n, k, spread=20.0):
    q = rng.uniform(-spread, spread, (n, 2))
    v = rng.normal(0, 1, (n, 2))
    obs_q = rng.uniform(-spread, spread, (k, 2))
    obs_v = np.where(rng.random((k, 1)) < 0.5, 0.0, rng.normal(0, 1, (k, 2)))
    body_q = np.vstack([q, obs_q])
    body_v = np.vstack([v, obs_v])
    radius = rng.uniform(0.2, 0.8, n)
    body_r = np.concatenate([radius, rng.uniform(0.3, 2.0, k)])
    goal = rng.uniform(-spread, spread, (n, 2))
    ii, jj = np.meshgrid(np.arange(n), np.arange(n + k), indexing="ij")
    keep = ii != jj
    return PlannerInput(q, v, goal, radius, rng.uniform(0.5, 3, n), body_q, body_v, body_r,
                        ii[keep], jj[keep], np.arange(n))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("name", ["apf", "apfcc_per_cone"])
@pytest.mark.parametrize("variant", [{}, {"repulsion": "center"},
                                     {"cone_velocity": "velocity", "ttc_horizon": 3.0},
                                     {"goal_aware": False, "sensing_range": 4.0, "mu": 2.5}])
def test_vectorised_planner_matches_scalar_reference(seed, name, variant):
    info = get_planner(name.removesuffix("_per_cone"))
    p = {k: v.default for k, v in info.params.items()}
    if name == "apfcc_per_cone":  # the paper's cone force, with the paper's gains
        p.update(escape="per_cone", eta=1.0, d_rep=10.0, margin=0.5, sensing_range=None)
    p.update({k: v for k, v in variant.items() if k in p})
    rng = np.random.default_rng(seed)
    inp = _random_scene(rng, 30, 20)
    out = info.fn(inp, p)
    for a in range(inp.n):
        others = [(tuple(inp.body_q[j]), tuple(inp.body_v[j]), inp.body_r[j])
                  for j in range(len(inp.body_q)) if j != a]
        want = ref.apfcc_agent(tuple(inp.q[a]), tuple(inp.v[a]), tuple(inp.goal[a]),
                               inp.radius[a], inp.max_speed[a], others,
                               {**{"mu": 0, "margin": 0, "ttc_horizon": None,
                                   "cone_velocity": "apf", "goal_aware": False}, **p},
                               use_cones=name == "apfcc_per_cone")
        assert out.command[a] == pytest.approx(want, rel=1e-9, abs=1e-9)
    assert np.all(np.isfinite(out.command))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("variant", [{}, {"ttc_aggregate": "min", "reciprocal": False},
                                     {"margin_growth": 0.0, "goal_aware": False},
                                     {"horizon_standing": None, "arrive": None, "headings": 12},
                                     {"guard_reciprocal": "predicted"},
                                     {"lateral": 1.0, "w_partner": 1.0,
                                      "horizon_walls": None}, {"commit": 0.0},
                                     {"commit": 2.0, "margin_growth_partner": 0.3},
                                     {"ttc_aggregate_partner": "max"},
                                     {"partner_growth_fade": False}, {"partner_side": 0.0},
                                     {"partner_side": 0.6, "partner_side_time": 0.5},
                                     {"partner_side_keep": False},
                                     {"partner_room": None}, {"partner_room": 3.0},
                                     {"partner_room": 3.0, "partner_side": 0.0},
                                     {"commit_person": None},
                                     {"commit": 0.0, "commit_person": 3.0},
                                     {"heading_warp": 1.0},
                                     {"heading_warp": 2.0, "commit_person": None}])
def test_union_escape_matches_its_scalar_reference(seed, variant):
    """escape="union" (the default) against reference.union_agent, candidate by candidate."""
    info = get_planner("apfcc")
    # the reference does not model ``lane`` (tests/test_lanes.py checks it)
    p = {k: v.default for k, v in info.params.items()} | {"lane": None} | variant
    rng = np.random.default_rng(100 + seed)
    inp = _random_scene(rng, 12, 10, spread=6.0)
    inp.bounds = np.array([[-8.0, -8.0], [8.0, 8.0]])
    inp.dt = 0.25
    plans = np.arange(len(inp.body_q)) < inp.n
    out = info.fn(inp, p)
    cmd = clip_norm(out.command, inp.max_speed)  # the velocity it asks for
    assert out.n_cones.sum() > 0  # the scene has threats to escape from
    for a in range(inp.n):
        others = [(tuple(inp.body_q[j]), tuple(inp.body_v[j]), inp.body_r[j], plans[j])
                  for j in range(len(inp.body_q)) if j != a]
        want = ref.union_agent(tuple(inp.q[a]), tuple(inp.v[a]), tuple(inp.goal[a]),
                               inp.radius[a], inp.max_speed[a], others, p,
                               bounds=((-8, -8), (8, 8)), dt=0.25)
        assert cmd[a] == pytest.approx(want, rel=1e-6, abs=1e-6)  # rounding of angles


@pytest.mark.parametrize("block", [1, 3, 7, 50])
def test_union_escape_memory_blocks_give_the_same_result(block):
    """``block`` only cuts the (pairs x candidates) work into pieces: any size, one answer."""
    info = get_planner("apfcc")
    p = {k: v.default for k, v in info.params.items()}
    inp = _random_scene(np.random.default_rng(7), 40, 15, spread=8.0)
    inp.dt = 0.1
    whole = info.fn(inp, {**p, "block": None})
    parts = info.fn(inp, {**p, "block": block})
    assert np.array_equal(whole.command, parts.command)
