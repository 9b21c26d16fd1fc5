"""The union escape's choice (``escape.choose_numpy``) as fused numba kernels, bit for bit.

Per step: the pair table (``escape.predict`` per pair, one pass), each pair's threat (does
v_apf enter its cone within the horizon, or touch within the step), then per threatened
agent its candidates, scored against all of its pairs in one pass that vectorises across
the candidates, and the first within ``escape.TIE`` of the least cost. Two things keep the
work down without changing any choice:
- a candidate costs at least its ``_base`` (its distance from v_apf and its commitment,
  urgencies being >= 0), so once v_apf and standing still are scored (``_bound``), every
  candidate whose base exceeds the better of them plus TIE is skipped: it can never be
  within TIE of the least;
- ``escape.collision_rate``'s form, 1 / ttc = (B + sqrt(disc)) / cc with 1 / cc per pair,
  needs one square root and no division per pair and candidate.
Every value that is computed repeats numpy's operations one by one, in the same order,
without fast-math (no reassociation, no fused multiply-add), and an agent's urgencies are
summed in ``np.add.reduceat``'s order (``numba_sums``), so the choices, counts and cones
equal the numpy path's (tests/test_escape_speed.py checks them). Hot agents are independent:
runs of them go to numba's threads (``NUMBA_NUM_THREADS``; the same bits on any number)
when the step's pairs can pay for the threads (``PARALLEL_PAIRS``) and do in this process
(``_Pick``: timed); otherwise the same kernels run compiled serial (``_serial``), which
cost no thread start-up and never wait for a core that another process holds. numba is
optional (``pip install apfcc2d[fast]``): without it the numpy path runs.
"""

from __future__ import annotations

import math
import time
import types
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numba as nb
import numpy as np

from apfcc2d.planners.cones import COINCIDENT
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.bounds import wall_costs, wall_gaps, wall_hot
from apfcc2d.planners.escape.common import (
    TIE,
    Choice,
    agent_rotations,
    body_plans,
    candidates,
    directions,
    hot_input,
    person_pairs,
    rotations,
)
from apfcc2d.planners.escape.lanes import hot_lanes, lane_costs, lane_hot, lane_pairs
from apfcc2d.planners.escape.numba_sums import _pairwise, _reduce
from apfcc2d.planners.escape.numpy_path import SIDE, commit_rates, goal_unit, warped

INF = np.inf
# pairs in a step from which the parallel kernels beat the serial ones on 2 cores
# (tools/bench_paid.py's kernel sweep); below, the serial twins run
PARALLEL_PAIRS = 10_000


def _serial(kernel):
    """The parallel ``kernel`` compiled serial (``prange`` as ``range``: the same
    arithmetic, the same bits), under its own name so that the two cache apart."""
    f = kernel.py_func
    g = types.FunctionType(f.__code__, f.__globals__, f"{f.__name__}_serial",
                           f.__defaults__, f.__closure__)
    g.__qualname__ = f"{f.__qualname__}_serial"
    return nb.njit(cache=True)(g)


@nb.njit(cache=True)
def _entry_time(a: float, b: float, cc: float, R: float, g: float) -> float:
    """``escape._entry_time`` for one pair and candidate (pairs within their disc only)."""
    A = a - g * g
    B = b + R * g
    disc = B * B - A * cc
    sq = np.sqrt(max(disc, 0.0))
    small = abs(A) < 1e-9
    r_small = cc / max(2 * B, 1e-12) if B > 0 else INF
    root = r_small if small else (B - sq) / A
    hit = (B > 0) if small else (((B > 0) & (disc > 0)) if A > 0 else True)
    return root if hit & (root >= 0) else INF


@nb.njit(cache=True)
def _pair(r: int, x: float, y: float, sp: float, pf: np.ndarray, aware: bool, dt: float
          ) -> tuple[float, bool, float]:
    """Urgency, step-guard hit (dt > 0) and collision rate of candidate (x, y), speed sp,
    against pair row r: ``escape.collision_rate`` and ``escape.urgency`` for one pair and
    candidate."""
    sc, ox, oy, d0, d1, R = pf[r, 0], pf[r, 1], pf[r, 2], pf[r, 3], pf[r, 4], pf[r, 5]
    D2, cc, t2, g, ih, tg = pf[r, 6], pf[r, 7], pf[r, 8], pf[r, 9], pf[r, 10], pf[r, 11]
    wx = sc * x - ox
    wy = sc * y - oy
    a = max(wx * wx + wy * wy, 1e-12)
    b = wx * d0 + wy * d1
    if cc > 0:
        A = a - g * g
        B = b + R * g
        disc = B * B - A * cc
        sq = np.sqrt(max(disc, 0.0))
        rate = (B + sq) * pf[r, 15] if ((B > 0) & (disc > 0)) | (A < -1e-9) else 0.0
    else:
        ttc = 0.0 if b > 0 else _entry_time(a, b, cc, R, g)
        rate = 1.0 / ttc if ttc > 0 else INF
    if pf[r, 22] > 0.0:  # a moving body that comes on while the agent stands at a wall
        rate = _dead_end(r, x, y, rate, pf)
    if aware and pf[r, 14] > 0.0 and rate > 0 and tg * rate <= sp:
        rate = 0.0  # a standing body past the goal
    if pf[r, 25] > 0.0 and _goal_first(x, y, rate, pf[r, 23], pf[r, 24], pf[r, 25],
                                       pf[r, 26]):
        rate = 0.0  # a walker's cone past the goal the candidate covers
    u = min(rate, 1e6) - ih
    hit = False
    if dt > 0:
        if pf[r, 12] > 0.0:  # a partner: keep to half the gap
            hit = (x * d0 + y * d1) * dt > pf[r, 13]
        else:
            end = D2 - 2 * dt * b + dt * dt * a < t2
            hit = (b > 0) & (end if b >= a * dt else (D2 - t2) * a < b * b)
    return max(0.0, u) * pf[r, 16], hit, rate


@nb.njit(cache=True)
def _goal_first(x: float, y: float, rate: float, ex: float, ey: float, gcc: float,
                within: float) -> bool:
    """``numpy_path.goal_first`` for one candidate (x, y) of a pair it covers (gcc > 0):
    its path covers the goal within ``within`` seconds and before it enters the disc."""
    ec = ex * x + ey * y
    c2 = x * x + y * y
    disc = ec * ec - c2 * gcc
    t0 = ec - np.sqrt(max(disc, 0.0))
    return (ec > 0) & (disc >= 0) & (t0 <= within * c2) & (rate * t0 < c2)


