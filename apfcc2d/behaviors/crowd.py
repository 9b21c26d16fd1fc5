"""Obstacle behaviours: pedestrians that react, registered by name (as planners are).

A behaviour drives every obstacle whose ``behavior`` block names it, in one vectorised call
per step. It sees the bodies its ``sees`` setting allows: ``obstacles`` (other obstacles
only: CrowdNav's invisible-robot setting) or ``all`` (agents too). Like every moving
obstacle, a pedestrian is a kinematic body: it pushes what it walks into, and every touch is
a contact.

>>> sorted(behavior_names())
['orca', 'social_force']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from apfcc2d import plugins
from apfcc2d.behaviors.tasks import task_schema
from apfcc2d.planners.capsules import closest_points
from apfcc2d.planners.contract import Param


@dataclass(frozen=True)
class Walls:
    """The static geometry pedestrians see, as capsules (segment a-b grown by r): every
    standing wall, polygon edge and polyline piece, and the world's bounds (the same
    capsules the planners see). ``owners``: the body rows seen through these capsules
    instead of as discs."""

    a: np.ndarray  # (c, 2)
    b: np.ndarray  # (c, 2)
    r: np.ndarray  # (c,)
    owners: np.ndarray  # (s,) int

    @classmethod
    def none(cls) -> Walls:
        z = np.zeros((0, 2))
        return cls(z, z.copy(), np.zeros(0), np.zeros(0, np.intp))

    def __len__(self) -> int:
        return len(self.r)

    def gaps(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every (point, capsule) pair: point row, capsule, the unit vector from the
        capsule to the point, and the distance from the point to the capsule's surface."""
        k, c = len(q), len(self)
        i, w = np.repeat(np.arange(k), c), np.tile(np.arange(c), k)
        near, _, dist = closest_points(q[i], self.a[w], self.b[w])
        e = q[i] - near
        unit = e / np.maximum(dist, 1e-12)[:, None]
        return i, w, unit, dist - self.r[w]


@dataclass
class Crowd:
    """What a behaviour's controller gets each step (all arrays in body order)."""

    pos: np.ndarray  # (m, 2) every body
    vel: np.ndarray  # (m, 2)
    radius: np.ndarray  # (m,)
    n: int  # agents are bodies 0..n-1
    members: np.ndarray  # (k,) body indices of the pedestrians of this behaviour
    goal: np.ndarray  # (k, 2) each member's current goal
    dt: float
    walls: Walls = field(default_factory=Walls.none)  # the static geometry
    #: periodic worlds: rows after the m bodies are their images across the seam, and
    #: ``image_of`` (rows,) names each row's body; None: every row is its own body
    image_of: np.ndarray | None = None

    @property
    def owner(self) -> np.ndarray:
        """(rows,) the body each row of ``pos`` stands for (itself, or the imaged body)."""
        return np.arange(len(self.pos)) if self.image_of is None else self.image_of


#: a controller returns the members' velocities for this step, (k, 2)
Controller = Callable[[Crowd], np.ndarray]


@dataclass(frozen=True)
class BehaviorInfo:
    name: str
    params: Mapping[str, Param]
    doc: str
    #: make(params of each member, member body indices, radii) -> controller for one run
    make: Callable[[list[Mapping[str, Any]], np.ndarray, np.ndarray], Controller]
    #: the fastest a member with these params can move (for the substep policy)
    top_speed: Callable[[Mapping[str, Any]], float]
    #: parameters that must be equal for members to share one controller
    shared: tuple[str, ...] = ("sees",)


_REGISTRY: dict[str, BehaviorInfo] = {}

