"""Interruption, determinism across processes, fuzzed worlds and fuzzed files."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from apfcc2d.sim import Simulation, expected_frames
from apfcc2d.world import WorldError, build, parse
from tests.conftest import WORLDS
from tests.test_cli import _count_frames, _probe


def _cli(*args, cwd):
    return subprocess.Popen([sys.executable, "-m", "apfcc2d", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_cleanly(tmp_path, sig, code):
    out = tmp_path / "out"
    p = _cli("run", str(WORLDS / "circle_32.json"), "-o", str(out), cwd=tmp_path)
    deadline = time.time() + 60
    while not (out / ".video.part.mp4").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # let some frames reach the encoder
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert f"interrupted by signal {int(sig)}" in err and "Traceback" not in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["signal"] == int(sig)
    assert 0 < m["t_end"] < 90
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []
    frames = expected_frames(m["t_end"], 30, 1.0)
    assert m["video"]["frames"] == frames
    assert "h264" in _probe(out / "video.mp4")
    assert _count_frames(out / "video.mp4") == frames
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + 32 * (m["steps"] + 1)
    assert rows[-1].startswith(f"{m['t_end']:.6g},")


def test_same_world_same_bytes_across_processes(tmp_path):
    world = str(WORLDS / "crossing.json")
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        p = _cli("run", world, "-o", str(out), "--no-video", "--quiet", cwd=tmp_path)
        p.communicate(timeout=120)
        assert p.returncode == 0
        outs.append(out)
    a, b = (json.loads((o / "metrics.json").read_text()) for o in outs)
    assert a.pop("wall") != b.pop("wall") or True  # wall-clock numbers live only here
    assert json.dumps(a) == json.dumps(b)
    assert (outs[0] / "trajectory.csv").read_bytes() == (outs[1] / "trajectory.csv").read_bytes()


# ---- fuzzing: random valid worlds run without error, NaN or escape -------------------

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
        pos, vel, obs_v, out = sim.observe()
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
        assert np.all(np.isfinite(out.command))
        agents = pos[: sim.n]
        assert np.all(agents >= lo + r - 1e-6) and np.all(agents <= hi - r + 1e-6)
        obs = pos[sim.n:][keep]
        rad = np.array([w.obstacles[k].radius for k in keep])[:, None]
        assert np.all(obs >= lo + rad - 0.35) and np.all(obs <= hi - rad + 0.35)
        sim.advance(out, obs_v)


# ---- fuzzing the loader: a mutated file is refused cleanly or loads -----------------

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
    p = _cli("run", str(bad), cwd=tmp_path)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "runs").exists()
    assert os.listdir(tmp_path) == ["w.json"]