@nb.njit(cache=True)
def _dead_end(r: int, x: float, y: float, rate: float, pf: np.ndarray) -> float:
    """``numpy_path.dead_end_rate`` for one pair and candidate (x, y): the candidate's
    time to the bounds tw (the agent's room in pf[r, 18:22]), and if its collision comes
    later, the earlier of it and tw + the body's own entry into the disc grown by then."""
    tx = pf[r, 20] / x if x > 0 else (pf[r, 18] / x if x < 0 else INF)
    ty = pf[r, 21] / y if y > 0 else (pf[r, 19] / y if y < 0 else INF)
    tw = max(min(tx, ty), 0.0)
    ttc = 1.0 / rate if rate > 0 else INF
    if not (ttc > tw and tw < INF):
        return rate
    vx, vy, g = pf[r, 1], pf[r, 2], pf[r, 9]
    dwx = pf[r, 3] - (x - vx) * tw
    dwy = pf[r, 4] - (y - vy) * tw
    Rw = pf[r, 5] + g * tw
    b2 = -(vx * dwx + vy * dwy)
    cc2 = dwx * dwx + dwy * dwy - Rw * Rw
    tau = 0.0 if (cc2 <= 0) & (b2 > 0) else _entry_time(max(vx * vx + vy * vy, 1e-12), b2,
                                                         cc2, Rw, g)
    end = tw + tau
    return max(rate, 1.0 / end if end > 0 else INF)


@nb.njit(cache=True)
def _dev(x: float, y: float, vx: float, vy: float, ux: float, uy: float, lat: float
         ) -> float:
    """``numpy_path.deviation`` of candidate (x, y): |c - v_apf|, the part across v_apf's
    direction (ux, uy) weighted by ``lateral`` unless that is 1."""
    ex, ey = x - vx, y - vy
    if lat != 1.0:
        ex, ey = ex * ux + ey * uy, lat * (ey * ux - ex * uy)
    return np.sqrt(ex * ex + ey * ey)


@nb.njit(cache=True)
def _base(x: float, y: float, vx: float, vy: float, ux: float, uy: float, lat: float,
          ox: float, oy: float, gx: float, gy: float, commit: float) -> float:
    """``_dev`` plus ``numpy_path.commitment``: commit * max(0, -(u x c) sin(u, v)),
    (ox, oy) the agent's own velocity v, (gx, gy) u, the unit toward its goal (nothing
    added when commit is 0, as numpy adds nothing)."""
    return _base_at(x, y, vx, vy, ux, uy, lat, gx, gy, commit, _side(ox, oy, gx, gy))


@nb.njit(cache=True)
def _side(ox: float, oy: float, gx: float, gy: float) -> float:
    """``numpy_path.commitment``'s sin(u, v), 0 within SIDE of u's line (one per agent)."""
    sp = np.sqrt(ox * ox + oy * oy)
    side = (oy * gx - ox * gy) / (sp if sp > 0 else 1.0)
    return side if abs(side) > SIDE else 0.0


@nb.njit(cache=True)
def _base_at(x: float, y: float, vx: float, vy: float, ux: float, uy: float, lat: float,
             gx: float, gy: float, commit: float, side: float) -> float:
    """``_base`` with the agent's ``_side`` given."""
    dev = _dev(x, y, vx, vy, ux, uy, lat)
    if commit == 0.0:
        return dev
    return dev + commit * max(0.0, -((y - vy) * gx - (x - vx) * gy) * side)


@nb.njit(cache=True)
def _cost(x: float, y: float, vx: float, vy: float, ux: float, uy: float, own: np.ndarray,
          lo: int, up: int, pf: np.ndarray, wu: float, wb: bool, cfg: np.ndarray,
          col: np.ndarray, ex: float) -> tuple[float, bool]:
    """(cost, False) of candidate (x, y) for the agent of pair rows lo..up (own: its
    velocity and goal unit), as ``escape.candidate_costs`` scores it; (INF, True) if it
    fails the step guard. cfg: w_ttc, sum (1) or max (0), walls, goal_aware, dt (0: no
    guard), lateral, (unused: own[4] is the agent's ``commit_rates``), partners by max
    (``ttc_aggregate_partner``); ex: its cost of the persons' paths ahead
    (``escape.lanes``, added to the base as numpy adds it)."""
    aware, dt = cfg[3] > 0, cfg[4]
    pmax = cfg[1] > 0 and cfg[7] > 0
    if wb:
        return INF, True
    sp = np.sqrt(x * x + y * y) if aware else 0.0
    mx = 0.0
    for r in range(lo, up):
        u, hit, _ = _pair(r, x, y, sp, pf, aware, dt)
        if hit:
            return INF, True
        if pmax and pf[r, 0] > 1.0:  # a partner: only the most urgent one counts
            mx = max(mx, u)
            u = 0.0
        col[r - lo] = u
    return _total(x, y, vx, vy, ux, uy, own, up - lo, wu, cfg, col, mx, ex), False


@nb.njit(cache=True)
def _cost_v(vx: float, vy: float, ux: float, uy: float, own: np.ndarray, lo: int, up: int,
            pf: np.ndarray, u0: np.ndarray, h0: np.ndarray, wu: float, wb: bool,
            cfg: np.ndarray, col: np.ndarray, ex: float) -> tuple[float, bool]:
    """``_cost`` of v_apf itself (vx, vy), from its urgencies u0 and guard hits h0 per
    pair row, which ``_threats`` found with the same ``_pair`` call."""
    pmax = cfg[1] > 0 and cfg[7] > 0
    if wb:
        return INF, True
    mx = 0.0
    for r in range(lo, up):
        u = u0[r]
        if h0[r]:
            return INF, True
        if pmax and pf[r, 0] > 1.0:
            mx = max(mx, u)
            u = 0.0
        col[r - lo] = u
    return _total(vx, vy, vx, vy, ux, uy, own, up - lo, wu, cfg, col, mx, ex), False


