"""Samplers in world files: drawn from the world's seed at load time, recorded in the
built world (so world.json re-runs the same), refused in one line when malformed."""

import json

import pytest

from apfcc2d.world import WorldError, build, document
from apfcc2d.world.samplers import draw

DOC = {"name": "t", "duration": 2, "seed": 3, "agents": [
    {"id": "a", "start": [{"uniform": [-6, -4]}, 0], "goal": [6, 0],
     "max_speed": {"normal": [1.2, 0.1]}, "radius": {"choice": [0.3, 0.4, {"uniform": [
         0.5, 0.6]}]}}]}


def _agent(seed):
    return build({**json.loads(json.dumps(DOC)), "seed": seed}).agents[0]


def test_draws_come_from_the_seed_within_their_ranges():
    a = [_agent(s) for s in range(30)]
    assert _agent(3) == a[3]  # the same seed draws the same
    assert len({x.start for x in a}) == 30  # another seed, another draw
    assert all(-6 <= x.start[0] <= -4 and x.start[1] == 0 for x in a)
    assert {x.radius for x in a} - {0.3, 0.4} and {0.3, 0.4} <= {x.radius for x in a}
    assert all(0.5 <= x.radius <= 0.6 for x in a if x.radius not in (0.3, 0.4))
    speeds = [x.max_speed for x in a]
    assert 1.1 < sum(speeds) / 30 < 1.3 and len(set(speeds)) == 30


def test_the_built_world_holds_the_draws_and_rebuilds_the_same():
    w = build(json.loads(json.dumps(DOC)))
    assert build(json.loads(json.dumps(document(w)))).agents == w.agents
    assert [n for n in w.notes if n.startswith("sampled: agents[0].max_speed = ")]


def test_a_document_without_samplers_is_untouched():
    doc = {"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0]}]}
    assert draw(doc)[0] is doc and draw(doc)[1] == []


def test_a_generator_draws_the_same_with_a_sampler_beside_it():
    gen = {"type": "circle", "n": 6, "radius": 4, "jitter": 0.5}
    plain = build({"name": "t", "seed": 2, "generate": gen})
    sampled = build({"name": "t", "seed": 2, "generate": gen,
                     "duration": {"uniform": [10, 20]}})
    assert plain.agents == sampled.agents and 10 <= sampled.duration <= 20


@pytest.mark.parametrize("value, line", [
    ({"uniform": [0.5]}, "agents[0].radius: uniform: must be a list of 2 numbers"),
    ({"uniform": [2, 1]}, "agents[0].radius: uniform: [low, high] needs low <= high"),
    ({"normal": [1, -1]}, "agents[0].radius: normal: [mu, sigma] needs sigma >= 0"),
    ({"choice": []}, "agents[0].radius: choice: must be a non-empty list"),
    ({"uniform": [1, 2], "normal": [1, 0]},
     "agents[0].radius: a sampler holds one key (uniform, choice, normal), not 2"),
    ({"choice": [-1.0]}, "agents[0].radius: must be > 0"),  # the drawn value is checked
])
def test_a_malformed_sampler_is_refused_in_one_line(value, line):
    doc = {"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0],
                                    "radius": value}]}
    with pytest.raises(WorldError) as e:
        build(doc)
    assert str(e.value) == line


def test_the_seed_is_never_drawn():
    with pytest.raises(WorldError, match=r"^seed: cannot be drawn by a sampler"):
        build({"name": "t", "seed": {"choice": [1, 2]},
               "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0]}]})
