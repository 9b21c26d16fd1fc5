"""World generators: a world file's ``generate`` blocks, expanded at load time.

Each block adds agents or obstacles to the document from the world's seed, so the same
file always expands to the same world. Pure data in, data out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apfcc2d.world import crowdnav, navground_scenarios, social_scenarios
from apfcc2d.world.crowdnav import SCHEMA
from apfcc2d.world.limits import MAX_BODIES, MAX_CROWD, MAX_GENERATED

_NUM = {"type": "number", "minimum": -1e6, "maximum": 1e6}
_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}
_NONNEG = {"type": "number", "minimum": 0, "maximum": 1e6}
_RANGE = {"type": "array", "items": _POS, "minItems": 2, "maxItems": 2}
_VEC = {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2}
_COUNT = {"type": "integer", "minimum": 1, "maximum": 100000}
_AGENT_TEMPLATE = {
    "type": "object",
    "additionalProperties": False,
    "properties": {k: _POS for k in ("radius", "mass", "max_speed", "max_force",
                                     "goal_tolerance")},
    "description": "fields given to every generated agent",
}

GENERATORS: dict[str, dict[str, Any]] = {
    "circle": {
        "description": "n agents on a ring, each swapping to the antipodal point",
        "required": ["n", "radius"],
        "properties": {"n": _COUNT, "radius": _POS, "center": _VEC, "jitter": _NONNEG,
                       "phase": _NUM, "agent": _AGENT_TEMPLATE,
                       "id_prefix": {"type": "string"}},
    },
    "streams": {
        "description": "k streams of agents from evenly spaced directions, all crossing the "
                       "centre to the opposite side",
        "required": ["streams", "per_stream"],
        "properties": {"streams": _COUNT, "per_stream": _COUNT, "distance": _POS,
                       "spacing": _POS, "lane_offset": _NUM, "center": _VEC, "phase": _NUM,
                       "agent": _AGENT_TEMPLATE, "id_prefix": {"type": "string"}},
    },
    "crowd": {
        "description": "n obstacles at random places with random headings, bouncing in the "
                       "bounds, kept clear of every agent's start and goal",
        "required": ["n"],
        "properties": {"n": _COUNT, "radius": _RANGE, "speed": _RANGE,
                       "region": {"type": "object", "required": ["min", "max"],
                                  "additionalProperties": False,
                                  "properties": {"min": _VEC, "max": _VEC}},
                       "clear": _NONNEG, "id_prefix": {"type": "string"}},
    },
    "wall": {
        "description": "a line of static obstacles from one point to another",
        "required": ["from", "to"],
        "properties": {"from": _VEC, "to": _VEC, "radius": _POS, "spacing": _POS,
                       "id_prefix": {"type": "string"}},
    },
    "rooms": {
        "description": "a grid of rooms walled by polylines, a door of width `door` in the "
                       "middle of every inner wall and of the outer walls on `open_sides`",
        "required": ["rows", "cols", "size"],
        "properties": {"rows": _COUNT, "cols": _COUNT, "size": _RANGE, "origin": _VEC,
                       "door": _POS, "thickness": _POS,
                       "open_sides": {"type": "array", "items": {
                           "enum": ["north", "south", "east", "west"]}},
                       "id_prefix": {"type": "string"}},
    },
    "shelves": {
        "description": "aisles of rectangular shelves (static polygons)",
        "required": ["rows", "cols", "size"],
        "properties": {"rows": _COUNT, "cols": _COUNT, "size": _RANGE, "origin": _VEC,
                       "aisle": _RANGE, "id_prefix": {"type": "string"}},
    },
    **navground_scenarios.schemas(),
}


def _crowdnav(g, rng, doc, n_gen):
    return crowdnav.generate(g, int(doc.get("seed", 0)))


def _social(g, rng, doc, n_gen):
    return social_scenarios.generate(g, int(doc.get("seed", 0)))


def schema() -> dict[str, Any]:
    GENERATORS.setdefault("crowdnav", SCHEMA)
    GENERATORS.setdefault("social", social_scenarios.SCHEMA)
    branches = []
    for name, g in GENERATORS.items():
        props = {"type": {"const": name}, **g["properties"]}
        branches.append({"if": {"properties": {"type": {"const": name}}},
                         "then": {"required": g["required"], "properties": props,
                                  "additionalProperties": False,
                                  "description": g["description"]}})
    block = {"type": "object", "required": ["type"],
             "properties": {"type": {"enum": list(GENERATORS)}}, "allOf": branches}
    return {"anyOf": [block, {"type": "array", "items": block}],
            "description": "a generator block, or a list of them, expanded at load time "
                           "from the world's seed"}


def _rot(v: np.ndarray, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _agent(aid: str, start, goal, template: dict[str, Any]) -> dict[str, Any]:
    return {"id": aid, "start": [float(start[0]), float(start[1])],
            "goal": [float(goal[0]), float(goal[1])], **template}


def _circle(g, rng, doc, n_gen):
    n, r = int(g["n"]), float(g["radius"])
    c = np.array(g.get("center", [0.0, 0.0]), float)
    jitter = float(g.get("jitter", 0.0))
    phase = float(g.get("phase", 0.0))
    pre = g.get("id_prefix", f"c{n_gen}_")
    out = []
    for i in range(n):
        a = phase + 2 * math.pi * i / n
        p = c + r * np.array([math.cos(a), math.sin(a)])
        start = p.copy()
        if jitter > 0:
            ang, rad = rng.uniform(0, 2 * math.pi), jitter * math.sqrt(rng.uniform())
            start = p + rad * np.array([math.cos(ang), math.sin(ang)])
        out.append(_agent(f"{pre}{i}", start, 2 * c - p, g.get("agent", {})))
    return "agents", out


def _streams(g, rng, doc, n_gen):
    k, m = int(g["streams"]), int(g["per_stream"])
    if k * m > MAX_GENERATED:
        raise ValueError(f"streams x per_stream: more than {MAX_GENERATED} agents")
    dist = float(g.get("distance", 10.0))
    gap = float(g.get("spacing", 2.0))
    lane = float(g.get("lane_offset", 0.0))
    c = np.array(g.get("center", [0.0, 0.0]), float)
    phase = float(g.get("phase", 0.0))
    pre = g.get("id_prefix", f"s{n_gen}_")
    out = []
    for s in range(k):
        a = phase + 2 * math.pi * s / k
        head = np.array([math.cos(a), math.sin(a)])  # direction of travel
        side = _rot(head, -math.pi / 2) * lane
        for j in range(m):
            back = dist + j * gap
            start = c - head * back + side
            goal = c + head * (dist + (m - 1 - j) * gap) + side
            out.append(_agent(f"{pre}{s}_{j}", start, goal, g.get("agent", {})))
    return "agents", out


def _crowd(g, rng, doc, n_gen):
    b = g.get("region") or doc.get("bounds")
    if not b:
        raise ValueError("a crowd needs 'region' or the world's bounds")
    lo, hi = np.array(b["min"], float), np.array(b["max"], float)
    r_lo, r_hi = g.get("radius", [0.4, 0.8])
    s_lo, s_hi = g.get("speed", [0.3, 0.8])
    if r_lo > r_hi or s_lo > s_hi:
        raise ValueError("radius and speed: give [low, high] with low <= high")
    if not (lo < hi).all():
        raise ValueError("region: min must be below max")
    clear = float(g.get("clear", 1.5))
    pre = g.get("id_prefix", f"g{n_gen}_")
    keep = [(np.array(a["start"], float), a.get("radius", 0.5) + clear)
            for a in doc.get("agents", [])]
    keep += [(np.array(a["goal"], float), a.get("radius", 0.5) + clear)
             for a in doc.get("agents", [])]
    keep += [(np.array(o.get("position", (o.get("waypoints") or [[1e18, 1e18]])[0]), float),
              o["radius"] + 0.2) for o in doc.get("obstacles", [])
             if o.get("shape", "circle") == "circle"]
    out = []
    for i in range(int(g["n"])):
        for _ in range(10000):
            r = rng.uniform(r_lo, r_hi)
            p = rng.uniform(lo + r, hi - r)
            if all(np.hypot(*(p - q)) > r + rr for q, rr in keep):
                break
        else:
            raise ValueError(f"no free place for crowd obstacle {i}: the region is too full")
        a = rng.uniform(0, 2 * math.pi)
        v = rng.uniform(s_lo, s_hi) * np.array([math.cos(a), math.sin(a)])
        keep.append((p, r + 0.2))
        out.append({"id": f"{pre}{i}", "position": [float(p[0]), float(p[1])],
                    "radius": float(r), "velocity": [float(v[0]), float(v[1])],
                    "bounce": True})
    return "obstacles", out


def _wall(g, rng, doc, n_gen):
    a, b = np.array(g["from"], float), np.array(g["to"], float)
    r = float(g.get("radius", 0.5))
    gap = float(g.get("spacing", 1.6 * r))
    length = float(np.hypot(*(b - a)))
    count = length / gap
    if not math.isfinite(count) or count >= MAX_GENERATED:
        raise ValueError(f"spacing: the wall would hold more than {MAX_GENERATED} obstacles")
    k = max(1, int(math.floor(count + 1e-9)) + 1)
    pre = g.get("id_prefix", f"w{n_gen}_")
    out = []
    for i in range(k):
        p = a + (b - a) * (i / (k - 1) if k > 1 else 0.0)
        out.append({"id": f"{pre}{i}", "position": [float(p[0]), float(p[1])], "radius": r})
    return "obstacles", out


def _wall_with_door(a, b, door: float | None, r: float) -> list[list[list[float]]]:
    """The polylines of one straight wall, with a clear opening of ``door`` in its middle
    (the round ends of the two pieces are ``door`` apart)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if door is None:
        return [[a.tolist(), b.tolist()]]
    length = float(np.hypot(*(b - a)))
    half = 0.5 * door + r
    if 2 * half >= length:
        raise ValueError("door: wider than the wall it is in")
    u = (b - a) / length
    mid = 0.5 * (a + b)
    return [[a.tolist(), (mid - half * u).tolist()], [(mid + half * u).tolist(), b.tolist()]]


