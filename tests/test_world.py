"""Loading, defaults, the schema, and every refusal path of the world format."""

import json

import jsonschema
import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.world import AGENT_DEFAULTS, WorldError, build, load, parse, schema


def _set(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return f


def _pop(path):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node.pop(path[-1])

    return f


REFUSALS = [
    (_set(["agents", 0, "radius"], 0), "agents[0].radius: must be > 0"),
    (_set(["agents", 1, "mass"], -1), "agents[1].mass: must be > 0"),
    (_set(["agents", 0, "radus"], 1), "agents[0]: unknown key 'radus' (did you mean 'radius'?)"),
    (_set(["duraton"], 3), "(top level): unknown key 'duraton' (did you mean 'duration'?)"),
    (_pop(["agents", 0, "goal"]), "agents[0]: missing required key 'goal'"),
    (_pop(["name"]), "(top level): missing required key 'name'"),
    (_set(["agents", 0, "start"], [1, 2, 3]), "agents[0].start: must be a list of 2 numbers"),
    (_set(["dt"], "fast"), "dt: must be a number"),
    (_set(["dt"], 0), "dt: must be > 0"),
    (_set(["agents", 0, "max_speed"], True), "agents[0].max_speed: must be a number"),
    (_set(["agents", 1, "id"], "a"), "agents[1].id: duplicate id 'a' (also agents[0])"),
    (_set(["obstacles", 0, "id"], "b"), "obstacles[0].id: duplicate id 'b' (also agents[1])"),
    (_set(["agents", 1, "start"], [-5, 0.5]), "agents[1].start: overlaps agents[0] ('a') at t = 0"),
    (_set(["agents", 0, "start"], [0, -4.8]), "agents[0].start: overlaps obstacles[0] ('o')"),
    (_set(["agents", 0, "goal"], [0.5, -5]), "agents[0].goal: inside static obstacles[0] ('o')"),
    (_set(["bounds"], {"min": [5, -5], "max": [-5, 5]}), "bounds: min must be below max"),
    (_set(["agents", 0, "goal"], [50, 0]), "agents[0].goal: the agent does not fit inside bounds"),
    (_set(["obstacles", 1, "waypoints"], [[0, 0]]), "obstacles[1].waypoints: needs at least 2"),
    (_set(["obstacles", 1, "velocity"], [1, 0]), "obstacles[1].velocity: give either velocity or"),
    (_pop(["obstacles", 0, "position"]), "obstacles[0]: missing required key 'position'"),
    (_set(["planner"], {"type": "apfcc", "mue": 1}), "planner: unknown key 'mue' (did you mean 'mu'?)"),
    (_set(["planner"], {"type": "nope"}), 'planner.type: must be one of "apf", "apfcc"'),
    (_set(["agents", 0, "planner"], {"type": "apf", "mu": 1}), "agents[0].planner: unknown key 'mu'"),
    (_set(["planner"], {"repulsion": "edge"}), 'planner.repulsion: must be one of "center"'),
    (_set(["control"], "torque"), 'control: must be one of "velocity", "force"'),
    (_set(["render"], {"width": 0}), "render.width: must be >= 16"),
    (_set(["render"], {"height": -4}), "render.height: must be >= 16"),
    (_set(["expect"], {"reach": True}), "expect: unknown key 'reach' (did you mean 'reach_goal'?)"),
    (_set(["substeps"], 1), None),  # allowed: slow enough at dt = 0.05
    (lambda d: (d.__setitem__("dt", 1.0), d.__setitem__("substeps", 1)),
     "substeps: 1 lets bodies pass through each other in one step"),
    (_set(["obstacles", 0, "bounce"], True), None),
    (lambda d: (d.pop("bounds"), d["obstacles"][0].__setitem__("bounce", True)),
     "obstacles[0].bounce: needs the world's bounds"),
]


@pytest.mark.parametrize("mutate,message", REFUSALS)
def test_refusals_name_the_field(base_doc, mutate, message):
    mutate(base_doc)
    if message is None:
        build(base_doc)
        return
    with pytest.raises(WorldError) as e:
        build(base_doc)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text,message", [
    ("", "the file is empty"),
    ("   \n", "the file is empty"),
    ('{"name": "x",\n "agents": [}', "line 2 column 13: invalid JSON"),
    ("[1, 2]", "(top level): must be an object"),
    ('"x"', "(top level): must be an object"),
    ("\x00\x01\x02", "not a text file"),
    ('{"name": "x", "dt": NaN, "agents": []}', "dt: must be a finite number, not nan"),
    ('{"name": "x", "agents": [{"id": "a", "start": [0, -Infinity]}]}',
     "agents[0].start[1]: must be a finite number"),
])
def test_unparseable_text_is_refused(text, message):
    with pytest.raises(WorldError) as e:
        build(parse(text))
    assert message in str(e.value)


def test_binary_file_is_refused(tmp_path):
    p = tmp_path / "w.json"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(WorldError, match="not a UTF-8 text file"):
        load(p)


