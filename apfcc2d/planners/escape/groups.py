"""``group_gap``: the way round a group of people standing together, for APF-CC's union
escape.

People who stand closer than ``group_gap`` (surface to surface) to one another talk, queue
or wait together (a group: those linked by such gaps); walking through it is the intrusion
social-navigation benchmarks count (Francis et al. 2023, "leaving group"), and the cones
alone allow it wherever a gap is wide enough for the robot's disc: a robot leaving a group
of three cut through its middle with 0.2 m to spare, and under noisy sensing (tracks'
discs grown by their spread) the gaps closed behind it and it stayed inside. An agent
outside a group (its people span less than half a turn as the agent sees them) whose
straight way to its goal passes through the group's discs, grown by the agent's radius
and margin, is attracted instead toward a point as far away past the group's nearer side
(the tangent to those discs; ``detour``). An agent inside a group, or whose goal is within
``group_gap`` of one of its people (joining it), or whose way round meets a wall (people
waiting either side of a door), keeps its goal. Only bodies that do not plan, are persons
(``PlannerInput.body_person``) and move slower than ``group_speed`` count. A cost on
candidates that cross a gap was tried instead: the agent then stood at the gap, where the
attraction still pulled it through (a local minimum), so the attraction itself leads round.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from apfcc2d.planners.capsules import segment_distance
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import body_plans

#: rad: how much longer the side an agent already moves toward may be and still be kept
KEEP = np.pi / 4


def _standing(inp: PlannerInput, j: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """(pairs,) bodies that are persons standing (not planning, not shapes)."""
    v = inp.body_v[j]
    keep = j < len(inp.body_person)  # rows appended after (virtual discs) are no one
    keep[keep] = inp.body_person[j[keep]]
    keep &= ~body_plans(inp)[j]
    keep &= np.hypot(v[:, 0], v[:, 1]) <= float(p["group_speed"])
    if inp.body_capsule is not None:
        keep &= inp.body_capsule[j] < 0
    return keep


def _groups(i: np.ndarray, q: np.ndarray, r: np.ndarray, gap: float) -> np.ndarray:
    """(k,) each standing person's group (the least row linked to it by gaps under
    ``gap``, among the people its agent sees: rows i, sorted by agent); -1 for one
    standing alone. Labels spread one link a round (a handful of rounds: groups are
    small)."""
    d = np.hypot(q[:, None, 0] - q[None, :, 0], q[:, None, 1] - q[None, :, 1])
    near = (d - r[:, None] - r[None, :] < gap) & (i[:, None] == i[None, :])
    np.fill_diagonal(near, False)
    label = np.arange(len(i))
    while True:  # rounds of the spread, not agents or pairs
        nxt = np.minimum(label, np.where(near, label[None, :], len(i)).min(axis=1))
        if np.array_equal(nxt, label):
            break
        label = nxt
    return np.where(near.any(axis=1), label, -1)


def detour(inp: PlannerInput, i: np.ndarray, j: np.ndarray, p: Mapping[str, Any]
           ) -> PlannerInput:
    """``inp`` with the goal of each agent whose straight way to it passes through a group
    of people standing together replaced by a point as far away past the group's nearer
    side; none changed (or ``group_gap`` 0, or no one is a person): ``inp`` itself."""
    gap = float(p.get("group_gap") or 0.0)
    if not gap or inp.body_person is None or len(i) < 2:
        return inp
    s = np.flatnonzero(_standing(inp, j, p))
    if len(s) < 2:
        return inp
    order = np.argsort(i[s], kind="stable")
    si, sj = i[s][order], j[s][order]
    label = _groups(si, inp.body_q[sj], inp.body_r[sj], gap)
    keep = label >= 0
    if not keep.any():
        return inp
    e = inp.goal - inp.q
    far = np.hypot(e[:, 0], e[:, 1])
    turn, reach = _round(inp, e, far, si[keep], sj[keep], label[keep], gap,
                         float(p["margin"]))
    moved = np.isfinite(turn)
    if not moved.any():
        return inp
    c, s_ = np.cos(np.where(moved, turn, 0.0)), np.sin(np.where(moved, turn, 0.0))
    way = np.stack([c * e[:, 0] - s_ * e[:, 1], s_ * e[:, 0] + c * e[:, 1]], axis=1)
    moved &= ~_walled(inp, way * (np.minimum(reach, far) / np.maximum(far, 1e-12))[:, None],
                      moved)
    if not moved.any():
        return inp
    return replace(inp, goal=np.where(moved[:, None], inp.q + way, inp.goal))


def _round(inp: PlannerInput, e: np.ndarray, far: np.ndarray, ag: np.ndarray, j: np.ndarray,
           label: np.ndarray, gap: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(n,) each agent's turn (rad) from its goal's direction to the nearer side of the
    group its way passes through (inf: none), and how far that group's farthest person
    is (``e``, ``far``: each agent's way to its goal and its length). Seen from the agent,
    each person's disc grown by the agent's radius and margin spans its bearing
    +- asin(R / distance); a group spans the widest either side."""
    g = e[ag] / np.maximum(far[ag], 1e-12)[:, None]
    w = inp.body_q[j] - inp.q[ag]
    dist = np.hypot(w[:, 0], w[:, 1])
    phi = np.arctan2(g[:, 0] * w[:, 1] - g[:, 1] * w[:, 0], g[:, 0] * w[:, 0] + g[:, 1] * w[:, 1])
    half = np.arcsin(np.clip((inp.body_r[j] + inp.radius[ag] + margin)
                             / np.maximum(dist, 1e-12), 0.0, 1.0))
    grp, first, label = np.unique(label, return_index=True, return_inverse=True)
    k, owner = len(grp), ag[first]  # a group's people are one agent's (its own view)
    lo, hi = _span(label, phi - half, phi + half, k)
    clo, chi = _span(label, phi, phi, k)  # the centres' bearings alone
    near, reach = _span(label, dist, dist, k)
    joins = np.zeros(k, bool)
    to_goal = np.hypot(*(inp.goal[ag] - inp.body_q[j]).T) - inp.body_r[j]
    np.logical_or.at(joins, label, to_goal <= gap)
    # the way passes through the grown discs' span, the agent is outside (the centres span
    # less than half a turn), the group is before the goal, and the goal not by it
    blocks = (lo < 0) & (hi > 0) & (chi - clo < np.pi) & (near < far[owner]) & ~joins
    return _nearer_side(inp, e, owner[blocks], lo[blocks], hi[blocks], reach[blocks])


