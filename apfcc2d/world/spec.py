"""The world format, declared once: every field's default, JSON Schema, meaning and type.

Each dataclass below *is* the declaration of one block of the file. The JSON Schema
(``schema.py``), the defaults a file may leave out, the conversion from JSON values, and the
table in ``docs/world-format.md`` are all read off these fields, so adding a field to the
format is one ``spec(...)`` line here plus the code that uses it.

>>> AgentSpec.defaults()["radius"]
0.5
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

from apfcc2d.behaviors import behavior_schema, with_defaults
from apfcc2d.behaviors.tasks import task_schema
from apfcc2d.planners import get_planner, planner_names
from apfcc2d.world import robot

LIMIT = 1e6  # |coordinates|, sizes, speeds, forces: beyond this a world is a typo
NUM = {"type": "number", "minimum": -LIMIT, "maximum": LIMIT}
POS = {"type": "number", "exclusiveMinimum": 0, "maximum": LIMIT}
NONNEG = {"type": "number", "minimum": 0, "maximum": LIMIT}
VEC = {"type": "array", "items": NUM, "minItems": 2, "maxItems": 2}
ID = {"type": "string", "minLength": 1, "maxLength": 200,
      "pattern": "^[^,\"'\\\\\\x00-\\x1f\\x7f-\\x9f\\ud800-\\udfff]+$",
      "x-pattern-text": "may not hold commas, quotes, backslashes or control characters "
                        "(it is written to CSV files and printed)"}
FLAG = {"type": "boolean"}
_REQUIRED = object()


def _opt_float(x: Any) -> float | None:
    return None if x is None else float(x)


def vec(v) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


SHAPES = ("circle", "polygon", "polyline")
MAP_SCHEMA = {
    "type": ["object", "null"], "required": ["image", "resolution"],
    "additionalProperties": False,
    "properties": {
        "image": {"type": "string", "minLength": 1,
                  "description": "a PNG (or any image OpenCV reads), relative to the world file"},
        "resolution": dict(POS, description="metres per pixel"),
        "origin": dict(VEC, description="world position of the image's lower-left corner"),
        "threshold": {"type": "number", "minimum": 0, "maximum": 1,
                      "description": "grey level (0 black, 1 white) below which a pixel is "
                                     "occupied (default 0.5)"},
    },
}


def _points(w):
    return None if w is None else tuple(vec(p) for p in w)


def spec(default: Any = _REQUIRED, schema: dict[str, Any] | Callable[[], dict] | None = None,
         doc: str = "", convert: Callable[[Any], Any] | None = None,
         from_file: bool = True, default_doc: str = "") -> Any:
    """One field of the format. ``convert`` turns the JSON value into the field's value
    (None: the builder fills it itself); ``from_file`` False marks derived fields;
    ``default_doc`` says in words what an optional field the builder fills defaults to."""
    md = {"schema": schema, "doc": doc, "convert": convert, "from_file": from_file,
          "default_doc": default_doc}
    if default is _REQUIRED:
        return field(metadata=md)
    return field(default=default, metadata=md)


class Block:
    """What every declared block can say about itself."""

    REQUIRED: ClassVar[tuple[str, ...]] = ()
    #: the docs' "required" cell of keys required only sometimes
    NEED_TEXT: ClassVar[dict[str, str]] = {}

    @classmethod
    def file_fields(cls) -> list[dataclasses.Field]:
        return [f for f in dataclasses.fields(cls) if f.metadata.get("from_file")]

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """The value of every optional field a file may leave out, as JSON would give it."""
        return {f.name: _as_json(f.default) for f in cls.file_fields()
                if f.default is not dataclasses.MISSING and f.metadata["convert"] is not None}

    @classmethod
    def object_schema(cls, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        props = {}
        for f in cls.file_fields():
            s = f.metadata["schema"]
            s = s() if callable(s) else s
            props[f.name] = dict(s, description=f.metadata["doc"]) if f.metadata["doc"] else s
        props.update(extra or {})
        return {"type": "object", "required": list(cls.REQUIRED),
                "additionalProperties": False, "properties": props}

    @classmethod
    def convert(cls, merged: dict[str, Any]) -> dict[str, Any]:
        """Keyword arguments for the fields that convert themselves."""
        return {f.name: f.metadata["convert"](merged[f.name]) for f in cls.file_fields()
                if f.metadata["convert"] is not None and f.name in merged}


def _as_json(v: Any) -> Any:
    return json.loads(json.dumps(v))


def _default_text(block: type[Block], f: dataclasses.Field) -> str:
    """What a file that leaves the key out gets: required keys have none."""
    if f.name in block.REQUIRED:
        return "-"
    if f.metadata.get("default_doc"):
        return f.metadata["default_doc"]
    if f.default is dataclasses.MISSING or f.metadata["convert"] is None:
        return "see below"
    return f"`{json.dumps(_as_json(f.default))}`"


def markdown_table(block: type[Block]) -> str:
    """The docs table of one block: key, required, default, meaning (read off the
    declarations)."""
    rows = ["| key | required | default | meaning |", "|---|---|---|---|"]
    for f in block.file_fields():
        need = "yes" if f.name in block.REQUIRED else "no"
        if f.name in block.NEED_TEXT:
            need = block.NEED_TEXT[f.name]
        rows.append(f"| `{f.name}` | {need} | {_default_text(block, f)} | "
                    f"{f.metadata['doc']} |")
    return "\n".join(rows)


@dataclass(frozen=True)
class PlannerSpec:
    type: str
    params: dict[str, Any]
    #: the parameters the world set (the rest are defaults): what a planner swap keeps
    given: frozenset[str] = field(default=frozenset(), compare=False)

    @property
    def key(self) -> str:
        """Agents with equal keys are planned by one vectorised call."""
        return json.dumps([self.type, self.params], sort_keys=True)


@dataclass(frozen=True, kw_only=True)
class AgentSpec(Block):
    REQUIRED = ("id", "start", "goal")
    NEED_TEXT = {"goal": "yes, unless `task`"}
    id: str = spec(schema=ID, doc="unique among agents and obstacles", convert=str)
    start: tuple[float, float] = spec(schema=VEC, doc="start position [x, y] (m)", convert=vec)
    goal: tuple[float, float] = spec(schema=VEC, doc="goal position [x, y] (m)", convert=vec)
    radius: float = spec(0.5, POS, "body radius (m)", float)
    mass: float = spec(1.0, POS, "mass (kg), used under force control and in E", float)
    max_speed: float = spec(1.5, POS, "speed limit (m/s)", float)
    max_force: float = spec(5.0, POS, "force limit under force control (N)", float)
    goal_tolerance: float = spec(0.25, POS, "within this distance of its goal an agent has "
                                 "arrived (m)", float)
    planner: PlannerSpec = spec(schema=lambda: planner_schema(),
                                doc="overrides the world's planner block for this agent",
                                default_doc="the world's `planner`")
    max_acceleration: float | None = spec(
        None, {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": LIMIT},
        "acceleration limit (m/s^2), every control mode: a holonomic agent's |dv/dt|, a "
        "steered robot's forward |ds/dt| (null: unlimited for a holonomic agent, "
        f"{robot.STEERED_ACCELERATION:g} for a steered one, as before). The kinematics "
        "block's `max_acceleration` is its old spelling, moved here at load",
        _opt_float)
    max_angular_acceleration: float | None = spec(
        None, {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": LIMIT},
        "a steered robot's turn-rate change limit |d omega/dt| (rad/s^2; null: unlimited); "
        "a holonomic agent has no heading of its own to turn", _opt_float)
    heading: float | None = spec(None, {"type": ["number", "null"], "minimum": -LIMIT,
                                        "maximum": LIMIT},
                                 "initial heading (rad; null: facing the goal)", _opt_float)
    kinematics: dict[str, Any] | None = spec(
        None, lambda: robot.kinematics_schema(), "how the robot moves: `{\"type\": "
        "\"holonomic\" | \"unicycle\" | \"diff_drive\" | \"bicycle\", ...}` (null: "
        "holonomic)", lambda b: robot.kinematics_block(b))
    sensing: dict[str, Any] | None = spec(
        None, lambda: robot.sensing_schema(), "overrides keys of the world's sensing block "
        "for this agent", lambda b: robot.sensing_block(b))
    waypoints: tuple[tuple[float, float], ...] | None = spec(
        None, {"type": ["array", "null"], "items": VEC, "minItems": 1},
        "a route to follow on the way to the goal (the goal is its last point); a route moves "
        "on to its next point once that is in sight (for targets reached one by one: `task`)",
        _points)
    route: str | None = spec(None, {"enum": [None, "visibility"]},
                             "`visibility`: the shortest route through the static geometry, "
                             "found at load time (instead of waypoints)", lambda r: r)
    clearance: float = spec(0.2, NONNEG, "gap kept from static geometry by a `visibility` "
                            "route, beyond the agent's radius (m)", float)
    task: dict[str, Any] | None = spec(
        None, task_schema, "what the agent goes for, instead of its goal: `{\"type\": "
        "\"waypoints\" | \"random\" | \"direction\", ...}` (see Tasks; with a task `goal` may be "
        "left out)", lambda t: None if t is None else dict(t))
    path: tuple[tuple[float, float], ...] = spec((), from_file=False)  # the route, goal last

    @classmethod
    def object_schema(cls, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """``goal`` is required unless a ``task`` says where the agent goes."""
        s = super().object_schema(extra)
        s["required"] = [k for k in s["required"] if k != "goal"]
        s["if"] = {"not": {"required": ["task"]}}
        s["then"] = {"required": ["goal"]}
        return s


@dataclass(frozen=True, kw_only=True)
class ObstacleSpec(Block):
    REQUIRED = ("id",)
    id: str = spec(schema=ID, doc="unique among agents and obstacles", convert=str)
    shape: str = spec("circle", {"enum": list(SHAPES)}, "`circle`, `polygon` (`vertices`) or "
                      "`polyline` (`points`)", str)
    radius: float | None = spec(
        None, {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": LIMIT},
        "circle: body radius (m, required); polyline: half its thickness (default 0.05); "
        "polygon: rounding of its edges (default 0)", lambda r: None if r is None else float(r))
    vertices: tuple[tuple[float, float], ...] | None = spec(
        None, {"type": ["array", "null"], "items": VEC, "minItems": 3},
        "polygon: its corners relative to `position`, a simple polygon (convex or not)",
        _points)
    points: tuple[tuple[float, float], ...] | None = spec(
        None, {"type": ["array", "null"], "items": VEC, "minItems": 2},
        "polyline: its points relative to `position`", _points)
    angle: float = spec(0.0, NUM, "initial rotation about `position` (rad)", float)
    angular_velocity: float = spec(0.0, NUM, "constant turning rate about `position` (rad/s)",
                                   float)
    position: tuple[float, float] = spec(
        schema=VEC, doc="start position [x, y] (m); a circle without waypoints must give it",
        default_doc="the first waypoint; `[0, 0]` for a polygon or polyline")
    velocity: tuple[float, float] = spec((0.0, 0.0), VEC, "constant velocity (m/s); zero: "
                                         "static", vec)
    waypoints: tuple[tuple[float, float], ...] | None = spec(
        None, {"type": "array", "items": VEC, "minItems": 2},
        "a route followed at `speed` (instead of velocity)",
        lambda w: None if w is None else tuple(vec(p) for p in w))
    speed: float = spec(1.0, POS, "speed along the waypoints (m/s)", float)
    loop: bool = spec(False, FLAG, "after the last waypoint, go back to the first", bool)
    bounce: bool = spec(False, FLAG, "reflect the velocity off the world's bounds", bool)
    behavior: dict[str, Any] | None = spec(
        None, behavior_schema, "a reactive pedestrian instead of a scripted motion: "
        "`{\"type\": \"orca\" | \"social_force\", \"goal\": [x, y], ...}`",
        lambda b: None if b is None else with_defaults(b))
    color: str | None = spec(None, {"type": ["string", "null"], "pattern": "^#[0-9a-fA-F]{6}$",
                                    "x-pattern-text": "must be a colour like #ff8800"},
                             "fill colour in the video, #rrggbb (null: grey if it stands, reddish "
                             "brown if it moves)", lambda c: c)

    @property
    def moves(self) -> bool:
        return (self.waypoints is not None or self.velocity != (0.0, 0.0)
                or self.behavior is not None or self.angular_velocity != 0.0)

    @property
    def outline(self) -> tuple[tuple[float, float], ...]:
        """A polygon's vertices or a polyline's points (relative to position); () for a
        circle."""
        return self.vertices or self.points or ()


@dataclass(frozen=True, kw_only=True)
class RenderSpec(Block):
    width: int = spec(1280, {"type": "integer", "minimum": 16, "maximum": 7680},
                      "video width (pixels; rounded up to even)", int)
    height: int = spec(720, {"type": "integer", "minimum": 16, "maximum": 4320},
                       "video height (pixels; rounded up to even)", int)
    fps: int = spec(30, {"type": "integer", "minimum": 1, "maximum": 240},
                    "video frames per second", int)
    speed: float = spec(1.0, {"type": "number", "minimum": 0.01, "maximum": 1000},
                        "simulated seconds per video second", float)
    trails: bool = spec(True, FLAG, "draw fading trails behind agents", bool)
    trail_seconds: float = spec(8.0, {"type": "number", "exclusiveMinimum": 0, "maximum": 3600},
                                "trail length (simulated s)", float)
    show_cones: bool = spec(False, FLAG, "draw each agent's active collision cones", bool)
    show_forces: bool = spec(False, FLAG, "draw each agent's planner command", bool)
    show_sensing: bool = spec(False, FLAG, "draw each agent's field of view and the bodies it "
                              "perceives", bool)


EXPECT_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "reach_goal": {"type": "boolean", "description": "every agent arrives"},
        "collision_free": {"type": "boolean", "description": "no contact at all"},
        "max_time": dict(POS, description="the last agent arrives by then (s)"),
        "min_legs": {"type": "integer", "minimum": 0, "maximum": 1000000,
                     "description": "every agent with a `waypoints` or `random` task reached "
                                    "at least this many targets (legs)"},
        "min_clearance": dict(NUM, description="the smallest surface gap is at least this"),
    },
}
BOUNDS_SCHEMA = {"type": ["object", "null"], "required": ["min", "max"],
                 "additionalProperties": False, "properties": {"min": VEC, "max": VEC}}
NAME_SCHEMA = {"type": "string", "pattern": r"^(?!\.+$)[A-Za-z0-9_.-]{1,100}$",
               "x-pattern-text": "may hold only letters, digits, '_', '.', '-' (1 to 100, "
                                 "not only dots)"}


def _bounds(b) -> tuple[tuple[float, float], tuple[float, float]] | None:
    return (vec(b["min"]), vec(b["max"])) if b else None


PERIODIC_SCHEMA = {
    "type": ["object", "null"], "additionalProperties": False, "minProperties": 1,
    "properties": {
        "x": dict(VEC, description="[x0, x1]: leaving at x1 enters at x0 (m)"),
        "y": dict(VEC, description="[y0, y1]: leaving at y1 enters at y0 (m)"),
    },
}


def _periodic(p) -> dict[str, tuple[float, float]] | None:
    return None if p is None else {k: vec(v) for k, v in sorted(p.items())}


@dataclass(frozen=True, kw_only=True)
class World(Block):
    REQUIRED = ("name",)
    name: str = spec(schema=NAME_SCHEMA, doc="names the output folder", convert=str)
    description: str = spec("", {"type": "string"}, "one line shown in reports", str)
    dt: float = spec(0.05, POS, "planner period and physics step (s); smaller is safer but "
                     "slower", float)
    duration: float = spec(60.0, POS, "simulated time limit (s)", float)
    seed: int = spec(0, {"type": "integer", "minimum": 0}, "seeds every generator", int)
    bounds: tuple[tuple[float, float], tuple[float, float]] | None = spec(
        None, BOUNDS_SCHEMA, "walls around the world, {min: [x, y], max: [x, y]}", _bounds)
    periodic: dict[str, tuple[float, float]] | None = spec(
        None, PERIODIC_SCHEMA, "a torus: `{\"x\": [x0, x1], \"y\": [y0, y1]}` (either axis "
        "optional). Bodies leaving at one side enter at the other, and see, touch and avoid "
        "each other across the seam by the shortest way; a goal across it is reached the "
        "short way. On a periodic axis `bounds` must equal the interval and have no walls "
        "across it; obstacles must be circles, and there is no lidar (null: no seam)", _periodic)
    control: str = spec("velocity", {"enum": ["velocity", "force"]},
                        "the planner's output is a velocity, or a force on a body of the "
                        "agent's mass", str)
    drag: float = spec(1.0, NONNEG, "linear drag (1/s) under force control: damps the goal "
                       "spring", float)
    substeps: int | None = spec(None, {"type": ["integer", "null"], "minimum": 1, "maximum": 64},
                                "physics steps per dt (null: as many as tunnelling needs)",
                                default_doc="`null`")
    stop_when_arrived: bool = spec(True, FLAG, "end the run once every agent has arrived", bool)
    stuck_window: float = spec(10.0, POS, "an agent with no progress for this long is stuck (s)",
                               float)
    stuck_progress: float = spec(0.1, POS, "progress toward the goal that counts (m)", float)
    map: dict[str, Any] | None = spec(
        None, MAP_SCHEMA, "an occupancy image, `{image, resolution, origin}`: its dark pixels "
        "become static polygons at load time", lambda m: None if m is None else dict(m))
    planner: PlannerSpec | None = spec(None, lambda: planner_schema(),
                                       "the planner of every agent: `type` and its parameters",
                                       default_doc='`{"type": "apfcc"}` at its defaults')
    agents: tuple[AgentSpec, ...] = spec(
        (), lambda: {"type": "array", "items": AgentSpec.object_schema()}, "the robots")
    obstacles: tuple[ObstacleSpec, ...] = spec(
        (), lambda: {"type": "array", "items": ObstacleSpec.object_schema()},
        "bodies that move by a script, not a planner")
    render: RenderSpec = spec(RenderSpec(), lambda: RenderSpec.object_schema(), "the video")
    expect: dict[str, Any] = spec(None, EXPECT_SCHEMA, "what a run of this world must show "
                                  "(keys below)", default_doc="`{}`: nothing checked")
    sensing: dict[str, Any] | None = spec(
        None, lambda: robot.sensing_schema(), "what the agents perceive: `range`, `fov`, "
        "`occlusion`, `position_noise`, `velocity`, `latency` (null: everything, exactly)",
        lambda b: robot.sensing_block(b))
    lidar: dict[str, Any] | None = spec(
        None, lambda: robot.lidar_schema(), "a ray-cast range sensor on every agent, "
        "recorded to lidar.parquet: `beams`, `fov`, `range`, `noise` (null: none)",
        lambda b: robot.lidar_block(b))
    observed_velocity: str = spec(
        "this_step", {"enum": ["this_step", "last_step"]}, "the velocity of a moving obstacle "
        "that the agents' planners and sensors see: `this_step`, the one it moves with in the "
        "coming step (its script or behaviour decides before the agents plan); `last_step`, "
        "the one it moved with in the step before, as when every body acts at once on the "
        "state at t (CrowdNav++: there a human's velocity is that of its last step, and a "
        "robot at rest among humans who start walking is not held back by ORCA)", str)
    notes: tuple[str, ...] = spec((), from_file=False)
    source: str = spec("", from_file=False)

    @property
    def steps(self) -> int:

        return int(math.ceil(self.duration / self.dt - 1e-9))


def planner_schema() -> dict[str, Any]:
    """``planner`` blocks: ``type`` names a registered planner, its parameters sit beside it."""
    branches = []
    union: dict[str, Any] = {}
    for name in planner_names():
        info = get_planner(name)
        props = {"type": {"const": name}}
        props.update({k: dict(p.schema, description=p.doc) for k, p in info.params.items()})
        union.update({k: v for k, v in props.items() if k != "type"})
        branches.append(
            {
                "if": {"required": ["type"], "properties": {"type": {"const": name}}},
                "then": {"properties": props, "additionalProperties": False},
            }
        )
    # No type: the planner is inherited (an agent's block); its keys are checked against
    # that planner once it is known.
    branches.append({"if": {"not": {"required": ["type"]}},
                     "then": {"properties": union, "additionalProperties": False}})
    return {
        "type": "object",
        "properties": {"type": {"enum": planner_names()}},
        "allOf": branches,
        "description": "planner.type names a registered planner; its parameters sit beside it",
    }
