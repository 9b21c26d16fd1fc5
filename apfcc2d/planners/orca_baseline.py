"""ORCA (RVO2) as a baseline planner, through the ``pyrvo`` bindings (extra ``[orca]``).

The planner runs inside apfcc2d's pymunk engine like any other: each step it hands every
body's position and velocity to an RVO2 simulator, lets ORCA choose new velocities, and
returns the agents' ones as velocity commands. Obstacles enter RVO2 as agents that keep
their own velocity (RVO2 has no moving obstacles), so ORCA assumes they share the effort of
avoiding: a weaker guarantee against non-reactive obstacles than against other agents.
Static polygons and polylines enter RVO2 as obstacles (segments); moving ones are not seen.
With ``walls`` the world's bounds enter as four segments (a periodic axis has no walls: the
two along it run far past the seam), so ORCA keeps agents off the walls as it keeps them off
each other; off by default, because RVO2's obstacle horizon makes an agent whose goal lies
near a wall crawl toward it (at most gap / time_horizon_obst).

pyrvo exchanges one agent per call, so this planner loops over bodies in Python every step;
that cost is pyrvo's and is what the benchmark measures for it too.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.contract import Param, PlannerInput, PlannerOutput, register_planner

ORCA_PARAMS: dict[str, Param] = {  # defaults: RVO2's examples (Circle: 15, 10, 10, 10)
    "neighbor_dist": Param(15.0, {"type": "number", "exclusiveMinimum": 0},
                           "how far ORCA looks for neighbours, centre to centre (m; RVO2's "
                           "neighborDist)"),
    "max_neighbors": Param(10, {"type": ["integer", "null"], "minimum": 1},
                           "how many neighbours ORCA considers, nearest first (null: 10; "
                           "RVO2's maxNeighbors)"),
    "time_horizon": Param(10.0, {"type": "number", "exclusiveMinimum": 0},
                          "ORCA's time horizon against other bodies (s; RVO2's timeHorizon)"),
    "time_horizon_obst": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                               "ORCA's time horizon against static obstacles (s; RVO2's "
                               "timeHorizonObst; null: time_horizon)"),
    "safety_margin": Param(0.0, {"type": "number", "minimum": 0, "maximum": 1e3},
                           "extra clearance (m): the robot enters RVO2 with radius + this, "
                           "so ORCA keeps it from every body (navground's safety_margin, "
                           "CrowdNav++'s safety_space 0.15; RVO2 itself: 0)"),
    "body_radius": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0,
                                "maximum": 1e3},
                         "the radius every other body is given in RVO2 (m; null: its own). "
                         "CrowdNav++'s ORCA robot makes its RVO2 simulator once, in its "
                         "test's first step, so every later case sees each human with the "
                         "radius + 0.16 of that moment: 0.46 for most (docs/crowdnav.md)"),
    "walls": Param(False, {"type": "boolean"},
                   "the world's bounds as RVO2 obstacles (navground's ORCA sees its walls). "
                   "Off: ORCA does not see them and the engine stops agents at them; on: "
                   "an agent slows toward a wall within time_horizon_obst, goal or not "
                   "(the suite's crossing: 19.8 -> 28.9 s)"),
    "pref_speed": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                        "preferred speed toward the goal (null: the agent's max_speed)"),
}


def available() -> bool:
    try:
        import pyrvo  # noqa: F401
    except ImportError:
        return False
    return True


def _make(params: Mapping[str, Any]):
    try:
        import pyrvo
    except ImportError:
        raise RuntimeError("planner 'orca' needs pyrvo: pip install 'apfcc2d[orca]'") from None
    state: dict[str, Any] = {}

    def orca(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
        # RVO2 agents: every real body but polygons and polylines (virtual discs, appended
        # for disc planners, are left out: static shapes enter RVO2 as obstacles instead);
        # a periodic world's images across the seam come after the bodies (``_images``)
        m = len(inp.body_q) if inp.body_capsule is None else int(
            np.count_nonzero(inp.body_capsule < 0))
        if inp.body_image_of is not None:
            m_img = m
            m = int(np.count_nonzero(inp.body_image_of[:m_img] < 0))
        n = inp.n
        if inp.body_is_shape is None:
            rows = np.arange(m)
        else:
            rows = np.flatnonzero(~inp.body_is_shape[:m])
        rvo = np.full(m, -1, np.intp)
        rvo[rows] = np.arange(len(rows))
        own = np.zeros(m, bool)
        own[inp.self_body] = True
        if "sim" not in state:
            state["sim"] = _build(pyrvo, inp, p, rows, rvo, own)
        sim = state["sim"]
        to_goal = inp.goal - inp.q
        dist = np.hypot(to_goal[:, 0], to_goal[:, 1])
        pref = inp.max_speed if p["pref_speed"] is None else np.minimum(
            float(p["pref_speed"]), inp.max_speed)
        dt = float(inp.dt or 0.1)
        speed = np.minimum(pref, dist / dt)
        v_pref = np.zeros((m, 2))
        v_pref[~own] = inp.body_v[:m][~own]
        v_pref[inp.self_body] = to_goal * (speed / np.maximum(dist, 1e-12))[:, None]
        for b in rows:  # pyrvo has no batch interface
            k = int(rvo[b])
            sim.set_agent_position(k, (float(inp.body_q[b, 0]), float(inp.body_q[b, 1])))
            sim.set_agent_velocity(k, (float(inp.body_v[b, 0]), float(inp.body_v[b, 1])))
            sim.set_agent_pref_velocity(k, (float(v_pref[b, 0]), float(v_pref[b, 1])))
        if inp.body_image_of is not None or "pool" in state:
            _images(sim, state, inp, m, p)
        sim.do_step()
        cmd = np.array([sim.get_agent_velocity(int(rvo[b])).to_tuple() for b in inp.self_body],
                       float).reshape(n, 2)
        out = PlannerOutput.zeros(n)
        out.command = cmd
        out.f_att = v_pref[inp.self_body]
        return out

    return orca


def _images(sim, state: dict[str, Any], inp: PlannerInput, m: int,
            p: Mapping[str, Any]) -> None:
    """A periodic world's images of bodies across the seam (the rows after the m bodies)
    as RVO2 agents that keep their velocity, so ORCA avoids a body on the other side as
    apfcc2d's own planners do. RVO2 cannot remove agents: a pool grows as needed, and its
    unused agents wait far away, out of each other's reach (pyrvo has no batch calls)."""
    of = np.zeros(0, np.intp) if inp.body_image_of is None else inp.body_image_of[m:]
    img = m + np.flatnonzero(of >= 0)
    of = of[of >= 0]
    if inp.body_is_shape is not None:  # shapes are RVO2 obstacles, not agents
        img = img[~inp.body_is_shape[of]]
    if len(img):  # one agent per image, however many agents see it
        key = np.c_[inp.body_image_of[img], np.round(inp.body_q[img], 9)]
        img = img[np.sort(np.unique(key, axis=0, return_index=True)[1])]
    pool: list[int] = state.setdefault("pool", [])
    gap = 2.0 * float(p["neighbor_dist"]) + 10.0
    while len(pool) < len(img):
        pool.append(int(sim.add_agent((1e6 + gap * len(pool), 1e6))))
    for k, a in enumerate(pool):
        if k < len(img):
            b = int(img[k])
            q, v = tuple(map(float, inp.body_q[b])), tuple(map(float, inp.body_v[b]))
            sim.set_agent_radius(a, float(inp.body_r[b] if p.get("body_radius") is None
                                          else p["body_radius"]))
            sim.set_agent_max_speed(a, max(float(np.hypot(*v)), 1e-6))
        else:
            q, v = (1e6 + gap * k, 1e6), (0.0, 0.0)
        sim.set_agent_position(a, q)
        sim.set_agent_velocity(a, v)
        sim.set_agent_pref_velocity(a, v)