def _rooms(g, rng, doc, n_gen):
    rows, cols = int(g["rows"]), int(g["cols"])
    w, h = (float(v) for v in g["size"])
    ox, oy = (float(v) for v in g.get("origin", [0.0, 0.0]))
    door = float(g.get("door", 2.4))
    r = 0.5 * float(g.get("thickness", 0.2))
    open_sides = set(g.get("open_sides", []))
    pre = g.get("id_prefix", f"r{n_gen}_")
    walls = []
    for k in range(rows + 1):  # horizontal walls
        side = "south" if k == 0 else "north" if k == rows else None
        for c in range(cols):
            y, x0 = oy + k * h, ox + c * w
            has = side is None or side in open_sides
            walls += _wall_with_door((x0, y), (x0 + w, y), door if has else None, r)
    for c in range(cols + 1):  # vertical walls
        side = "west" if c == 0 else "east" if c == cols else None
        for k in range(rows):
            x, y0 = ox + c * w, oy + k * h
            has = side is None or side in open_sides
            walls += _wall_with_door((x, y0), (x, y0 + h), door if has else None, r)
    return "obstacles", [{"id": f"{pre}{i}", "shape": "polyline", "points": pts, "radius": r}
                         for i, pts in enumerate(walls)]


def _shelves(g, rng, doc, n_gen):
    rows, cols = int(g["rows"]), int(g["cols"])
    w, h = (float(v) for v in g["size"])
    ax, ay = (float(v) for v in g.get("aisle", [2.5, 2.5]))
    ox, oy = (float(v) for v in g.get("origin", [0.0, 0.0]))
    pre = g.get("id_prefix", f"s{n_gen}_")
    out = []
    for k in range(rows):
        for c in range(cols):
            x, y = ox + c * (w + ax) + 0.5 * w, oy + k * (h + ay) + 0.5 * h
            out.append({"id": f"{pre}{k}_{c}", "shape": "polygon", "position": [x, y],
                        "vertices": [[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2],
                                     [-w / 2, h / 2]]})
    return "obstacles", out


