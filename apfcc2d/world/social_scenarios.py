"""The social-navigation interactions of Francis et al. 2023 ("Principles and guidelines
for evaluating social robot navigation algorithms", Fig. 7) as a world generator.

``{"type": "social", "interaction": "frontal_approach"}`` makes one robot (an agent,
radius 0.3 m, 1 m/s, moving toward +x unless the interaction says otherwise) and the
pedestrians of that interaction, who see the robot (``behavior`` with ``"sees": "all"``),
with the walls the interaction has (polylines 0.2 m thick). Positions, speeds and so the
timing of the encounter are drawn from the world's seed (a generator of its own, so the
block's place in the file does not matter): the same file always makes the same world.

>>> w = generate({"type": "social", "interaction": "narrow_doorway"}, 0)
>>> [a["id"] for a in w["agents"]], [o["id"] for o in w["obstacles"]]
(['robot'], ['wall_0', 'wall_1', 'ped_0'])
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

Doc = dict[str, Any]
_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}
ROBOT = {"radius": 0.3, "max_speed": 1.0}
PED_RADIUS = 0.3
WALL_R = 0.1  # half the walls' thickness (m)


def _wall(points: list[tuple[float, float]]) -> Doc:
    return {"shape": "polyline", "points": [[float(x), float(y)] for x, y in points],
            "radius": WALL_R}


def _ped(start, goals, speed: float, behavior: str, route: bool = False,
         loop: bool = False) -> Doc:
    """A pedestrian that sees the robot; one goal, or several (``loop``: it paces)."""
    beh: Doc = {"type": behavior, "sees": "all", "preferred_speed": round(float(speed), 3)}
    pts = [[round(float(x), 3), round(float(y), 3)] for x, y in goals]
    if len(pts) == 1:
        beh["goal"] = pts[0]
    else:
        beh["goals"], beh["loop"] = pts, loop
    if route:
        beh["route"] = "visibility"
    return {"position": [round(float(start[0]), 3), round(float(start[1]), 3)],
            "radius": PED_RADIUS, "behavior": beh}


def _standing(at, behavior: str) -> Doc:
    """A pedestrian who stands (its goal is where it is) but steps aside when pressed."""
    return _ped(at, [at], 1.0, behavior)


def _robot(start, goal, route: bool = False) -> Doc:
    a: Doc = {"id": "robot", "start": [round(float(start[0]), 3), round(float(start[1]), 3)],
              "goal": [round(float(goal[0]), 3), round(float(goal[1]), 3)], **ROBOT}
    if route:
        a["route"] = "visibility"
    return a


def _hallway(x0: float, x1: float, width: float) -> list[Doc]:
    h = 0.5 * width + WALL_R
    return [_wall([(x0, h), (x1, h)]), _wall([(x0, -h), (x1, -h)])]


def _room(x0: float, x1: float, y0: float, y1: float, door: float, door_y: float
          ) -> list[Doc]:
    """A closed room with a door of clear width ``door`` in its west wall at ``door_y``."""
    half = 0.5 * door + WALL_R
    return [_wall([(x0, door_y + half), (x0, y1), (x1, y1), (x1, y0), (x0, y0),
                   (x0, door_y - half)])]


# -- the interactions: each returns (robot, obstacles) ---------------------------------------

def _frontal_approach(u: Callable, b: str):
    y = u(-0.3, 0.3)
    return _robot((-6, 0), (6, 0)), [_ped((u(5, 7), y), [(-8, y + u(-0.3, 0.3))], u(0.8, 1.1),
                                          b)]


def _pedestrian_obstruction(u, b):
    return _robot((-6, 0), (6, 0)), [*_hallway(-8, 8, 3.0),
                                     _standing((u(-1, 1), u(-0.4, 0.4)), b)]


def _overtaking(u, b):
    y = u(-0.3, 0.3)
    return _robot((-7, 0), (7, 0)), [*_hallway(-9, 9, 3.0),
                                     _ped((u(-4.5, -3), y), [(11, y)], u(0.35, 0.5), b)]


def _blind_corner(u, b):
    """An L-shaped corridor 2.5 m wide, closed at the robot's end: the robot goes north then
    east; a pedestrian comes round the corner the other way, unseen until it is there."""
    h = 1.25 + WALL_R
    walls = [_wall([(8, h), (-h, h), (-h, -8), (h, -8), (h, -h), (8, -h)])]
    ped = _ped((u(4.5, 7), u(-0.4, 0.4)), [(u(-0.4, 0.4), -6)], u(0.8, 1.1), b, route=True)
    return _robot((0, -7), (7, 0), route=True), [*walls, ped]


def _narrow_hallway(u, b):
    y = u(-0.2, 0.2)
    return _robot((-7, 0), (7, 0)), [*_hallway(-5, 5, 2.0),
                                     _ped((u(6, 7.5), y), [(-8, y)], u(0.8, 1.1), b)]


def _narrow_doorway(u, b):
    """A wall across the way with a door 1.2 m wide; a pedestrian comes through it the
    other way, sooner or later."""
    half = 0.6 + WALL_R
    y = u(-0.3, 0.3)
    walls = [_wall([(0, -5), (0, y - half)]), _wall([(0, y + half), (0, 5)])]
    ped = _ped((u(3, 6), u(-1.5, 1.5)), [(-5.5, u(-1.5, 1.5))], u(0.8, 1.1), b, route=True)
    return _robot((-5, u(-1, 1)), (5, u(-1, 1)), route=True), [*walls, ped]


def _intersection(u, b):
    """Two corridors 3 m wide cross; a pedestrian crosses the robot's way from the south."""
    c = 1.5 + WALL_R
    walls = [_wall([(sx * 8, sy * c), (sx * c, sy * c), (sx * c, sy * 8)])
             for sx in (-1, 1) for sy in (-1, 1)]
    x = u(-0.5, 0.5)
    return _robot((-7, 0), (7, 0)), [*walls, _ped((x, -u(5.5, 8)), [(x, 9)], u(0.8, 1.1), b)]