def _build(pyrvo, inp: PlannerInput, p: Mapping[str, Any], rows: np.ndarray, rvo: np.ndarray,
           own: np.ndarray):
    """The RVO2 simulator of one run: an agent per body row, static shapes as obstacles."""
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(float(inp.dt or 0.1))
    vmax = float(inp.max_speed.max())
    th_obst = p.get("time_horizon_obst")
    sim.set_agent_defaults(float(p["neighbor_dist"]), int(p["max_neighbors"] or 10),
                           float(p["time_horizon"]),
                           float(p["time_horizon"] if th_obst is None else th_obst),
                           float(inp.body_r[rows].max()), vmax)
    margin = np.where(own, float(p.get("safety_margin") or 0.0), 0.0)
    radius = inp.body_r[: len(own)] + margin
    if p.get("body_radius") is not None:
        radius = np.where(own, radius, float(p["body_radius"]))
    for b in rows:  # once per run
        sim.add_agent(tuple(inp.body_q[b]))
        sim.set_agent_radius(int(rvo[b]), float(radius[b]))
    for a in range(inp.n):
        sim.set_agent_max_speed(int(rvo[inp.self_body[a]]), float(inp.max_speed[a]))
    for b in rows[~own[rows]]:
        speed = float(np.hypot(*inp.body_v[b]))
        sim.set_agent_max_speed(int(rvo[b]), max(speed, 1e-6))
    walls = _add_static_capsules(sim, inp)
    if p.get("walls") and inp.bounds is not None:
        a, b = bound_segments(np.asarray(inp.bounds, float))
        add_capsule_obstacles(sim, a, b, np.zeros(len(a)))
        walls = walls or len(a) > 0
    if walls:
        sim.process_obstacles()
    return sim


