"""Fuzzing: random valid worlds run cleanly; mutated files and values are refused with one line; absurd sizes are refused by field."""

import json
import os
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import WorldError, build, parse
from tests.conftest import WORLDS, cli_process

vec = st.tuples(st.floats(-9, 9), st.floats(-9, 9))


@st.composite
def worlds(draw):
    n = draw(st.integers(1, 6))
    k = draw(st.integers(0, 6))
    agents = [{"id": f"a{i}", "start": list(draw(vec)), "goal": list(draw(vec)),
               "radius": draw(st.floats(0.1, 1.0)), "mass": draw(st.floats(0.2, 5.0)),
               "max_speed": draw(st.floats(0.1, 4.0)), "max_force": draw(st.floats(0.1, 20.0))}
              for i in range(n)]
    obstacles = []
    for i in range(k):
        kind = draw(st.sampled_from(["static", "velocity", "bounce", "waypoints"]))
        o = {"id": f"o{i}", "radius": draw(st.floats(0.1, 2.0))}
        if kind == "waypoints":
            o["waypoints"] = [list(draw(vec)) for _ in range(draw(st.integers(2, 4)))]
            o["speed"] = draw(st.floats(0.1, 3.0))
            o["loop"] = draw(st.booleans())
        else:
            o["position"] = list(draw(vec))
            if kind != "static":
                o["velocity"] = list(draw(st.tuples(st.floats(-2, 2), st.floats(-2, 2))))
            o["bounce"] = kind == "bounce"
        obstacles.append(o)
    planner = draw(st.sampled_from([{"type": "apf"}, {"type": "apfcc"},
                                    {"type": "apfcc", "repulsion": "center", "mu": 3.0},
                                    {"type": "apfcc", "cone_velocity": "velocity"}]))
    return {"name": "fuzz", "dt": draw(st.sampled_from([0.02, 0.05, 0.1])), "duration": 3,
            "seed": draw(st.integers(0, 99)), "bounds": {"min": [-10, -10], "max": [10, 10]},
            "control": draw(st.sampled_from(["velocity", "force"])), "planner": planner,
            "agents": agents, "obstacles": obstacles}


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=worlds())
def test_random_valid_worlds_run_cleanly(doc):
    try:
        w = build(doc)
    except WorldError:
        assume(False)
    sim = Simulation(w)
    lo, hi = np.array([-10, -10]), np.array([10, 10])
    r = np.array([a.radius for a in w.agents])[:, None]
    keep = [k for k, o in enumerate(w.obstacles) if o.bounce or o.waypoints]
    for _ in range(w.steps + 1):
        step = sim.observe()
        pos, vel, out = step.pos, step.vel, step.out
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
        assert np.all(np.isfinite(out.command))
        agents = pos[: sim.n]
        assert np.all(agents >= lo + r - 1e-6) and np.all(agents <= hi - r + 1e-6)
        obs = pos[sim.n:][keep]
        rad = np.array([w.obstacles[k].radius for k in keep])[:, None]
        assert np.all(obs >= lo + rad - 0.35) and np.all(obs <= hi - rad + 0.35)
        sim.advance(step)


BASE_TEXT = (WORLDS / "crossing.json").read_text()


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_mutated_files_are_refused_cleanly(data):
    text = BASE_TEXT
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        i = data.draw(st.integers(0, len(text)))
        if op == "delete":
            j = min(len(text), i + data.draw(st.integers(1, 12)))
            text = text[:i] + text[j:]
        else:
            s = data.draw(st.sampled_from(["0", "-1", "1e309", "NaN", '"x"', "[]", "{}", "null",
                                           "true", ",", "]", "}", ":", "\x00", "é", "999999"]))
            j = i + (1 if op == "replace" else 0)
            text = text[:i] + s + text[j:]
    try:
        build(parse(text))
    except WorldError as e:
        msg = str(e)
        assert msg and "\n" not in msg and ":" in msg


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_mutated_values_are_refused_cleanly(data):
    doc = json.loads(BASE_TEXT)
    paths = []

    def walk(node, path):
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, v in items:
            paths.append([*path, k])
            if isinstance(v, (dict, list)):
                walk(v, [*path, k])

    walk(doc, [])
    path = data.draw(st.sampled_from(paths))
    value = data.draw(st.one_of(st.none(), st.booleans(), st.integers(-5, 5),
                                st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=3),
                                st.lists(st.integers(-3, 3), max_size=3), st.just({})))
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    text = json.dumps(doc)  # NaN / Infinity as JSON writes them
    try:
        build(parse(text))
    except WorldError as e:
        assert "\n" not in str(e)


