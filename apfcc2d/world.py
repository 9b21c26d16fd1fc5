"""World files: the JSON Schema, the defaults (all in one place), loading and validation.

A refused file raises ``WorldError`` whose text is one line, ``field.path: problem``. The
CLI prints it with the file name and exits 2.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np

from . import generate
from .planners import get_planner, planner_names


class WorldError(ValueError):
    """A world file that cannot be run; the message names the field and the problem."""


# Every default of the format, in one place.
DEFAULTS: dict[str, Any] = {
    "description": "",
    "dt": 0.05,
    "duration": 60.0,
    "seed": 0,
    "bounds": None,
    "control": "velocity",
    "drag": 1.0,
    "substeps": None,
    "stop_when_arrived": True,
    "stuck_window": 10.0,
    "stuck_progress": 0.1,
    "planner": {"type": "apfcc"},
}
AGENT_DEFAULTS: dict[str, Any] = {
    "radius": 0.5,
    "mass": 1.0,
    "max_speed": 1.5,
    "max_force": 5.0,
    "goal_tolerance": 0.25,
}
OBSTACLE_DEFAULTS: dict[str, Any] = {
    "velocity": [0.0, 0.0],
    "speed": 1.0,
    "loop": False,
    "bounce": False,
}
RENDER_DEFAULTS: dict[str, Any] = {
    "width": 1280,
    "height": 720,
    "fps": 30,
    "speed": 1.0,
    "trails": True,
    "trail_seconds": 8.0,
    "show_cones": False,
    "show_forces": False,
}
EXPECT_KEYS = ("reach_goal", "collision_free", "max_time", "min_clearance")

LIMIT = 1e6  # |coordinates|, sizes, speeds, forces: beyond this a world is a typo
_NUM = {"type": "number", "minimum": -LIMIT, "maximum": LIMIT}
_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": LIMIT}
_NONNEG = {"type": "number", "minimum": 0, "maximum": LIMIT}
_VEC = {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2}
MAX_STEPS = 10**8
MAX_BODIES = 100_000
TRAIL_BUDGET = 32_000_000  # trail samples x agents held for the video (16 bytes each)
_ID = {"type": "string", "minLength": 1}


def _planner_schema() -> dict[str, Any]:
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


def schema() -> dict[str, Any]:
    """The JSON Schema of the world format (built from the planner registry)."""
    planner = _planner_schema()
    agent = {
        "type": "object",
        "required": ["id", "start", "goal"],
        "additionalProperties": False,
        "properties": {
            "id": _ID,
            "start": _VEC,
            "goal": _VEC,
            "radius": _POS,
            "mass": _POS,
            "max_speed": _POS,
            "max_force": _POS,
            "goal_tolerance": _POS,
            "planner": planner,
        },
    }
    obstacle = {
        "type": "object",
        "required": ["id", "radius"],
        "additionalProperties": False,
        "properties": {
            "id": _ID,
            "radius": _POS,
            "position": _VEC,
            "velocity": _VEC,
            "waypoints": {"type": "array", "items": _VEC, "minItems": 2},
            "speed": _POS,
            "loop": {"type": "boolean"},
            "bounce": {"type": "boolean"},
        },
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "apfcc2d world",
        "type": "object",
        "required": ["name"],
        "additionalProperties": False,
        "properties": {
            "name": {"type": "string", "pattern": r"^(?!\.+$)[A-Za-z0-9_.-]{1,100}$"},
            "description": {"type": "string"},
            "dt": _POS,
            "duration": _POS,
            "seed": {"type": "integer", "minimum": 0},
            "bounds": {
                "type": ["object", "null"],
                "required": ["min", "max"],
                "additionalProperties": False,
                "properties": {"min": _VEC, "max": _VEC},
            },
            "control": {"enum": ["velocity", "force"]},
            "drag": _NONNEG,
            "substeps": {"type": ["integer", "null"], "minimum": 1, "maximum": 64},
            "stop_when_arrived": {"type": "boolean"},
            "stuck_window": _POS,
            "stuck_progress": _POS,
            "planner": planner,
            "agents": {"type": "array", "items": agent},
            "generate": generate.schema(),
            "obstacles": {"type": "array", "items": obstacle},
            "render": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "width": {"type": "integer", "minimum": 16, "maximum": 7680},
                    "height": {"type": "integer", "minimum": 16, "maximum": 4320},
                    "fps": {"type": "integer", "minimum": 1, "maximum": 240},
                    "speed": {"type": "number", "minimum": 0.01, "maximum": 1000},
                    "trails": {"type": "boolean"},
                    "trail_seconds": {"type": "number", "exclusiveMinimum": 0,
                                      "maximum": 3600},
                    "show_cones": {"type": "boolean"},
                    "show_forces": {"type": "boolean"},
                },
            },
            "expect": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "reach_goal": {"type": "boolean"},
                    "collision_free": {"type": "boolean"},
                    "max_time": _POS,
                    "min_clearance": _NUM,
                },
            },
        },
    }


@dataclass(frozen=True)
class PlannerSpec:
    type: str
    params: dict[str, Any]

    @property
    def key(self) -> str:
        """Agents with equal keys are planned by one vectorised call."""
        return json.dumps([self.type, self.params], sort_keys=True)


@dataclass(frozen=True)
class AgentSpec:
    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    radius: float
    mass: float
    max_speed: float
    max_force: float
    goal_tolerance: float
    planner: PlannerSpec


@dataclass(frozen=True)
class ObstacleSpec:
    id: str
    radius: float
    position: tuple[float, float]
    velocity: tuple[float, float]
    waypoints: tuple[tuple[float, float], ...] | None
    speed: float
    loop: bool
    bounce: bool

    @property
    def moves(self) -> bool:
        return self.waypoints is not None or self.velocity != (0.0, 0.0)


@dataclass(frozen=True)
class RenderSpec:
    width: int
    height: int
    fps: int
    speed: float
    trails: bool
    trail_seconds: float
    show_cones: bool
    show_forces: bool


@dataclass(frozen=True)
class World:
    name: str
    description: str
    dt: float
    duration: float
    seed: int
    bounds: tuple[tuple[float, float], tuple[float, float]] | None
    control: str
    drag: float
    substeps: int
    stop_when_arrived: bool
    stuck_window: float
    stuck_progress: float
    agents: tuple[AgentSpec, ...]
    obstacles: tuple[ObstacleSpec, ...]
    render: RenderSpec
    expect: dict[str, Any]
    notes: tuple[str, ...] = field(default=())
    source: str = ""

    @property
    def steps(self) -> int:
        return int(math.ceil(self.duration / self.dt - 1e-9))


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def _describe(err: jsonschema.ValidationError) -> str:
    v, kw, inst = err.validator_value, err.validator, err.instance
    if kw == "additionalProperties":
        allowed = list(err.schema.get("properties", {}))
        extra = [k for k in inst if k not in allowed]
        k = extra[0] if extra else "?"
        close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return f"unknown key '{k}'{hint}"
    if kw == "required":
        missing = [k for k in v if k not in inst]
        return f"missing required key '{missing[0]}'"
    if kw == "exclusiveMinimum":
        return f"must be > {v:g}"
    if kw == "minimum":
        return f"must be >= {v:g}"
    if kw == "maximum":
        return f"must be <= {v:g}"
    if kw in ("enum", "const"):
        choices = v if kw == "enum" else [v]
        return "must be one of " + ", ".join(json.dumps(c) for c in choices)
    if kw == "type":
        types = v if isinstance(v, list) else [v]
        names = {"number": "a number", "integer": "an integer", "string": "a string",
                 "boolean": "true or false", "object": "an object", "array": "a list",
                 "null": "null"}
        return "must be " + " or ".join(names.get(t, t) for t in types)
    if kw in ("minItems", "maxItems") and err.schema.get("minItems") == err.schema.get("maxItems"):
        return f"must be a list of {err.schema['minItems']} numbers"
    if kw == "minItems":
        return f"needs at least {v} item{'s' if v != 1 else ''}"
    if kw == "minLength":
        return "must not be empty"
    if kw == "pattern":
        return "may hold only letters, digits, '_', '.', '-' (1 to 100, not only dots)"
    return err.message


def _nonfinite(node: Any, path: list) -> str | None:
    """Path of the first NaN or infinity in a parsed document (JSON itself has neither)."""
    if isinstance(node, float) and not math.isfinite(node):
        return f"{_path(path)}: must be a finite number, not {node}"
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for k, v in items:
        found = _nonfinite(v, [*path, k])
        if found:
            return found
    return None


def parse(text: str) -> dict[str, Any]:
    """JSON text to a dict, or a WorldError that says where the syntax broke."""
    if not text.strip():
        raise WorldError("(top level): the file is empty")
    if "\x00" in text:
        raise WorldError("(top level): not a text file")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise WorldError(f"line {e.lineno} column {e.colno}: invalid JSON: {e.msg}") from None
    except RecursionError:
        raise WorldError("(top level): nested too deeply") from None
    if not isinstance(doc, dict):
        raise WorldError("(top level): must be an object")
    bad = _nonfinite(doc, [])
    if bad:
        raise WorldError(bad)
    return doc


def _check_schema(doc: dict[str, Any]) -> None:
    validator = jsonschema.Draft202012Validator(schema())
    errors = list(validator.iter_errors(doc))
    if not errors:
        return
    # anyOf (a generator block or a list of them): report what is wrong inside the branch
    # that matches the shape given, not "is not valid under any of the given schemas".
    def leaves(e: jsonschema.ValidationError):
        if not e.context:
            yield e
        for c in e.context:
            yield from leaves(c)

    errors = [leaf for e in errors for leaf in leaves(e)]
    # Deepest first, then in document order: the most specific problem is the one to show.
    def depth_first(e: jsonschema.ValidationError):
        # deepest first, then document order; an unknown key (likely a typo) before the
        # missing key it was meant to be
        return (-len(e.absolute_path), [str(p) for p in e.absolute_path],
                e.validator != "additionalProperties")

    err = sorted(errors, key=depth_first)[0]
    raise WorldError(f"{_path(err.absolute_path)}: {_describe(err)}")


def _planner(block: dict[str, Any] | None, base: PlannerSpec | None, path: str) -> PlannerSpec:
    block = dict(block or {})
    ptype = block.pop("type", None) or (base.type if base else DEFAULTS["planner"]["type"])
    info = get_planner(ptype)
    params = {k: p.default for k, p in info.params.items()}
    if base is not None and base.type == ptype:
        params.update(base.params)
    for k, v in block.items():
        if k not in info.params:  # reached only for planners registered after the schema
            raise WorldError(f"{path}.{k}: unknown parameter of planner '{ptype}'")
        params[k] = v
    return PlannerSpec(ptype, params)


def _vec(v) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def build(doc: dict[str, Any], source: str = "") -> World:
    """A validated document to a World, with every default filled in and every generator
    expanded (from the world's seed)."""
    _check_schema(doc)
    try:
        doc = generate.expand(doc)
    except generate.GeneratorError as e:
        raise WorldError(str(e)) from None
    _check_schema(doc)
    if not doc.get("agents"):
        raise WorldError("agents: needs at least 1 agent (given or generated)")
    g = {**DEFAULTS, **doc}
    world_planner = _planner(doc.get("planner"), None, "planner")
    agents = []
    for n, a in enumerate(doc["agents"]):
        a = {**AGENT_DEFAULTS, **a}
        planner = (
            _planner(a["planner"], world_planner, f"agents[{n}].planner")
            if "planner" in a
            else world_planner
        )
        agents.append(
            AgentSpec(
                str(a["id"]), _vec(a["start"]), _vec(a["goal"]), float(a["radius"]),
                float(a["mass"]), float(a["max_speed"]), float(a["max_force"]),
                float(a["goal_tolerance"]), planner,
            )
        )
    obstacles = []
    for n, o in enumerate(doc.get("obstacles", [])):
        o = {**OBSTACLE_DEFAULTS, **o}
        wps = o.get("waypoints")
        path = f"obstacles[{n}]"
        if wps is not None and "velocity" in doc["obstacles"][n]:
            raise WorldError(f"{path}.velocity: give either velocity or waypoints, not both")
        if o["bounce"] and wps is not None:
            raise WorldError(f"{path}.bounce: bounce goes with velocity, not waypoints")
        if "position" not in o and wps is None:
            raise WorldError(f"{path}: missing required key 'position' (or 'waypoints')")
        pos = o["position"] if "position" in o else wps[0]
        obstacles.append(
            ObstacleSpec(
                str(o["id"]), float(o["radius"]), _vec(pos), _vec(o["velocity"]),
                tuple(_vec(w) for w in wps) if wps is not None else None,
                float(o["speed"]), bool(o["loop"]), bool(o["bounce"]),
            )
        )
    b = g["bounds"]
    bounds = (_vec(b["min"]), _vec(b["max"])) if b else None
    r = {**RENDER_DEFAULTS, **doc.get("render", {})}
    for k in ("width", "height", "fps"):  # JSON Schema counts 320.0 as an integer
        r[k] = int(r[k])
    render = RenderSpec(**{k: r[k] for k in RENDER_DEFAULTS})
    world = World(
        name=g["name"], description=g["description"], dt=float(g["dt"]),
        duration=float(g["duration"]), seed=int(g["seed"]), bounds=bounds,
        control=g["control"], drag=float(g["drag"]), substeps=1,
        stop_when_arrived=bool(g["stop_when_arrived"]), stuck_window=float(g["stuck_window"]),
        stuck_progress=float(g["stuck_progress"]), agents=tuple(agents),
        obstacles=tuple(obstacles), render=render, expect=dict(doc.get("expect", {})),
        source=source,
    )
    _check_semantics(world)
    return _with_substeps(world, g["substeps"])


def _check_sizes(w: World) -> None:
    """Worlds that validate but could never run: too many steps, bodies or trail samples."""
    if w.duration / w.dt > MAX_STEPS:
        raise WorldError(f"duration: {w.duration:g} s at dt {w.dt:g} is more than {MAX_STEPS} "
                         "steps")
    if len(w.agents) + len(w.obstacles) > MAX_BODIES:
        raise WorldError(f"agents: more than {MAX_BODIES} bodies in all")
    for n, a in enumerate(w.agents):
        if a.radius < 1e-3:
            raise WorldError(f"agents[{n}].radius: must be >= 0.001")
        if a.mass < 1e-6:
            raise WorldError(f"agents[{n}].mass: must be >= 1e-06")
    for n, o in enumerate(w.obstacles):
        if o.radius < 1e-3:
            raise WorldError(f"obstacles[{n}].radius: must be >= 0.001")
    r = w.render
    samples = (r.trail_seconds * r.fps / r.speed) * len(w.agents)
    if r.trails and samples > TRAIL_BUDGET:
        raise WorldError("render.trail_seconds: trails this long for this many agents need "
                         "too much memory; shorten them, raise render.speed, or set "
                         "render.trails false")


def _check_semantics(w: World) -> None:
    """What a schema cannot say: ids, geometry at t = 0, bounds."""
    _check_sizes(w)
    seen: dict[str, str] = {}
    for kind, items in (("agents", w.agents), ("obstacles", w.obstacles)):
        for n, it in enumerate(items):
            if it.id in seen:
                raise WorldError(f"{kind}[{n}].id: duplicate id '{it.id}' (also {seen[it.id]})")
            seen[it.id] = f"{kind}[{n}]"
    if w.bounds is not None:
        (x0, y0), (x1, y1) = w.bounds
        if not (x0 < x1 and y0 < y1):
            raise WorldError("bounds: min must be below max in both x and y")

        def outside(p, r):
            return not (x0 + r <= p[0] <= x1 - r and y0 + r <= p[1] <= y1 - r)

        for n, a in enumerate(w.agents):
            for key in ("start", "goal"):
                if outside(getattr(a, key), a.radius):
                    raise WorldError(f"agents[{n}].{key}: the agent does not fit inside bounds")
        for n, o in enumerate(w.obstacles):
            pts = o.waypoints or (o.position,)
            if any(outside(p, o.radius) for p in pts):
                raise WorldError(f"obstacles[{n}]: does not fit inside bounds")
    elif any(o.bounce for o in w.obstacles):
        n = next(n for n, o in enumerate(w.obstacles) if o.bounce)
        raise WorldError(f"obstacles[{n}].bounce: needs the world's bounds to bounce off")
    for n, o in enumerate(w.obstacles):
        if o.waypoints and any(
            math.dist(a, b) == 0 for a, b in zip(o.waypoints, o.waypoints[1:], strict=False)
        ):
            raise WorldError(f"obstacles[{n}].waypoints: two consecutive waypoints are equal")
    _check_overlaps(w)


def _check_overlaps(w: World) -> None:
    """Agents overlapping each other or an obstacle at t = 0, goals inside static obstacles
    (k-d trees, so that a world of 100k bodies is checked in a moment)."""
    from scipy.spatial import cKDTree

    starts = np.array([a.start for a in w.agents], float)
    goals = np.array([a.goal for a in w.agents], float)
    ra = np.array([a.radius for a in w.agents], float)
    pairs = cKDTree(starts).query_pairs(2 * float(ra.max()), output_type="ndarray")
    if len(pairs):
        d = np.hypot(*(starts[pairs[:, 0]] - starts[pairs[:, 1]]).T)
        bad = pairs[d < ra[pairs[:, 0]] + ra[pairs[:, 1]]]
        if len(bad):
            n, m = sorted(bad[np.lexsort((bad[:, 0], bad[:, 1]))][0])
            raise WorldError(f"agents[{m}].start: overlaps agents[{n}] ('{w.agents[n].id}') "
                             "at t = 0")
    if not w.obstacles:
        return
    op = np.array([o.position for o in w.obstacles], float)
    ro = np.array([o.radius for o in w.obstacles], float)
    static = np.array([not o.moves for o in w.obstacles], bool)
    tree = cKDTree(op)
    reach = float(ra.max() + ro.max())
    for label, pts, only_static in (("start", starts, False), ("goal", goals, True)):
        near = tree.query_ball_point(pts, reach)
        for n, js in enumerate(near):  # candidates only: a handful per agent
            for m in sorted(js):
                if only_static and not static[m]:
                    continue
                if math.dist(pts[n], op[m]) < ra[n] + ro[m]:
                    o = w.obstacles[m]
                    if label == "start":
                        raise WorldError(f"agents[{n}].start: overlaps obstacles[{m}] "
                                         f"('{o.id}') at t = 0")
                    raise WorldError(f"agents[{n}].goal: inside static obstacles[{m}] "
                                     f"('{o.id}'), unreachable")


def _with_substeps(w: World, asked: int | None) -> World:
    """Guard against tunnelling: no body may move more than half the thinnest pair's
    radius sum within one physics step. Substep automatically, and say so."""
    speeds = [a.max_speed for a in w.agents] + [
        max(o.speed if o.waypoints else 0.0, math.hypot(*o.velocity)) for o in w.obstacles
    ]
    radii = sorted([a.radius for a in w.agents] + [o.radius for o in w.obstacles])
    thinnest = radii[0] + (radii[1] if len(radii) > 1 else radii[0])
    # Two bodies closing head-on: their relative step is the sum of the two fastest.
    top = sorted(speeds, reverse=True)
    closing = top[0] + (top[1] if len(top) > 1 else 0.0)
    ratio = closing * w.dt / (0.5 * thinnest)
    if not math.isfinite(ratio) or ratio > 64:
        raise WorldError(
            f"dt: {w.dt:g} is too long for these speeds and radii (more than 64 substeps "
            "would be needed); make it shorter")
    need = max(1, math.ceil(ratio))
    notes = list(w.notes)
    if asked is None:
        n = need
        if n > 1:
            notes.append(f"substeps: {n} physics steps per dt, so no body can pass through another")
    else:
        n = int(asked)
        if n < need:
            raise WorldError(
                f"substeps: {n} lets bodies pass through each other in one step "
                f"(closing speed {closing:g} * dt {w.dt:g}); use >= {need} or leave it out"
            )
    if n > 64:
        raise WorldError(
            f"dt: {w.dt:g} is too long for these speeds and radii ({n} substeps); make it shorter"
        )
    return World(**{**w.__dict__, "substeps": n, "notes": tuple(notes)})


def load(path: str | Path) -> World:
    """Read and validate a world file."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise WorldError(f"(file): cannot read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise WorldError("(top level): not a UTF-8 text file") from None
    return build(parse(text), source=str(p))


def with_planner(w: World, ptype: str) -> World:
    """The same world with every agent planned by ``ptype``; parameters the new planner
    also has are kept, the others fall back to its defaults."""
    info = get_planner(ptype)

    def swap(spec: PlannerSpec) -> PlannerSpec:
        params = {k: p.default for k, p in info.params.items()}
        params.update({k: v for k, v in spec.params.items() if k in info.params})
        return PlannerSpec(ptype, params)

    agents = tuple(AgentSpec(**{**a.__dict__, "planner": swap(a.planner)}) for a in w.agents)
    return World(**{**w.__dict__, "agents": agents})


def with_params(w: World, **params: Any) -> World:
    """The same world with these planner parameters set for every agent whose planner has
    them (e.g. ``repulsion="center"``)."""

    def swap(spec: PlannerSpec) -> PlannerSpec:
        known = get_planner(spec.type).params
        return PlannerSpec(spec.type, {**spec.params,
                                       **{k: v for k, v in params.items() if k in known}})

    agents = tuple(AgentSpec(**{**a.__dict__, "planner": swap(a.planner)}) for a in w.agents)
    return World(**{**w.__dict__, "agents": agents})