def _span(label: np.ndarray, low: np.ndarray, high: np.ndarray, k: int
          ) -> tuple[np.ndarray, np.ndarray]:
    """(k,) the least of ``low`` and the largest of ``high`` over each group's rows."""
    lo, hi = np.full(k, np.inf), np.full(k, -np.inf)
    np.minimum.at(lo, label, low)
    np.maximum.at(hi, label, high)
    return lo, hi


def _nearer_side(inp: PlannerInput, e: np.ndarray, ag: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) the turn to the nearer side of each agent's blocking group (inf: none; two
    groups in the way: the largest turn, either way), and that group's reach. The nearer
    side, unless the agent already moves toward the other one and it is not longer by more
    than ``KEEP`` (two nearly equal sides would swap places every step)."""
    side = e[ag, 0] * inp.v[ag, 1] - e[ag, 1] * inp.v[ag, 0]
    left = np.where(side > 0, hi <= -lo + KEEP, np.where(side < 0, hi + KEEP < -lo, hi <= -lo))
    t = np.where(left, hi, lo)
    turn, out = np.full(inp.n, np.inf), np.zeros(inp.n)
    order = np.argsort(-np.abs(t), kind="stable")  # the widest turn wins per agent
    a, tt, rr = ag[order], t[order], reach[order]
    uniq, at = np.unique(a, return_index=True)
    turn[uniq], out[uniq] = tt[at], rr[at]
    return turn, out


def _walled(inp: PlannerInput, step: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(n,) the agents ``rows`` whose way round, q -> q + step, meets a wall (a shape
    within its radius, or the bounds): people waiting either side of a door leave no way
    round, and the agent passes between them."""
    out = np.zeros(inp.n, bool)
    end = inp.q + step
    if inp.bounds is not None:
        lo, hi = inp.bounds[0] + inp.radius[:, None], inp.bounds[1] - inp.radius[:, None]
        out |= np.any((end < lo) | (end > hi), axis=1)
    caps = inp.caps
    if len(caps) and len(caps.pair_i):
        pick = rows[caps.pair_i]
        ci, cc = caps.pair_i[pick], caps.pair_c[pick]
        d = segment_distance(inp.q[ci], end[ci], caps.a[cc], caps.b[cc]) - caps.r[cc]
        np.logical_or.at(out, ci, d <= inp.radius[ci])
    return out & rows