@nb.njit(cache=True)
def _total(x: float, y: float, vx: float, vy: float, ux: float, uy: float, own: np.ndarray,
           m: int, wu: float, cfg: np.ndarray, col: np.ndarray, mx: float, ex: float
           ) -> float:
    """``_cost``'s sum: the base, the persons' paths ex, and w_ttc times the m pairs'
    urgencies col aggregated (the partners' max mx added) and merged with the walls'."""
    w, use_sum, walls = cfg[0], cfg[1] > 0, cfg[2] > 0
    pmax = use_sum and cfg[7] > 0
    agg = col[0] if m > 0 else 0.0
    if m > 1:
        if use_sum:
            agg += _pairwise(col, 1, m - 1)
        else:
            for r in range(1, m):
                agg = max(agg, col[r])
    if pmax and m > 0:
        agg = agg + mx
    return (_base(x, y, vx, vy, ux, uy, cfg[5], own[0], own[1], own[2], own[3], own[4])
            + ex + w * _merged(wu, agg, use_sum, walls))


@nb.njit(cache=True)
def _merged(wu: float, agg: float, use_sum: bool, walls: bool) -> float:
    """The walls' urgency wu and the pairs' agg combined as ``escape.candidate_costs``
    merges them (0 + wu = wu for an agent without pairs, the same bits)."""
    if not walls:
        return agg
    return wu + agg if use_sum else max(wu, agg)


@nb.njit(cache=True)
def _candidates(vx: float, vy: float, ux: float, uy: float, ms: float, ct: np.ndarray,
                st: np.ndarray, frac: np.ndarray, X: np.ndarray, Y: np.ndarray,
                base: np.ndarray, lat: float, own: np.ndarray) -> None:
    """All of one agent's candidates (``escape.candidates``'s, in its order) and their
    deviations from v_apf with the commitment (``_base``; own: velocity, goal unit,
    commit)."""
    X[0], Y[0], X[1], Y[1] = vx, vy, 0.0, 0.0
    speeds = len(frac)
    for h in range(len(ct)):
        hx, hy = ux * ct[h] - uy * st[h], uy * ct[h] + ux * st[h]
        for lv in range(speeds):
            lev = ms * frac[lv]
            X[2 + h * speeds + lv], Y[2 + h * speeds + lv] = hx * lev, hy * lev
    side = _side(own[0], own[1], own[2], own[3])
    for k in range(len(X)):
        base[k] = _base_at(X[k], Y[k], vx, vy, ux, uy, lat, own[2], own[3], own[4], side)


@nb.njit(cache=True)
def _rows(lo: int, up: int, cx: np.ndarray, cy: np.ndarray, sp: np.ndarray, kc: int,
          pf: np.ndarray, aware: bool, dt: float, buf: np.ndarray, hits: np.ndarray,
          pmax: bool, mx: np.ndarray) -> None:
    """Pair rows lo..up against candidates (cx, cy)[:kc]: urgencies into buf's rows, step-
    guard hits or-ed into hits; with pmax a partner's urgency goes to mx (their max) and
    its row is 0. A pair outside its disc and no dead end (``_dead_end``; nearly all) takes
    ``_pair``'s arithmetic as selects, with no division, so the loop over candidates
    vectorises; what is constant along a row (a standing body, a partner's half gap)
    picks the loop, so each computes only what its row uses."""
    guard = dt > 0
    for r in range(lo, up):
        row = buf[r - lo]
        if pf[r, 7] <= 0 or pf[r, 22] > 0:  # within the disc, or a dead end: the slow path
            for k in range(kc):
                row[k], hit, _ = _pair(r, cx[k], cy[k], sp[k], pf, aware, dt)
                hits[k] |= hit
            if pmax and pf[r, 0] > 1.0:
                _to_max(row, mx, kc)
            continue
        sc, ox, oy, d0, d1, R = pf[r, 0], pf[r, 1], pf[r, 2], pf[r, 3], pf[r, 4], pf[r, 5]
        D2, cc, t2, g, ih, tg = pf[r, 6], pf[r, 7], pf[r, 8], pf[r, 9], pf[r, 10], pf[r, 11]
        half, rm, icc, standing = pf[r, 12] > 0.0, pf[r, 13], pf[r, 15], aware and pf[r, 14] > 0
        share = pf[r, 16]
        gg, Rg = g * g, R * g
        if standing:
            for k in range(kc):
                rate = _cone_rate(cx[k], cy[k], sc, ox, oy, d0, d1, gg, Rg, cc, icc)
                rate = 0.0 if (rate > 0) & (tg * rate <= sp[k]) else rate
                row[k] = max(0.0, min(rate, 1e6) - ih) * share
        elif pf[r, 25] > 0.0:  # ``goal_first``: a walker's cone past the goal is moot
            ex, ey, gcc, within = pf[r, 23], pf[r, 24], pf[r, 25], pf[r, 26]
            for k in range(kc):
                rate = _cone_rate(cx[k], cy[k], sc, ox, oy, d0, d1, gg, Rg, cc, icc)
                rate = 0.0 if _goal_first(cx[k], cy[k], rate, ex, ey, gcc, within) else rate
                row[k] = max(0.0, min(rate, 1e6) - ih) * share
        else:
            for k in range(kc):
                rate = _cone_rate(cx[k], cy[k], sc, ox, oy, d0, d1, gg, Rg, cc, icc)
                row[k] = max(0.0, min(rate, 1e6) - ih) * share
        if guard and half:  # a partner: keep to half the gap
            for k in range(kc):
                hits[k] |= (cx[k] * d0 + cy[k] * d1) * dt > rm
        elif guard:
            far_t2 = D2 - t2
            for k in range(kc):
                wx = sc * cx[k] - ox
                wy = sc * cy[k] - oy
                a = max(wx * wx + wy * wy, 1e-12)
                b = wx * d0 + wy * d1
                end = D2 - 2 * dt * b + dt * dt * a < t2
                hits[k] |= (b > 0) & (end if b >= a * dt else far_t2 * a < b * b)
        if pmax and sc > 1.0:
            _to_max(row, mx, kc)


@nb.njit(cache=True, inline="always")
def _cone_rate(x: float, y: float, sc: float, ox: float, oy: float, d0: float, d1: float,
               gg: float, Rg: float, cc: float, icc: float) -> float:
    """``_pair``'s entry rate of candidate (x, y) into a pair's cone, outside its disc,
    as selects (no division): inlined into ``_rows``' loops, so each still vectorises."""
    wx = sc * x - ox
    wy = sc * y - oy
    a = max(wx * wx + wy * wy, 1e-12)
    b = wx * d0 + wy * d1
    A = a - gg
    B = b + Rg
    disc = B * B - A * cc
    sq = np.sqrt(max(disc, 0.0))
    return (B + sq) * icc if ((B > 0) & (disc > 0)) | (A < -1e-9) else 0.0


