"""From a parsed document to a frozen World: defaults filled, generators expanded, every
field converted, then checked (``checks``)."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path
from typing import Any

from apfcc2d.behaviors import goal_list
from apfcc2d.behaviors.tasks import endless, final_point, task_problem
from apfcc2d.planners import get_planner
from apfcc2d.world import generate, samplers
from apfcc2d.world.checks import check_semantics, with_substeps
from apfcc2d.world.errors import WorldError, parse
from apfcc2d.world.limits import MAX_BODIES, MAX_WORLD_BYTES
from apfcc2d.world.outlines import check_shape, map_polygons, static_geometry
from apfcc2d.world.routes import visibility_route
from apfcc2d.world.schema import check_schema, schema_problems
from apfcc2d.world.spec import AgentSpec, ObstacleSpec, PlannerSpec, RenderSpec, World, vec

DEFAULT_PLANNER = "apfcc"


def planner_spec(block: dict[str, Any] | None, base: PlannerSpec | None,
                 path: str) -> PlannerSpec:
    """A planner block on top of ``base`` (the world's, for an agent's own block)."""
    block = dict(block or {})
    ptype = block.pop("type", None) or (base.type if base else DEFAULT_PLANNER)
    info = get_planner(ptype)
    params = {k: p.default for k, p in info.params.items()}
    given = frozenset()
    if base is not None and base.type == ptype:
        params.update(base.params)
        given = base.given
    for k, v in block.items():
        if k not in info.params:  # reached only for planners registered after the schema
            raise WorldError(f"{path}.{k}: unknown parameter of planner '{ptype}'")
        params[k] = v
    return PlannerSpec(ptype, params, given | frozenset(block))


def _moved_keys(a: dict[str, Any], n: int) -> dict[str, Any]:
    """An agent with the kinematics block's old ``max_acceleration`` moved onto it (one
    key for one limit)."""
    kin = a.get("kinematics")
    if not kin or "max_acceleration" not in kin:
        return a
    if a.get("max_acceleration") is not None:
        raise WorldError(f"agents[{n}].max_acceleration: given twice (also as "
                         "kinematics.max_acceleration, its old spelling); give it once")
    kin = {k: v for k, v in kin.items() if k != "max_acceleration"}
    return {**a, "kinematics": kin, "max_acceleration": a["kinematics"]["max_acceleration"]}


def _agent(a: dict[str, Any], n: int, world_planner: PlannerSpec) -> AgentSpec:
    a = _moved_keys(a, n)
    task = a.get("task")
    if task is not None:
        _check_task(task, f"agents[{n}].task")
        for key in ("waypoints", "route"):
            if a.get(key) is not None:
                raise WorldError(f"agents[{n}].task: give either task or {key}, not both")
        if "goal" not in a:
            a = {**a, "goal": list(final_point(task, a["start"]))}
    elif "goal" not in a:
        raise WorldError(f"agents[{n}]: missing required key 'goal'")
    merged = {**AgentSpec.defaults(), **a}
    planner = (planner_spec(a["planner"], world_planner, f"agents[{n}].planner")
               if "planner" in a else world_planner)
    return AgentSpec(**AgentSpec.convert(merged), planner=planner)


def _obstacle(o: dict[str, Any], n: int) -> ObstacleSpec:
    merged = {**ObstacleSpec.defaults(), **o}
    wps = o.get("waypoints")
    path = f"obstacles[{n}]"
    shape = merged["shape"]
    check_shape(o, shape, path)
    if shape != "circle":
        if merged["radius"] is None:
            merged["radius"] = 0.0 if shape == "polygon" else 0.05
        if "position" not in o and wps is None:
            o = {**o, "position": [0.0, 0.0]}
    if wps is not None and "velocity" in o:
        raise WorldError(f"{path}.velocity: give either velocity or waypoints, not both")
    if merged["bounce"] and wps is not None:
        raise WorldError(f"{path}.bounce: bounce goes with velocity, not waypoints")
    if "position" not in o and wps is None:
        raise WorldError(f"{path}: missing required key 'position' (or 'waypoints')")
    if "behavior" in o:
        _check_behavior(o, path)
    pos = o["position"] if "position" in o else wps[0]
    return ObstacleSpec(**ObstacleSpec.convert(merged), position=vec(pos))


def _check_task(task: dict[str, Any], path: str) -> None:
    """What the schema cannot say about a task block."""
    problem = task_problem(task)
    if problem:
        raise WorldError(f"{path}.{problem}")


def _check_behavior(o: dict[str, Any], path: str) -> None:
    """A pedestrian walks by its behaviour alone, toward at least one goal (or by its
    task, instead of goals)."""
    for key in ("velocity", "waypoints", "bounce"):
        if key in o:
            raise WorldError(f"{path}.{key}: give either behavior or {key}, not both")
    b = o["behavior"]
    if b.get("task") is not None:
        _check_task(b["task"], f"{path}.behavior.task")
        for key in ("goal", "goals", "new_goal", "goal_change", "route"):
            if b.get(key) is not None:
                raise WorldError(f"{path}.behavior.task: give either task or {key}, not both")
        if b.get("loop"):
            raise WorldError(f"{path}.behavior.loop: a task says loop itself (task.loop)")
        return
    if b.get("goal") is None and not b.get("goals"):
        raise WorldError(f"{path}.behavior: needs a goal (or goals, or a task)")


def _check_count(doc: dict[str, Any]) -> None:
    """Too many bodies listed is refused before the schema walks every one of them."""
    listed = [len(doc.get(k)) for k in ("agents", "obstacles") if isinstance(doc.get(k), list)]
    if sum(listed) > MAX_BODIES:
        raise WorldError(f"agents: more than {MAX_BODIES} bodies in all")


def build(doc: dict[str, Any], source: str = "") -> World:
    """A validated document to a World, with every default filled in and every generator
    expanded (from the world's seed)."""
    _check_count(doc)
    doc, drawn = samplers.draw(doc)
    check_schema(doc)
    try:
        expanded = generate.expand(doc)
    except generate.GeneratorError as e:
        raise WorldError(str(e)) from None
    if expanded != doc:  # what the generators made is checked too (nothing new: no need)
        check_schema(expanded)
    doc = expanded
    if not doc.get("agents"):
        raise WorldError("agents: needs at least 1 agent (given or generated)")
    notes = [f"sampled: {d}" for d in drawn]
    if doc.get("map"):
        base = Path(source).resolve().parent if source else Path.cwd()
        polys = map_polygons(doc["map"], base)
        doc = {**doc, "map": None, "obstacles": list(doc.get("obstacles", [])) + [
            {"id": f"map_{k}", "shape": "polygon", "vertices": v} for k, v in enumerate(polys)]}
    world_planner = planner_spec(doc.get("planner"), None, "planner")
    render = RenderSpec(**RenderSpec.convert({**RenderSpec.defaults(),
                                              **doc.get("render", {})}))
    world = World(
        **World.convert({**World.defaults(), **doc}),
        planner=world_planner,
        agents=tuple(_agent(a, n, world_planner) for n, a in enumerate(doc["agents"])),
        obstacles=tuple(_obstacle(o, n) for n, o in enumerate(doc.get("obstacles", []))),
        render=render, expect=dict(doc.get("expect", {})), substeps=1, source=source,
        notes=tuple(notes),
    )
    check_semantics(world)
    _check_endless(world)
    world = with_routes(world)
    return with_substeps(world, doc.get("substeps"))


def _check_endless(w: World) -> None:
    """``reach_goal`` cannot hold for an agent whose task never ends."""
    if not w.expect.get("reach_goal"):
        return
    for n, a in enumerate(w.agents):
        if endless(a.task):
            raise WorldError(f"expect.reach_goal: agents[{n}] ('{a.id}') has a task that never "
                             "ends (a loop, a direction, or random without count): expect "
                             "min_legs instead")


def _route_of(w: World, n: int, a: AgentSpec, geoms: list) -> tuple:
    """The points an agent steers through, its goal last."""
    if a.route == "visibility":
        if a.waypoints is not None:
            raise WorldError(f"agents[{n}].route: give either route or waypoints, not both")
        route = visibility_route(a.start, a.goal, geoms, w.bounds, a.radius, a.clearance)
        if route is None:
            raise WorldError(f"agents[{n}].route: no route from start to goal with clearance "
                             f"{a.clearance:g}")
        return tuple(route)
    if a.waypoints is None:
        return ()
    pts = list(a.waypoints)
    if pts[-1] != a.goal:
        pts.append(a.goal)
    return tuple(pts)


def with_routes(w: World) -> World:
    """Each agent's ``path``: its waypoints then its goal, or its visibility route; each
    pedestrian with ``route: visibility``: its goals through the route's corners."""
    walkers = [n for n, o in enumerate(w.obstacles)
               if o.behavior is not None and o.behavior.get("route") == "visibility"]
    if not walkers and not any(a.route or a.waypoints for a in w.agents):
        return w
    geoms = static_geometry(w)
    agents = tuple(dataclasses.replace(a, path=_route_of(w, n, a, geoms))
                   for n, a in enumerate(w.agents))
    obstacles = list(w.obstacles)
    for n in walkers:
        obstacles[n] = _walker_route(w, n, obstacles[n], geoms)
    return dataclasses.replace(w, agents=agents, obstacles=tuple(obstacles))


def _walker_route(w: World, n: int, o: ObstacleSpec, geoms: list) -> ObstacleSpec:
    """A pedestrian's goals replaced by the visibility route through them; the route is
    then off, so the run folder's world.json re-runs the same."""
    b = o.behavior
    if b["loop"]:
        raise WorldError(f"obstacles[{n}].behavior.route: a visibility route does not loop; "
                         "list the goals of the round trip instead")
    goals = goal_list(b)
    points: list[tuple[float, float]] = []
    for k, (start, goal) in enumerate(zip([tuple(o.position), *goals], goals, strict=False)):
        route = visibility_route(start, goal, geoms, w.bounds, o.radius, float(b["clearance"]))
        if route is None:
            raise WorldError(f"obstacles[{n}].behavior.route: no route to goal {k + 1} with "
                             f"clearance {float(b['clearance']):g}")
        points += [tuple(map(float, q)) for q in route]
    walk = {**b, "goal": None, "goals": [list(q) for q in points], "route": None}
    return dataclasses.replace(o, behavior=walk)

def _read_text(p: Path) -> str:
    """A world file's text (WorldError: too large, unreadable, not UTF-8)."""
    try:
        with open(p, "rb") as f:  # at most the limit, whatever the file (/dev/zero)
            raw = f.read(MAX_WORLD_BYTES + 1)
    except OSError as e:
        raise WorldError(f"(file): cannot read: {e.strerror or e}") from None
    if len(raw) > MAX_WORLD_BYTES:
        raise WorldError(f"(file): larger than {MAX_WORLD_BYTES // 2**20} MB; not a world file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise WorldError("(top level): not a UTF-8 text file") from None


def load(path: str | Path, values: dict[str, Any] | None = None) -> World:
    """Read and validate a world file, with ``values`` set in it first (``set_values``)."""
    p = Path(path)
    doc = parse(_read_text(p))
    return build(set_values(doc, values) if values else doc, source=str(p))


def set_values(doc: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A copy of the document with each dotted key set (``dt``, ``render.fps``,
    ``planner.mu``: the world's planner block, and every agent's own block too, so that
    the value reaches every agent the key names); a part of a key that is not an object
    is a WorldError naming the key."""
    doc = json.loads(json.dumps(doc))
    for key, v in values.items():
        parts = key.split(".")
        nodes = [doc]
        if parts[0] == "planner":
            doc.setdefault("planner", {})
            nodes += [a for a in doc.get("agents", []) if isinstance(a.get("planner"), dict)]
        for node in nodes:
            for part in parts[:-1]:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise WorldError(f"{key}: {part} is not an object in the world")
            node[parts[-1]] = v
    return doc


def problems(path: str | Path) -> tuple[World | None, list[str]]:
    """A world file checked for every problem at once (``apfcc2d validate``): the world
    and no line, or None and one line per schema error (or the one line that stopped
    reading or building it)."""
    p = Path(path)
    try:
        doc = parse(_read_text(p))
        _check_count(doc)
        doc = samplers.draw(doc)[0]
        found = schema_problems(doc)
        if found:
            return None, found
        return build(doc, source=str(p)), []
    except WorldError as e:
        return None, [str(e)]


def _swap_planners(w: World, swap) -> World:
    agents = tuple(dataclasses.replace(a, planner=swap(a.planner)) for a in w.agents)
    return dataclasses.replace(w, agents=agents, planner=swap(w.planner))


def with_planner(w: World, ptype: str) -> World:
    """The same world with every agent planned by ``ptype``: parameters the world set that
    the new planner also has are kept, the others are the new planner's defaults (so that
    ``--planner apf`` on an apfcc world is APF at its own defaults, not at apfcc's)."""
    info = get_planner(ptype)

    def swap(spec: PlannerSpec) -> PlannerSpec:
        params = {k: p.default for k, p in info.params.items()}
        kept = {k: v for k, v in spec.params.items() if k in info.params and k in spec.given}
        params.update(kept)
        return PlannerSpec(ptype, params, frozenset(kept))

    return _swap_planners(w, swap)


def with_params(w: World, **params: Any) -> World:
    """The same world with these planner parameters set for every agent whose planner has
    them (e.g. ``repulsion="center"``)."""

    def swap(spec: PlannerSpec) -> PlannerSpec:
        known = get_planner(spec.type).params
        new = {k: v for k, v in params.items() if k in known}
        return PlannerSpec(spec.type, {**spec.params, **new}, spec.given | frozenset(new))

    return _swap_planners(w, swap)


def _planner_block(p: PlannerSpec) -> dict[str, Any]:
    return {"type": p.type, **p.params}


def _agent_doc(a: AgentSpec) -> dict[str, Any]:
    """An agent's block: asdict's, its planner as ``_planner_block``. asdict runs on a copy
    without the planner: it would deep-copy every parameter one by one (most of a
    Circle-250 world.json's 0.06 s CPU) for a value replaced at once."""
    bare = copy.copy(a)
    object.__setattr__(bare, "planner", None)  # the copy's own field (a is frozen)
    d = {**dataclasses.asdict(bare), "planner": _planner_block(a.planner)}
    del d["path"]  # derived (from waypoints or route)
    for key in ("waypoints", "route", "task"):
        if d[key] is None:
            del d[key]
    return d


def _obstacle_doc(o: ObstacleSpec) -> dict[str, Any]:
    d = dataclasses.asdict(o)
    for key in ("vertices", "points"):
        if d[key] is None:
            del d[key]
    if d["shape"] == "polygon" and d["radius"] == 0.0:
        del d["radius"]  # not rounded (a radius must be > 0)
    return d


def document(w: World) -> dict[str, Any]:
    """The world as a document that builds the same World again (``build(document(w))``
    equals ``w`` but for ``source``): generators expanded, every default written out, the
    planners as run (after ``with_planner`` and ``--set``). A run folder's ``world.json``."""
    doc: dict[str, Any] = {}
    for f in World.file_fields():
        v = getattr(w, f.name)
        if f.name == "bounds":
            v = None if v is None else {"min": list(v[0]), "max": list(v[1])}
        elif f.name == "planner":
            v = _planner_block(v)
        elif f.name == "agents":
            v = [_agent_doc(a) for a in v]
        elif f.name == "obstacles":
            v = [_obstacle_doc(o) for o in v]
        elif f.name == "render":
            v = dataclasses.asdict(v)
        elif f.name == "substeps" and any(n.startswith("substeps:") for n in w.notes):
            v = None  # chosen automatically: let the builder choose (and note) it again
        doc[f.name] = v
    for o in doc["obstacles"]:
        if o["behavior"] is not None:  # a pedestrian walks by its behaviour alone
            for key in ("velocity", "waypoints", "bounce"):
                del o[key]
            continue
        del o["behavior"]
        if o["waypoints"] is not None:
            del o["velocity"]  # velocity goes with no waypoints
        else:
            del o["waypoints"]
    return json.loads(json.dumps(doc))  # tuples to lists
