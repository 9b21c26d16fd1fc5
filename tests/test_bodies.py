"""The per-body table: one build from the world, the same order everywhere."""

import numpy as np

from apfcc2d.sim.engine import Engine
from apfcc2d.world import build
from apfcc2d.world.bodies import Bodies


def test_table_follows_the_world_agents_first(base_doc):
    w = build(base_doc)
    b = Bodies.of(w)
    assert b.ids == ("a", "b", "o", "p") and b.kinds == ("agent",) * 2 + ("obstacle",) * 2
    assert b.radius.tolist() == [0.5, 0.5, 1.0, 0.5]
    assert b.start.tolist() == [[-5, 0], [5, 3], [0, -5], [-3, 6]]  # p starts at waypoint 0
    assert b.goal.tolist() == [[5, 0], [-5, 3]] and b.moves.tolist() == [False, True]


def test_engine_bodies_are_the_table(base_doc):
    w = build(base_doc)
    b = Bodies.of(w)
    pos, _ = Engine(w, b).read()
    assert np.array_equal(pos, b.start)
