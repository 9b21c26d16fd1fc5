"""``lane``: a cost on candidates by how long they keep the agent in a walking person's
path ahead (CrowdNav++'s intrusion zone), for the union escape.

A pedestrian blind to the robot walks on whether or not the robot is in its way.
CrowdNav++'s intrusion time ratio counts the steps the robot stands within its radius +
0.3 m of where a person will be in the next 1.25 s (docs/social-metrics.md): in the
person's frame, the stadium of radius rho = radius + ``lane_radius`` around the segment
from the person to q_j + v_j ``lane``. A candidate c, held, moves the agent relative to
the person along r0 + (c - v_j) t; the time that line spends inside the stadium within
``lane_horizon`` seconds, over ``lane_horizon``, times ``w_lane``, summed over the
walking persons, is added to the candidate's cost. Crossing just ahead of a person,
walking on in its lane ahead of it, or standing where it walks, cost for as long as they
last; passing behind it costs nothing, so of two ways round a walker the one behind it
wins unless the other is better by more (a social convention that costs little time).

Unlike ``lead`` (discs of the path ahead scored by urgency and kept out of by the step
guard, which made the robot slow), this is a bounded cost on the deviation's scale: it
chooses between ways out, it never forbids one. Only persons (bodies that do not plan,
walking faster than ``standing_speed``, not shapes) count, so worlds without people do not
change. The stadium is convex, so the line's time inside is one interval: the union of
the intervals inside the two end discs and inside the rectangle between them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import body_plans

#: a time far beyond any horizon, for "always" (a line at rest relative to the person)
FOREVER = 1e9


class Lanes(NamedTuple):
    """Per (agent, walking person) pair: the agent's row, the person's position relative
    to the agent (d), its velocity and the stadium's radius rho."""

    i: np.ndarray
    d: np.ndarray
    v: np.ndarray
    rho: np.ndarray


def lane_pairs(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
               p: Mapping[str, Any]) -> Lanes | None:
    """The pairs (i, j, d) whose body is a walking person, or None (``lane`` off, or
    nobody walks)."""
    if p.get("lane") is None or float(p["w_lane"]) == 0.0 or len(i) == 0:
        return None
    v = inp.body_v[j]
    walking = ~body_plans(inp)[j] & (np.hypot(v[:, 0], v[:, 1]) > float(p["standing_speed"]))
    if inp.body_capsule is not None:
        walking &= inp.body_capsule[j] < 0
    if inp.body_horizon is not None:  # not a turning shape's corner (``sweep``)
        walking &= np.isnan(inp.body_horizon[j])
    if not walking.any():
        return None
    li = i[walking]
    return Lanes(li, d[walking], v[walking], inp.radius[li] + float(p["lane_radius"]))


def _slab(x0: np.ndarray, w: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float
          ) -> tuple[np.ndarray, np.ndarray]:
    """The times t with lo <= x0 + w t <= hi (lo > hi when none)."""
    still = w == 0.0
    ws = npf.where(still, 1.0, w)
    t1, t2 = (lo - x0) / ws, (hi - x0) / ws
    inside = (x0 >= lo) & (x0 <= hi)
    a = npf.where(still, npf.where(inside, -FOREVER, FOREVER), np.minimum(t1, t2))
    b = npf.where(still, npf.where(inside, FOREVER, -FOREVER), np.maximum(t1, t2))
    return a, b


