"""What each generator parameter means and what it defaults to: the declarations that
docs/world-format.md prints beside the schema in ``generate``.

A default is a JSON value the generator's code uses when the key is left out (a test
expands every generator with and without its declared defaults and gets the same world),
or a sentence where it depends on something else (``id_prefix``, a wall's ``spacing``).
"""

from __future__ import annotations

from typing import Any

from apfcc2d.world import navground_scenarios
from apfcc2d.world.crowdnav import DEFAULTS as CROWDNAV_DEFAULTS
from apfcc2d.world.social_scenarios import INTERACTIONS


class Said(str):
    """A default that depends on something else, in words (not a JSON value)."""


_PREFIX = (Said("a letter and the block's index, e.g. `c0_`"), "the start of every "
           "generated id")
_AGENT = ({}, "fields given to every generated agent: `radius`, `mass`, `max_speed`, "
          "`max_force`, `goal_tolerance`")

# type: {key: (default: a JSON value, a Said, or None: required; meaning)}
PARAMS: dict[str, dict[str, tuple[Any, str]]] = {
    "circle": {
        "n": (None, "how many agents"), "radius": (None, "the ring's radius (m)"),
        "center": ([0.0, 0.0], "the ring's centre [x, y] (m)"),
        "jitter": (0.0, "each start moved by a random offset up to this (m), from the seed"),
        "phase": (0.0, "angle of the first agent on the ring (rad)"),
        "agent": _AGENT, "id_prefix": _PREFIX},
    "streams": {
        "streams": (None, "how many streams, from evenly spaced directions"),
        "per_stream": (None, "agents in each stream"),
        "distance": (10.0, "from the centre to a stream's first agent (m)"),
        "spacing": (2.0, "between agents of a stream (m)"),
        "lane_offset": (0.0, "a stream's sideways shift to the right of its direction (m)"),
        "center": ([0.0, 0.0], "the crossing point [x, y] (m)"),
        "phase": (0.0, "direction of the first stream (rad)"),
        "agent": _AGENT, "id_prefix": _PREFIX},
    "crowd": {
        "n": (None, "how many obstacles"),
        "radius": ([0.4, 0.8], "[low, high] of the uniform radius (m)"),
        "speed": ([0.3, 0.8], "[low, high] of the uniform speed (m/s), random heading"),
        "region": (Said("the world's bounds"),
                   "`{min: [x, y], max: [x, y]}` where they are placed"),
        "clear": (1.5, "gap kept from every agent's start and goal, beyond its radius (m)"),
        "id_prefix": _PREFIX},
    "wall": {
        "from": (None, "one end [x, y] (m)"), "to": (None, "the other end [x, y] (m)"),
        "radius": (0.5, "each obstacle's radius (m)"),
        "spacing": (Said("1.6 x radius"), "between obstacle centres, at most (m)"),
        "id_prefix": _PREFIX},
    "rooms": {
        "rows": (None, "rooms along y"), "cols": (None, "rooms along x"),
        "size": (None, "[width, height] of a room (m)"),
        "origin": ([0.0, 0.0], "lower-left corner of the grid [x, y] (m)"),
        "door": (2.4, "clear width of each door (m)"),
        "thickness": (0.2, "wall thickness (m)"),
        "open_sides": ([], "outer walls that get doors too: `north`, `south`, `east`, `west`"),
        "id_prefix": _PREFIX},
    "shelves": {
        "rows": (None, "shelves along y"), "cols": (None, "shelves along x"),
        "size": (None, "[width, height] of a shelf (m)"),
        "aisle": ([2.5, 2.5], "[x, y] width of the aisles between shelves (m)"),
        "origin": ([0.0, 0.0], "lower-left corner [x, y] (m)"),
        "id_prefix": _PREFIX},
    "crowdnav": {
        "scenario": (CROWDNAV_DEFAULTS["scenario"], "CrowdNav's layout: `circle_crossing` or "
                     "`square_crossing`"),
        "humans": (CROWDNAV_DEFAULTS["humans"], "how many humans"),
        "circle_radius": (CROWDNAV_DEFAULTS["circle_radius"],
                          "circle crossing: the humans' circle; the robot goes (0, -r) to "
                          "(0, r) (m)"),
        "square_width": (CROWDNAV_DEFAULTS["square_width"], "square crossing: its side (m)"),
        "discomfort_dist": (CROWDNAV_DEFAULTS["discomfort_dist"],
                            "extra gap between drawn starts and goals (m)"),
        "human_radius": (CROWDNAV_DEFAULTS["human_radius"], "(m)"),
        "human_speed": (CROWDNAV_DEFAULTS["human_speed"], "the humans' preferred speed (m/s)"),
        "robot_radius": (CROWDNAV_DEFAULTS["robot_radius"], "(m; also its goal tolerance)"),
        "robot_speed": (CROWDNAV_DEFAULTS["robot_speed"], "the robot's max_speed (m/s)"),
        "behavior": (CROWDNAV_DEFAULTS["behavior"], "the humans' behaviour: `orca` or "
                     "`social_force`"),
        "sees": (CROWDNAV_DEFAULTS["sees"], "`obstacles`: the humans are blind to the robot "
                 "(CrowdNav's invisible test); `all`: they see it"),
        "case_offset": (CROWDNAV_DEFAULTS["case_offset"],
                        "case k is drawn from seed case_offset + the world's seed"),
        "robot": ({}, "more fields of the robot agent (e.g. its kinematics), checked as an "
                  "agent's"),
        "protocol": ("crowdnav", "`crowdnav`: CrowdNav's test (ICRA 2019); `crowdnav_pp`: "
                     "CrowdNav++'s (ICRA 2023), whose defaults replace the ones above"),
        "randomize": (Said("true under crowdnav_pp"), "crowdnav_pp: each human's radius "
                      "U(0.3, 0.5), speed U(0.5, 1.5) and ORCA neighbour distance U(5, 10)"),
        "arena_size": (Said("6 under crowdnav_pp"), "crowdnav_pp: half the side of the "
                       "square new goals are drawn in (m)"),
        "sensor_range": (Said("5 under crowdnav_pp"), "crowdnav_pp: the robot senses bodies "
                         "within this surface gap (m; null: all, exactly)"),
        "new_goal": (Said("true under crowdnav_pp"), "crowdnav_pp: humans take a new goal "
                     "on arrival"),
        "goal_change": (Said("true under crowdnav_pp"), "crowdnav_pp: every 5 s each human "
                        "takes a new goal with chance 0.5")},
    "social": {
        "interaction": (None, "one of Francis et al.'s interactions: " + ", ".join(
            f"`{k}`" for k in INTERACTIONS)),
        "behavior": ("orca", "the pedestrians' behaviour: `orca` or `social_force` (they "
                     "see the robot: `sees: all`)"),
        "robot": ({}, "more fields of the robot agent (radius 0.3 m and max_speed 1 m/s "
                  "unless given here), checked as an agent's")},
}

