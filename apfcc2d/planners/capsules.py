"""Capsule geometry for planners, vectorised over pairs: walls, polygons and polylines.

A capsule is a segment a-b with a radius r (polygon edges r = 0, polyline pieces r = half
the thickness). Conventions (as ``geometry``): p is the agent's centre, the agent a point,
``R`` the enlarged radius (agent + capsule radius + margin), ``w`` the agent's velocity
relative to the capsule.

- ``closest_points``: the point of each segment nearest each p (the repulsion direction is
  p - point, the surface gap |p - point| - r_agent - r_capsule);
- ``capsule_ttc``: the first t >= 0 with dist(p + w t, segment) = R (0 if already within
  R, inf if never);
- ``capsule_cones``: the collision cone of a capsule, the angular hull of the cones of its
  two end discs grown by R, as its two edge directions;
- ``virtual_discs`` / ``with_virtual_discs``: the contract that makes every disc-based
  planner avoid shapes unchanged: each (agent, capsule) pair becomes a disc at the
  capsule's closest point, with the capsule's radius and that point's velocity, appended to
  the body arrays (``PlannerInput.body_capsule`` says which capsule each came from);
- ``capsule_terms``: the repulsion of the capsules under the APF law, and the virtual pairs;
- ``virtual_cone_edges``: for the pairs of a virtual-disc input, the capsule's true cone (its
  angular hull) to use instead of the disc's where a planner asks for cone tangents.

Scalar references (slow, by bisection on the convex distance along a ray):
``tests/reference_capsules.py``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import PlannerInput, sensing_range
from apfcc2d.planners.fields import repulsion_magnitude, sum_by_agent

TINY = 1e-300
#: a ray slower than this (|w|^2 below it) never reaches a disc: its squares (B^2, A C) fall
#: among the subnormal floats, whose lost digits gave a disc "hit" at t 5e146 that the ray
#: does not reach (hypothesis: |w| 4e-154); 1e-100 m/s is slower than anything that moves
SLOW_A = 1e-200


def closest_points(p: np.ndarray, a: np.ndarray, b: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row by row: the point of segment a-b nearest p, its parameter t in [0, 1] (a: 0) and
    the distance. A segment with a == b is the point a."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = npf.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(L2, TINY), 0.0, 1.0)
    t = npf.where(L2 > 0, t, 0.0)
    c = a + t[:, None] * ab
    e = p - c
    return c, t, np.hypot(e[:, 0], e[:, 1])


def segment_distance(p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray
                     ) -> np.ndarray:
    """Row by row: the distance between segments p0-p1 and a-b (0 where they cross): the
    least of the four end-point-to-segment distances, measured in one ``closest_points``
    call (each row's operations as four calls would make them: the same bits)."""
    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    r, s = p1 - p0, b - a
    d1, d2 = cross(s, p0 - a), cross(s, p1 - a)
    d3, d4 = cross(r, a - p0), cross(r, b - p0)
    crosses = (d1 * d2 < 0) & (d3 * d4 < 0)
    _, _, d = closest_points(npf.concatenate([p0, p1, a, b]), npf.concatenate([a, a, p0, p0]),
                             npf.concatenate([b, b, p1, p1]))
    return npf.where(crosses, 0.0, d.reshape(4, -1).min(axis=0))


def _ray_disc(p: np.ndarray, w: np.ndarray, c: np.ndarray, R: np.ndarray) -> np.ndarray:
    """First t >= 0 with |p + w t - c| = R for p outside the disc (inf if never)."""
    d = p - c
    A = np.einsum("ij,ij->i", w, w)
    B = np.einsum("ij,ij->i", d, w)
    C = np.einsum("ij,ij->i", d, d) - R * R
    disc = B * B - A * C
    t = (-B - np.sqrt(np.maximum(disc, 0.0))) / np.maximum(A, TINY)
    ok = (A > SLOW_A) & (disc >= 0) & (t >= 0)
    return npf.where(ok, t, np.inf)


def capsule_ttc(p: np.ndarray, w: np.ndarray, a: np.ndarray, b: np.ndarray,
                R: np.ndarray | float) -> np.ndarray:
    """Row by row: the first time t >= 0 with dist(p + w t, segment a-b) = R; 0 when p is
    already within R, inf when the ray never comes that close. The grown capsule is convex,
    so its first boundary hit is the earliest of: the two end discs, and the two sides
    (lines at +-R from the segment, hit within the segment's span)."""
    p, w, a, b = (np.asarray(x, float) for x in (p, w, a, b))
    R = np.broadcast_to(np.asarray(R, float), p.shape[:1])
    _, _, dist = closest_points(p, a, b)
    t = np.minimum(_ray_disc(p, w, a, R), _ray_disc(p, w, b, R))
    ab = b - a
    L = np.hypot(ab[:, 0], ab[:, 1])
    u = ab / np.maximum(L, TINY)[:, None]
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    s0 = np.einsum("ij,ij->i", p - a, nrm)
    ws = np.einsum("ij,ij->i", w, nrm)
    side = npf.where(s0 >= 0, 1.0, -1.0)
    with np.errstate(over="ignore"):  # a grazing ray's huge ts is as good as inf
        ts = (side * R - s0) / npf.where(ws != 0, ws, np.inf)
    tsafe = npf.where(np.isfinite(ts), ts, 0.0)
    along = np.einsum("ij,ij->i", p + tsafe[:, None] * w - a, u)
    hit = (L > 0) & (ws != 0) & (ts >= 0) & (along >= 0) & (along <= L) & (np.abs(s0) >= R)
    t = np.minimum(t, npf.where(hit, ts, np.inf))
    return npf.where(dist <= R, 0.0, t)


@dataclass
class CapsuleCones:
    inside: np.ndarray  # (p,) bool: the agent is within R of the segment (no cone)
    right: np.ndarray  # (p, 2) unit edge direction, clockwise side
    left: np.ndarray  # (p, 2) unit edge direction, counter-clockwise side
    right_point: np.ndarray  # (p, 2) tangent point of the right edge on its end disc
    left_point: np.ndarray  # (p, 2)
    half: np.ndarray  # (p,) half the cone's opening (rad)
    axis: np.ndarray  # (p, 2) unit bisector
    in_cone: np.ndarray  # (p,) bool: w (if given) points strictly inside the cone


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _unit(ang: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def capsule_cones(p: np.ndarray, a: np.ndarray, b: np.ndarray, R: np.ndarray | float,
                  w: np.ndarray | None = None) -> CapsuleCones:
    """The collision cone of each capsule seen from p: the angular hull of the cones of the
    discs of radius R at a and at b (the grown capsule is convex and, from outside, spans
    less than pi). Inside (within R of the segment) there is no cone: both edges are then
    the direction to the closest point."""
    p, a, b = (np.asarray(x, float) for x in (p, a, b))
    R = np.broadcast_to(np.asarray(R, float), p.shape[:1])
    c, _, dist = closest_points(p, a, b)
    inside = dist <= R
    da, db = a - p, b - p
    Da, Db = np.hypot(da[:, 0], da[:, 1]), np.hypot(db[:, 0], db[:, 1])
    base = np.arctan2(da[:, 1], da[:, 0])
    delta = _wrap(np.arctan2(db[:, 1], db[:, 0]) - base)
    ha = np.arcsin(np.clip(R / np.maximum(Da, TINY), 0.0, 1.0))
    hb = np.arcsin(np.clip(R / np.maximum(Db, TINY), 0.0, 1.0))
    lo_a, lo_b = -ha, delta - hb
    hi_a, hi_b = ha, delta + hb
    lo = np.minimum(lo_a, lo_b)
    hi = np.maximum(hi_a, hi_b)
    lo_from_a, hi_from_a = lo_a <= lo_b, hi_a >= hi_b
    toc = np.arctan2((c - p)[:, 1], (c - p)[:, 0])
    lo = npf.where(inside, toc - base, lo)
    hi = npf.where(inside, toc - base, hi)
    right, left = _unit(base + lo), _unit(base + hi)
    ta = np.sqrt(np.maximum(Da * Da - R * R, 0.0))
    tb = np.sqrt(np.maximum(Db * Db - R * R, 0.0))
    right_point = p + right * npf.where(lo_from_a, ta, tb)[:, None]
    left_point = p + left * npf.where(hi_from_a, ta, tb)[:, None]
    half = 0.5 * (hi - lo)
    axis = _unit(base + 0.5 * (lo + hi))
    if w is None:
        in_cone = np.zeros(len(p), bool)
    else:
        w = np.asarray(w, float)
        ang = _wrap(np.arctan2(w[:, 1], w[:, 0]) - base - 0.5 * (lo + hi))
        in_cone = (~inside) & (np.hypot(w[:, 0], w[:, 1]) > 0) & (np.abs(ang) < half)
    return CapsuleCones(inside, right, left, right_point, left_point, half, axis, in_cone)


# -- the planner contract ------------------------------------------------------------------

@dataclass
class VirtualDiscs:
    i: np.ndarray  # (v,) agent of each pair (index into the call's agents)
    cap: np.ndarray  # (v,) capsule
    q: np.ndarray  # (v, 2) closest point on the segment
    v: np.ndarray  # (v, 2) that point's velocity
    r: np.ndarray  # (v,) the capsule's radius
    gap: np.ndarray  # (v,) surface gap to the agent


def virtual_discs(inp: PlannerInput) -> VirtualDiscs:
    """For each (agent, capsule) pair of ``inp``: a disc at the capsule's closest point with
    the capsule's radius and the point's velocity (interpolated between the endpoints'
    velocities, exact for a rigid body).

    Only the local minima of the distance along each shape's outline count, so a wall of
    many pieces (or a map's staircase) pushes as one: a piece's closest point inside it
    always; its start vertex only where the previous piece also ends nearest there (a
    corner, seen once) or where the outline starts; its end vertex only where the outline
    ends."""
    caps = inp.caps
    i, k = caps.pair_i, caps.pair_c
    c, t, dist = caps.near if caps.near is not None else closest_points(
        inp.q[i], caps.a[k], caps.b[k])
    keep = ((t > 0.0) & (t < 1.0)) | ((t == 1.0) & caps.own_b[k])
    C = len(caps)
    key = i * C + k  # pairs are sorted by (agent, capsule)
    prev = caps.prev[k]
    want = i * C + np.maximum(prev, 0)
    at = np.minimum(key.searchsorted(want), len(key) - 1)  # the method: no wrappers
    t_prev = npf.where((key[at] == want) & (prev >= 0), t[at], np.nan)
    keep |= (t == 0.0) & ((prev < 0) | (t_prev == 1.0))
    i, k, c, t, dist = i[keep], k[keep], c[keep], t[keep], dist[keep]
    v = caps.va[k] + t[:, None] * (caps.vb[k] - caps.va[k])
    r = caps.r[k]
    return VirtualDiscs(i, k, c, v, r, dist - inp.radius[i] - r)


def with_virtual_discs(inp: PlannerInput) -> PlannerInput:
    """``inp`` with each (agent, capsule) pair turned into a virtual disc body appended to
    the body arrays, and a pair (agent, that body) appended to the pair arrays: any
    disc-based planner (repulsion and cones) then avoids walls and polygons unchanged.
    Unchanged when ``inp`` has no capsule pairs."""
    if len(inp.caps.pair_i) == 0:
        return inp
    vd = virtual_discs(inp)
    m = len(inp.body_q)
    body_capsule = (np.full(m, -1, np.intp) if inp.body_capsule is None
                    else inp.body_capsule)
    extra = m + np.arange(len(vd.i))
    pi = npf.concatenate([inp.pair_i, vd.i])
    pj = npf.concatenate([inp.pair_j, extra])
    order = pi.argsort(kind="stable")  # pairs stay grouped by agent (the method: no wrappers)
    return _replaced(
        inp, body_q=npf.concatenate([inp.body_q, vd.q]),
        body_v=npf.concatenate([inp.body_v, vd.v]),
        body_r=npf.concatenate([inp.body_r, vd.r]),
        pair_i=pi[order], pair_j=pj[order],
        body_capsule=npf.concatenate([body_capsule, vd.cap]),
        body_agent=None if inp.body_agent is None else npf.concatenate(
            [inp.body_agent, np.zeros(len(vd.q), bool)]),
        body_image_of=None if inp.body_image_of is None else npf.concatenate(
            [inp.body_image_of, np.full(len(vd.q), -1, np.intp)]),
        body_vspread=None if inp.body_vspread is None else npf.concatenate(
            [inp.body_vspread, np.zeros(len(vd.q))]))


def _replaced(inp: PlannerInput, **fields: Any) -> PlannerInput:
    """``dataclasses.replace(inp, **fields)`` as a shallow copy with those fields set (the
    constructor's run over every field costs microseconds a step that a small world
    counts; ``PlannerInput`` has no ``__post_init__``)."""
    sub = object.__new__(PlannerInput)
    sub.__dict__.update(inp.__dict__)
    sub.__dict__.update(fields)
    return sub


def capsule_terms(inp: PlannerInput, p: Mapping[str, Any]
                  ) -> tuple[np.ndarray, VirtualDiscs]:
    """The capsules' repulsion on each agent under the APF law (eq. 4, rho as
    ``repulsion`` says: the surface gap, or the distance to the closest point), and the
    virtual discs it came from (for a planner's own cone code)."""
    vd = virtual_discs(inp)
    e = inp.q[vd.i] - vd.q
    D = np.hypot(e[:, 0], e[:, 1])
    u = e / np.maximum(D, 1e-12)[:, None]
    rho = vd.gap if p.get("repulsion", "surface") == "surface" else D
    mag = repulsion_magnitude(rho, float(p["eta"]), float(p["d_rep"]), float(p["eps"]))
    mag = npf.where(vd.gap < sensing_range(p), mag, 0.0)
    return sum_by_agent(inp.n, vd.i, u * mag[:, None]), vd


def virtual_cone_edges(inp: PlannerInput, i: np.ndarray, j: np.ndarray, R: np.ndarray,
                       w: np.ndarray | None = None) -> tuple[np.ndarray, CapsuleCones]:
    """For pairs (agent i, body j) of an input made by ``with_virtual_discs``: which bodies
    are virtual discs, and the true cone of the capsule each stands for (its angular hull,
    grown by R), to replace the disc's cone where a planner asks for cone tangents. Rows of
    real bodies hold the cone of a zero-length capsule at the body (the disc's own cone)."""
    j = np.asarray(j)
    if inp.body_capsule is None:
        virtual = np.zeros(len(j), bool)
        cap = np.zeros(len(j), np.intp)
    else:
        cap = inp.body_capsule[j]
        virtual = cap >= 0
    caps = inp.caps
    a = npf.where(virtual[:, None], caps.a[np.maximum(cap, 0)] if len(caps) else 0.0,
                 inp.body_q[j])
    b = npf.where(virtual[:, None], caps.b[np.maximum(cap, 0)] if len(caps) else 0.0,
                 inp.body_q[j])
    return virtual, capsule_cones(inp.q[i], a, b, R, w)
