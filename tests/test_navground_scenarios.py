"""navground's scenarios as generators: Antipodal, Cross, Corridor and CrossTorus place and
task their agents by navground's rules (navground_sim/src/scenarios/*.cpp)."""

import importlib.util
import math

import numpy as np

from apfcc2d.world import build
from apfcc2d.world.navground_scenarios import space_apart
from tests.conftest import ROOT

AGENT = {"radius": 0.3, "max_speed": 1.0}


def _world(g, seed=1):
    return build({"name": "t", "dt": 0.1, "seed": seed, "generate": {**g, "agent": AGENT}})


def _starts(w):
    return np.array([a.start for a in w.agents])


def _gaps(p, period=None):
    d = p[:, None] - p[None]
    if period is not None:
        d -= period * np.round(d / period)
    g = np.hypot(d[..., 0], d[..., 1]) - 0.6
    np.fill_diagonal(g, np.inf)
    return g


def test_antipodal_places_evenly_and_sends_each_to_its_antipode():
    w = _world({"type": "antipodal", "n": 8, "radius": 5, "tolerance": 0.2})
    for k, a in enumerate(w.agents):
        ang = 2 * math.pi * k / 8
        assert np.allclose(a.start, [5 * math.cos(ang), 5 * math.sin(ang)])
        assert np.allclose(a.goal, [-5 * math.cos(ang), -5 * math.sin(ang)])
        assert math.isclose(a.heading, ang + math.pi) and a.goal_tolerance == 0.2
    noisy = _world({"type": "antipodal", "n": 8, "radius": 5, "position_noise": 0.05,
                    "shuffle": True})
    off = np.hypot(*(_starts(noisy).T)) - 5
    assert 0 < np.abs(off).max() < 0.3
    ring = np.arctan2(*_starts(noisy)[:, ::-1].T) % (2 * math.pi)
    assert sorted(np.round(ring / (math.pi / 4)).astype(int) % 8) == list(range(8))
    assert list(np.round(ring / (math.pi / 4)).astype(int) % 8) != list(range(8))


def test_cross_draws_in_the_box_spaces_apart_and_loops_between_opposite_targets():
    w = _world({"type": "cross", "n": 20, "side": 12, "tolerance": 1.0,
                "agent_margin": 0.1, "target_margin": 0.5})
    p = _starts(w)
    assert np.abs(p).max() < 5.5 + 0.3 and _gaps(p).min() >= 0.1 - 1e-9
    targets = [(6, 0), (-6, 0), (0, 6), (0, -6)]
    for i, a in enumerate(w.agents):
        t = targets[i % 4]
        assert a.task == {"type": "waypoints", "points": [list(t), [-t[0], -t[1]]],
                          "loop": True, "tolerance": 1.0}
        assert math.isclose(a.heading, math.atan2(t[1] - a.start[1], t[0] - a.start[0]))
    assert _starts(_world({"type": "cross", "n": 20, "side": 12}, seed=1)).tolist() == \
        _starts(_world({"type": "cross", "n": 20, "side": 12}, seed=1)).tolist()
    assert not np.allclose(p, _starts(_world({"type": "cross", "n": 20, "side": 12,
                                              "tolerance": 1.0}, seed=2)))


def test_corridor_wraps_in_x_keeps_off_the_walls_and_goes_both_ways():
    w = _world({"type": "corridor", "n": 20, "length": 20, "width": 3})
    assert w.periodic == {"x": (0.0, 20.0)}
    assert w.bounds == ((0.0, 0.0), (20.0, 3.0))
    p = _starts(w)
    assert (p[:, 0] >= 0).all() and (p[:, 0] < 20).all()
    # off the walls by the radius + margin (up to what the last of 10 rounds left)
    assert (p[:, 1] > 0.39).all() and (p[:, 1] < 2.61).all()
    assert _gaps(p, np.array([20.0, 1e9])).min() >= 0.09  # across the seam too
    dirs = [a.task["direction"] for a in w.agents]
    assert dirs[::2] == [[1.0, 0.0]] * 10 and dirs[1::2] == [[-1.0, 0.0]] * 10
    assert [a.heading for a in w.agents[:2]] == [0.0, math.pi]


def test_cross_torus_wraps_both_ways_and_heads_in_four_directions():
    w = _world({"type": "cross_torus", "n": 8, "side": 10})
    assert w.periodic == {"x": (0.0, 10.0), "y": (0.0, 10.0)}
    p = _starts(w)
    assert ((p >= 0) & (p < 10)).all() and _gaps(p, np.array([10.0, 10.0])).min() >= 0.1 - 1e-9
    assert [a.task["direction"] for a in w.agents[:4]] == [[1.0, 0.0], [0.0, 1.0],
                                                           [-1.0, 0.0], [0.0, -1.0]]


def test_spacing_apart_is_navgrounds_relaxation():
    """Two discs overlapping by 0.2: each moves half the overlap + 1 mm; across a seam the
    pair is seen the short way; a disc in a wall leaves it by its overlap + 1 mm."""
    r, m = np.array([0.5, 0.5]), np.array([0.1, 0.1])
    p = space_apart(np.array([[0.0, 0.0], [0.9, 0.0]]), r, m, rounds=1)
    assert np.allclose(p, [[-0.101, 0.0], [1.001, 0.0]])
    p = space_apart(np.array([[0.2, 5.0], [9.9, 5.0]]), r, m, period=((0.0, 10.0), None))
    assert np.allclose(p[:, 0], [0.2 + 0.401, 9.9 - 0.401])
    p = space_apart(np.array([[3.0, 0.2]]), r[:1], m[:1], walls_y=(0.0,), rounds=1)
    assert np.allclose(p, [[3.0, 0.601]])


def test_a_readme_cell_of_a_task_world_counts_legs():
    spec = importlib.util.spec_from_file_location("g", ROOT / "tools" / "gen_readme_tables.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    row = {"agents": 20, "arrived": 0, "stuck": 1, "contacts": 0, "legs": "49"}
    assert gen.cell(row) == "49 legs, 0 contacts, 1 stuck"
