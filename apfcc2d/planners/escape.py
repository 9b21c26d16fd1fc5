"""APF-CC's cone force chosen against the union of all cones (``escape: "union"``).

The paper's F_CC adds one tangent-normal push per cone. With several cones at once (a
crowd) those pushes can steer the command into a third cone or cancel out, and a constant
push of size mu cannot brake. Here the fusion stays ``F = F_att + F_rep + F_CC``, but F_CC
is found against every cone at once: it is the step that takes the APF command
``v_apf = clip(F_att + F_rep, max_speed)`` to the best velocity of a fixed candidate set
(``headings`` x ``speeds`` around v_apf, v_apf itself, and standing still), scored as one
(pairs x candidates) array:

    cost(c) = |c - v_apf|                                stay with what the field asks
            + w_ttc * sum_cones (1/ttc(c) - 1/horizon)+  urgency of entering the cones
            + inf if c may touch a body within dt        never into a body this step

ttc(c) is the time until c carries the agent onto a body's enlarged disc, the body moving
on at its current velocity (the velocity obstacle of van den Berg et al.; the sampled cost
is that of RVO2's first version and of time-to-collision forces, Karamouzas et al. 2014).
The step guard checks a body's straight motion over dt; against a partner that plans too
(``guard_reciprocal``), whose choice this step cannot be predicted, the agent keeps to its
half of the surface gap instead, so two agents that both do cannot touch at any dt. The
guard is strict (unless every candidate fails it): no urgency, however large, buys a touch.
When v_apf lies in no cone within the horizon it is its own best candidate and F_CC = 0:
away from everybody the planner is the APF. Braking is part of the set (slower speeds, and
zero), so an agent slows, waits or backs off when no full-speed way out exists.

Each choice is a parameter of ``apfcc`` (see ``apfcc.APFCC_PARAMS``). No Python loop over
agents or pairs: only over memory blocks of about ``block`` pairs. With numba installed the
same choice runs as fused kernels (``escape_numba.choose_numba``, bit for bit this
module's ``choose_numpy``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import cache
from typing import Any, NamedTuple

import numpy as np

from .base import PlannerInput, PlannerOutput, clip_norm
from .escape_walls import wall_costs, wall_hot
from .geometry import collision_cones


def arrive_attraction(inp: PlannerInput, arrive: float) -> np.ndarray:
    """``arrive``: attraction as a speed profile, max_speed toward the goal, ramping to 0
    only within ``arrive`` metres (eq. 5's -k e crawls over its last few metres)."""
    e = inp.goal - inp.q
    dist = np.hypot(e[:, 0], e[:, 1])
    s = inp.max_speed * np.minimum(1.0, dist / arrive)
    return e * (s / np.maximum(dist, 1e-12))[:, None]


@dataclass
class Prediction:
    """Per pair, what the candidates' time to collision needs (rows sorted by agent)."""

    i: np.ndarray  # agent
    d: np.ndarray  # (p, 2) agent -> body
    scale: np.ndarray  # 2 for a reciprocal partner (it does half), else 1
    offset: np.ndarray  # (p, 2) w = scale * c - offset
    touch: np.ndarray  # radius sum
    standing: np.ndarray
    parked: np.ndarray  # standing and not an agent: its disc does not grow
    horizon: np.ndarray
    to_goal: np.ndarray  # the agent's distance to its goal
    half: np.ndarray  # the step guard keeps the agent to its half of the gap (a partner)
    room: np.ndarray  # |d| max(|d| - touch, 0) / 2: c . d dt beyond it crosses the half gap
    # (0 when the discs overlap, as a perceived, grown body may: then no closing at all)

    def rows(self, sel) -> Prediction:
        return Prediction(**{k: v[sel] for k, v in self.__dict__.items()})


def body_plans(inp: PlannerInput) -> np.ndarray:
    """(m,) bool: bodies that plan (agents), which share the avoidance (RVO)."""
    if inp.body_agent is not None:
        return inp.body_agent
    plans = np.zeros(len(inp.body_q), bool)
    plans[inp.self_body] = True
    return plans


def predict(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
            p: Mapping[str, Any], v_apf: np.ndarray) -> Prediction:
    """Constant-velocity predictions of the seen bodies, with the reciprocity and horizons
    that ``reciprocal``, ``horizon`` and ``horizon_standing`` ask for. A reciprocal pair's
    apex is (v_apf + v_j) / 2, RVO's with the agent's APF command for its own velocity: a
    choice that does not feed on the agent's own last choice cannot flip every step."""
    vb = inp.body_v[j] if p["predict"] == "constant_velocity" else np.zeros_like(d)
    plans = body_plans(inp)[j]
    recip = plans if p["reciprocal"] else np.zeros(len(i), bool)
    standing = np.hypot(vb[:, 0], vb[:, 1]) <= float(p["standing_speed"])
    parked = standing & ~plans  # a slow agent in a jam is planning, not parked
    h = float(p["horizon"])
    hs = h if p["horizon_standing"] is None else float(p["horizon_standing"])
    e = inp.goal[i] - inp.q[i]
    touch = inp.radius[i] + inp.body_r[j]
    D = np.hypot(d[:, 0], d[:, 1])
    half = recip & (p["guard_reciprocal"] == "half_gap")
    return Prediction(i, d, np.where(recip, 2.0, 1.0),
                      vb + np.where(recip[:, None], inp.v[i], 0.0),
                      touch, standing, parked, np.where(parked, hs, h),
                      np.hypot(e[:, 0], e[:, 1]), half, 0.5 * D * np.maximum(D - touch, 0.0))


def _entry_rate(a, b, cc, R, g, icc):
    """1 / the first t >= 0 with |d - w t| <= R + g t, for pairs outside the disc (cc > 0):
    the smaller root of (a - g^2) t^2 - 2 (b + R g) t + cc is cc / (B + sqrt(disc)), so its
    inverse is (B + sqrt(disc)) / cc, a product with icc = 1 / cc (per pair): no division
    per candidate. 0: never."""
    A, B = a - g * g, b + R * g
    disc = B * B - A * cc
    sq = np.sqrt(np.maximum(disc, 0.0))
    return np.where(((B > 0) & (disc > 0)) | (A < -1e-9), (B + sq) * icc, 0.0)


def _inside_rate(a, b, cc, R, g):
    """The rate of a pair within its enlarged disc (cc <= 0, rare): inf while closing, else
    1 / ``_entry_time``."""
    ttc = np.where(b > 0, 0.0, _entry_time(a, b, cc, R, g))
    return np.where(ttc > 0, 1.0 / np.where(ttc > 0, ttc, 1.0), np.inf)


def _entry_time(a, b, cc, R, g):
    """First t >= 0 with |d - w t| <= R + g t: the roots of (a - g^2) t^2 - 2 (b + R g) t
    + cc; inf if never."""
    A, B = a - g * g, b + R * g
    disc = B * B - A * cc
    sq = np.sqrt(np.maximum(disc, 0.0))
    small = np.abs(A) < 1e-9
    root = np.where(small, np.where(B > 0, cc / np.maximum(2 * B, 1e-12), np.inf),
                    (B - sq) / np.where(small, 1.0, A))
    hit = np.where(small, B > 0, np.where(A > 0, (B > 0) & (disc > 0), True))
    return np.where(hit & (root >= 0), root, np.inf)


def collision_rate(cx: np.ndarray, cy: np.ndarray, q: Prediction, p: Mapping[str, Any],
                   dt: float = 0.0) -> tuple[np.ndarray, np.ndarray | None]:
    """(pairs, K): 1 / the time at which each candidate (cx, cy) reaches the pair's
    enlarged disc, which grows by ``margin_growth`` per second for moving bodies (0: never,
    inf: inside and closing); and, if dt > 0, whether it touches the body within dt. The
    inverse needs no division and orders the same: ttc < h is rate > 1 / h."""
    d = q.d
    wx = q.scale[:, None] * cx - q.offset[:, 0:1]
    wy = q.scale[:, None] * cy - q.offset[:, 1:2]
    R = (q.touch + float(p["margin"]))[:, None]
    D2 = (d[:, 0] ** 2 + d[:, 1] ** 2)[:, None]
    a = np.maximum(wx * wx + wy * wy, 1e-12)
    b = wx * d[:, 0:1] + wy * d[:, 1:2]  # closing speed * D
    cc = D2 - R * R
    g = np.where(q.parked, 0.0, float(p["margin_growth"]))[:, None]
    out = cc[:, 0] > 0
    rate = _entry_rate(a, b, cc, R, g, 1.0 / np.where(out[:, None], cc, 1.0))
    if not out.all():
        rate = np.where(out[:, None], rate, _inside_rate(a, b, cc, R, g))
    if p["goal_aware"] and q.standing.any():  # the goal comes first: that cone is moot
        moot = (rate > 0) & (q.to_goal[:, None] * rate <= np.sqrt(cx * cx + cy * cy))
        rate = np.where(q.standing[:, None] & moot, 0.0, rate)
    if dt <= 0:
        return rate, None
    t2 = (q.touch ** 2)[:, None]
    # the least gap within dt: at the closest approach b / a, or at dt if that lies beyond
    end = D2 - 2 * dt * b + dt * dt * a < t2
    hit = (b > 0) & np.where(b >= a * dt, end, (D2 - t2) * a < b * b)
    if q.half.any():  # ``guard_reciprocal``: a partner's own choice is not predicted
        own = (cx * d[:, 0:1] + cy * d[:, 1:2]) * dt > q.room[:, None]
        hit = np.where(q.half[:, None], own, hit)
    return rate, hit


def urgency(rate: np.ndarray, horizon: np.ndarray) -> np.ndarray:
    """1/ttc - 1/horizon where positive, 1/ttc capped at 1e6 (a collision now)."""
    return np.maximum(0.0, np.minimum(rate, 1e6) - 1.0 / horizon[:, None])


def heading_order(headings: int) -> np.ndarray:
    """Steps of 2 pi / headings from the APF direction, 0, -1, +1, -2, +2, ...: among equal
    costs the smaller turn wins, and the right-hand one (clockwise) before the left. This is
    the deterministic tie-break of exactly symmetric meetings: pass on the right."""
    k = np.arange(1, headings)
    steps = np.where(k % 2 == 1, -(k + 1) // 2, k // 2)
    return np.r_[0, steps]


def directions(inp: PlannerInput, v_apf: np.ndarray, headings: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 2) unit of v_apf's direction (the goal's, for an agent the field leaves at rest)
    and the cos and sin of the ``headings`` rotations from it, in ``heading_order``."""
    sp = np.hypot(v_apf[:, 0], v_apf[:, 1])
    base = np.where((sp > 1e-9)[:, None], v_apf, inp.goal - inp.q)
    bl = np.hypot(base[:, 0], base[:, 1])
    u = np.where((bl > 0)[:, None], base / np.where(bl > 0, bl, 1.0)[:, None], [1.0, 0.0])
    th = 2 * np.pi * heading_order(headings) / headings  # rotations of u: no trig per agent
    return u, np.cos(th), np.sin(th)


def candidates(inp: PlannerInput, v_apf: np.ndarray, headings: int, speeds: int
               ) -> np.ndarray:
    """(n, K, 2): v_apf, standing still, then ``headings`` x ``speeds`` velocities spread
    evenly from v_apf's direction (``directions``)."""
    n = inp.n
    u, cos, sin = directions(inp, v_apf, headings)
    ct, st = cos[None, :], sin[None, :]
    ux, uy = u[:, 0:1], u[:, 1:2]
    lev = inp.max_speed[:, None] * (np.arange(1, speeds + 1) / speeds)[None, :]
    buf = np.empty((2, n, 2 + headings * speeds))  # x and y planes: cand[..., 0] contiguous
    buf[:, :, 0] = v_apf.T
    buf[:, :, 1] = 0.0
    for plane, unit in ((buf[0], ux * ct - uy * st), (buf[1], uy * ct + ux * st)):
        np.multiply(unit[:, :, None], lev[:, None, :],  # the x and y planes, not agents
                    out=plane[:, 2:].reshape(n, headings, speeds))
    return buf.transpose(1, 2, 0)


def _blocks(i: np.ndarray, block: int | None) -> np.ndarray:
    """Cut points of the (sorted) pair rows into blocks of whole agents, ~block rows each:
    the (pairs x K) temporaries stay small (memory blocking only: the same result)."""
    starts = np.flatnonzero(np.r_[True, i[1:] != i[:-1]])
    size = int(block) if block else len(i)
    at = np.searchsorted(starts, np.arange(0, len(i), size))  # first agent at or past
    cuts = np.unique(starts[at[at < len(starts)]])
    return np.r_[cuts, len(i)]


def pair_terms_numpy(inp: PlannerInput, cand: np.ndarray, q: Prediction,
                     p: Mapping[str, Any], guard: bool
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Per agent with pairs in ``q`` (rows sorted by agent): the agent, its pairs' urgency
    of each candidate (summed in ``np.add.reduceat``'s order, or the max) and the step-guard
    hits (None without the guard), scored block by block."""
    cx, cy = cand[..., 0], cand[..., 1]
    red = np.add if p["ttc_aggregate"] == "sum" else np.maximum
    rows, urg, hits = [], [], []
    cuts = _blocks(q.i, p["block"])
    for lo, up in zip(cuts[:-1], cuts[1:], strict=True):  # memory blocks, not agents
        sub = q.rows(slice(lo, up))
        rate, hit = collision_rate(cx[sub.i], cy[sub.i], sub, p, inp.dt if guard else 0.0)
        u = urgency(rate, sub.horizon)
        st = np.flatnonzero(np.r_[True, sub.i[1:] != sub.i[:-1]])
        rows.append(sub.i[st])
        urg.append(red.reduceat(u, st, axis=0))
        if guard:
            hits.append(np.logical_or.reduceat(hit, st, axis=0))
    return np.concatenate(rows), np.concatenate(urg), (np.concatenate(hits) if guard else None)


@cache
def _fused_kernel() -> Callable[..., Any] | None:
    """``escape_numba.choose_numba`` if numba is installed (and APFCC2D_NUMBA is not 0):
    ``choose_numpy``'s choices, bit for bit, many times faster."""
    if os.environ.get("APFCC2D_NUMBA", "1") == "0":
        return None
    try:
        from .escape_numba import choose_numba
    except ImportError:
        return None
    return choose_numba


def candidate_costs(inp: PlannerInput, cand: np.ndarray, v_apf: np.ndarray, q: Prediction,
                    p: Mapping[str, Any], guard: bool) -> np.ndarray:
    """(n, K) cost of every candidate of the agents that have pairs in ``q``."""
    cx, cy = cand[..., 0], cand[..., 1]
    ex, ey = cx - v_apf[:, 0:1], cy - v_apf[:, 1:2]
    cost = np.sqrt(ex * ex + ey * ey)  # |c - v_apf| (np.hypot is several times slower)
    walls = inp.bounds is not None and bool(p["walls"])
    urg, bad = wall_costs(inp, cand, p, guard)
    if len(q.i):
        rows, u, hit = pair_terms_numpy(inp, cand, q, p, guard)
        if not walls and len(rows) == len(urg):  # every row scored, nothing to merge into
            urg, bad = u, (hit if guard else bad)  # 0 + u and False | hit: the same bits
        else:
            red = np.add if p["ttc_aggregate"] == "sum" else np.maximum
            urg[rows] = red(urg[rows], u)
            if guard:
                bad[rows] |= hit
    cost += float(p["w_ttc"]) * urg
    return np.where(bad & ~bad.all(axis=1, keepdims=True), np.inf, cost)


def threatened(inp: PlannerInput, v_apf: np.ndarray, q: Prediction, p: Mapping[str, Any],
               guard: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pairs whose cone holds v_apf within the horizon (``in_cone``), and those v_apf
    touches this step too (the threat); the cones counted per agent; the agents inside an
    enlarged disc. Only the threatened agents need their candidates scored: the others keep
    v_apf (cost 0, the least)."""
    rate, hit = collision_rate(v_apf[q.i, 0:1], v_apf[q.i, 1:2], q, p,
                               inp.dt if guard else 0.0)
    in_cone = rate[:, 0] > 1.0 / q.horizon
    R = q.touch + float(p["margin"])
    inside = np.einsum("pc,pc->p", q.d, q.d) <= R * R
    threat = in_cone | (hit[:, 0] if guard else False)
    return threat, in_cone, np.bincount(q.i[in_cone], minlength=inp.n), np.bincount(
        q.i[inside], minlength=inp.n)


TIE = 1e-9  # costs this close are a tie, whatever the rounding of each agent's own frame


def first_best(cost: np.ndarray) -> np.ndarray:
    """Per row, the first candidate within TIE of the least cost. A symmetric meeting gives
    both agents the same costs up to rounding; comparing with a tolerance lets the order
    (``heading_order``: right first) decide for both alike, so they pass on the right
    instead of dodging to the same side and back every step."""
    return np.argmax(cost <= cost.min(axis=1, keepdims=True) + TIE, axis=1)


class Choice(NamedTuple):
    """The union escape's decision for every agent of a step."""

    best: np.ndarray  # (n,) index of the chosen candidate (0: v_apf itself)
    v_star: np.ndarray  # (n, 2) the chosen velocity
    act: np.ndarray  # (p,) pairs whose cone v_star lies in within the horizon
    R: np.ndarray  # (p,) each pair's enlarged radius
    n_cones: np.ndarray  # (n,) cones holding v_apf within the horizon
    n_inside: np.ndarray  # (n,) enlarged discs the agent is inside


def hot_input(inp: PlannerInput, h: np.ndarray) -> PlannerInput:
    """The agents h alone (their rows of the per-agent fields)."""
    return replace(inp, q=inp.q[h], v=inp.v[h], goal=inp.goal[h], radius=inp.radius[h],
                   max_speed=inp.max_speed[h], self_body=inp.self_body[h])


def choose_numpy(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
                 d: np.ndarray, p: Mapping[str, Any], guard: bool) -> Choice:
    """Each hot agent's best candidate against the pairs (i, j, d) (rows sorted by agent),
    scored on the hot agents' rows alone: every row's costs are its own elementwise
    arithmetic, so the others' absence changes no bit, and an agent that is not hot keeps
    v_apf (candidate 0, cost 0, the least)."""
    n = inp.n
    q = predict(inp, i, j, d, p, v_apf)
    n_cones = n_inside = np.zeros(n, np.int64)
    hot = wall_hot(inp, v_apf, p, guard)
    if len(q.i):
        threat, _, n_cones, n_inside = threatened(inp, v_apf, q, p, guard)
        hot[q.i[threat]] = True
    best, v_star = np.zeros(n, np.intp), v_apf.copy()
    if hot.any():
        h = np.flatnonzero(hot)
        sub = hot_input(inp, h)
        qh = q.rows(hot[q.i])
        qh.i = (np.cumsum(hot) - 1)[qh.i]  # agent -> its row among the hot ones
        cand = candidates(sub, v_apf[h], int(p["headings"]), int(p["speeds"]))
        best[h] = first_best(candidate_costs(sub, cand, v_apf[h], qh, p, guard))
        v_star[h] = cand[np.arange(len(h)), best[h]]
    rate, _ = collision_rate(v_star[q.i, 0:1], v_star[q.i, 1:2], q, p)
    return Choice(best, v_star, rate[:, 0] > 1.0 / q.horizon, q.touch + float(p["margin"]),
                  n_cones, n_inside)


def union_escape(inp: PlannerInput, f_att: np.ndarray, f_rep: np.ndarray, i: np.ndarray,
                 j: np.ndarray, d: np.ndarray, p: Mapping[str, Any]) -> PlannerOutput:
    """F = F_att + F_rep + F_CC with F_CC chosen against the union of the cones."""
    F = f_att + f_rep
    v_apf = clip_norm(F, inp.max_speed)
    if len(i) > 1 and (i[1:] < i[:-1]).any():  # rows by agent, for per-agent reductions
        order = np.argsort(i, kind="stable")
        i, j, d = i[order], j[order], d[order]
    guard = bool(p["step_guard"]) and inp.dt > 0
    c = (_fused_kernel() or choose_numpy)(inp, v_apf, i, j, d, p, guard)
    f_cc = np.where((c.best == 0)[:, None], 0.0, c.v_star - F)
    out = PlannerOutput(command=F + f_cc, f_att=f_att, f_rep=f_rep, f_cc=f_cc,
                        n_cones=c.n_cones, n_inside=c.n_inside)
    if c.act.any():  # the cones the chosen velocity still lies in, for the video
        a, jj, R = i[c.act], j[c.act], c.R[c.act]
        cones = collision_cones(d[c.act], c.v_star[a] - inp.body_v[jj], R)
        out.cone_i = a
        out.cone_a = inp.body_q[jj] + R[:, None] * cones.right
        out.cone_b = inp.body_q[jj] + R[:, None] * cones.left
    return out


def closing_pairs(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray
                  ) -> np.ndarray:
    """``rep_closing_only``: pairs the agent still closes in on; a body passing by or
    moving away does not deflect it."""
    return np.einsum("pc,pc->p", inp.v[i] - inp.body_v[j], d) > 0

