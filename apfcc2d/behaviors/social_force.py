"""Social-force pedestrians (Helbing & Molnar 1995, "Social force model for pedestrian
dynamics", Phys. Rev. E 51, 4282), vectorised over pairs; their published parameters.

Each step a pedestrian alpha accelerates by

    (v_pref e_alpha - v_alpha) / tau                      driving term, tau = 0.5 s
  + sum_beta w(f) f_ab,  f_ab = -grad_r V0 exp(-b / sigma)  other moving bodies
  + sum_B -grad_r U0 exp(-d_aB / R)                        standing bodies (their border)
  + sum_W -grad_r U0 exp(-d_aW / R)                        walls, polygons, polylines, bounds

with 2b = sqrt((|r| + |r - v_b dt_b e_b|)^2 - (v_b dt_b)^2), r = r_alpha - r_beta (the
ellipse of the paper), V0 = 2.1 m^2/s^2, sigma = 0.3 m, dt_b = 2 s, U0 = 10 m^2/s^2,
R = 0.2 m, and w = 1 inside the half-angle of sight phi = 100 deg, c = 0.5 outside. The
new speed is capped at 1.3 v_pref, as in the paper. The gradient of V is taken by central
differences (as PySocialForce does); the walls' term, d_aW the distance to the nearest
point of a capsule (``Crowd.walls``), exactly. Pure numpy: no Python loop over pedestrians
or pairs.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.behaviors.crowd import Crowd, preferred_velocity, register_behavior
from apfcc2d.planners.contract import Param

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
SHARED = ("sees", *SF_PARAMS)
_H = 1e-3  # central-difference step, m


def _ellipse_b(r: np.ndarray, step: np.ndarray) -> np.ndarray:
    """b of the paper's elliptical potential for offsets r (p, 2) and strides step (p, 2)."""
    a = np.hypot(r[:, 0], r[:, 1])
    rs = r - step
    c = np.hypot(rs[:, 0], rs[:, 1])
    s = np.hypot(step[:, 0], step[:, 1])
    return 0.5 * np.sqrt(np.maximum((a + c) ** 2 - s * s, 1e-12))


def _grad(fn, r: np.ndarray) -> np.ndarray:
    """Central-difference gradient of fn(r) (p,) with respect to r (p, 2)."""
    dx, dy = np.array([_H, 0.0]), np.array([0.0, _H])
    return np.stack([(fn(r + dx) - fn(r - dx)) / (2 * _H),
                     (fn(r + dy) - fn(r - dy)) / (2 * _H)], axis=1)


def _pairs(c: Crowd, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(member row, body) pairs within the cutoff, self excluded, agents only if seen."""
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    q = c.pos[c.members]
    reach = float(p["cutoff"]) + 2 * float(c.radius.max())
    sdm = cKDTree(q).sparse_distance_matrix(cKDTree(c.pos), reach, output_type="ndarray")
    i, j = sdm["i"].astype(np.intp), sdm["j"].astype(np.intp)
    own = j if c.image_of is None else c.image_of[j]  # an image is its body
    keep = own != c.members[i]
    if p["sees"] != "all":
        keep &= own >= c.n
    if len(c.walls.owners):  # walls and polygons are seen as their capsules, not as discs
        keep &= ~np.isin(own, c.walls.owners)
    order = np.lexsort((j[keep], i[keep]))  # a fixed order: the same sums every run
    return i[keep][order], j[keep][order]


def _wall_force(q: np.ndarray, c: Crowd, U0: float, R: float, cutoff: float) -> np.ndarray:
    """(k, 2) the border term -grad U0 exp(-d_aB / R) of every capsule within the cutoff,
    d_aB the distance to its nearest point (the paper's f_aB, exact: U0/R e^(-d/R) along
    the normal), summed per pedestrian."""
    i, _, unit, d = c.walls.gaps(q)
    near = d < cutoff
    f = unit[near] * (U0 / R * np.exp(-d[near] / R))[:, None]
    k = len(q)
    return np.stack([np.bincount(i[near], weights=f[:, 0], minlength=k),
                     np.bincount(i[near], weights=f[:, 1], minlength=k)], axis=1)


def _make(params: list[Mapping[str, Any]], members: np.ndarray, radius: np.ndarray):
    p = params[0]
    speed = np.array([float(x["preferred_speed"]) for x in params])
    V0, sigma, U0, R = (float(p[k]) for k in ("V0", "sigma", "U0", "R"))
    cos_sight = np.cos(np.radians(float(p["sight"])))

    def step(c: Crowd) -> np.ndarray:
        k = len(c.members)
        q, v = c.pos[c.members], c.vel[c.members]
        pref = preferred_velocity(q, c.goal, speed)
        e = pref / np.maximum(np.hypot(pref[:, 0], pref[:, 1]), 1e-12)[:, None]
        acc = (pref - v) / float(p["tau"])
        i, j = _pairs(c, p)
        r = q[i] - c.pos[j]
        vj = c.vel[j]
        moving = np.hypot(vj[:, 0], vj[:, 1]) > 1e-9
        stride = vj * float(p["step_time"])
        f = np.zeros((len(i), 2))
        m, s = moving, ~moving
        f[m] = -_grad(lambda x: V0 * np.exp(-_ellipse_b(x, stride[m]) / sigma), r[m])
        rb = c.radius[j[s]]
        f[s] = -_grad(lambda x: U0 * np.exp(-(np.hypot(x[:, 0], x[:, 1]) - rb) / R), r[s])
        fn = np.hypot(f[:, 0], f[:, 1])
        ahead = np.einsum("ij,ij->i", e[i], -f) >= fn * cos_sight
        f *= np.where(ahead, 1.0, float(p["behind"]))[:, None]
        acc[:, 0] += np.bincount(i, weights=f[:, 0], minlength=k)
        acc[:, 1] += np.bincount(i, weights=f[:, 1], minlength=k)
        if len(c.walls):
            acc += _wall_force(q, c, U0, R, float(p["cutoff"]))
        new = v + acc * c.dt
        top = 1.3 * speed
        sp = np.hypot(new[:, 0], new[:, 1])
        return new * np.minimum(1.0, top / np.maximum(sp, 1e-12))[:, None]

    return step


register_behavior("social_force", SF_PARAMS, "Helbing-Molnar social-force pedestrians "
                  "(published parameters)", _make, top_speed=lambda p: 1.3 * float(
                      p["preferred_speed"]), shared=SHARED)