def test_defaults_fill_in_and_agent_planner_overrides(base_doc):
    base_doc["planner"] = {"type": "apfcc", "mu": 2.0}
    base_doc["agents"][1]["planner"] = {"eta": 3.0}
    base_doc["agents"].append({"id": "c", "start": [0, 8], "goal": [0, -8],
                               "planner": {"type": "apf"}})
    w = build(base_doc)
    a, b, c = w.agents
    assert a.radius == AGENT_DEFAULTS["radius"] and a.max_speed == AGENT_DEFAULTS["max_speed"]
    assert a.planner.params["mu"] == 2.0 and a.planner.params["k"] == 0.5
    assert b.planner.params["mu"] == 2.0 and b.planner.params["eta"] == 3.0
    assert c.planner.type == "apf" and "mu" not in c.planner.params
    assert w.obstacles[1].position == (-3.0, 6.0)  # a waypoint obstacle starts at waypoint 0


@pytest.fixture(scope="module")
def shipped():
    """Every shipped world file, loaded once for the tests of this module (loading plans
    the visibility routes, which costs seconds in the office)."""
    from tests.conftest import WORLDS

    return {f: load(f) for f in sorted(WORLDS.glob("*.json"))}


def test_every_shipped_world_validates_against_the_published_schema(shipped):
    s = schema()
    jsonschema.Draft202012Validator.check_schema(s)
    check = jsonschema.Draft202012Validator(s)  # one validator: checking the schema costs
    assert len(shipped) >= 4
    for f in shipped:
        check.validate(json.loads(f.read_text()))


def test_validate_and_schema_commands(tmp_path, capsys, base_doc):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(base_doc))
    base_doc["agents"][0]["radius"] = -1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(base_doc))
    assert main(["validate", str(good)]) == 0
    assert main(["validate", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"apfcc2d: {bad}: agents[0].radius: must be > 0"]
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["title"] == "apfcc2d world"


def test_obstacle_color_is_declared_once_and_drawn(base_doc):
    """The obstacle ``color`` field: schema, default, docs and the video all follow from its
    one declaration (see the README's "Adding a field")."""
    from apfcc2d.render.frame import FrameDrawer
    from apfcc2d.world.spec import ObstacleSpec

    assert ObstacleSpec.defaults()["color"] is None
    assert "color" in schema()["properties"]["obstacles"]["items"]["properties"]
    base_doc["obstacles"][0]["color"] = "#ff0000"
    w = build(base_doc)
    assert w.obstacles[0].color == "#ff0000" and w.obstacles[1].color is None
    d = FrameDrawer(w, 200, 200)
    x, y = d.px(np.array([w.obstacles[0].position]))[0]
    assert tuple(int(c) for c in d.base[y, x]) == (0, 0, 255)  # BGR red at its centre
    base_doc["obstacles"][0]["color"] = "red"
    with pytest.raises(WorldError, match=r"obstacles\[0\]\.color: must be a colour like #ff8800"):
        build(base_doc)


def test_document_builds_the_same_world(shipped):
    """world.json in a run folder: build(document(w)) is w, for every shipped world, with
    its generators expanded and after --planner."""
    import dataclasses
    import json

    from apfcc2d.world import build, document, with_planner

    for path, w in shipped.items():
        for ww in (w, with_planner(w, "apf")):
            doc = json.loads(json.dumps(document(ww)))
            assert "generate" not in doc
            assert dataclasses.replace(build(doc), source=ww.source) == ww, path.name


def test_a_valid_document_is_remembered_and_a_problem_always_found_afresh(tmp_path, monkeypatch):
    import importlib

    sch = importlib.import_module("apfcc2d.world.schema")  # the module (world.schema: its function)
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path))
    walked, real = [], jsonschema.Draft202012Validator

    def counting(*a, **k):
        walked.append(1)
        return real(*a, **k)

    monkeypatch.setattr(jsonschema, "Draft202012Validator", counting)
    doc = {"name": "m", "agents": [{"id": "a", "start": [0, 0], "goal": [3, 0]}]}
    sch.check_schema(doc)
    sch.check_schema(json.loads(json.dumps(doc)))  # the same text: remembered
    assert len(walked) == 1
    bad = {**doc, "dt": "fast"}
    for _ in range(2):  # never remembered: refused each time
        with pytest.raises(WorldError, match="dt"):
            sch.check_schema(bad)
    assert len(walked) == 3
    odd = {**doc, "agents": [{"id": "a", "start": (0, 0), "goal": [3, 0]}]}
    for _ in range(2):  # a tuple is not JSON's array: checked each time, never remembered
        with pytest.raises(WorldError, match="start"):
            sch.check_schema(odd)
    assert len(walked) == 5
    monkeypatch.setenv("APFCC2D_CACHE_DIR", "")  # nothing kept: checked each time
    sch.check_schema(doc)
    assert len(walked) == 6


def test_valid_documents_are_lines_of_one_file_that_starts_afresh_when_full(tmp_path,
                                                                            monkeypatch):
    import importlib

    sch, kept = (importlib.import_module(f"apfcc2d.world.{m}") for m in ("schema", "kept"))
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path))
    docs = [{"name": "m", "seed": k, "agents": [{"id": "a", "start": [0, 0], "goal": [3, 0]}]}
            for k in range(5)]
    for d in docs:
        sch.check_schema(d)
    (lines,) = tmp_path.glob("valid-*")
    assert len(lines.read_bytes().splitlines()) == 5  # five documents, one file
    assert not kept.has_line(lines.name, lines.read_bytes().splitlines()[0][:-1])  # whole lines
    monkeypatch.setattr(kept, "LINES_MAX", 100)
    sch.check_schema({**docs[0], "seed": 9})  # past the limit: the file starts afresh
    assert len(lines.read_bytes().splitlines()) == 1
