"""Social force (Helbing & Molnar 1995, "Social force model for pedestrian dynamics",
Phys. Rev. E 51, 4282): the force law, shared by the pedestrians
(``behaviors.social_force``) and the robot planner ``social_force`` registered here.

An agent alpha accelerates by

    (v_pref e_alpha - v_alpha) / tau                      driving term, tau = 0.5 s
  + sum_beta w(f) f_ab,  f_ab = -grad_r V0 exp(-b / sigma)  other moving bodies
  + sum_B -grad_r U0 exp(-d_aB / R)                        standing bodies (their border)
  + sum_W -grad_r U0 exp(-d_aW / R)                        walls, polygons, polylines

with 2b = sqrt((|r| + |r - v_b dt_b e_b|)^2 - (v_b dt_b)^2), r = r_alpha - r_beta (the
ellipse of the paper), V0 = 2.1 m^2/s^2, sigma = 0.3 m, dt_b = 2 s, U0 = 10 m^2/s^2,
R = 0.2 m, and w = 1 inside the half-angle of sight phi = 100 deg, c = 0.5 outside. The
gradient of V is taken by central differences (as PySocialForce does); the walls' term,
d_aW the distance to the nearest point of a capsule, exactly. Pure numpy, vectorised over
pairs.

As a robot planner the same sum is integrated over the planner period into a velocity
command, capped at the robot's max_speed (the paper's cap is 1.3 v_pref), so every
kinematics and control mode takes it as it takes ORCA's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.capsules import closest_points
from apfcc2d.planners.contract import Param, PlannerInput, PlannerOutput, register_planner

_POS = {"type": "number", "exclusiveMinimum": 0}
SF_PARAMS: dict[str, Param] = {
    "tau": Param(0.5, _POS, "relaxation time of the driving term, s"),
    "V0": Param(2.1, _POS, "strength of the repulsion between pedestrians, m^2/s^2"),
    "sigma": Param(0.3, _POS, "range of the repulsion between pedestrians, m"),
    "step_time": Param(2.0, _POS, "the ellipse's stride time dt_b, s"),
    "U0": Param(10.0, _POS, "strength of the repulsion of standing bodies, m^2/s^2"),
    "R": Param(0.2, _POS, "range of the repulsion of standing bodies, m"),
    "sight": Param(100.0, {"type": "number", "exclusiveMinimum": 0, "maximum": 180},
                   "half-angle of sight, degrees; forces from behind weigh `behind`"),
    "behind": Param(0.5, {"type": "number", "minimum": 0, "maximum": 1},
                    "weight of a force from outside the angle of sight"),
    "cutoff": Param(4.0, _POS, "bodies farther than this (m, beyond both radii) are ignored: "
                    "exp(-b/sigma) is below 1e-5 there"),
}
_H = 1e-3  # central-difference step, m


def ellipse_b(r: np.ndarray, step: np.ndarray) -> np.ndarray:
    """b of the paper's elliptical potential for offsets r (p, 2) and strides step (p, 2)."""
    a = np.hypot(r[:, 0], r[:, 1])
    rs = r - step
    c = np.hypot(rs[:, 0], rs[:, 1])
    s = np.hypot(step[:, 0], step[:, 1])
    return 0.5 * np.sqrt(np.maximum((a + c) ** 2 - s * s, 1e-12))


def grad(fn, r: np.ndarray) -> np.ndarray:
    """Central-difference gradient of fn(r) (p,) with respect to r (p, 2)."""
    dx, dy = np.array([_H, 0.0]), np.array([0.0, _H])
    return np.stack([(fn(r + dx) - fn(r - dx)) / (2 * _H),
                     (fn(r + dy) - fn(r - dy)) / (2 * _H)], axis=1)


def _shrunk(x: np.ndarray, by: np.ndarray) -> np.ndarray:
    """Offsets x shortened by ``by`` (to the bodies' surfaces), at least 1 mm long."""
    L = np.hypot(x[:, 0], x[:, 1])
    return x * (np.maximum(L - by, 1e-3) / np.maximum(L, 1e-12))[:, None]


def pair_forces(r: np.ndarray, vj: np.ndarray, rj: np.ndarray, e: np.ndarray,
                p: Mapping[str, Any], ri: np.ndarray | None = None) -> np.ndarray:
    """(p, 2) the force of each body j on agent i: r = q_i - q_j, vj and rj the body's
    velocity and radius, e the agent's desired direction (one row per pair). Moving bodies
    push by the ellipse, standing ones by their border; forces from outside the angle of
    sight are weighed by ``behind``. With the agents' radii ``ri``, offsets are measured
    between surfaces (the paper's pedestrians: between centres)."""
    V0, sigma, U0, R = (float(p[k]) for k in ("V0", "sigma", "U0", "R"))
    cos_sight = np.cos(np.radians(float(p["sight"])))
    moving = np.hypot(vj[:, 0], vj[:, 1]) > 1e-9
    stride = vj * float(p["step_time"])
    f = np.zeros((len(r), 2))
    m, s = moving, ~moving
    if ri is None:
        f[m] = -grad(lambda x: V0 * np.exp(-ellipse_b(x, stride[m]) / sigma), r[m])
        rb = rj[s]
    else:
        by = (ri + rj)[m]
        f[m] = -grad(lambda x: V0 * np.exp(-ellipse_b(_shrunk(x, by), stride[m]) / sigma),
                     r[m])
        rb = (rj + ri)[s]
    f[s] = -grad(lambda x: U0 * np.exp(-(np.hypot(x[:, 0], x[:, 1]) - rb) / R), r[s])
    fn = np.hypot(f[:, 0], f[:, 1])
    ahead = np.einsum("ij,ij->i", e, -f) >= fn * cos_sight
    f *= np.where(ahead, 1.0, float(p["behind"]))[:, None]
    return f


