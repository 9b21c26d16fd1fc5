"""World generators: seeded, shaped as asked, errors name the block."""

import numpy as np
import pytest

from apfcc2d.world import WorldError, build, schema
from apfcc2d.world.generate import expand


def test_circle_generator_is_antipodal_and_seeded():
    doc = {"name": "c", "seed": 4, "generate": {"type": "circle", "n": 12, "radius": 9,
                                                "jitter": 0.05}}
    w1, w2 = build(dict(doc)), build(dict(doc))
    assert [a.start for a in w1.agents] == [a.start for a in w2.agents]  # same seed, same world
    other = build({**doc, "seed": 5})
    assert [a.start for a in other.agents] != [a.start for a in w1.agents]
    for a in w1.agents:
        assert np.hypot(*a.goal) == pytest.approx(9.0)
        assert np.hypot(*np.subtract(a.start, np.negative(a.goal))) <= 0.05 + 1e-12
    exact = build({**doc, "generate": {**doc["generate"], "jitter": 0}})
    for a in exact.agents:
        assert a.goal == pytest.approx(tuple(-np.array(a.start)))


def test_streams_crowd_and_wall_generators():
    doc = {"name": "g", "seed": 2, "bounds": {"min": [-15, -15], "max": [15, 15]},
           "generate": [{"type": "streams", "streams": 4, "per_stream": 3, "distance": 8},
                        {"type": "crowd", "n": 20, "clear": 2.0},
                        {"type": "wall", "from": [-10, 13], "to": [10, 13], "radius": 0.5,
                         "spacing": 1.0}]}
    w = build(doc)
    assert len(w.agents) == 12
    crowd = [o for o in w.obstacles if o.bounce]
    wall = [o for o in w.obstacles if not o.moves]
    assert len(crowd) == 20 and len(wall) == 21
    for o in crowd:
        for a in w.agents:
            for p in (a.start, a.goal):
                assert np.hypot(*np.subtract(o.position, p)) > o.radius + a.radius + 2.0
    xs = sorted(o.position[0] for o in wall)
    assert np.allclose(np.diff(xs), 1.0)
    assert expand(doc) == expand(doc)


def test_generator_errors_name_the_block():
    with pytest.raises(WorldError, match=r"generate\[0\]: no free place"):
        build({"name": "g", "bounds": {"min": [-2, -2], "max": [2, 2]},
               "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}],
               "generate": [{"type": "crowd", "n": 50, "radius": [0.9, 1.0]}]})
    with pytest.raises(WorldError, match=r"generate\.n: must be >= 1"):
        build({"name": "g", "generate": {"type": "circle", "n": 0, "radius": 3}})
    assert "generate" in schema()["properties"]