_PT = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
_NONNEG = {"type": "number", "minimum": 0, "maximum": 1e6}
_NEW_GOAL = {"type": ["object", "string", "null"], "allOf": [
    {"if": {"type": "string"}, "then": {"enum": ["crowdnav_pp"]}},
    {"if": {"type": "object"}, "then": {
        "additionalProperties": False, "minProperties": 1,
        "oneOf": [{"required": ["region"]}, {"required": ["circle"]}],
        "properties": {
            "region": {"type": "object", "required": ["min", "max"],
                       "additionalProperties": False, "properties": {"min": _PT, "max": _PT}},
            "circle": {"type": "object", "required": ["radius"], "additionalProperties": False,
                       "properties": {"center": _PT, "noise": _NONNEG,
                                      "radius": {"type": "number", "exclusiveMinimum": 0,
                                                 "maximum": 1e6}}},
            "clearance": _NONNEG}}}]}
#: CrowdNav++'s new goal on arrival (crowd_sim.py, update_human_goal): a point on its circle
#: (config.sim.circle_radius 6 sqrt 2) with noise (U - 0.5) x v_pref, clear of the robot and
#: every other human (start and goal) by both radii + discomfort_dist 0.25
CROWDNAV_PP_GOAL = {"circle": {"center": [0.0, 0.0], "radius": 6.0 * 2 ** 0.5, "noise": 1.0},
                    "clearance": 0.25}

COMMON: dict[str, Param] = {
    "goal": Param(None, {"type": ["array", "null"], "items": {"type": "number"},
                         "minItems": 2, "maxItems": 2},
                  "where the pedestrian walks (with `goals`: the first of them)"),
    "goals": Param(None, {"type": ["array", "null"], "minItems": 1,
                          "items": {"type": "array", "items": {"type": "number"},
                                    "minItems": 2, "maxItems": 2}},
                   "several goals in turn; with `loop` it starts over after the last"),
    "loop": Param(False, {"type": "boolean"}, "after the last goal, go back to the first"),
    "route": Param(None, {"enum": [None, "visibility"]},
                   "`visibility`: walk to each goal by the shortest route around the static "
                   "geometry (the robots' route), so a goal behind a wall is reached through "
                   "its door; null: straight at it"),
    "clearance": Param(0.2, {"type": "number", "minimum": 0, "maximum": 1e6},
                       "gap a `visibility` route keeps from the geometry (m)"),
    "preferred_speed": Param(1.0, {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6},
                             "walking speed (m/s); within this many metres of its goal a "
                             "pedestrian slows down as CrowdNav's do (speed = distance)"),
    "sees": Param("obstacles", {"enum": ["obstacles", "all"]},
                  "what it avoids: other obstacles only (the robot is invisible to it, as in "
                  "CrowdNav's default), or agents too"),
    "goal_tolerance": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                            "a goal counts as reached within this distance (null: the "
                            "pedestrian's radius, as CrowdNav)"),
    "new_goal": Param(None, _NEW_GOAL, "on reaching its last goal (without `loop`) the pedestrian "
                      "takes a new one, drawn from the run's seed: `{\"region\": {\"min\": "
                      "[x, y], \"max\": [x, y]}}` uniform in a box, `{\"circle\": "
                      "{\"center\": [x, y], \"radius\": r, \"noise\": s}}` at a uniform "
                      "angle on a circle plus a square noise of side s x preferred_speed, "
                      "each redrawn until it keeps radius + radius + `clearance` (m, default 0) "
                      "from every body and every goal of its group; `\"crowdnav_pp\"`: "
                      "CrowdNav++'s rule (update_human_goal: circle of radius 6 sqrt 2 about "
                      "the origin, noise 1, clearance 0.25); null: it stands"),
    "goal_change": Param(None, {"type": ["object", "null"], "required": ["every", "chance"],
                                "additionalProperties": False,
                                "properties": {"every": {"type": "number",
                                                         "exclusiveMinimum": 0,
                                                         "maximum": 1e6},
                                               "chance": {"type": "number", "minimum": 0,
                                                          "maximum": 1}}},
                         "`{\"every\": s, \"chance\": p}`: every s seconds, with chance "
                         "p, the pedestrian takes a new goal by its `new_goal` rule before "
                         "reaching the one it has (CrowdNav++'s random_goal_changing: every "
                         "5 s, chance 0.5); null: never"),
    "task": Param(None, task_schema(), "instead of goals: a task, as an agent's (`waypoints`, "
                  "`random` or `direction`; see Tasks), its tolerance by default "
                  "`goal_tolerance`"),
}