#: how far the walls along a periodic axis run past the bounds' finite sides (m)
SEAM_REACH = 1e4


def bound_segments(bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) ends of the bounds' walls: the four sides, less those across a periodic axis
    (the planners' bounds are infinite there); a wall along such an axis runs
    ``SEAM_REACH`` past the other walls' span."""
    lo, hi = bounds
    fin = np.isfinite(lo) & np.isfinite(hi)
    span = np.where(fin, hi - lo, 0.0)
    ends_lo = np.where(fin, lo, -SEAM_REACH - span)
    ends_hi = np.where(fin, hi, SEAM_REACH + span)
    a, b = [], []
    for axis in (0, 1):  # the two walls across ``axis`` (x = lo, x = hi for axis 0)
        if not fin[axis]:
            continue
        other = 1 - axis
        for c in (lo[axis], hi[axis]):
            p, q = np.empty(2), np.empty(2)
            p[axis] = q[axis] = c
            p[other], q[other] = ends_lo[other], ends_hi[other]
            a.append(p)
            b.append(q)
    return np.reshape(a, (-1, 2)), np.reshape(b, (-1, 2))

def _add_static_capsules(sim, inp: PlannerInput) -> bool:
    """The capsules that stand still at the first step (walls, polygons, the map) as RVO2
    obstacles: a segment, or the rectangle of a thick one, counter-clockwise. Moving and
    turning shapes are not seen by ORCA (RVO2 has no moving obstacles)."""
    caps = inp.caps
    if len(caps) == 0:
        return False
    still = ~(np.any(caps.va != 0, axis=1) | np.any(caps.vb != 0, axis=1))
    add_capsule_obstacles(sim, caps.a[still], caps.b[still], caps.r[still])
    return bool(still.any())


def add_capsule_obstacles(sim, a: np.ndarray, b: np.ndarray, r: np.ndarray) -> None:
    """Capsules as RVO2 obstacles of a pyrvo simulator: a segment, or the rectangle of a
    thick one, counter-clockwise (set-up only: pyrvo takes one obstacle per call)."""
    for pa, pb, pr in zip(a, b, r, strict=True):
        d = pb - pa
        L = float(np.hypot(*d))
        if L == 0:
            continue
        if pr <= 0:
            sim.add_obstacle([tuple(map(float, pa)), tuple(map(float, pb))])
            continue
        u = d / L * pr
        nrm = np.array([-u[1], u[0]])
        quad = [pa - u - nrm, pb + u - nrm, pb + u + nrm, pa - u + nrm]  # counter-clockwise
        sim.add_obstacle([tuple(map(float, q)) for q in quad])


register_planner("orca", None, ORCA_PARAMS,
                 "ORCA (RVO2) through pyrvo, as a velocity command (extra [orca])",
                 output="velocity", factory=_make)
