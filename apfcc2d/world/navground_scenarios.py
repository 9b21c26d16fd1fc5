"""navground's scenarios as generators: ``antipodal``, ``cross``, ``corridor``, ``cross_torus``.

Each follows its navground source (navground_sim/src/scenarios/*.cpp) with the same
parameters and defaults: Antipodal puts the agents evenly on a circle (optionally shuffled,
with Gaussian position and orientation noise), each going to the antipode of its noise-free
place; Cross draws the starts uniformly in [-p, p]^2, p = side / 2 - target_margin, and
gives agent i a loop between target i % 4 of (t, 0), (-t, 0), (0, t), (0, -t) (t = side / 2)
and its opposite; Corridor draws them in [0, length] x [0, width] between two walls, the
corridor wrapping in x, every other agent going the other way (``bidirectional``);
CrossTorus draws them in [0, side]^2 on a torus, agent i heading at i x 90 degrees.
Cross, Corridor and CrossTorus then space the agents apart as navground's
``World::space_agents_apart`` does: up to 10 rounds in which every pair closer than both
radii + the margin is pushed apart, each by half the overlap + 1 mm, and every agent out of
the walls, the seam seen the short way (the margin is ``agent_margin``, plus the agents'
``safety_margin`` when ``add_safety_to_agent_margin``).

The draws come from the world's seed through numpy, not navground's std::mt19937, so the
same seed gives other positions than navground's, drawn by the same rules.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}
_NONNEG = {"type": "number", "minimum": 0, "maximum": 1e6}
_FLAG = {"type": "boolean"}
_COUNT = {"type": "integer", "minimum": 1, "maximum": 100000}
_AGENT = {"type": "object", "additionalProperties": False,
          "properties": {k: _POS for k in ("radius", "mass", "max_speed", "max_force")},
          "description": "fields given to every generated agent"}
_AGENT_DOC = ({}, "fields given to every generated agent: `radius`, `mass`, `max_speed`, "
              "`max_force`")
_PREFIX_DOC = ("a letter and the block's index, e.g. `a0_`", "the start of every generated id")
_COMMON = {"n": (_COUNT, None, "how many agents (navground: the group's `number`)"),
           "agent": (_AGENT, *_AGENT_DOC),
           "id_prefix": ({"type": "string"}, *_PREFIX_DOC)}
_SPACING = {
    "agent_margin": (_NONNEG, 0.1, "initial smallest gap between agents (m)"),
    "add_safety_to_agent_margin": (_FLAG, True, "add the agents' `safety_margin` to "
                                   "agent_margin"),
    "safety_margin": (_NONNEG, 0.0, "the agents' behaviour safety margin navground adds "
                      "(m; navground's default 0)"),
}

#: type: (description, {key: (schema, default (None: required; str: said in words), doc)})
SCENARIOS: dict[str, tuple[str, dict[str, tuple[dict, Any, str]]]] = {
    "antipodal": ("navground's Antipodal: n agents evenly on a circle, each going to the "
                  "antipode", {
        **_COMMON,
        "radius": (_POS, 1.0, "the circle's radius (m)"),
        "tolerance": (_POS, 0.1, "goal tolerance (m)"),
        "position_noise": (_NONNEG, 0.0, "sigma of the Gaussian noise on each start (m)"),
        "orientation_noise": (_NONNEG, 0.0, "sigma of the Gaussian noise on each heading "
                              "(rad)"),
        "shuffle": (_FLAG, False, "shuffle the agents before placing them")}),
    "cross": ("navground's Cross: n agents at random, each looping between one of four "
              "targets and its opposite", {
        **_COMMON,
        "side": (_POS, 2.0, "distance between opposite targets (m)"),
        "tolerance": (_POS, 0.25, "goal tolerance at each target (m)"),
        "target_margin": (_NONNEG, 0.5, "initial smallest distance between agents and "
                          "targets (m)"),
        **_SPACING}),
    "corridor": ("navground's Corridor: n agents at random in a corridor that wraps around "
                 "in x, half of them going each way", {
        **_COMMON,
        "width": (_POS, 1.0, "corridor width (m)"),
        "length": (_POS, 10.0, "corridor length, its period in x (m)"),
        "bidirectional": (_FLAG, True, "every other agent goes the other way"),
        **_SPACING}),
    "cross_torus": ("navground's CrossTorus: n agents at random on a torus, going in four "
                    "directions", {
        **_COMMON,
        "side": (_POS, 2.0, "the torus' side, its period in x and y (m)"),
        **_SPACING}),
}


def schemas() -> dict[str, dict[str, Any]]:
    """The generators' blocks as ``generate.GENERATORS`` holds them."""
    return {kind: {"description": desc,
                   "required": [k for k, (_, d, _) in keys.items() if d is None],
                   "properties": {k: s for k, (s, _, _) in keys.items()}}
            for kind, (desc, keys) in SCENARIOS.items()}