def register_behavior(name: str, params: Mapping[str, Param], doc: str, make,
                      top_speed=None, shared: tuple[str, ...] = ("sees",),
                      replace: bool = False) -> BehaviorInfo:
    """Make ``name`` usable as ``behavior.type``; a taken name is refused unless replaced.

    ``make(params, members, radii)`` returns the controller of one group of pedestrians
    whose ``shared`` parameters are equal; it is called once per run and group."""
    if name in _REGISTRY and not replace:
        raise ValueError(f"behavior {name!r} is already registered (pass replace=True to "
                         "replace it)")
    info = BehaviorInfo(name, {**COMMON, **params}, doc, make,
                        top_speed or (lambda p: float(p["preferred_speed"])), tuple(shared))
    _REGISTRY[name] = info
    return info


PLUGINS = "apfcc2d.behaviors"  # the entry-point group of other packages' behaviours


def _adopt(name: str, obj: Any) -> None:
    """A plugin that did not register itself: a ``BehaviorInfo``, or a ``make`` factory
    with ``params`` (and a docstring) as attributes."""
    if isinstance(obj, BehaviorInfo):
        _REGISTRY[name] = obj
        return
    if not callable(obj):
        raise TypeError(f"{obj!r} is neither a behaviour factory nor a BehaviorInfo")
    register_behavior(name, getattr(obj, "params", {}),
                      (obj.__doc__ or "").strip().split("\n")[0], obj)


def get_behavior(name: str) -> BehaviorInfo:
    """The behavior registered as ``name`` (built-in, registered in Python, or a plugin)."""
    return plugins.lookup(PLUGINS, _REGISTRY, _adopt, name, "behavior")


def behavior_names() -> list[str]:
    """Every registered behavior name, installed plugins included."""
    return plugins.names(PLUGINS, _REGISTRY, _adopt)


def behavior_schema() -> dict[str, Any]:
    """JSON Schema of a ``behavior`` block: a registered type and its parameters."""
    branches = []
    for name in behavior_names():
        props = {"type": {"const": name}}
        props.update({k: dict(p.schema, description=p.doc)
                      for k, p in get_behavior(name).params.items()})
        branches.append({"if": {"properties": {"type": {"const": name}}},
                         "then": {"properties": props, "additionalProperties": False}})
    return {"type": "object", "required": ["type"],
            "properties": {"type": {"enum": behavior_names()}}, "allOf": branches,
            "description": "a reactive pedestrian: `type` names a registered behaviour"}


def with_defaults(block: Mapping[str, Any]) -> dict[str, Any]:
    """A behavior block with every parameter of its type filled in."""
    info = get_behavior(block["type"])
    return {"type": info.name, **{k: p.default for k, p in info.params.items()},
            **{k: v for k, v in block.items() if k != "type"}}


def goal_list(p: Mapping[str, Any]) -> list[tuple[float, float]]:
    """The goals of a behavior block, in order (``goal`` first, then ``goals``)."""
    out = [tuple(map(float, p["goal"]))] if p.get("goal") is not None else []
    return out + [tuple(map(float, g)) for g in (p.get("goals") or [])]


def preferred_velocity(pos: np.ndarray, goal: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Toward the goal at ``speed``, and slower within ``speed`` metres of it (speed =
    distance): CrowdNav's humans' rule, so a pedestrian settles on its goal and stands."""
    to = goal - pos
    dist = np.hypot(to[:, 0], to[:, 1])
    scale = np.where(dist > speed, speed / np.maximum(dist, 1e-12), 1.0)
    return to * scale[:, None]