@nb.njit(cache=True)
def _to_max(row: np.ndarray, mx: np.ndarray, kc: int) -> None:
    """A partner's urgencies (row) into the partners' max (mx); its row then adds 0."""
    for k in range(kc):
        mx[k] = max(mx[k], row[k])
        row[k] = 0.0


@nb.njit(cache=True)
def _bound(lo: int, up: int, X, Y, ux, uy, own, pf, u0, h0, wu, wb, cfg, col, ex) -> float:
    """The least cost of v_apf and of standing still (candidates 0 and 1) that pass the
    guard (INF if neither does): every candidate farther than that from v_apf can be
    skipped. v_apf's urgencies u0 and hits h0 per pair row are ``_threats``'s."""
    T = INF
    c, bad = _cost_v(X[0], Y[0], ux, uy, own, lo, up, pf, u0, h0, wu[0], wb[0], cfg, col,
                     ex[0])
    if not bad:
        T = c
    c, bad = _cost(X[1], Y[1], X[0], Y[0], ux, uy, own, lo, up, pf, wu[1], wb[1], cfg, col,
                   ex[1])
    if not bad:
        T = min(T, c)
    return T


@nb.njit(cache=True)
def _select(kc: int, sel, base, S, hits, wu_a, wb_a, cfg, X, Y, lo, up, pf) -> int:
    """``escape.first_best`` over the scored candidates: costs base + w urgency, INF for
    a guard hit unless all hit (then for a hit of a wall or of a body that stands for
    good, unless all hit one: ``bounds.guarded``); the first within TIE of the least."""
    w, use_sum, walls = cfg[0], cfg[1] > 0, cfg[2] > 0
    all_bad = True
    for c in range(kc):
        all_bad &= hits[c]
    if all_bad:  # ``numpy_path.with_still_bodies``
        all_still = True
        for c in range(kc):
            k = sel[c]
            hits[c] = wb_a[k] or _still_hit(lo, up, X[k], Y[k], pf, cfg[4])
            all_still &= hits[c]
        if all_still:
            hits[:kc] = False
    least = INF
    for c in range(kc):
        k = sel[c]
        urg = _merged(wu_a[k], S[c], use_sum, walls)
        S[c] = INF if hits[c] else base[k] + w * urg
        least = min(least, S[c])
    c = 0
    while S[c] > least + TIE:
        c += 1
    return sel[c]


@nb.njit(cache=True)
def _still_hit(lo: int, up: int, x: float, y: float, pf: np.ndarray, dt: float) -> bool:
    """Whether candidate (x, y) fails the step guard against a body of rows lo..up that
    stands for good (parked, offset 0: a map wall, a shape), which standing still never
    fails."""
    for r in range(lo, up):
        if pf[r, 17] > 0 and pf[r, 1] == 0.0 and pf[r, 2] == 0.0:
            if _pair(r, x, y, 0.0, pf, False, dt)[1]:
                return True
    return False