def _entering_room(u, b):
    """The robot enters a 6 x 5 m room through a door 1.2 m wide while a pedestrian paces
    across the room behind the door."""
    dy = u(-0.5, 0.5)
    px = u(1.5, 2.5)
    ped = _ped((px, u(-2, 2)), [(px, 1.9), (px, -1.9)], u(0.6, 1.0), b, loop=True)
    return (_robot((-4, 0), (4.5, u(-1, 1)), route=True),
            [*_room(0, 6, -2.5, 2.5, 1.2, dy), ped])


def _leaving_room(u, b):
    """The robot leaves the room; outside, a pedestrian paces along the wall past the door."""
    dy = u(-0.5, 0.5)
    px = u(-2.0, -1.3)
    ped = _ped((px, u(-3.5, 3.5)), [(px, 4), (px, -4)], u(0.6, 1.0), b, loop=True)
    return (_robot((4.5, u(-1, 1)), (-4, u(-1, 1)), route=True),
            [*_room(0, 6, -2.5, 2.5, 1.2, dy), ped])


def _entering_elevator(u, b):
    """A 2 x 2 m cab with a door 1.2 m wide: two pedestrians step out as the robot comes to
    step in."""
    peds = [_ped((1.35, s * 0.45), [(-4.5, s * u(1.5, 3))], u(0.8, 1.1), b, route=True)
            for s in (1, -1)]
    return (_robot((u(-5, -3.5), u(-0.5, 0.5)), (1.0, 0), route=True),
            [*_room(0, 2.2, -1.1, 1.1, 1.2, 0.0), *peds])


def _leaving_elevator(u, b):
    """The robot steps out of the cab between two pedestrians waiting beside its door."""
    peds = [_standing((-u(0.7, 1.0), s * u(1.0, 1.3)), b) for s in (1, -1)]
    return (_robot((1.1, 0), (-4.5, u(-1, 1)), route=True),
            [*_room(0, 2.2, -1.1, 1.1, 1.2, 0.0), *peds])


def _group(u, b, c: np.ndarray, turn: float) -> list[Doc]:
    """Three standing pedestrians on a circle of 1 m about c, the robot's place (at 180
    degrees, turned by ``turn``) left open between them."""
    angles = np.radians([0.0, 100.0, 260.0]) + turn
    return [_standing(c + np.array([math.cos(a), math.sin(a)]), b) for a in angles]


def _joining_group(u, b):
    c, turn = np.array([3.0, u(-0.5, 0.5)]), math.radians(u(-10, 10))
    slot = c + np.array([math.cos(math.pi + turn), math.sin(math.pi + turn)])
    return _robot((-5, u(-1, 1)), slot), _group(u, b, c, turn)


def _leaving_group(u, b):
    c, turn = np.array([0.0, u(-0.5, 0.5)]), math.radians(u(-10, 10))
    slot = c + np.array([math.cos(math.pi + turn), math.sin(math.pi + turn)])
    return _robot(slot, (6, u(-1.5, 1.5))), _group(u, b, c, turn)


INTERACTIONS: dict[str, Callable] = {
    "frontal_approach": _frontal_approach, "pedestrian_obstruction": _pedestrian_obstruction,
    "overtaking": _overtaking, "blind_corner": _blind_corner,
    "narrow_hallway": _narrow_hallway, "narrow_doorway": _narrow_doorway,
    "intersection": _intersection, "entering_room": _entering_room,
    "leaving_room": _leaving_room, "entering_elevator": _entering_elevator,
    "leaving_elevator": _leaving_elevator, "joining_group": _joining_group,
    "leaving_group": _leaving_group,
}

SCHEMA = {
    "description": "one of the social-navigation interactions of Francis et al. 2023 (Fig. "
                   "7): a robot, pedestrians that see it, and the walls of the interaction, "
                   "placed and timed from the world's seed",
    "required": ["interaction"],
    "properties": {
        "interaction": {"enum": list(INTERACTIONS)},
        "behavior": {"enum": ["orca", "social_force"],
                     "description": "the pedestrians' behaviour (default orca)"},
        "robot": {"type": "object", "description": "more fields of the robot agent (e.g. "
                  "its radius or kinematics), checked as an agent's"},
    },
}


def generate(block: dict[str, Any], seed: int) -> dict[str, list[Doc]]:
    """The robot (an agent) and the pedestrians and walls (obstacles) of one interaction."""
    rng = np.random.default_rng([int(seed), 7])

    def u(lo: float, hi: float) -> float:
        return float(rng.uniform(lo, hi))

    robot, obstacles = INTERACTIONS[block["interaction"]](u, block.get("behavior", "orca"))
    robot.update(block.get("robot", {}))
    walls = [o for o in obstacles if "shape" in o]
    peds = [o for o in obstacles if "shape" not in o]
    named = ([{"id": f"wall_{k}", **w} for k, w in enumerate(walls)]
             + [{"id": f"ped_{k}", **p} for k, p in enumerate(peds)])
    return {"agents": [robot], "obstacles": named}