def _disc(x0: np.ndarray, y0: np.ndarray, wx: np.ndarray, wy: np.ndarray, rho: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """The times t with |(x0, y0) + (wx, wy) t| <= rho (lo > hi when none)."""
    A = wx * wx + wy * wy
    B = x0 * wx + y0 * wy
    C = x0 * x0 + y0 * y0 - rho * rho
    disc = B * B - A * C
    moving = A > 0.0
    As = npf.where(moving, A, 1.0)
    s = np.sqrt(np.maximum(disc, 0.0))
    ok = moving & (disc > 0.0)
    still_in = ~moving & (C < 0.0)
    lo = npf.where(ok, (-B - s) / As, npf.where(still_in, -FOREVER, FOREVER))
    hi = npf.where(ok, (-B + s) / As, npf.where(still_in, FOREVER, -FOREVER))
    return lo, hi


def time_inside(rx: np.ndarray, ry: np.ndarray, wx: np.ndarray, wy: np.ndarray,
                vx: np.ndarray, vy: np.ndarray, rho: np.ndarray, lane: float,
                horizon: float) -> np.ndarray:
    """How long, within [0, horizon], the point (rx, ry) + (wx, wy) t stays within rho of
    the segment from 0 to (vx, vy) lane (arrays broadcast together; v nonzero)."""
    sp = np.sqrt(vx * vx + vy * vy)
    ux, uy = vx / sp, vy / sp
    a0, b0 = rx * ux + ry * uy, ry * ux - rx * uy  # along the path, across it
    wa, wb = wx * ux + wy * uy, wy * ux - wx * uy
    ell = sp * lane
    s1, s2 = _slab(a0, wa, 0.0, ell)
    r1, r2 = _slab(b0, wb, -rho, rho)
    box_lo, box_hi = np.maximum(s1, r1), np.minimum(s2, r2)
    d1, d2 = _disc(a0, b0, wa, wb, rho)
    e1, e2 = _disc(a0 - ell, b0, wa, wb, rho)
    lo, hi = np.full(np.broadcast(box_lo, d1).shape, FOREVER), np.full(d1.shape, -FOREVER)
    for x, y in ((box_lo, box_hi), (d1, d2), (e1, e2)):
        some = x < y
        lo = npf.where(some, np.minimum(lo, x), lo)
        hi = npf.where(some, np.maximum(hi, y), hi)
    return np.maximum(0.0, np.minimum(hi, horizon) - np.maximum(lo, 0.0))


def col(x: np.ndarray) -> np.ndarray:
    """x as a (p, 1) column."""
    return x[:, None]


def lane_costs(cand: np.ndarray, lanes: Lanes, n: int, p: Mapping[str, Any]
               ) -> np.ndarray:
    """(n, K) ``w_lane`` * the candidates' time (s) in the persons' paths ahead within
    ``lane_horizon``, summed over the persons (rows of ``lanes.i``
    index the candidates' agents)."""
    out = np.zeros(cand.shape[:2])
    if len(lanes.i) == 0:
        return out
    h = float(p["lane_horizon"])
    c = cand[lanes.i]  # (pairs, K, 2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = time_inside(col(-lanes.d[:, 0]), col(-lanes.d[:, 1]),
                        c[..., 0] - col(lanes.v[:, 0]), c[..., 1] - col(lanes.v[:, 1]),
                        col(lanes.v[:, 0]), col(lanes.v[:, 1]), col(lanes.rho),
                        float(p["lane"]), h)
    np.add.at(out, lanes.i, t)
    return out * float(p["w_lane"])


def lane_hot(v_apf: np.ndarray, lanes: Lanes | None, n: int, p: Mapping[str, Any]
             ) -> np.ndarray:
    """(n,) agents whose APF command itself enters a person's path ahead: their
    candidates must be scored even when no cone threatens."""
    if lanes is None:
        return np.zeros(n, bool)
    return lane_costs(v_apf[:, None, :], lanes, n, p)[:, 0] > 0.0


def hot_lanes(lanes: Lanes | None, hot: np.ndarray) -> Lanes | None:
    """The pairs of the hot agents, each agent renumbered to its row among them."""
    if lanes is None:
        return None
    keep = hot[lanes.i]
    return Lanes((np.cumsum(hot) - 1)[lanes.i[keep]], lanes.d[keep], lanes.v[keep],
                 lanes.rho[keep])
