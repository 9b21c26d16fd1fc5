"""The `social` generator: Francis et al.'s interactions, one shipped world each, with
pedestrians that see the robot, walls where the interaction has them, and placement drawn
from the world's seed."""

import json

import pytest

from apfcc2d.world import WorldError, build
from apfcc2d.world.social_scenarios import INTERACTIONS
from tests.conftest import WORLDS

FRANCIS = ["frontal_approach", "pedestrian_obstruction", "overtaking", "blind_corner",
           "narrow_hallway", "narrow_doorway", "intersection", "entering_room",
           "leaving_room", "entering_elevator", "leaving_elevator", "joining_group",
           "leaving_group"]
WALLED = {"pedestrian_obstruction", "overtaking", "blind_corner", "narrow_hallway",
          "narrow_doorway", "intersection", "entering_room", "leaving_room",
          "entering_elevator", "leaving_elevator"}


def _doc(interaction, seed=0, **more):
    return json.loads((WORLDS / f"social_{interaction}.json").read_text()) | {
        "seed": seed, **more}


def test_every_interaction_of_fig_7_is_a_shipped_world():
    assert list(INTERACTIONS) == FRANCIS
    for name in FRANCIS:
        doc = json.loads((WORLDS / f"social_{name}.json").read_text())
        assert doc["generate"] == {"type": "social", "interaction": name}
        assert doc["expect"]["reach_goal"] and doc["expect"]["collision_free"]


@pytest.mark.parametrize("name", FRANCIS)
def test_one_robot_reacting_pedestrians_and_the_walls_it_has(name):
    w = build(_doc(name))
    assert [a.id for a in w.agents] == ["robot"]
    peds = [o for o in w.obstacles if o.behavior is not None]
    walls = [o for o in w.obstacles if o.shape == "polyline"]
    assert peds and all(o.behavior["sees"] == "all" for o in peds)
    assert bool(walls) == (name in WALLED)


@pytest.mark.parametrize("name", FRANCIS)
def test_placement_is_drawn_from_the_seed(name):
    def layout(seed):
        w = build(_doc(name, seed))
        return ([a.start + a.goal for a in w.agents],
                [(o.position, json.dumps(o.behavior, sort_keys=True)) for o in w.obstacles])

    assert layout(3) == layout(3)
    assert layout(3) != layout(4)


def test_social_force_pedestrians_and_robot_fields_can_be_asked_for():
    doc = _doc("frontal_approach")
    doc["generate"] |= {"behavior": "social_force", "robot": {"radius": 0.4}}
    w = build(doc)
    assert w.agents[0].radius == 0.4
    assert {o.behavior["type"] for o in w.obstacles} == {"social_force"}


def test_an_unknown_interaction_is_refused_in_one_line():
    doc = _doc("frontal_approach")
    doc["generate"]["interaction"] = "dancing"
    with pytest.raises(WorldError, match=r"generate.interaction") as e:
        build(doc)
    assert "\n" not in str(e.value)