def param_docs() -> dict[str, dict[str, tuple[Any, str]]]:
    """Defaults and meanings as ``gen_docs.PARAMS`` holds them (a str default is said in
    words: the id prefix)."""
    return {kind: {k: (d, doc) for k, (_, d, doc) in keys.items()}
            for kind, (_, keys) in SCENARIOS.items()}


EXAMPLES = {"antipodal": {"type": "antipodal", "n": 8, "radius": 5, "position_noise": 0.05},
            "cross": {"type": "cross", "n": 8, "side": 10, "tolerance": 0.5},
            "corridor": {"type": "corridor", "n": 6, "length": 12, "width": 3},
            "cross_torus": {"type": "cross_torus", "n": 8, "side": 10}}


def _get(g: dict[str, Any], key: str) -> Any:
    """A block's value, or its declared default."""
    return g.get(key, SCENARIOS[g["type"]][1][key][1])


def space_apart(p: np.ndarray, radius: np.ndarray, margin: np.ndarray,
                walls_y: tuple[float, ...] = (), period: tuple | None = None,
                rounds: int = 10) -> np.ndarray:
    """navground's ``World::space_agents_apart`` (world.cpp): up to ``rounds`` Jacobi
    rounds; a pair closer than both radii + the first one's margin moves apart, each by half
    the overlap + 1e-3 along their line; an agent within radius + margin of a wall (a
    horizontal line y = c) moves out by its overlap + 1e-3; positions wrap on the periodic
    axes (``period``: (x or None, y or None) intervals), pairs seen the short way."""
    p = _wrap(p.copy(), period)
    n = len(p)
    upper = np.triu(np.ones((n, n), bool), 1)
    for _ in range(rounds):
        d = p[:, None, :] - p[None, :, :]
        if period is not None:
            for ax, iv in enumerate(period):
                if iv is not None:
                    L = iv[1] - iv[0]
                    d[..., ax] -= L * np.round(d[..., ax] / L)
        dist = np.hypot(d[..., 0], d[..., 1])
        pen = dist - radius[:, None] - radius[None, :] - margin[:, None]
        hit = upper & (pen <= 0)
        corr = np.zeros_like(p)
        if hit.any():
            i, j = np.nonzero(hit)
            c = (-pen[i, j] * 0.5 + 1e-3)[:, None] * d[i, j] / dist[i, j, None]
            np.add.at(corr, i, c)
            np.add.at(corr, j, -c)
        moved = bool(hit.any())
        for c_y in walls_y:
            gap = p[:, 1] - c_y
            over = np.abs(gap) - radius - margin
            out = over < 0
            corr[out, 1] += np.sign(gap[out]) * (-over[out] + 1e-3)
            moved |= bool(out.any())
        p = _wrap(p + corr, period)
        if not moved:
            break
    return p


def _wrap(p: np.ndarray, period: tuple | None) -> np.ndarray:
    if period is not None:
        for ax, iv in enumerate(period):
            if iv is not None:
                p[:, ax] = iv[0] + np.mod(p[:, ax] - iv[0], iv[1] - iv[0])
    return p


def _template(g: dict[str, Any]) -> tuple[dict[str, Any], int, float, np.ndarray]:
    n = int(g["n"])
    agent = dict(g.get("agent", {}))
    r = float(agent.get("radius", 0.5))
    margin = float(_get(g, "agent_margin")) if "agent_margin" in SCENARIOS[g["type"]][1] \
        else 0.0
    if "add_safety_to_agent_margin" in SCENARIOS[g["type"]][1] and \
            _get(g, "add_safety_to_agent_margin"):
        margin += float(_get(g, "safety_margin"))
    return agent, n, r, np.full(n, margin)