_BUILD = {"circle": _circle, "streams": _streams, "crowd": _crowd, "wall": _wall,
          "crowdnav": _crowdnav, "rooms": _rooms, "shelves": _shelves, "social": _social,
          **navground_scenarios.BUILD}
_MAKES_AGENTS = ("circle", "streams", "crowdnav", "social", *navground_scenarios.BUILD)


def _count(g: dict[str, Any]) -> tuple[str, float]:
    """How many bodies a block will add, from its counts alone, and the fields saying so."""
    t = g["type"]
    if t in ("rooms", "shelves"):
        rows, cols = int(g["rows"]), int(g["cols"])
        walls = (rows + 1) * cols + (cols + 1) * rows
        return "rows x cols", float(rows * cols if t == "shelves" else 2 * walls)
    if t == "streams":
        return "streams x per_stream", float(g["streams"]) * float(g["per_stream"])
    if t == "wall":
        gap = float(g.get("spacing", 1.6 * float(g.get("radius", 0.5))))
        return "spacing", math.dist(g["from"], g["to"]) / gap + 1
    if t == "crowdnav":
        return "humans", float(g.get("humans", 5)) + 1
    if t == "social":
        return "interaction", 8.0  # a robot, at most 4 walls and 3 pedestrians
    return "n", float(g["n"])