PARAMS.update({kind: {k: (Said(d) if isinstance(d, str) else d, doc)
                       for k, (d, doc) in keys.items()}
               for kind, keys in navground_scenarios.param_docs().items()})

EXAMPLES: dict[str, dict[str, Any]] = {
    "circle": {"type": "circle", "n": 8, "radius": 6, "jitter": 0.2},
    "streams": {"type": "streams", "streams": 4, "per_stream": 3, "distance": 8},
    "crowd": {"type": "crowd", "n": 6, "radius": [0.3, 0.6], "speed": [0.3, 0.6]},
    "wall": {"type": "wall", "from": [-5, 3], "to": [5, 3], "radius": 0.4},
    "rooms": {"type": "rooms", "rows": 1, "cols": 2, "size": [8, 8], "origin": [-8, -4],
              "open_sides": ["west"]},
    "shelves": {"type": "shelves", "rows": 2, "cols": 2, "size": [3, 1], "origin": [-4, -3]},
    "crowdnav": {"type": "crowdnav", "humans": 3},
    "social": {"type": "social", "interaction": "narrow_doorway"},
    **navground_scenarios.EXAMPLES,
}


def json_defaults(kind: str) -> dict[str, Any]:
    """The declared defaults of a generator that are JSON values (not sentences)."""
    return {k: d for k, (d, _) in PARAMS[kind].items()
            if d is not None and not isinstance(d, Said)}
