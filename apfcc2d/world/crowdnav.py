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
import threading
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
        "protocol": {"enum": ["crowdnav", "crowdnav_pp"],
                     "description": "crowdnav: CrowdNav's test (ICRA 2019); crowdnav_pp: "
                     "CrowdNav++'s (ICRA 2023, CrowdSimVarNum): 20 humans of random radius "
                     "and speed who take new goals, a robot with a 5 m sensor range"},
        "randomize": {"type": "boolean", "description": "crowdnav_pp: draw each human's "
                      "radius U(0.3, 0.5), speed U(0.5, 1.5) and ORCA neighbour distance "
                      "U(5, 10) (its env.randomize_attributes; false: its ORCA_no_rand "
                      "setting)"},
        "arena_size": _POS,
        "sensor_range": {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": 1e6,
                         "description": "crowdnav_pp: the robot senses bodies within this "
                         "surface gap (m; null: all, exactly)"},
        "new_goal": {"type": "boolean", "description": "crowdnav_pp: humans take a new "
                     "goal on arrival (CrowdNav++'s end_goal_changing)"},
        "goal_change": {"type": "boolean", "description": "crowdnav_pp: every 5 s each "
                        "human takes a new goal with chance 0.5 (its random_goal_changing)"},
    },
}
DEFAULTS = {"scenario": "circle_crossing", "humans": 5, "circle_radius": 4.0,
            "square_width": 10.0, "discomfort_dist": 0.2, "human_radius": 0.3,
            "human_speed": 1.0, "robot_radius": 0.3, "robot_speed": 1.0, "behavior": "orca",
            "sees": "obstacles", "case_offset": 1000}
MAX_TRIES = 100_000
#: CrowdNav++'s test protocol (Shuijing725/CrowdNav_Prediction_AttnGraph: crowd_nav/configs/
#: config.py, crowd_sim/envs/crowd_sim_var_num.py, crowd_sim/envs/utils/agent.py)
PP_DEFAULTS = {"humans": 20, "circle_radius": 6.0 * 2 ** 0.5, "arena_size": 6.0,
               "discomfort_dist": 0.25, "human_radius": 0.3, "human_speed": 1.0,
               "robot_radius": 0.3, "robot_speed": 1.0, "behavior": "orca",
               "sees": "obstacles", "case_offset": 1000 + 425, "randomize": True,
               "sensor_range": 5.0, "new_goal": True, "goal_change": True}
PP_ROBOT_TRAVEL = 8.0  # m: its robot's start and goal are at least this far apart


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


def _pp_human(rs, g, placed) -> tuple[tuple, tuple, float, float, float | None]:
    """CrowdNav++'s CrowdSimVarNum.generate_circle_crossing_human, draw for draw: a new
    Human (with randomised attributes it first redraws ORCA's neighbour distance U(5, 10),
    then its speed U(0.5, 1.5) and radius U(0.3, 0.5)), then a start on the circle plus a
    noise U(0, 1) x 2 in each axis, redrawn until it keeps both radii + discomfort_dist
    from every earlier start and goal; the goal is the start's opposite."""
    nd = speed = None
    radius, speed = float(g["human_radius"]), float(g["human_speed"])
    if g["randomize"]:
        nd = rs.uniform(5, 10)
        speed = rs.uniform(0.5, 1.5)
        radius = rs.uniform(0.3, 0.5)
    R = float(g["circle_radius"])
    for _ in range(MAX_TRIES):
        angle = rs.random_sample() * np.pi * 2
        px_noise = rs.uniform(0, 1) * 2
        py_noise = rs.uniform(0, 1) * 2
        p = (R * np.cos(angle) + px_noise, R * np.sin(angle) + py_noise)
        gap = lambda r: radius + r + g["discomfort_dist"]  # noqa: E731
        if _far(p, [(s_, r) for s_, _, r in placed], gap) and \
                _far(p, [(q, r) for _, q, r in placed], gap):
            return p, (-p[0], -p[1]), radius, float(speed), nd
    raise ValueError("humans: no free place on the circle")


