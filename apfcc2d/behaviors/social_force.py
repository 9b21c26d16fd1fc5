"""Social-force pedestrians (Helbing & Molnar 1995, "Social force model for pedestrian
dynamics", Phys. Rev. E 51, 4282) with their published parameters: the force law of
``planners.social_force_law`` (shared with the robot planner of that name) driving every
pedestrian of a behaviour in one call. The new speed is capped at 1.3 v_pref, as in the
paper. Pure numpy: no Python loop over pedestrians or pairs.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.behaviors.crowd import Crowd, preferred_velocity, register_behavior
from apfcc2d.planners.social_force_law import SF_PARAMS, pair_forces, sum_rows, wall_forces

SHARED = ("sees", *SF_PARAMS)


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


def _make(params: list[Mapping[str, Any]], members: np.ndarray, radius: np.ndarray):
    p = params[0]
    speed = np.array([float(x["preferred_speed"]) for x in params])

    def step(c: Crowd) -> np.ndarray:
        k = len(c.members)
        q, v = c.pos[c.members], c.vel[c.members]
        pref = preferred_velocity(q, c.goal, speed)
        e = pref / np.maximum(np.hypot(pref[:, 0], pref[:, 1]), 1e-12)[:, None]
        acc = (pref - v) / float(p["tau"])
        i, j = _pairs(c, p)
        acc += sum_rows(i, pair_forces(q[i] - c.pos[j], c.vel[j], c.radius[j], e[i], p), k)
        if len(c.walls):
            wi, _, unit, d = c.walls.gaps(q)
            acc += wall_forces(wi, unit, d, k, p)
        new = v + acc * c.dt
        top = 1.3 * speed
        sp = np.hypot(new[:, 0], new[:, 1])
        return new * np.minimum(1.0, top / np.maximum(sp, 1e-12))[:, None]

    return step


register_behavior("social_force", SF_PARAMS, "Helbing-Molnar social-force pedestrians "
                  "(published parameters)", _make, top_speed=lambda p: 1.3 * float(
                      p["preferred_speed"]), shared=SHARED)
