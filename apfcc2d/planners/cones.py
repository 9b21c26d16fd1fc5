"""Collision-cone geometry (paper section 2.2), vectorised over pairs.

Conventions, fixed here once:
- ``d`` is the vector from the agent to the obstacle centre, ``w = v_agent - v_obstacle``.
- ``R`` is the enlarged radius (agent + obstacle + margin); the agent is a point.
- w is in the cone iff D > R, w != 0 and angle(w, d) < asin(R / D).
- The tangent points are q_o + R rot(+-beta) u with u = (q - q_o)/D and beta = acos(R/D).
  rot(+beta) u lies to the right of the line of sight d, rot(-beta) u to its left.
- The chosen tangent point is the one on w's side of the line of sight. On the line itself
  (a tie, as in every exactly head-on meeting) the agent keeps right: the right-hand point.
- Inside (D <= R) there is no cone: the "normal" is the radial direction u, and ``closing``
  says whether w still carries the agent toward the centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcc2d import npfast as npf


@dataclass
class Cones:
    inside: np.ndarray  # (p,) bool: D <= R
    in_cone: np.ndarray  # (p,) bool
    normal: np.ndarray  # (p, 2) unit (q_CC - q_o)/R of the chosen tangent point (u if inside)
    right: np.ndarray  # (p, 2) unit normal of the right-hand tangent point
    left: np.ndarray  # (p, 2) unit normal of the left-hand tangent point
    ttc: np.ndarray  # (p,) time until w carries the agent onto the enlarged disc (inf if never)
    closing: np.ndarray  # (p,) bool: w points toward the obstacle centre (w . d > 0)
    depth: np.ndarray  # (p,) 1 - angle(w, d) / half-angle: 0 on the rim, 1 on the axis


COINCIDENT = 1e-12  # centres closer than this have no direction between them


def _rot(u: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rotate rows of u counter-clockwise by the angle whose cosine and sine are c, s
    (written into the columns: np.stack's wrappers cost more than the arithmetic)."""
    out = np.empty((len(u), 2))
    np.subtract(u[:, 0] * c, u[:, 1] * s, out=out[:, 0])
    np.add(u[:, 0] * s, u[:, 1] * c, out=out[:, 1])
    return out


def collision_cones(
    d: np.ndarray, w: np.ndarray, R: np.ndarray, fallback: np.ndarray | None = None
) -> Cones:
    """Cone test and tangent normals for p pairs at once.

    ``fallback`` (p, 2) is the unit direction u to use where the two centres coincide
    (D <= COINCIDENT); by default +x. It keeps the result finite and deterministic.
    """
    d = np.asarray(d, dtype=float)
    w = np.asarray(w, dtype=float)
    R = np.broadcast_to(np.asarray(R, dtype=float), d.shape[:1])
    D, u, inside, ratio, sin_b, right, left = _tangents(d, R, fallback)
    wn = np.hypot(w[:, 0], w[:, 1])
    wd = w[:, 0] * d[:, 0] + w[:, 1] * d[:, 1]
    # angle(w, d) < half-angle  <=>  w.d > |w| D cos(half angle); strict, so the rim is out
    in_cone = (~inside) & (wn > 0.0) & (wd > wn * D * sin_b)
    cross = d[:, 0] * w[:, 1] - d[:, 1] * w[:, 0]
    normal = npf.where((cross > 0.0)[:, None], left, right)
    normal = npf.where(inside[:, None], u, normal)
    # Entry time: smallest t >= 0 with |d - w t| = R (exists exactly when in the cone).
    a = np.maximum(wn * wn, 1e-300)
    disc = np.maximum(0.0, wd * wd - a * (D * D - R * R))
    ttc = npf.where(in_cone, (wd - np.sqrt(disc)) / a, np.inf)
    ttc = npf.where(inside, 0.0, ttc)
    half = np.arcsin(np.minimum(1.0, ratio))
    cos_a = np.clip(wd / np.maximum(wn * D, 1e-300), -1.0, 1.0)
    depth = npf.where(in_cone, 1.0 - np.arccos(cos_a) / np.maximum(half, 1e-300), 0.0)
    return Cones(inside, in_cone, normal, right, left, ttc, wd > 0.0, depth)


def _tangents(d: np.ndarray, R: np.ndarray, fallback: np.ndarray | None) -> tuple:
    """The cone's geometry that w does not enter: D, u, inside, cos and sin of beta, and
    the right- and left-hand tangent normals."""
    D = np.hypot(d[:, 0], d[:, 1])
    coincident = D <= COINCIDENT
    safeD = npf.where(coincident, 1.0, D)
    u = -d / safeD[:, None]
    if npf.count_nonzero(coincident):
        fb = np.tile([1.0, 0.0], (d.shape[0], 1)) if fallback is None else fallback
        u[coincident] = fb[coincident]
    inside = D <= R
    ratio = npf.where(inside, 1.0, R / np.maximum(D, R))  # cos(beta) = sin(half angle)
    sin_b = np.sqrt(np.maximum(0.0, 1.0 - ratio * ratio))  # = cos(half angle)
    return D, u, inside, ratio, sin_b, _rot(u, ratio, sin_b), _rot(u, ratio, -sin_b)


def tangent_normals(d: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``collision_cones(d, w, R)``'s right and left, without the tests that need w (the
    cones a step records for its video)."""
    d = np.asarray(d, dtype=float)
    R = np.asarray(R, dtype=float)
    if R.shape != d.shape[:1]:  # a (p,) R as it is: np.broadcast_to's Python costs us
        R = np.broadcast_to(R, d.shape[:1])
    return _tangents(d, R, None)[5:]