@nb.njit(cache=True, parallel=True)
def _threats(i: np.ndarray, vap: np.ndarray, pf: np.ndarray, aware: bool, dt: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``escape.threatened`` per pair row: v_apf's cone holds within the horizon, and
    that or a step-guard hit (the threat); and v_apf's urgency and hit per row, which
    ``_bound`` takes rather than computing them again."""
    in_cone = np.zeros(len(i), np.bool_)
    threat = np.zeros(len(i), np.bool_)
    u0, h0 = np.empty(len(i)), np.empty(len(i), np.bool_)
    for r in nb.prange(len(i)):
        x, y = vap[i[r], 0], vap[i[r], 1]
        u0[r], h0[r], rate = _pair(r, x, y, np.sqrt(x * x + y * y) if aware else 0.0, pf,
                                   aware, dt)
        in_cone[r] = rate > pf[r, 10]
        threat[r] = in_cone[r] | h0[r]
    return in_cone, threat, u0, h0


@nb.njit(cache=True)
def _choose_part(c0, c1, hot, ptr, vap, own, unit, ms, ct, st, speeds, pf, wu, wb, cfg,
                 act, best, out, ex, u0, h0) -> None:
    """``_choose`` for the hot agents c0..c1, with scratch buffers of their own."""
    K = wu.shape[1]
    w, use_sum, aware, dt = cfg[0], cfg[1] > 0, cfg[3] > 0, cfg[4]
    pmax = use_sum and cfg[7] > 0
    w_all, e_all = wu.shape[0] > 1, ex.shape[0] > 1  # else one row of zeros for all
    X, Y, base, mx = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    sel, cx, cy, sp = np.empty(K, np.int64), np.empty(K), np.empty(K), np.empty(K)
    S, spk, hits = np.empty(K), np.empty(K), np.empty(K, np.bool_)
    m_max = 1
    for c in range(c0, c1):
        m_max = max(m_max, ptr[hot[c] + 1] - ptr[hot[c]])
    flat, col, acc_flat = np.empty(m_max * K), np.empty(m_max), np.empty(9 * K)
    frac = np.empty(speeds)
    for lv in range(speeds):
        frac[lv] = (lv + 1) / speeds
    for c in range(c0, c1):
        a = hot[c]
        lo, up = ptr[a], ptr[a + 1]
        wc, ec = c if w_all else 0, c if e_all else 0
        _candidates(vap[a, 0], vap[a, 1], unit[c, 0], unit[c, 1], ms[c], ct[c], st[c], frac,
                    X, Y, base, cfg[5], own[c])
        for k in range(K):  # the persons' paths ahead (0 without: the same bits)
            base[k] = base[k] + ex[ec, k]
        T = _bound(lo, up, X, Y, unit[c, 0], unit[c, 1], own[c], pf, u0, h0, wu[wc], wb[wc],
                   cfg, col, ex[ec]) + TIE
        if aware:  # the candidates' speeds, in a loop that vectorises
            for k in range(K):
                spk[k] = np.sqrt(X[k] * X[k] + Y[k] * Y[k])
        kc = 0
        for k in range(K):
            if base[k] + w * wu[wc, k] <= T:
                sel[kc], cx[kc], cy[kc], hits[kc] = k, X[k], Y[k], wb[wc, k]
                sp[kc] = spk[k] if aware else 0.0
                kc += 1
        buf = flat[: (up - lo) * kc].reshape((up - lo, kc))
        mx[:kc] = 0.0
        _rows(lo, up, cx, cy, sp, kc, pf, aware, dt, buf, hits, pmax, mx)
        if up > lo:
            _reduce(buf, up - lo, use_sum, acc_flat[: 9 * kc].reshape((9, kc)), S[:kc])
            if pmax:
                for k in range(kc):
                    S[k] = S[k] + mx[k]
        else:
            S[:kc] = 0.0
        k = _select(kc, sel, base, S, hits, wu[wc], wb[wc], cfg, X, Y, lo, up, pf)
        best[c], out[c, 0], out[c, 1] = k, X[k], Y[k]
        if k == 0:  # v_apf: act holds its cones already (``_threats``' in_cone)
            continue
        speed = np.sqrt(X[k] * X[k] + Y[k] * Y[k]) if aware else 0.0
        for r in range(lo, up):
            act[r] = _pair(r, X[k], Y[k], speed, pf, aware, 0.0)[2] > pf[r, 10]


@nb.njit(cache=True, parallel=True)
def _choose(hot, ptr, vap, own, unit, ms, ct, st, speeds, pf, wu, wb, cfg, act, parts, ex,
            u0, h0):
    """Per hot agent (c-th of ``hot``): its candidates, those that can still win
    (``_bound``) scored against all its pairs at once, the first within TIE of the least
    cost, and ``act``: its pairs whose cone the chosen velocity still lies in. Agents are
    independent: runs of them go to numba's threads (the same bits on any number). ex:
    (hot, K) the candidates' costs of the persons' paths ahead (``escape.lanes``); u0, h0:
    v_apf's urgency and hit per pair row (``_threats``)."""
    n = len(hot)
    best = np.zeros(n, np.int64)
    out = np.empty((n, 2))
    parts = min(n, parts)
    for t in nb.prange(parts):
        _choose_part(t * n // parts, (t + 1) * n // parts, hot, ptr, vap, own, unit, ms, ct,
                     st, speeds, pf, wu, wb, cfg, act, best, out, ex, u0, h0)
    return best, out


@nb.njit(cache=True)
def _lean(dx: float, dy: float, w0x: float, w0y: float, D: float, R: float, side: float,
          lead: float, keep: bool, spread: float) -> float:
    """``common.side_shift`` for one pair, over |d| (the shift is k times d's left
    normal)."""
    b0 = dx * w0x + dy * w0y
    sa = np.sqrt(w0x * w0x + w0y * w0y)
    tg = max(D - R, 0.0) * D / (b0 if b0 > 0 else 1.0)
    cos = max(b0, 0.0) / max(sa * D, 1e-12)
    f = (min(1.0, tg / lead) if b0 > 0 else 1.0) * cos * cos
    if keep:
        m = (dy * w0x - dx * w0y) / max(sa, 1e-12)
        u = 2.0 * D * spread / max(sa, 1e-12)
        m = math.copysign(max(abs(m) - u, 0.0), m)
        f = f * min(1.0, max(-1.0, 1.0 + m / R))
    return side * f / max(D, 1e-12)


@nb.njit(cache=True)
def _pinned(dx: float, dy: float, D: float, w0x: float, w0y: float, R: float, q: np.ndarray,
            r: float, bounds: np.ndarray, side: float, k: float) -> bool:
    """``common.pinned`` for one pair (``common.ray_room`` inline), q the partner's centre."""
    sa = math.sqrt(w0x * w0x + w0y * w0y)
    m = (dy * w0x - dx * w0y) / max(sa, 1e-12)
    s = (1.0 if m > (-R if side != 0.0 else 0.0) else -1.0) / max(D, 1e-12)
    room = np.inf
    for ax in range(2):
        n, c = (-dy * s, q[0]) if ax == 0 else (dx * s, q[1])
        if n > 0:
            room = min(room, (bounds[1, ax] - r - c) / n)
        elif n < 0:
            room = min(room, (bounds[0, ax] + r - c) / n)
    return max(room, 0.0) < k * R


@nb.njit(cache=True)
def _growth_share(dx: float, dy: float, wx: float, wy: float, D2: float, R: float,
                  g: float, h: float) -> float:
    """``common.growth_share`` for one pair."""
    a0 = wx * wx + wy * wy
    b0 = wx * dx + wy * dy
    if not (b0 > 0 and a0 > 0):
        return 0.0
    miss = math.sqrt(max(D2 - b0 * b0 / a0, 0.0))
    G = g * min(b0 / a0, h)
    share = (R + G - miss) / G if G > 0 else 1.0 * (miss <= R)
    return min(1.0, max(0.0, share))


@nb.njit(cache=True)
def _one_side(q: np.ndarray, goal: np.ndarray, body_v: np.ndarray, cv: bool,
              s_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_table``'s values that depend on the agent or the body alone, once each rather
    than once per pair (the same arithmetic, the same bits): each agent's distance to its
    goal; whether each body stands (its predicted velocity's norm at most s_speed) and
    its speed |v_j| (``_course``'s)."""
    to_goal = np.empty(len(q))
    for a in range(len(q)):
        to_goal[a] = math.hypot(goal[a, 0] - q[a, 0], goal[a, 1] - q[a, 1])
    still, speed = np.empty(len(body_v), np.bool_), np.empty(len(body_v))
    for b in range(len(body_v)):
        vx, vy = body_v[b, 0], body_v[b, 1]
        still[b] = (math.hypot(vx, vy) if cv else math.hypot(0.0, 0.0)) <= s_speed
        speed[b] = np.sqrt(vx * vx + vy * vy)
    return to_goal, still, speed


@nb.njit(cache=True)
def _course(sp: float, top: float) -> float:
    """``common.partner_course`` for one pair, sp the body's speed |v_j| (``_one_side``):
    min(1, sp / max(top_i, 1e-12)), with np.minimum's and np.maximum's NaN rule."""
    den = top if (top >= 1e-12 or top != top) else 1e-12
    k = sp / den
    return 1.0 if (1.0 <= k) else k  # NaN: k


@nb.njit(cache=True, parallel=True)
def _table(i, j, d, q, v, goal, radius, body_v, body_r, plans, body_h, ms, body_s, cfg,
           body_q, bounds, person) -> np.ndarray:
    """(p, 27) per-pair columns, ``escape.predict``'s: scale, offset x y, d x y, R, D2, cc,
    touch^2, growth, 1/horizon (<= the body's ``body_h``), to_goal, half, room, standing,
    1/cc (1 inside), the share of w_ttc (``w_partner`` for a partner), parked, the dead
    ends (4 + 1), ``goal_first``'s goal - q, |goal - q|^2 - r^2 (-1: off) and time; ms: top
    speeds; body_s: ``body_vspread``. cfg: constant velocity, reciprocal, half gap,
    standing speed, horizon, standing horizon, margin, growth, w_partner, partner growth,
    fade, ``partner_side`` and its time and keep, ``partner_room`` (< 0: off),
    ``spread_growth`` and its max, ``goal_first`` (< 0: off); body_q, bounds: for
    ``partner_room`` and the dead ends (infinite bounds: none); person: (p,) the pairs
    whose body is a person (``common.person_pairs``)."""
    cv, rec, hg, s_speed = cfg[0] > 0, cfg[1] > 0, cfg[2] > 0, cfg[3]
    h, hs, margin, growth, wp, gp = cfg[4], cfg[5], cfg[6], cfg[7], cfg[8], cfg[9]
    fade, side, keep, pin = cfg[10] > 0, cfg[11], cfg[13] > 0, cfg[14]
    to_goal, still, speed = _one_side(q, goal, body_v, cv, s_speed)
    pf, walled, first = np.empty((len(i), 27)), np.isfinite(bounds).any(), cfg[17] >= 0
    for r in nb.prange(len(i)):
        a, b = i[r], j[r]
        vbx, vby = (body_v[b, 0], body_v[b, 1]) if cv else (0.0, 0.0)
        plan = plans[b]
        recip = plan and rec
        standing = still[b]
        parked = standing and not plan
        touch = radius[a] + body_r[b]
        D = math.hypot(d[r, 0], d[r, 1])
        R = touch + margin
        D2 = d[r, 0] ** 2 + d[r, 1] ** 2
        cc = D2 - R * R
        partner = recip  # its urgency at w_partner, pinned or not
        if recip and pin >= 0.0:  # ``common.pinned``
            recip = not _pinned(d[r, 0], d[r, 1], D, v[a, 0] - vbx, v[a, 1] - vby, R,
                                body_q[b], body_r[b], bounds, side, pin)
        row = pf[r]
        row[0] = 2.0 if recip else 1.0
        row[1] = vbx + (v[a, 0] if recip else 0.0)
        row[2] = vby + (v[a, 1] if recip else 0.0)
        if side != 0.0 and recip:  # ``common.side_shift``
            k = _lean(d[r, 0], d[r, 1], v[a, 0] - vbx, v[a, 1] - vby, D, R, side, cfg[12],
                      keep, body_s[b])
            row[1] = row[1] + -d[r, 1] * k
            row[2] = row[2] + d[r, 0] * k
        row[3], row[4], row[5], row[6], row[7], row[8] = d[r, 0], d[r, 1], R, D2, cc, touch**2
        row[9] = 0.0 if parked else (gp if recip else growth)
        if not (recip or parked) and cfg[15] != 0.0:  # ``common.spread_growth``
            row[9] = row[9] + cfg[15] * min(body_s[b], cfg[16])
        hh = hs if parked else h
        if not math.isnan(body_h[b]):  # a prediction that holds only so far
            hh = min(hh, body_h[b])
        if fade and recip:
            row[9] = _faded(row[9], d[r, 0], d[r, 1], v[a, 0] - vbx, v[a, 1] - vby, D2, R,
                            hh, speed[b], ms[a])
        row[10], row[11], row[12] = 1.0 / hh, to_goal[a], (1.0 if (recip and hg) else 0.0)
        row[13] = 0.5 * D * max(D - touch, 0.0)
        row[14], row[17] = (1.0 if standing else 0.0), (1.0 if parked else 0.0)
        row[15], row[16] = 1.0 / (cc if cc > 0 else 1.0), (wp if partner else 1.0)
        _wall_room(row, radius[a], q[a], bounds, walled and not plan and not standing)
        _goal_row(row, goal[a], q[a], radius[a],
                  first and person[r] and not plan and not standing, cfg[17])
    return pf


@nb.njit(cache=True)
def _faded(g: float, dx: float, dy: float, wx: float, wy: float, D2: float, R: float,
           hh: float, speed: float, top: float) -> float:
    """A partner's growth g as far as its course needs it (``common.growth_share``), and
    only as far as it is under way (``_course``)."""
    share = _growth_share(dx, dy, wx, wy, D2, R, g, hh)
    return g * (1.0 - _course(speed, top) * (1.0 - share))


@nb.njit(cache=True)
def _goal_row(row: np.ndarray, goal: np.ndarray, qa: np.ndarray, ra: float, on: bool,
              within: float) -> None:
    """``common.goal_rows`` for one pair, into row[23:26], and its time ``within`` into
    row[26]."""
    ex, ey = goal[0] - qa[0], goal[1] - qa[1]
    gcc = (ex * ex + ey * ey) - ra * ra
    row[23], row[24] = ex, ey
    row[25] = gcc if (on and gcc > 0) else -1.0
    row[26] = within


@nb.njit(cache=True)
def _wall_room(row: np.ndarray, ra: float, qa: np.ndarray, bounds: np.ndarray,
               dead: bool) -> None:
    """``common.dead_ends`` for one pair: the agent's room to its bounds less its radius
    into row[18:22], and whether its candidates may end at them into row[22]."""
    row[18], row[19] = (bounds[0, 0] + ra) - qa[0], (bounds[0, 1] + ra) - qa[1]
    row[20], row[21] = (bounds[1, 0] - ra) - qa[0], (bounds[1, 1] - ra) - qa[1]
    row[22] = 1.0 if dead else 0.0


_threats_serial, _choose_serial = _serial(_threats), _serial(_choose)
_table_serial = _serial(_table)


class _Pick:
    """Serial or parallel for a step of at least PARALLEL_PAIRS pairs, by what each cost per
    pair in this process lately (the same bits either way, so only time decides): on a
    machine where another process holds a core, threads that would wait for it lose and
    are not used. Every EXPLORE-th such step tries the other; each one's first call, which
    loads or compiles it, is not counted."""

    EXPLORE = 32

    def __init__(self) -> None:
        self.cost: dict[bool, float] = {}
        self.seen: set[bool] = set()
        self.calls, self.last = 0, False

    def parallel(self, pairs: int) -> bool:
        if pairs < PARALLEL_PAIRS or nb.get_num_threads() < 2:
            return False
        self.calls += 1
        for par in (True, False):
            if par not in self.cost:
                return par
        best = self.cost[True] <= self.cost[False]
        return (not best) if self.calls % self.EXPLORE == 0 else best

    def note(self, par: bool, pairs: int, seconds: float) -> None:
        if pairs < PARALLEL_PAIRS:
            return
        if par not in self.seen:
            self.seen.add(par)
            return
        per, old = seconds / pairs, self.cost.get(par)
        # a run of calls averages; a call after the other variant's (a try) starts anew
        self.cost[par] = per if old is None or par != self.last else 0.5 * old + 0.5 * per
        self.last = par


_pick = _Pick()


def _kernels(par: bool) -> tuple:
    """(table, threats, choose): the parallel kernels or their serial twins."""
    if par:
        return _table, _threats, _choose
    return _table_serial, _threats_serial, _choose_serial


#: the bounds ``_table`` is given in a world without them (never written)
_NO_BOUNDS = np.array([[-np.inf, -np.inf], [np.inf, np.inf]])


def pair_table(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
               p: Mapping[str, Any], par: bool = False) -> np.ndarray:
    """``_table`` (or its serial twin) for the pairs (i, j, d) of ``inp``."""
    h = float(p["horizon"])
    hs = h if p["horizon_standing"] is None else float(p["horizon_standing"])
    cfg = np.array([p["predict"] == "constant_velocity", bool(p["reciprocal"]),
                    p["guard_reciprocal"] == "half_gap", float(p["standing_speed"]), h, hs,
                    float(p["margin"]), float(p["margin_growth"]), float(p["w_partner"]),
                    float(p["margin_growth"] if p["margin_growth_partner"] is None
                          else p["margin_growth_partner"]), bool(p["partner_growth_fade"]),
                    float(p["partner_side"]), float(p["partner_side_time"]),
                    bool(p["partner_side_keep"]),
                    -1.0 if inp.bounds is None or p["partner_room"] is None
                    else float(p["partner_room"]), float(p["spread_growth"]),
                    float(p["spread_growth_max"]),
                    -1.0 if p["goal_first"] is None else float(p["goal_first"])],
                   float)
    c = np.ascontiguousarray
    body_h = (np.full(len(inp.body_q), np.nan) if inp.body_horizon is None
              else c(inp.body_horizon, float))
    body_s = (np.zeros(len(inp.body_q)) if inp.body_vspread is None
              else c(inp.body_vspread, float))
    table = _kernels(par)[0]
    return table(i, j, c(d, float), c(inp.q, float), c(inp.v, float), c(inp.goal, float),
                 c(inp.radius, float), c(inp.body_v, float), c(inp.body_r, float),
                 c(body_plans(inp)), body_h, c(inp.max_speed, float), body_s, cfg,
                 c(inp.body_q, float), _NO_BOUNDS if inp.bounds is None
                 else c(inp.bounds, float), person_pairs(inp, j))


def choose_numba(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
                 d: np.ndarray, p: Mapping[str, Any], guard: bool,
                 gaps: np.ndarray | None = None) -> Choice:
    """``escape.choose_numpy`` through the kernels (rows sorted by agent; ``gaps``: as
    ``choose_numpy``'s)."""
    par, t0 = _pick.parallel(len(i)), time.perf_counter()
    c = _choose_with(inp, v_apf, i, j, d, p, guard, gaps, par)
    _pick.note(par, len(i), time.perf_counter() - t0)
    return c


def _choose_with(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
                 d: np.ndarray, p: Mapping[str, Any], guard: bool,
                 gaps: np.ndarray | None, par: bool) -> Choice:
    """``choose_numba`` on the parallel kernels or on their serial twins."""
    n = inp.n
    _, threats, choose = _kernels(par)
    pf = pair_table(inp, i, j, d, p, par)
    aware = bool(p["goal_aware"]) and bool(pf[:, 14].any())
    dt = float(inp.dt) if guard else 0.0
    in_cone, threat, u0, h0 = threats(i, v_apf, pf, aware, dt)
    lanes = lane_pairs(inp, i, j, d, p)
    in_lane = lane_hot(v_apf, lanes, n, p)
    if gaps is None and inp.bounds is not None and p["walls"]:  # measured once, as numpy's
        gaps = wall_gaps(inp)[0]
    hot = wall_hot(inp, v_apf, p, guard, gaps) | in_lane
    n_cones, n_inside, ptr = _counts(i, in_cone, threat, pf, hot, n)
    best, v_star = np.zeros(n, np.intp), v_apf.copy()
    if not hot.any():
        return Choice(best, v_star, in_cone, pf[:, 5], n_cones, n_inside)
    h = np.flatnonzero(hot)
    heads, speeds = int(p["headings"]), int(p["speeds"])
    walkers = _walkers(inp, j, pf, p)  # warped's and _commits' alike
    warps = warped(inp, v_apf, i, j, walkers, threat, in_lane, p)
    warps = warps if np.ndim(warps) == 0 else warps[h]  # scalar: one table serves all
    K = 2 + heads * speeds
    walls = inp.bounds is not None and bool(p["walls"])
    wu, wb = np.zeros((1, K)), np.zeros((1, K), bool)  # no walls: one row serves all
    ex = wu
    if walls or lanes is not None:
        sub = hot_input(inp, h)
        cand = candidates(sub, v_apf[h], heads, speeds, warp=warps)
        if walls:
            wu, wb = wall_costs(sub, cand, p, guard, None if gaps is None else gaps[h])
        lh = hot_lanes(lanes, hot)
        ex = ex if lh is None else lane_costs(cand, lh, len(h), p)
    unit, own, top = _hot_frames(inp, v_apf, h, _commits(inp, i, walkers, threat, p, in_lane))
    ct, st = (_tiled(heads, float(warps), len(h)) if np.ndim(warps) == 0  # (hot, headings)
              else agent_rotations(heads, warps))
    cfg = np.array([float(p["w_ttc"]), p["ttc_aggregate"] == "sum", walls, aware, dt,
                    float(p["lateral"]), float(p["commit"]),
                    p["ttc_aggregate_partner"] == "max"])
    best[h], v_star[h] = choose(h, ptr, np.ascontiguousarray(v_apf), own, unit, top, ct, st,
                                speeds, pf, np.ascontiguousarray(wu),
                                np.ascontiguousarray(wb), cfg, in_cone,
                                4 * nb.get_num_threads(), ex, u0, h0)
    return Choice(best, v_star, in_cone, pf[:, 5], n_cones, n_inside)


@lru_cache(maxsize=64)
def _tiled(headings: int, warp: float, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """``rotations(headings, warp)`` as (rows, headings) tables, every row the same (what
    ``agent_rotations`` gives at one warp), made once per size: read-only for the kernel.
    The hot agents' count changes step by step, so only the recent sizes are kept (a run
    through every size up to 1000 would otherwise hold 286 MB)."""
    cos, sin = rotations(headings, warp)
    return np.tile(cos, (rows, 1)), np.tile(sin, (rows, 1))


def _walkers(inp: PlannerInput, j: np.ndarray, pf: np.ndarray, p: Mapping[str, Any]
             ) -> np.ndarray:
    """(p,) the pairs whose body walks without planning: neither a partner nor parked
    (pf[:, 17]), ``commit_rates``' and ``persons``' walker."""
    return ~(body_plans(inp)[j] & bool(p["reciprocal"])) & (pf[:, 17] == 0)


def _commits(inp: PlannerInput, i: np.ndarray, walkers: np.ndarray, threat: np.ndarray,
             p: Mapping[str, Any], in_lane: np.ndarray) -> np.ndarray:
    """(n,) each agent's ``commit``, ``numpy_path.commit_rates``'s (``walkers``: the pairs'
    ``_walkers``)."""
    rates = commit_rates(inp.n, i, walkers, threat, p, in_lane)
    return np.full(inp.n, float(p["commit"])) if rates is None else rates


def _hot_frames(inp: PlannerInput, v_apf: np.ndarray, h: np.ndarray, commits: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hot agents' ``directions`` unit, (v, ``goal_unit``, ``commits``) and top
    speed: one kernel on float64 input (numpy's bits), numpy's own functions otherwise."""
    f64, c = np.float64, np.ascontiguousarray  # no generators: calls a small step counts
    if (v_apf.dtype == f64 and inp.v.dtype == f64 and inp.q.dtype == f64
            and inp.goal.dtype == f64 and inp.max_speed.dtype == f64):
        return _frames(h, c(v_apf), c(inp.v), c(inp.q), c(inp.goal), c(inp.max_speed), commits)
    sub = hot_input(inp, h)
    own = np.ascontiguousarray(np.hstack([sub.v, *goal_unit(sub), commits[h, None]]), float)
    return (directions(sub, v_apf[h], 1)[0], own,
            np.ascontiguousarray(sub.max_speed, float))


@nb.njit(cache=True)
def _counts(i: np.ndarray, in_cone: np.ndarray, threat: np.ndarray, pf: np.ndarray,
            hot: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per agent (np.bincount's): its pairs in a cone and inside their enlarged disc; each
    agent's first pair row (ptr, rows sorted by agent); the threatened agents made hot."""
    n_cones, n_inside = np.zeros(n, np.int64), np.zeros(n, np.int64)
    ptr = np.zeros(n + 1, np.int64)
    for r in range(len(i)):
        a = i[r]
        n_cones[a] += in_cone[r]
        n_inside[a] += pf[r, 7] <= 0
        ptr[a + 1] += 1
        if threat[r]:
            hot[a] = True
    for a in range(n):
        ptr[a + 1] += ptr[a]
    return n_cones, n_inside, ptr


@nb.njit(cache=True)
def _frames(h: np.ndarray, vap: np.ndarray, v: np.ndarray, q: np.ndarray, goal: np.ndarray,
            ms: np.ndarray, cm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per hot agent h[c]: ``common.directions``' unit u (v_apf's direction, the goal's
    for an agent the field leaves at rest, +x for neither), its velocity,
    ``numpy_path.goal_unit`` and commit cm (own), its top speed; numpy's operations in
    its order."""
    nh = len(h)
    unit, own, top = np.empty((nh, 2)), np.empty((nh, 5)), np.empty(nh)
    for c in range(nh):
        a = h[c]
        vx, vy = vap[a, 0], vap[a, 1]
        ex, ey = goal[a, 0] - q[a, 0], goal[a, 1] - q[a, 1]
        bx, by = (vx, vy) if math.hypot(vx, vy) > 1e-9 else (ex, ey)
        bl = math.hypot(bx, by)
        unit[c, 0], unit[c, 1] = (bx / bl, by / bl) if bl > 0 else (1.0, 0.0)
        dist = np.sqrt(ex * ex + ey * ey)
        dd = dist if dist > 0 else 1.0
        own[c, 0], own[c, 1], own[c, 2], own[c, 3] = v[a, 0], v[a, 1], ex / dd, ey / dd
        own[c, 4] = cm[a]
        top[c] = ms[a]
    return unit, own, top


@nb.njit(cache=True)
def _np_max(a: float, b: float) -> float:
    """np.maximum of two floats: NaN if either is."""
    return a if (a >= b or a != a) else b


@nb.njit(cache=True)
def cone_ends(i: np.ndarray, j: np.ndarray, d: np.ndarray, R: np.ndarray, act: np.ndarray,
              body_q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``union_escape``'s cones for the video in one pass: the agent of each pair ``act``
    and the right- and left-hand tangent points, body_q[j] + R ``cones.tangent_normals``,
    with numpy's operations in its order (np.hypot is C's hypot in both)."""
    n = 0
    for r in range(len(act)):
        n += act[r]
    ci, ca, cb = np.empty(n, i.dtype), np.empty((n, 2)), np.empty((n, 2))
    c = 0
    for r in range(len(act)):
        if not act[r]:
            continue
        d0, d1, Rr = d[r, 0], d[r, 1], R[r]
        D = math.hypot(d0, d1)
        coincident = D <= COINCIDENT
        safe = 1.0 if coincident else D
        u0, u1 = (1.0, 0.0) if coincident else (-d0 / safe, -d1 / safe)
        ratio = 1.0 if D <= Rr else Rr / _np_max(D, Rr)
        sb = np.sqrt(_np_max(0.0, 1.0 - ratio * ratio))
        ns = -sb
        qx, qy = body_q[j[r], 0], body_q[j[r], 1]
        ci[c] = i[r]
        ca[c, 0], ca[c, 1] = qx + Rr * (u0 * ratio - u1 * sb), qy + Rr * (u0 * sb + u1 * ratio)
        cb[c, 0], cb[c, 1] = qx + Rr * (u0 * ratio - u1 * ns), qy + Rr * (u0 * ns + u1 * ratio)
        c += 1
    return ci, ca, cb
