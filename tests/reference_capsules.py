"""Scalar references of the capsule kernels (``planners.shapes``), one capsule at a time and
by a different route: the distance from a point moving along a ray to a segment is convex
in time, so its minimum is found by ternary search and its first root by bisection. Slow on
purpose: the tests check the vectorised kernels against these."""

from __future__ import annotations

import math

Vec = tuple[float, float]


def closest_point(p: Vec, a: Vec, b: Vec) -> tuple[Vec, float]:
    """The point of segment a-b nearest p, and the distance."""
    abx, aby = b[0] - a[0], b[1] - a[1]
    L2 = abx * abx + aby * aby
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * abx + (p[1] - a[1]) * aby)
                                           / L2))
    c = (a[0] + t * abx, a[1] + t * aby)
    return c, math.dist(p, c)


def _dist_at(p: Vec, w: Vec, a: Vec, b: Vec, t: float) -> float:
    return closest_point((p[0] + w[0] * t, p[1] + w[1] * t), a, b)[1]


def ttc(p: Vec, w: Vec, a: Vec, b: Vec, R: float, horizon: float = 1e6) -> float:
    """First t >= 0 with dist(p + w t, a-b) = R (0 if within R now, inf if never)."""
    if closest_point(p, a, b)[1] <= R:
        return 0.0
    lo, hi = 0.0, horizon
    for _ in range(300):  # ternary search for the minimum (convex)
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if _dist_at(p, w, a, b, m1) < _dist_at(p, w, a, b, m2):
            hi = m2
        else:
            lo = m1
    t_min = 0.5 * (lo + hi)
    if _dist_at(p, w, a, b, t_min) > R:
        return math.inf
    lo, hi = 0.0, t_min
    for _ in range(200):  # the distance falls from > R to <= R on [0, t_min]
        mid = 0.5 * (lo + hi)
        if _dist_at(p, w, a, b, mid) > R:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _hits(p: Vec, ang: float, a: Vec, b: Vec, R: float) -> bool:
    """Does the ray from p at angle ``ang`` come within R of the segment?"""
    return ttc(p, (math.cos(ang), math.sin(ang)), a, b, R, horizon=1e4) < math.inf


def cone_edges(p: Vec, a: Vec, b: Vec, R: float) -> tuple[float, float]:
    """The cone's edge angles (right, left) in radians, by bisection from the direction of
    the closest point (the set of hitting directions is one interval around it)."""
    c, _ = closest_point(p, a, b)
    axis = math.atan2(c[1] - p[1], c[0] - p[0])
    edges = []
    for sign in (-1.0, 1.0):
        lo, hi = 0.0, math.pi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if _hits(p, axis + sign * mid, a, b, R):
                lo = mid
            else:
                hi = mid
        edges.append(axis + sign * 0.5 * (lo + hi))
    return edges[0], edges[1]