def sum_rows(i: np.ndarray, f: np.ndarray, k: int) -> np.ndarray:
    """(k, 2) the rows of f summed per agent i."""
    return np.stack([np.bincount(i, weights=f[:, 0], minlength=k),
                     np.bincount(i, weights=f[:, 1], minlength=k)], axis=1).astype(float)


def wall_forces(i: np.ndarray, unit: np.ndarray, d: np.ndarray, k: int,
                p: Mapping[str, Any]) -> np.ndarray:
    """(k, 2) the border term -grad U0 exp(-d_aB / R) of every capsule within the cutoff,
    d_aB the distance to its nearest point (the paper's f_aB, exact: U0/R e^(-d/R) along
    the normal ``unit``), summed per agent i."""
    U0, R = float(p["U0"]), float(p["R"])
    near = d < float(p["cutoff"])
    f = unit[near] * (U0 / R * np.exp(-d[near] / R))[:, None]
    return sum_rows(i[near], f, k)


# -- the robot planner ---------------------------------------------------------------------

ROBOT_PARAMS: dict[str, Param] = {
    **SF_PARAMS,
    "distance": Param("surface", {"enum": ["surface", "centre"]},
                      "what the repulsion reads: the gap between the bodies' surfaces (a "
                      "robot is often larger than the paper's pedestrians), or the paper's "
                      "centre distance; walls: from the robot's surface, or its centre"),
    "pref_speed": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                        "preferred speed toward the goal (m/s; null: the agent's max_speed); "
                        "within this many metres of the goal it slows (speed = distance)"),
}


def _pref(inp: PlannerInput, p: Mapping[str, Any]) -> np.ndarray:
    """Toward the goal at the preferred speed, slower within that many metres of it."""
    speed = inp.max_speed if p["pref_speed"] is None else np.minimum(
        float(p["pref_speed"]), inp.max_speed)
    to = inp.goal - inp.q
    dist = np.hypot(to[:, 0], to[:, 1])
    return to * np.where(dist > speed, speed / np.maximum(dist, 1e-12), 1.0)[:, None]


def _disc_pairs(inp: PlannerInput, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The (agent, body) pairs of real discs within the cutoff (shapes and their virtual
    discs are seen through the capsules instead)."""
    i, j = inp.pair_i, inp.pair_j
    keep = np.ones(len(i), bool)
    if inp.body_capsule is not None:
        keep &= inp.body_capsule[j] < 0
    if inp.body_is_shape is not None:
        m = len(inp.body_is_shape)
        keep &= ~inp.body_is_shape[np.minimum(j, m - 1)] | (j >= m)
    d = inp.body_q[j] - inp.q[i]
    gap = np.hypot(d[:, 0], d[:, 1]) - inp.radius[i] - inp.body_r[j]
    keep &= gap < float(p["cutoff"])
    return i[keep], j[keep]


def _walls(inp: PlannerInput) -> tuple[np.ndarray, ...]:
    """Every (agent, wall) pair: agent, segment a-b, radius. The capsules in range, and the
    world's bounds as four segments (as pedestrians see them)."""
    caps = inp.caps
    i, c = caps.pair_i, caps.pair_c
    if inp.bounds is None:
        return i, caps.a[c], caps.b[c], caps.r[c]
    (x0, y0), (x1, y1) = inp.bounds
    box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    n = inp.n
    return (np.concatenate([i, np.repeat(np.arange(n), 4)]),
            np.concatenate([caps.a[c], np.tile(box, (n, 1))]),
            np.concatenate([caps.b[c], np.tile(np.roll(box, -1, axis=0), (n, 1))]),
            np.concatenate([caps.r[c], np.zeros(4 * n)]))


def _wall_term(inp: PlannerInput, p: Mapping[str, Any]) -> np.ndarray:
    """The walls' term over every (agent, wall) pair, as pedestrians feel it."""
    i, a, b, r = _walls(inp)
    near, _, dist = closest_points(inp.q[i], a, b)
    unit = (inp.q[i] - near) / np.maximum(dist, 1e-12)[:, None]
    own = inp.radius[i] if p["distance"] == "surface" else 0.0
    return wall_forces(i, unit, dist - r - own, inp.n, p)


def social_force(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """Helbing-Molnar for a robot: the pedestrians' force sum, integrated over one planner
    period into a velocity capped at max_speed."""
    n = inp.n
    pref = _pref(inp, p)
    e = pref / np.maximum(np.hypot(pref[:, 0], pref[:, 1]), 1e-12)[:, None]
    drive = (pref - inp.v) / float(p["tau"])
    i, j = _disc_pairs(inp, p)
    surface = p["distance"] == "surface"
    f = pair_forces(inp.q[i] - inp.body_q[j], inp.body_v[j], inp.body_r[j], e[i], p,
                    inp.radius[i] if surface else None)
    rep = sum_rows(i, f, n)
    rep = rep + _wall_term(inp, p)
    new = inp.v + (drive + rep) * float(inp.dt or 0.1)
    sp = np.hypot(new[:, 0], new[:, 1])
    out = PlannerOutput.zeros(n)
    out.command = new * np.minimum(1.0, inp.max_speed / np.maximum(sp, 1e-12))[:, None]
    out.f_att, out.f_rep = drive, rep
    return out


register_planner("social_force", social_force, ROBOT_PARAMS,
                 "Helbing-Molnar social force for a robot (the pedestrians' published "
                 "parameters), as a velocity command", output="velocity")
