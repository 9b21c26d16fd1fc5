"""The union escape's (pairs x candidates) scoring as one fused numba kernel.

``escape.candidate_costs`` builds a dozen (pairs x K) numpy temporaries per block; this
kernel computes each pair-candidate's time to collision, urgency and step-guard hit in
registers and reduces them per agent at once. It repeats numpy's operations one by one, in
the same order, without fast-math (no reassociation, no fused multiply-add), and sums each
agent's urgencies in ``np.add.reduceat``'s order (the first row, plus numpy's pairwise sum of
the rest), so its output is bit-identical to ``escape.pair_terms_numpy``'s
(tests/test_escape_speed.py checks it). numba is optional (``pip install apfcc2d[fast]``):
without it the numpy path runs, with the same results.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numba as nb
import numpy as np

from .base import PlannerInput

INF = np.inf


@nb.njit(cache=True)
def _entry(a: float, b: float, cc: float, R: float, g: float, growth_on: bool) -> float:
    """``escape._entry_time`` for one pair and candidate."""
    if not growth_on:
        disc = b * b - a * cc
        if b > 0 and disc > 0:
            return (b - np.sqrt(max(disc, 0.0))) / a
        return INF
    A = a - g * g
    B = b + R * g
    disc = B * B - A * cc
    if abs(A) < 1e-9:
        if not B > 0:
            return INF
        root = cc / max(2 * B, 1e-12)
    else:
        root = (B - np.sqrt(max(disc, 0.0))) / A
        if A > 0 and not (B > 0 and disc > 0):
            return INF
    return root if root >= 0 else INF


@nb.njit(cache=True)
def _pw_block(col: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise_sum of col[lo:lo + n] for n <= 128: 8 accumulators, in order."""
    if n < 8:
        res = 0.0
        for r in range(lo, lo + n):
            res += col[r]
        return res
    r0, r1, r2, r3 = col[lo], col[lo + 1], col[lo + 2], col[lo + 3]
    r4, r5, r6, r7 = col[lo + 4], col[lo + 5], col[lo + 6], col[lo + 7]
    i = 8
    while i < n - n % 8:
        b = lo + i
        r0 += col[b]
        r1 += col[b + 1]
        r2 += col[b + 2]
        r3 += col[b + 3]
        r4 += col[b + 4]
        r5 += col[b + 5]
        r6 += col[b + 6]
        r7 += col[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for r in range(lo + i, lo + n):
        res += col[r]
    return res


@nb.njit(cache=True)
def _pairwise(col: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise_sum of col[lo:lo + n]: above 128 it halves (to a multiple of 8)
    and adds the halves' sums. The recursion runs on an explicit stack: numba cannot load
    a cached recursive function."""
    if n <= 128:
        return _pw_block(col, lo, n)
    s_lo = np.empty(64, np.int64)
    s_n = np.empty(64, np.int64)
    s_left = np.empty(64)  # the left half's sum, once known
    s_stage = np.zeros(64, np.int64)  # 0: split me, 1: left half pending, 2: right half
    top, s_lo[0], s_n[0] = 0, lo, n
    while True:
        if s_n[top] > 128 and s_stage[top] == 0:
            n2 = s_n[top] // 2
            n2 -= n2 % 8
            s_stage[top] = 1
            s_lo[top + 1], s_n[top + 1], s_stage[top + 1] = s_lo[top], n2, 0
            top += 1
            continue
        v = _pw_block(col, s_lo[top], s_n[top])
        top -= 1
        while top >= 0 and s_stage[top] == 2:  # a right half done: finish its parent
            v = s_left[top] + v
            top -= 1
        if top < 0:
            return v
        s_left[top], s_stage[top] = v, 2  # a left half done: now the right half
        n2 = s_n[top] // 2
        n2 -= n2 % 8
        s_lo[top + 1], s_n[top + 1], s_stage[top + 1] = s_lo[top] + n2, s_n[top] - n2, 0
        top += 1


@nb.njit(cache=True)
def _reduce(buf: np.ndarray, m: int, use_sum: bool, out: np.ndarray) -> None:
    """One agent's per-candidate aggregate of its m pairs' urgencies (rows of buf.T)."""
    for k in range(buf.shape[0]):
        col = buf[k]
        if not use_sum:
            s = col[0]
            for r in range(1, m):
                s = max(s, col[r])
            out[k] = s
        elif m == 1:
            out[k] = col[0]
        else:
            out[k] = col[0] + _pairwise(col, 1, m - 1)


@nb.njit(cache=True)
def _score(starts, agent, cx, cy, sp, pf, pb, growth_on, goal_aware, dt, use_sum):
    """Per agent group [starts[g], starts[g+1]) of pairs: aggregated urgency and step-guard
    hits of each candidate. pf: (p, 12) float columns scale, ox, oy, d0, d1, R, D2, cc,
    touch^2, growth, 1/horizon, to_goal; pb: (p,) standing."""
    ng, K = len(starts) - 1, cx.shape[1]
    S = np.zeros((ng, K))
    H = np.zeros((ng, K), np.bool_)
    m_max = 1
    for g in range(ng):
        m_max = max(m_max, starts[g + 1] - starts[g])
    buf = np.empty((K, m_max))
    for g in range(ng):
        lo, up, i = starts[g], starts[g + 1], agent[g]
        for r in range(lo, up):
            sc, ox, oy, d0, d1, R = pf[r, 0], pf[r, 1], pf[r, 2], pf[r, 3], pf[r, 4], pf[r, 5]
            D2, cc, t2, gr, ih, tg = pf[r, 6], pf[r, 7], pf[r, 8], pf[r, 9], pf[r, 10], pf[r, 11]
            aware = goal_aware and pb[r]
            for k in range(K):
                wx = sc * cx[i, k] - ox
                wy = sc * cy[i, k] - oy
                a = max(wx * wx + wy * wy, 1e-12)
                b = wx * d0 + wy * d1
                ttc = _entry(a, b, cc, R, gr, growth_on)
                if cc < 0 and b > 0:
                    ttc = 0.0
                if aware and ttc < INF and tg <= ttc * sp[i, k]:
                    ttc = INF  # the goal comes first (escape.time_to_collision)
                x = 1.0 / max(ttc, 1e-6) - ih
                buf[k, r - lo] = x if x > 0.0 else 0.0
                if dt > 0 and b > 0:
                    t = min(max(b / a, 0.0), dt)
                    if D2 - 2 * t * b + t * t * a < t2:
                        H[g, k] = True
        _reduce(buf, up - lo, use_sum, S[g])
    return S, H


def pair_terms_numba(inp: PlannerInput, cand: np.ndarray, q: Any, p: Mapping[str, Any],
                     guard: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``escape.pair_terms_numpy`` through the fused kernel (the same bits)."""
    starts = np.flatnonzero(np.r_[True, q.i[1:] != q.i[:-1]])
    growth = float(p["margin_growth"])
    R = q.touch + float(p["margin"])
    D2 = q.d[:, 0] ** 2 + q.d[:, 1] ** 2
    pf = np.stack([q.scale, q.offset[:, 0], q.offset[:, 1], q.d[:, 0], q.d[:, 1], R, D2,
                   D2 - R * R, q.touch ** 2, np.where(q.parked, 0.0, growth),
                   1.0 / q.horizon, q.to_goal], axis=1)
    cx = np.ascontiguousarray(cand[..., 0])
    cy = np.ascontiguousarray(cand[..., 1])
    sp = np.hypot(cx, cy) if p["goal_aware"] else cx
    dt = float(inp.dt) if guard else 0.0
    S, H = _score(np.r_[starts, len(q.i)], q.i[starts], cx, cy, sp, pf,
                  np.ascontiguousarray(q.standing), growth > 0, bool(p["goal_aware"]), dt,
                  p["ttc_aggregate"] == "sum")
    return q.i[starts], S, (H if guard else None)