def check_counts(doc: dict[str, Any], blocks: list[dict[str, Any]]) -> None:
    """Refuse blocks (and their sum with the listed bodies) too large to make, before any
    is made (GeneratorError naming the block and field)."""
    total = len(doc.get("agents") or []) + len(doc.get("obstacles") or [])
    for n, g in enumerate(blocks):
        what, count = _count(g)
        if not math.isfinite(count) or count > MAX_GENERATED:
            noun = "agents" if g["type"] in _MAKES_AGENTS else "obstacles"
            raise GeneratorError(f"generate[{n}]: {what}: more than {MAX_GENERATED} {noun}"
                                 if what != "spacing" else f"generate[{n}]: spacing: the "
                                 f"wall would hold more than {MAX_GENERATED} obstacles")
        if g["type"] == "crowd" and count > MAX_CROWD:
            raise GeneratorError(f"generate[{n}].n: a crowd of more than {MAX_CROWD} "
                                 "obstacles (each is placed clear of all before it)")
        total += count
        if total > MAX_BODIES:
            raise GeneratorError(f"generate[{n}]: more than {MAX_BODIES} bodies in all")


def expand(doc: dict[str, Any]) -> dict[str, Any]:
    """The document with every generator block expanded (and the blocks removed)."""
    blocks = doc.get("generate")
    if isinstance(blocks, dict):
        blocks = [blocks]
    if not blocks:
        return {k: v for k, v in doc.items() if k != "generate"}
    check_counts(doc, blocks)
    out = {k: v for k, v in doc.items() if k != "generate"}
    out["agents"] = list(doc.get("agents", []))
    out["obstacles"] = list(doc.get("obstacles", []))
    rng = np.random.default_rng(int(doc.get("seed", 0)))
    # agents first, whatever the order of the blocks: a crowd keeps clear of every agent
    order = sorted(range(len(blocks)), key=lambda n: blocks[n]["type"] not in _MAKES_AGENTS)
    for n in order:
        g = blocks[n]
        try:
            made = _BUILD[g["type"]](g, rng, out, n)
        except ValueError as e:
            raise GeneratorError(f"generate[{n}]: {e}") from None
        for key, items in (made.items() if isinstance(made, dict) else [made]):
            if key in ("agents", "obstacles"):
                out[key].extend(items)
            elif key not in doc:  # a world key (bounds, periodic) the file does not set
                out[key] = items
    return out


class GeneratorError(ValueError):
    pass
