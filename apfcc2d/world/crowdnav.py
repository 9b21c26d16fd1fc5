"""CrowdNav's test scenarios as a world generator (vita-epfl/CrowdNav, crowd_sim.py).

``{"type": "crowdnav", "scenario": "circle_crossing" | "square_crossing", "humans": 5}``
makes CrowdNav's robot ((0, -r) -> (0, r), radius 0.3, speed 1) and its humans, drawn
exactly as CrowdNav draws test case k: the legacy global generator seeded with
``1000 + k`` (``case_offset`` + the world's ``seed``), humans in order, each redrawn until
it keeps ``radius + radius + discomfort_dist`` from the robot's and every earlier human's
start and goal. Humans are ORCA pedestrians (``behavior``), blind to the robot unless
``sees`` is ``all``, and stand at their goals.

>>> hs = generate({"type": "crowdnav", "humans": 2}, 0)["obstacles"]
>>> [h["id"] for h in hs]
['human_0', 'human_1']
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}
SCHEMA = {
    "description": "CrowdNav's test cases (circle or square crossing): its robot and its "
                   "ORCA humans, case k = the world's seed",
    "required": [],
    "properties": {
        "scenario": {"enum": ["circle_crossing", "square_crossing"]},
        "humans": {"type": "integer", "minimum": 1, "maximum": 1000},
        "circle_radius": _POS, "square_width": _POS, "discomfort_dist": _POS,
        "human_radius": _POS, "human_speed": _POS, "robot_radius": _POS, "robot_speed": _POS,
        "behavior": {"enum": ["orca", "social_force"]},
        "sees": {"enum": ["obstacles", "all"]},
        "case_offset": {"type": "integer", "minimum": 0},
        "robot": {"type": "object", "description": "more fields of the robot agent (e.g. "
                  "its kinematics), checked as an agent's"},
    },
}
DEFAULTS = {"scenario": "circle_crossing", "humans": 5, "circle_radius": 4.0,
            "square_width": 10.0, "discomfort_dist": 0.2, "human_radius": 0.3,
            "human_speed": 1.0, "robot_radius": 0.3, "robot_speed": 1.0, "behavior": "orca",
            "sees": "obstacles", "case_offset": 1000}
MAX_TRIES = 100_000


def _far(p, others, gap_of) -> bool:
    """p keeps at least gap_of(other) from every (position, radius) in others."""
    return all(math.hypot(p[0] - q[0], p[1] - q[1]) >= gap_of(r) for q, r in others)


def _circle_human(rs, g, placed) -> tuple[tuple, tuple]:
    """CrowdNav's generate_circle_crossing_human: start on the circle with noise, goal at
    the antipode; keep clear of every earlier start and goal."""
    for _ in range(MAX_TRIES):
        angle = rs.random_sample() * np.pi * 2
        px_noise = (rs.random_sample() - 0.5) * g["human_speed"]
        py_noise = (rs.random_sample() - 0.5) * g["human_speed"]
        p = (g["circle_radius"] * np.cos(angle) + px_noise,
             g["circle_radius"] * np.sin(angle) + py_noise)
        gap = lambda r: g["human_radius"] + r + g["discomfort_dist"]  # noqa: E731
        if _far(p, [(s, r) for s, _, r in placed], gap) and \
                _far(p, [(q, r) for _, q, r in placed], gap):
            return p, (-p[0], -p[1])
    raise ValueError("humans: no free place on the circle")


def _square_side(rs, g, placed, sign: float, which: int) -> tuple:
    w = g["square_width"]
    for _ in range(MAX_TRIES):
        p = (rs.random_sample() * w * 0.5 * sign, (rs.random_sample() - 0.5) * w)
        gap = lambda r: g["human_radius"] + r + g["discomfort_dist"]  # noqa: E731
        if _far(p, [(x[which], x[2]) for x in placed], gap):
            return p
    raise ValueError("humans: no free place in the square")


def _square_human(rs, g, placed) -> tuple[tuple, tuple]:
    """CrowdNav's generate_square_crossing_human: start on one side of the y axis, goal on
    the other; starts keep clear of starts, goals of goals."""
    sign = -1.0 if rs.random_sample() > 0.5 else 1.0
    start = _square_side(rs, g, placed, sign, 0)
    return start, _square_side(rs, g, placed, -sign, 1)


def generate(block: dict[str, Any], seed: int) -> dict[str, list[dict[str, Any]]]:
    """The robot (an agent) and the humans (pedestrian obstacles) of case ``seed``."""
    g = {**DEFAULTS, **block}
    rs = np.random.RandomState(int(g["case_offset"]) + int(seed))  # CrowdNav's np.random.seed
    r = float(g["circle_radius"])
    robot = ((0.0, -r), (0.0, r), float(g["robot_radius"]))
    placed = [robot]
    draw = _circle_human if g["scenario"] == "circle_crossing" else _square_human
    humans = []
    for i in range(int(g["humans"])):
        start, goal = draw(rs, g, placed)
        placed.append((start, goal, float(g["human_radius"])))
        humans.append({"id": f"human_{i}", "radius": float(g["human_radius"]),
                       "position": [float(start[0]), float(start[1])],
                       "behavior": {"type": g["behavior"], "goal": [float(goal[0]),
                                                                    float(goal[1])],
                                    "preferred_speed": float(g["human_speed"]),
                                    "sees": g["sees"]}})
    agent = {"id": "robot", "start": [0.0, -r], "goal": [0.0, r],
             "radius": float(g["robot_radius"]), "max_speed": float(g["robot_speed"]),
             "goal_tolerance": float(g["robot_radius"]), **block.get("robot", {})}
    return {"agents": [agent], "obstacles": humans}