def _xy(v) -> list[float]:
    return [float(v[0]), float(v[1])]


def antipodal(g, rng, doc, n_gen):
    agent, n, _, _ = _template(g)
    R, tol = float(_get(g, "radius")), float(_get(g, "tolerance"))
    pn, on = float(_get(g, "position_noise")), float(_get(g, "orientation_noise"))
    pre = g.get("id_prefix", f"a{n_gen}_")
    order = rng.permutation(n) if _get(g, "shuffle") else np.arange(n)
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for k, i in enumerate(order):  # the k-th place goes to agent i
        a = 2 * math.pi * k / n
        p = R * np.array([math.cos(a), math.sin(a)])
        start = p + (rng.normal(0.0, pn, 2) if pn else 0.0)
        heading = a + math.pi + (float(rng.normal(0.0, on)) if on else 0.0)
        out[i] = {"id": f"{pre}{i}", "start": _xy(start), "goal": _xy(-p),
                  "goal_tolerance": tol, "heading": heading, **agent}
    return "agents", out


def cross(g, rng, doc, n_gen):
    agent, n, r, margin = _template(g)
    side, tol = float(_get(g, "side")), float(_get(g, "tolerance"))
    t = 0.5 * side
    half = max(0.0, t - float(_get(g, "target_margin")))
    p = space_apart(rng.uniform(-half, half, (n, 2)), np.full(n, r), margin)
    targets = np.array([[t, 0.0], [-t, 0.0], [0.0, t], [0.0, -t]])
    pre = g.get("id_prefix", f"x{n_gen}_")
    out = []
    for i in range(n):
        tg = targets[i % 4]
        out.append({"id": f"{pre}{i}", "start": _xy(p[i]), "goal": _xy(tg),
                    "heading": math.atan2(tg[1] - p[i, 1], tg[0] - p[i, 0]),
                    "task": {"type": "waypoints", "points": [_xy(tg), _xy(-tg)],
                             "loop": True, "tolerance": tol}, **agent})
    return "agents", out


def _directions(pre: str, p: np.ndarray, angles: list[float], agent: dict) -> list[dict]:
    return [{"id": f"{pre}{i}", "start": _xy(p[i]), "heading": a,
             "task": {"type": "direction", "direction": [round(math.cos(a), 12),
                                                         round(math.sin(a), 12)]}, **agent}
            for i, a in enumerate(angles)]


def corridor(g, rng, doc, n_gen):
    agent, n, r, margin = _template(g)
    L, W = float(_get(g, "length")), float(_get(g, "width"))
    p0 = rng.uniform(0.0, 1.0, (n, 2)) * [L, W]  # x then y of each agent, as navground
    p = space_apart(p0, np.full(n, r), margin, walls_y=(0.0, W), period=((0.0, L), None))
    back = bool(_get(g, "bidirectional"))
    angles = [math.pi if back and i % 2 else 0.0 for i in range(n)]
    return {"agents": _directions(g.get("id_prefix", f"k{n_gen}_"), p, angles, agent),
            "bounds": {"min": [0.0, 0.0], "max": [L, W]}, "periodic": {"x": [0.0, L]}}


def cross_torus(g, rng, doc, n_gen):
    agent, n, r, margin = _template(g)
    s = float(_get(g, "side"))
    p = space_apart(rng.uniform(0.0, s, (n, 2)), np.full(n, r), margin,
                    period=((0.0, s), (0.0, s)))
    angles = [0.5 * math.pi * (i % 4) for i in range(n)]
    return {"agents": _directions(g.get("id_prefix", f"t{n_gen}_"), p, angles, agent),
            "bounds": {"min": [0.0, 0.0], "max": [s, s]},
            "periodic": {"x": [0.0, s], "y": [0.0, s]}}


BUILD = {"antipodal": antipodal, "cross": cross, "corridor": corridor,
         "cross_torus": cross_torus}