def _generate_pp(block: dict[str, Any], seed: int) -> dict[str, Any]:
    """CrowdNav++'s test case ``seed``: CrowdSimVarNum.reset in the test phase seeds the
    legacy global generator with 1000 (the test offset) + case + 425 (its --seed), draws the
    robot's start and goal U(-6, 6) each until 8 m apart, the number of humans (randint,
    range 0: always 20), then each human in order (``_pp_human``)."""
    g = {**DEFAULTS, **PP_DEFAULTS, **block}
    rs = legacy_rng(int(g["case_offset"]) + int(seed))
    a = float(g["arena_size"])
    while True:
        px, py, gx, gy = rs.uniform(-a, a, 4)
        if np.linalg.norm([px - gx, py - gy]) >= PP_ROBOT_TRAVEL:
            break
    n = int(g["humans"])
    n = int(rs.randint(low=n, high=n + 1))
    placed = [((px, py), (gx, gy), float(g["robot_radius"]))]
    drawn = []
    for _ in range(n):
        start, goal, radius, speed, nd = _pp_human(rs, g, placed)
        placed.append((start, goal, radius))
        drawn.append((start, goal, radius, speed, nd))
    # every human's ORCA shares one config object: all use the last neighbour distance drawn
    nds = [d[4] for d in drawn if d[4] is not None]
    orca = {"neighbor_dist": float(nds[-1]) if nds else 10.0, "max_neighbors": max(1, n - 1),
            "time_horizon": 5.0, "time_horizon_obst": 5.0, "safety_space": 0.15,
            "pref_velocity": "unit"}
    humans = []
    for i, (start, goal, radius, speed, _) in enumerate(drawn):
        beh = {"type": g["behavior"], "goal": [float(goal[0]), float(goal[1])],
               "preferred_speed": speed, "sees": g["sees"]}
        if g["new_goal"] or g["goal_change"]:
            beh["new_goal"] = "crowdnav_pp"
        if g["goal_change"]:
            beh["goal_change"] = {"every": 5.0, "chance": 0.5}
        if g["behavior"] == "orca":
            beh.update(orca)
        humans.append({"id": f"human_{i}", "radius": float(radius),
                       "position": [float(start[0]), float(start[1])], "behavior": beh})
    agent = {"id": "robot", "start": [float(px), float(py)], "goal": [float(gx), float(gy)],
             "radius": float(g["robot_radius"]), "max_speed": float(g["robot_speed"]),
             "goal_tolerance": float(g["robot_radius"])}
    if g["sensor_range"] is not None:
        agent["sensing"] = {"range": float(g["sensor_range"])}
    agent.update(block.get("robot", {}))
    # its robot acts on the state at t, where a human's velocity is that of its last step
    return {"agents": [agent], "obstacles": humans, "observed_velocity": "last_step"}


_LEGACY = threading.local()


def legacy_rng(seed: int) -> np.random.RandomState:
    """What ``np.random.seed(seed)`` makes of numpy's legacy generator (CrowdNav seeds it
    so), as one generator per thread reseeded in place: the same draws as
    ``RandomState(seed)``, without the OS entropy a new one draws first (a few hundred
    microseconds, paid per episode by a batch of envs)."""
    rs = getattr(_LEGACY, "rs", None)
    if rs is None:
        rs = _LEGACY.rs = np.random.RandomState()
    rs.seed(seed)
    return rs


def generate(block: dict[str, Any], seed: int) -> dict[str, list[dict[str, Any]]]:
    """The robot (an agent) and the humans (pedestrian obstacles) of case ``seed``."""
    if block.get("protocol") == "crowdnav_pp":
        return _generate_pp(block, seed)
    g = {**DEFAULTS, **block}
    rs = legacy_rng(int(g["case_offset"]) + int(seed))  # CrowdNav's np.random.seed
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