def test_no_traceback_for_a_mutated_file_on_the_command_line(tmp_path):
    bad = tmp_path / "w.json"
    bad.write_text(BASE_TEXT.replace('"radius": 1.0', '"radius": [1, {}]', 1))
    p = cli_process("run", str(bad), cwd=tmp_path)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "runs").exists()
    assert os.listdir(tmp_path) == ["w.json"]


HUGE = [
    ('{"name": "x", "agents": [{"id": "a", "start": [1' + "0" * 400 + ', 0], "goal": [1, 1]}]}',
     "agents[0].start[0]: must be <= 1e+06"),
    ('{"name": "x", "duration": 1e308, "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}]}',
     "duration: must be <= 1e+06"),
    ('{"name": "x", "dt": 1e-9, "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}]}',
     "duration: 60 s at dt 1e-09 is more than 100000000 steps"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1], "max_speed": 1e308}]}',
     "agents[0].max_speed: must be <= 1e+06"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1], "radius": 1e-320}]}',
     "agents[0].radius: must be >= 0.001"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1], "mass": 1e-320}]}',
     "agents[0].mass: must be >= 1e-06"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}], '
     '"render": {"speed": 1e-12}}', "render.speed: must be >= 0.01"),
    ('{"name": "x", "generate": [{"type": "streams", "streams": 100000, "per_stream": 100000}]}',
     "generate[0]: streams x per_stream: more than 100000 agents"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}], "generate": '
     '[{"type": "wall", "from": [10, 10], "to": [100000, 10], "spacing": 1e-10}]}',
     "generate[0]: spacing: the wall would hold more than 100000 obstacles"),
    ('{"name": "x", "bounds": {"min": [-9, -9], "max": [9, 9]}, "agents": [{"id": "a", '
     '"start": [0, 0], "goal": [1, 1]}], "generate": [{"type": "crowd", "n": 2, '
     '"radius": [0.8, 0.4]}]}', "generate[0]: radius and speed: give [low, high]"),
    ('{"name": "..", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}]}',
     "name: may hold only letters"),
    ('{"name": ".", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 1]}]}',
     "name: may hold only letters"),
]


@pytest.mark.parametrize("text,message", HUGE)
def test_absurd_sizes_are_refused_by_field(text, message):
    with pytest.raises(WorldError) as e:
        build(parse(text))
    assert message in str(e.value)


def test_integer_valued_floats_are_integers():
    w = build(parse('{"name": "x", "render": {"width": 320.0, "height": 240.0}, '
                    '"generate": {"type": "circle", "n": 3.0, "radius": 4}}'))
    assert len(w.agents) == 3 and w.render.width == 320 and isinstance(w.render.width, int)


def test_a_large_generated_world_validates_quickly():
    """Not quadratic in the agents: this process's CPU seconds, which other jobs on the
    machine do not move (wall time did, under a load of 10)."""
    t0 = time.process_time()
    w = build(parse('{"name": "x", "render": {"trails": false}, "generate": '
                    '{"type": "circle", "n": 20000, "radius": 6000}}'))
    assert len(w.agents) == 20000 and time.process_time() - t0 < 20
