"""The union escape's choice in numpy (``choose_numpy``): the reference back end, always
available; ``numba_path`` gives the same bits as fused kernels.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.bounds import guarded, wall_costs, wall_gaps, wall_hot
from apfcc2d.planners.escape.common import (
    COLUMNS,
    TIE,
    Choice,
    PairColumns,
    Prediction,
    candidates,
    directions,
    hot_input,
    person_warps,
    predict,
    scratch,
)
from apfcc2d.planners.escape.lanes import Lanes, hot_lanes, lane_costs, lane_hot, lane_pairs


def _entry_rate(a, b, k: PairColumns, tmp: np.ndarray) -> np.ndarray:
    """1 / the first t >= 0 with |d - w t| <= R + g t, for pairs outside the disc (cc > 0):
    the smaller root of (a - g^2) t^2 - 2 (b + R g) t + cc is cc / (B + sqrt(disc)), so its
    inverse is (B + sqrt(disc)) / cc, a product with icc = 1 / cc (per pair): no division
    per candidate. 0: never. The temporaries are (pairs, K): in the three scratch buffers
    ``tmp``, only the result is fresh."""
    A = np.subtract(a, k.gg, out=tmp[0])
    B = np.add(b, k.Rg, out=tmp[1])
    disc = np.multiply(B, B, out=tmp[2])
    ok = A < -1e-9
    disc -= np.multiply(A, k.cc, out=A)
    sq = np.maximum(disc, 0.0, out=A)
    np.sqrt(sq, out=sq)
    ok |= (B > 0) & (disc > 0)
    B += sq
    B *= k.icc
    return npf.where(ok, B, 0.0)


def _inside_rate(a, b, cc, R, g):
    """The rate of a pair within its enlarged disc (cc <= 0, rare): inf while closing, else
    1 / ``_entry_time``."""
    ttc = npf.where(b > 0, 0.0, _entry_time(a, b, cc, R, g))
    return npf.where(ttc > 0, 1.0 / npf.where(ttc > 0, ttc, 1.0), np.inf)


def _entry_time(a, b, cc, R, g):
    """First t >= 0 with |d - w t| <= R + g t: the roots of (a - g^2) t^2 - 2 (b + R g) t
    + cc; inf if never."""
    A, B = a - g * g, b + R * g
    disc = B * B - A * cc
    sq = np.sqrt(np.maximum(disc, 0.0))
    small = np.abs(A) < 1e-9
    closing = B > 0
    hit = closing & (disc > 0)  # where A > 0, else True: np.where's, in bool arithmetic
    hit |= ~(A > 0)
    if not npf.count_nonzero(small):  # no linear row (mostly): np.where's other branch
        root = (B - sq) / A
    else:
        root = npf.where(small, npf.where(closing, cc / np.maximum(2 * B, 1e-12), np.inf),
                        (B - sq) / npf.where(small, 1.0, A))
        hit = npf.where(small, closing, hit)
    return npf.where(hit & (root >= 0), root, np.inf)


def collision_rate(c: np.ndarray, q: Prediction, p: Mapping[str, Any], dt: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray | None]:
    """(pairs, K): 1 / the time at which each candidate reaches the pair's enlarged disc
    (``c``: (2, pairs, K), the candidates' x and y planes: the x and y halves of a term
    are one numpy call), which grows by ``margin_growth`` per second for moving bodies
    (``margin_growth_partner`` for a partner that plans too) (0: never,
    inf: inside and closing), sooner where the candidate ends at the bounds
    (``dead_end_rate``); and, if dt > 0, whether it touches the body within dt. The
    inverse needs no division and orders the same: ttc < h is rate > 1 / h. The per-pair
    terms come from ``Prediction.columns`` (a step's three calls share them); the
    temporaries live in ``scratch`` slots 0-4, the results are fresh."""
    k = q.columns()
    buf = scratch(c.shape[1:], 5)
    a, b = _closing(c, k, buf)
    rate = _entry_rate(a, b, k, buf[2:])
    if not k.all_out:
        rate = npf.where(k.out[:, None], rate, _inside_rate(a, b, k.cc, k.R, k.growth))
    if q.dead is not None and npf.count_nonzero(q.dead):
        # one context for the dead ends' divisions by zero (np.where's other branches) and
        # overflows (tw ~ 1e300 at speeds ~ 1e-300): each costs microseconds to enter
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            rate = dead_end_rate(rate, c, q, k)
    moot = p["goal_aware"] and k.any_standing
    whole = moot and (rate.size < GATHER or k.standing_rows is None)  # _moot on every row
    c2 = _speed2(c) if whole or q.goal is not None else None  # |c|^2, shared by both
    if moot:  # the goal comes first: that cone is moot
        rate = _moot(rate, c, c2, q, k)
    if q.goal is not None:  # ``goal_first``: a walker's cone past the goal is moot
        rate = goal_first(rate, c, q.goal, float(p["goal_first"]), c2)
    if dt <= 0:
        return rate, None
    return rate, _step_hits(c, a, b, q, k, dt, buf[2:])


def _speed2(c: np.ndarray) -> np.ndarray:
    """(pairs, K) cx * cx + cy * cy of the planes c (one product for both)."""
    sq = np.multiply(c, c)
    return np.add(sq[0], sq[1], out=sq[0])


def wall_time(c: np.ndarray, room: np.ndarray) -> np.ndarray:
    """(pairs, K) when each candidate (``c``: (2, pairs, K) planes) takes the agent to its
    bounds (inf: never; room: ``Prediction.wall_room``): both axes in each call. The
    caller silences the divisions by zero (np.where's other branch)."""
    lo, hi = room[:, 0:2].T[:, :, None], room[:, 2:4].T[:, :, None]  # (2, pairs, 1)
    t = npf.where(c > 0, hi / c, npf.where(c < 0, lo / c, np.inf))
    return np.maximum(np.minimum(t[0], t[1]), 0.0)


def dead_end_rate(rate: np.ndarray, c: np.ndarray, q: Prediction, k: PairColumns
                  ) -> np.ndarray:
    """A candidate ends where it meets the bounds: if that comes before its collision
    with a moving body that does not plan (``Prediction.dead``), the agent stands at the
    wall from then on and the body comes on, so the collision is at tw + the body's own
    entry time into the disc grown meanwhile, if that is sooner. Fleeing a body into a
    corner looked safe to the cone (its apex keeps going through the wall): so robots
    parked in ``corner_goals``' corners were run over (docs/crowdnav.md). On the dead rows
    alone where others are among them (map walls, standing bodies, partners): each
    element's arithmetic is its own, so the same bits. Only walls met within the
    horizon: one met later gives a rate of at most 1 / horizon, which every reader of
    the rates (the urgency, the cones within the horizon) reads as none, as it reads
    the rate it would raise."""
    dead = q.dead
    if int(npf.count_nonzero(dead)) == len(dead):
        return _dead_rows(rate, c, q.wall_room, k.table, q.horizon)
    s = dead.nonzero()[0]
    sub = rate[s]
    got = _dead_rows(sub, c[:, s], q.wall_room[s], k.table[s], q.horizon[s])
    if got is sub:  # no dead row's rate moved
        return rate
    out = rate.copy()
    out[s] = got
    return out


#: the ``PairColumns`` a dead end reads (a body that does not plan: the offset is its velocity)
_DEAD_COLUMNS = tuple(COLUMNS.index(c) for c in ("ox", "oy", "dx", "dy", "R", "growth"))


def _dead_rows(rate: np.ndarray, c: np.ndarray, room: np.ndarray, table: np.ndarray,
               horizon: np.ndarray) -> np.ndarray:
    """``dead_end_rate`` on rows that are all dead (``c``: their candidates' planes;
    ``table``: their ``PairColumns`` table, in ``COLUMNS``' order; ``horizon``: theirs);
    ``rate`` itself if none moves. A wall met at tw >= horizon is skipped: the dead end's
    rate 1 / (tw + tau) is then at most 1 / horizon (a sum of non-negative terms and a
    division round monotonically). The x and y halves of a term are one call each; the
    caller (``collision_rate``) silences divisions by zero and overflows."""
    tw = wall_time(c, room)
    # ttc = 1 / rate: a rate is +0.0 (never: 1 / +0.0 is inf), positive, inf or NaN (whose
    # max below is NaN, as the rate it keeps): np.where's guarded inverse, bit for bit
    mask = (1.0 / rate > tw) & (tw < horizon[:, None])
    if not npf.count_nonzero(mask):
        return rate
    # the rows' elements outside the mask make what the last where drops (their infs and
    # NaNs silenced by the caller): each element's arithmetic is its own
    cols = table[:, _DEAD_COLUMNS].T[:, :, None]  # (6, p, 1) columns
    v, dv, (R, g) = cols[0:2], cols[2:4], cols[4:6]  # (2, p, 1): velocity, offset d
    dw = dv - (c - v) * tw  # dx - (cx - vx) tw, and y
    Rw = R + g * tw
    vdw = v * dw
    b2 = -(vdw[0] + vdw[1])
    sq = np.multiply(dw, dw, out=dw)
    cc2 = sq[0] + sq[1] - Rw * Rw
    vx, vy = v
    tau = npf.where((cc2 <= 0) & (b2 > 0), 0.0, _entry_time(
        np.maximum(vx * vx + vy * vy, 1e-12), b2, cc2, Rw, g))
    end = tw + tau
    ahead = end > 0
    later = npf.where(ahead, 1.0 / npf.where(ahead, end, 1.0), np.inf)
    return npf.where(mask, np.maximum(rate, later), rate)


def _closing(c: np.ndarray, k: PairColumns, buf: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """|w|^2 (at least 1e-12) and w . d (closing speed * D) of w = scale c - offset, the
    same products and sums as written out, in buf[0] and buf[1] (buf[2] to buf[4]
    scratch); each product of both planes (``c``: (2, pairs, K)) one call."""
    w = np.multiply(k.scale, c, out=buf[1:3])  # (wx, wy)
    w -= k.offset2
    sq = np.multiply(w, w, out=buf[3:5])
    a = np.add(sq[0], sq[1], out=buf[0])
    np.maximum(a, 1e-12, out=a)
    w *= k.d2
    return a, np.add(w[0], w[1], out=w[0])  # b = wx dx + wy dy


#: (pairs, K) elements from which a rare branch gathers its own rows rather than running
#: over all of them (below, the gathers' calls cost more than the passes they save)
GATHER = 16384


def _moot(rate: np.ndarray, c: np.ndarray, c2: np.ndarray | None, q: Prediction,
          k: PairColumns) -> np.ndarray:
    """0 for a standing body's cone that the goal comes before (the candidate reaches its
    goal first; ``c``: the candidates' planes, ``c2`` their |c|^2 if made, as it is for a
    small block); on the standing rows alone (in place) for a large block."""
    if rate.size < GATHER or k.standing_rows is None:
        moot = (rate > 0) & (q.to_goal[:, None] * rate <= np.sqrt(c2))
        return npf.where(q.standing[:, None] & moot, 0.0, rate)
    s = k.standing_rows
    r = rate[s]
    c2 = _speed2(c[:, s]) if c2 is None else c2[s]
    moot = (r > 0) & (q.to_goal[s][:, None] * r <= np.sqrt(c2))
    rate[s] = npf.where(moot, 0.0, r)
    return rate


def goal_first(rate: np.ndarray, c: np.ndarray, goal: np.ndarray, within: float,
               c2: np.ndarray | None = None) -> np.ndarray:
    """0 where a candidate's straight path covers the agent's goal (|e - c t| <= r for
    some t > 0, e = goal - q: the earlier root t0 of |c|^2 t^2 - 2 (e . c) t + gcc, gcc =
    |e|^2 - r^2 > 0, exists and is positive) ``within`` seconds and before it enters
    the pair's disc (rate t0 < 1, as rate (e . c - sqrt(disc)) < |c|^2: no division):
    the agent arrives and stops there first (``goal_first``; ``goal``:
    ``Prediction.goal``, gcc < 0 off; ``c``: the candidates' (2, pairs, K) planes, ``c2``
    their |c|^2 if known)."""
    e, gcc = goal[:, 0:2].T[:, :, None], goal[:, 2:3]
    ecs = e * c
    ec = np.add(ecs[0], ecs[1], out=ecs[0])  # ex cx + ey cy
    c2 = _speed2(c) if c2 is None else c2
    disc = ec * ec - c2 * gcc
    with np.errstate(invalid="ignore"):
        t0 = ec - np.sqrt(disc)
        moot = (gcc > 0) & (ec > 0) & (disc >= 0) & (t0 <= within * c2) & (rate * t0 < c2)
    return npf.where(moot, 0.0, rate)


def _step_hits(c, a, b, q: Prediction, k: PairColumns, dt: float, tmp: np.ndarray
               ) -> np.ndarray:
    """Whether each candidate touches the pair's body within dt: the least gap within dt
    lies at the closest approach b / a, or at dt if that lies beyond. A partner of the
    guard (``guard_reciprocal``: its own choice is not predicted) is hit once the agent
    crosses its half of the gap instead. The where of the two cases is spelt in bool
    arithmetic (np.where on bools costs several passes); floats in the scratch ``tmp``."""
    if k.all_half:
        return _own_half(c, k.d2, k.room, dt, tmp)
    end = np.multiply(b, 2 * dt, out=tmp[0])  # D2 - 2 dt b + dt^2 a
    np.subtract(k.D2, end, out=end)
    end += np.multiply(a, dt * dt, out=tmp[1])
    beyond = b >= np.multiply(a, dt, out=tmp[1])
    hit = end < k.t2
    hit &= beyond
    far = np.multiply(k.far_t2, a, out=tmp[0]) < np.multiply(b, b, out=tmp[1])
    far &= ~beyond
    hit |= far
    hit &= b > 0
    if k.any_half and hit.size < GATHER:
        return npf.where(q.half[:, None], _own_half(c, k.d2, k.room, dt, tmp), hit)
    if k.any_half:
        s = k.half_rows
        hit[s] = _own_half(c[:, s], k.d2[:, s], k.room[s], dt)
    return hit


def _own_half(c: np.ndarray, d: np.ndarray, room: np.ndarray, dt: float,
              tmp: np.ndarray | None = None) -> np.ndarray:
    """Whether each candidate (``c``: (2, pairs, K) planes) carries the agent across its
    half of the gap within dt (``d``: (2, pairs, 1); floats in the scratch ``tmp`` (two
    slots, contiguous) if given)."""
    cd = np.multiply(c, d, out=None if tmp is None else tmp[0:2])
    own = np.add(cd[0], cd[1], out=cd[0])  # cx dx + cy dy
    own *= dt
    return own > room


def urgency(rate: np.ndarray, horizon: np.ndarray, out: np.ndarray | None = None
            ) -> np.ndarray:
    """1/ttc - 1/horizon where positive, 1/ttc capped at 1e6 (a collision now); into
    ``out`` if given (``rate`` itself may be it: the same operations element by element)."""
    u = np.minimum(rate, 1e6, out=out)
    u -= 1.0 / horizon[:, None]
    return np.maximum(0.0, u, out=u)


def _starts(i: np.ndarray) -> np.ndarray:
    """The first row of each agent's run in the (sorted) pair rows i (at least one row)."""
    new = np.empty(len(i), bool)
    new[0] = True
    np.not_equal(i[1:], i[:-1], out=new[1:])
    return new.nonzero()[0]  # np.flatnonzero's, without its wrappers


def _blocks(i: np.ndarray, block: int | None) -> np.ndarray:
    """Cut points of the (sorted) pair rows into blocks of whole agents, ~block rows each:
    the (pairs x K) temporaries stay small (memory blocking only: the same result)."""
    if not block or int(block) >= len(i):  # one block: what the general cut gives
        return np.array([0, len(i)])
    starts = _starts(i)
    size = int(block)
    at = np.searchsorted(starts, np.arange(0, len(i), size))  # first agent at or past
    cuts = np.unique(starts[at[at < len(starts)]])
    return np.r_[cuts, len(i)]


def aggregate(u: np.ndarray, st: np.ndarray, scale: np.ndarray, p: Mapping[str, Any],
              spare: np.ndarray | None = None) -> np.ndarray:
    """Per agent (its rows start at st), its pairs' urgencies u combined: summed
    (``ttc_aggregate``: crowded directions cost more) or the max; with
    ``ttc_aggregate_partner`` max, partners (scale 2) count by their most urgent alone,
    added to the other bodies' sum. ``spare``: a buffer of u's shape, which lets u be
    overwritten (the partners' rows zeroed in place rather than np.where's copies)."""
    if p["ttc_aggregate"] != "sum":
        return np.maximum.reduceat(u, st, axis=0)
    if p["ttc_aggregate_partner"] != "max":
        return np.add.reduceat(u, st, axis=0)
    part = scale > 1.0
    if spare is None:
        return (np.add.reduceat(npf.where(part[:, None], 0.0, u), st, axis=0)
                + np.maximum.reduceat(npf.where(part[:, None], u, 0.0), st, axis=0))
    np.copyto(spare, u)
    spare[~part] = 0.0  # the partners alone
    u[part] = 0.0  # the others alone
    return np.add.reduceat(u, st, axis=0) + np.maximum.reduceat(spare, st, axis=0)


def pair_terms_numpy(inp: PlannerInput, cand: np.ndarray, q: Prediction,
                     p: Mapping[str, Any], guard: bool, rates: list | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Per agent with pairs in ``q`` (rows sorted by agent): the agent, its pairs' urgency
    of each candidate (summed in ``np.add.reduceat``'s order, or the max) and the step-guard
    hits (None without the guard), scored block by block; the candidates of each block's
    pairs gathered into ``scratch`` slots 5 and 6 (``collision_rate`` takes 0-4), the
    urgencies made in slot 6 once the y's are used. ``rates``: a list that gets the
    (pairs, K) collision rates when there is one block (the chosen velocity's cones are
    read from them: no second ``collision_rate``)."""
    planes = cand.transpose(2, 0, 1)  # (2, n, K): the x and y planes
    # mode "clip": the rows are the agents' own, so clipping moves none; "raise" copies
    # through a buffer when given ``out`` (3x the time)
    rows, urg, hits = [], [], []
    cuts = _blocks(q.i, p["block"])
    for lo, up in zip(cuts[:-1], cuts[1:], strict=True):  # memory blocks, not agents
        sub = q if up - lo == len(q.i) else q.rows(slice(lo, up))  # one block: q's columns
        g = scratch((len(sub.i), cand.shape[1]), 2, first=5)
        rate, hit = collision_rate(planes.take(sub.i, axis=1, out=g, mode="clip"), sub, p,
                                   inp.dt if guard else 0.0)
        u = urgency(rate, sub.horizon, out=g[1])  # the y's are read: the rates are kept
        if rates is not None and up - lo == len(q.i):
            rates.append(rate)
        if float(p["w_partner"]) != 1.0:  # a partner's urgency at its share of w_ttc
            u *= npf.where(sub.partner, float(p["w_partner"]), 1.0)[:, None]
        st = _starts(sub.i)
        rows.append(sub.i[st])
        urg.append(aggregate(u, st, sub.scale, p, spare=g[0]))
        if guard:
            hits.append(np.logical_or.reduceat(hit, st, axis=0))
    if len(rows) == 1:  # one block: nothing to join
        return rows[0], urg[0], (hits[0] if guard else None)
    return npf.concatenate(rows), npf.concatenate(urg), (npf.concatenate(hits) if guard else None)


def offsets(cand: np.ndarray, v_apf: np.ndarray) -> np.ndarray:
    """(2, n, K) the x and y planes of c - v_apf (one call for both), which ``deviation``
    and ``commitment`` share."""
    return np.subtract(cand.transpose(2, 0, 1), v_apf.T[:, :, None])


def deviation(inp: PlannerInput, cand: np.ndarray, v_apf: np.ndarray,
              p: Mapping[str, Any], unit: np.ndarray | None = None,
              e: np.ndarray | None = None) -> np.ndarray:
    """(n, K) how far each candidate strays from v_apf: |c - v_apf| with the part across
    v_apf's direction u (the candidates' own frame; ``unit``: ``directions``' u, if the
    caller has it) weighted by ``lateral`` (``e``: ``offsets``, if made)."""
    ex, ey = offsets(cand, v_apf) if e is None else e
    lat = float(p["lateral"])
    if lat != 1.0:  # along u, and across it weighted
        u = directions(inp, v_apf, int(p["headings"]))[0] if unit is None else unit
        ux, uy = u[:, 0:1], u[:, 1:2]
        ex, ey = ex * ux + ey * uy, lat * (ey * ux - ex * uy)
    return np.sqrt(ex * ex + ey * ey)  # np.hypot is several times slower


#: |sin(u, v)| below which the own velocity is on no side of u (about 1 degree): a velocity
#: along u, as rounding leaves it, must not break the keep-right tie of a symmetric meeting
SIDE = 0.02


def goal_unit(inp: PlannerInput) -> tuple[np.ndarray, np.ndarray]:
    """(n, 1) x and y of the unit toward each agent's goal (0 at the goal)."""
    e = inp.goal - inp.q
    dist = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    g = e / npf.where(dist > 0, dist, 1.0)[:, None]
    return g[:, 0:1], g[:, 1:2]


def commitment(inp: PlannerInput, cand: np.ndarray, v_apf: np.ndarray,
               p: Mapping[str, Any], rate: np.ndarray | None = None,
               e: np.ndarray | None = None) -> np.ndarray:
    """(n, K) ``commit`` * max(0, -(u x (c - v_apf)) sin(u, v)), v the agent's own
    velocity, u the direction of its goal (which, unlike v_apf's, repulsion does not
    turn): a candidate that lies further than v_apf toward the other side of u than v pays
    for how far, so of two near-equal ways out, left and right, the one on the side the
    agent already moves to wins and it does not swap sides every step; v_apf pays nothing,
    so away from every cone it stays the best. ``rate``: (n, 1) each agent's own
    ``commit`` (``commit_rates``), if they differ; ``e``: ``offsets``, if made."""
    ux, uy = goal_unit(inp)
    vx, vy = inp.v[:, 0:1], inp.v[:, 1:2]
    sp = np.sqrt(vx * vx + vy * vy)
    side = (vy * ux - vx * uy) / npf.where(sp > 0, sp, 1.0)  # sin of v's angle from u
    side = npf.where(np.abs(side) > SIDE, side, 0.0)  # along u: on no side yet
    ex, ey = offsets(cand, v_apf) if e is None else e  # v_apf itself never pays
    k = float(p["commit"]) if rate is None else rate
    return k * np.maximum(0.0, -(ey * ux - ex * uy) * side)


def commit_rates(n: int, i: np.ndarray, walker: np.ndarray, threat: np.ndarray,
                 p: Mapping[str, Any], lane: np.ndarray | None = None) -> np.ndarray | None:
    """(n,) each agent's ``commit``: ``commit_person`` for one that a walking body that
    does not plan threatens (pairs (i) ``threatened``'s threat and ``walker``: neither a
    partner nor parked; ``lane``: the agents v_apf puts in a walking person's path ahead),
    whose course, not a shared convention, decides which side stays free; ``commit`` for
    the others. None: one value for all (``commit_person`` null or equal)."""
    cp, c = p.get("commit_person"), float(p["commit"])
    if cp is None or float(cp) == c:
        return None
    return npf.where(persons(n, i, walker, threat, lane), float(cp), c)


def persons(n: int, i: np.ndarray, walker: np.ndarray, threat: np.ndarray,
            lane: np.ndarray | None = None) -> np.ndarray:
    """(n,) the agents that a walking body that does not plan threatens (pairs (i)
    ``threatened``'s threat and ``walker``; ``lane``: the agents v_apf puts in a walking
    person's path ahead): ``commit_person``'s and ``heading_warp``'s agents."""
    person = np.zeros(n, bool) if lane is None else lane.copy()
    person[i[threat & walker]] = True
    return person


def warped(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
           walker: np.ndarray, threat: np.ndarray, lane: np.ndarray | None,
           p: Mapping[str, Any]) -> np.ndarray | float:
    """(n,) each agent's ``heading_warp`` (``common.person_warps``), or 1.0 for all when
    none warps (partners alone, no walker threatens: no per-agent rotations made, the
    step as without the warp): a holonomic agent under
    way (v_apf at least half its top speed) that a walking body of told velocity (spread
    0) threatens warps. An agent held at its goal prefers no direction (v_apf about 0),
    and there the even set's headings along the walls of a corner are its ways out
    (corner_goals seed 20: 12 contacts with the warp); against an estimated velocity the
    cone's edge is uncertain by more than the finer steps, and a steered robot does not
    hold a heading to them: both touched more with the warp (``tools/suite_variants.py``:
    unicycle 40 to 37 of 46 worlds, noisy 0 to 1 contact)."""
    if float(p["heading_warp"]) == 1.0 or not (npf.count_nonzero(walker & threat)
                                               or (lane is not None and npf.count_nonzero(lane))):
        return 1.0
    told = walker if inp.body_vspread is None else walker & (inp.body_vspread[j] == 0)
    person = persons(inp.n, i, told, threat, lane)
    sp2 = v_apf[:, 0] * v_apf[:, 0] + v_apf[:, 1] * v_apf[:, 1]
    person &= sp2 >= 0.25 * inp.max_speed * inp.max_speed
    if inp.steer is not None:
        person &= ~inp.steer.steered
    return person_warps(person, p) if npf.count_nonzero(person) else 1.0


def candidate_costs(inp: PlannerInput, cand: np.ndarray, v_apf: np.ndarray, q: Prediction,
                    p: Mapping[str, Any], guard: bool, unit: np.ndarray | None = None,
                    gaps: np.ndarray | None = None, lanes: Lanes | None = None,
                    rates: list | None = None, commits: np.ndarray | None = None
                    ) -> np.ndarray:
    """(n, K) cost of every candidate of the agents that have pairs in ``q`` (and in
    the persons' paths ahead ``lanes``, rows those agents'; ``unit``, ``gaps``:
    ``directions``' u and ``wall_gaps``' gaps of these agents, if known; ``rates``: as
    ``pair_terms_numpy``; ``commits``: these agents' ``commit_rates``, if they differ)."""
    e = offsets(cand, v_apf)
    cost = with_commitment(inp, cand, v_apf, p, deviation(inp, cand, v_apf, p, unit, e),
                           commits, e)
    if lanes is not None:
        cost = cost + lane_costs(cand, lanes, inp.n, p)
    walls = inp.bounds is not None and bool(p["walls"])
    urg, wall_bad = wall_costs(inp, cand, p, guard, gaps)
    bad = wall_bad
    if len(q.i):
        rows, u, hit = pair_terms_numpy(inp, cand, q, p, guard, rates)
        if not walls and len(rows) == len(urg):  # every row scored, nothing to merge into
            urg, bad = u, (hit if guard else bad)  # 0 + u and False | hit: the same bits
        else:
            red = np.add if p["ttc_aggregate"] == "sum" else np.maximum
            urg[rows] = red(urg[rows], u)
            if guard:
                bad = wall_bad.copy()
                bad[rows] |= hit
    cost += float(p["w_ttc"]) * urg
    every = np.logical_and.reduce(bad, axis=1)  # .all's, unwrapped
    if guard and len(q.i) and npf.count_nonzero(every):
        wall_bad = with_still_bodies(inp, cand, q, p, every, wall_bad)
    return npf.where(guarded(bad, wall_bad, every), np.inf, cost)


def with_commitment(inp: PlannerInput, cand: np.ndarray, v_apf: np.ndarray,
                    p: Mapping[str, Any], dev: np.ndarray, commits: np.ndarray | None,
                    e: np.ndarray | None = None) -> np.ndarray:
    """The deviations ``dev`` with the ``commitment`` added (at each agent's own
    ``commits``, if given), unless every agent's commit is 0 (nothing added; ``e``:
    ``offsets``, if made)."""
    if commits is None:
        if float(p["commit"]) == 0.0:
            return dev
        return dev + commitment(inp, cand, v_apf, p, e=e)
    if not npf.count_nonzero(commits):
        return dev
    return dev + commitment(inp, cand, v_apf, p, commits[:, None], e)


def with_still_bodies(inp: PlannerInput, cand: np.ndarray, q: Prediction,
                      p: Mapping[str, Any], every: np.ndarray, wall_bad: np.ndarray
                      ) -> np.ndarray:
    """``wall_bad`` with, for the agents every candidate of which fails the guard
    (``every``), the hits against bodies predicted to stand for good (parked, at velocity
    0: map walls, shapes): like the bounds, standing still never fails them (rare: only
    those agents' pairs are scored again)."""
    sel = every[q.i] & q.parked & (q.offset[:, 0] == 0.0) & (q.offset[:, 1] == 0.0)
    if not npf.count_nonzero(sel):
        return wall_bad
    sub = q.rows(sel)
    _, hit = collision_rate(cand.transpose(2, 0, 1)[:, sub.i], sub, p, inp.dt)
    out = wall_bad.copy()
    np.logical_or.at(out, sub.i, hit)
    return out


def threatened(inp: PlannerInput, v_apf: np.ndarray, q: Prediction, p: Mapping[str, Any],
               guard: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pairs whose cone holds v_apf within the horizon (``in_cone``), and those v_apf
    touches this step too (the threat); the cones counted per agent; the agents inside an
    enlarged disc. Only the threatened agents need their candidates scored: the others keep
    v_apf (cost 0, the least)."""
    rate, hit = collision_rate(v_apf[q.i].T[:, :, None], q, p, inp.dt if guard else 0.0)
    in_cone = rate[:, 0] > 1.0 / q.horizon
    inside = ~q.columns().out  # D2 - R^2 <= 0 exactly when D2 <= R^2
    threat = in_cone | (hit[:, 0] if guard else False)
    return threat, in_cone, np.bincount(q.i[in_cone], minlength=inp.n), np.bincount(
        q.i[inside], minlength=inp.n)


def first_best(cost: np.ndarray) -> np.ndarray:
    """Per row, the first candidate within TIE of the least cost. A symmetric meeting gives
    both agents the same costs up to rounding; comparing with a tolerance lets the order
    (``heading_order``: right first) decide for both alike, so they pass on the right
    instead of dodging to the same side and back every step."""
    least = np.minimum.reduce(cost, axis=1, keepdims=True)  # .min's and .argmax's, unwrapped
    return (cost <= least + TIE).argmax(axis=1)


def _hot_rows(inp: PlannerInput, q: Prediction, hot: np.ndarray, h: np.ndarray
              ) -> tuple[PlannerInput, Prediction]:
    """The hot agents' input and their pairs, each agent renumbered to its row among the
    hot ones; every agent hot (one agent alone, a crowd): ``inp`` and ``q`` themselves
    (the same rows, so the same bits, without copying them)."""
    if len(h) == inp.n:
        return inp, q
    rows = hot[q.i]
    every = npf.count_nonzero(rows) == len(rows)
    qh = q.with_i(q.i) if every else q.rows(rows)  # every: q's columns, its own i
    qh.i = (hot.cumsum() - 1)[qh.i]  # agent -> its row among the hot ones
    return hot_input(inp, h), qh


def choose_numpy(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
                 d: np.ndarray, p: Mapping[str, Any], guard: bool,
                 gaps: np.ndarray | None = None) -> Choice:
    """Each hot agent's best candidate against the pairs (i, j, d) (rows sorted by agent),
    scored on the hot agents' rows alone: every row's costs are its own elementwise
    arithmetic, so the others' absence changes no bit, and an agent that is not hot keeps
    v_apf (candidate 0, cost 0, the least). ``gaps``: the agents' ``wall_gaps``, if the
    caller has them (APF-CC's wall repulsion measured them)."""
    n = inp.n
    q = predict(inp, i, j, d, p, v_apf)
    n_cones = n_inside = np.zeros(n, np.int64)
    if gaps is None and inp.bounds is not None and p["walls"]:
        gaps = wall_gaps(inp)[0]
    lanes = lane_pairs(inp, i, j, d, p)
    in_lane = lane_hot(v_apf, lanes, n, p)
    hot = wall_hot(inp, v_apf, p, guard, gaps) | in_lane
    act, commits, threat = np.zeros(0, bool), None, np.zeros(0, bool)
    if len(q.i):
        threat, act, n_cones, n_inside = threatened(inp, v_apf, q, p, guard)
        hot[q.i[threat]] = True
        commits = commit_rates(n, q.i, ~q.partner & ~q.parked, threat, p, in_lane)
    warps = warped(inp, v_apf, q.i, j, ~q.partner & ~q.parked, threat, in_lane, p)
    best, v_star = np.zeros(n, np.intp), v_apf.copy()
    if npf.count_nonzero(hot):
        h = hot.nonzero()[0]
        sub, qh = _hot_rows(inp, q, hot, h)
        dirs = directions(sub, v_apf[h], int(p["headings"]),  # candidates' and deviation's
                          warps if np.ndim(warps) == 0 else warps[h])
        cand = candidates(sub, v_apf[h], int(p["headings"]), int(p["speeds"]), dirs)
        rates: list = []
        bh = best[h] = first_best(candidate_costs(sub, cand, v_apf[h], qh, p, guard, dirs[0],
                                                  None if gaps is None else gaps[h],
                                                  hot_lanes(lanes, hot), rates,
                                                  None if commits is None else commits[h]))
        v_star[h] = cand[np.arange(len(h)), bh]
        if len(q.i) and npf.count_nonzero(bh):  # v_star moved (candidate 0 is v_apf's copy)
            act = _star_cones(v_star, q, qh, hot, bh, rates, act, p)
    return Choice(best, v_star, act, q.R, n_cones, n_inside)


def _star_cones(v_star: np.ndarray, q: Prediction, qh: Prediction, hot: np.ndarray,
                bh: np.ndarray, rates: list, act: np.ndarray, p: Mapping[str, Any]
                ) -> np.ndarray:
    """The pairs whose cone v_star lies in within the horizon: a hot agent's from its
    chosen candidate's column of the candidates' rates (v_star is that candidate: the
    same arithmetic, the same bits), the others' v_apf's (``act``: ``threatened``'s);
    with several memory blocks (no rates kept) ``collision_rate`` of v_star again."""
    if len(rates) != 1:
        rate, _ = collision_rate(v_star[q.i].T[:, :, None], q, p)
        return rate[:, 0] > 1.0 / q.horizon
    mine = rates[0][np.arange(len(qh.i)), bh[qh.i]] > 1.0 / qh.horizon
    if len(qh.i) == len(q.i):  # every pair is a hot agent's
        return mine
    act = act.copy()
    act[hot[q.i]] = mine
    return act
