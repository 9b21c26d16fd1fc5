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
    """``escape._entry_time`` for one pair and candidate, as selects (no branches, so that
    the loop over candidates vectorises; the discarded lanes may divide by zero)."""
    if not growth_on:
        disc = b * b - a * cc
        root = (b - np.sqrt(max(disc, 0.0))) / a
        return root if (b > 0) & (disc > 0) else INF
    A = a - g * g
    B = b + R * g
    disc = B * B - A * cc
    sq = np.sqrt(max(disc, 0.0))
    small = abs(A) < 1e-9
    r_small = cc / max(2 * B, 1e-12)
    root = r_small if small else (B - sq) / A
    hit = (B > 0) if small else (((B > 0) & (disc > 0)) | (A <= 0))
    return root if hit & (root >= 0) else INF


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
def _pw_rows(buf: np.ndarray, lo: int, n: int, acc: np.ndarray, out: np.ndarray) -> None:
    """out[k] = _pw_block(buf[:, k], lo, n) for every column k at once (n <= 128): the
    same additions in the same order per column, vectorised across the candidates."""
    K = buf.shape[1]
    if n < 8:
        out[:] = 0.0
        for r in range(lo, lo + n):
            for k in range(K):
                out[k] += buf[r, k]
        return
    acc[:8] = buf[lo:lo + 8]
    i = 8
    while i < n - n % 8:
        for j in range(8):
            row, a = buf[lo + i + j], acc[j]
            for k in range(K):
                a[k] += row[k]
        i += 8
    for k in range(K):
        out[k] = ((acc[0, k] + acc[1, k]) + (acc[2, k] + acc[3, k])) + (
            (acc[4, k] + acc[5, k]) + (acc[6, k] + acc[7, k]))
    for r in range(lo + i, lo + n):
        for k in range(K):
            out[k] += buf[r, k]


@nb.njit(cache=True)
def _reduce(buf: np.ndarray, m: int, use_sum: bool, acc: np.ndarray, out: np.ndarray
            ) -> None:
    """One agent's per-candidate aggregate of its m pairs' urgencies (the rows of buf):
    the max, or as np.add.reduceat sums, the first row plus the pairwise sum of the rest."""
    K = buf.shape[1]
    out[:] = buf[0]
    if m == 1:
        return
    if not use_sum:
        for r in range(1, m):
            for k in range(K):
                out[k] = max(out[k], buf[r, k])
    elif m - 1 <= 128:
        rest = acc[8]
        _pw_rows(buf, 1, m - 1, acc, rest)
        for k in range(K):
            out[k] += rest[k]
    else:
        for k in range(K):
            out[k] += _pairwise(buf[:, k], 1, m - 1)


@nb.njit(cache=True)
def _score(starts, agent, cx, cy, sp, pf, pb, growth_on, goal_aware, dt, use_sum):
    """Per agent group [starts[g], starts[g+1]) of pairs: aggregated urgency and step-guard
    hits of each candidate. pf: (p, 12) float columns scale, ox, oy, d0, d1, R, D2, cc,
    touch^2, growth, 1/horizon, to_goal, half (0 or 1), room; pb: (p,) standing."""
    ng, K, guard = len(starts) - 1, cx.shape[1], dt > 0
    S = np.zeros((ng, K))
    H = np.zeros((ng, K), np.bool_)
    m_max = 1
    for g in range(ng):
        m_max = max(m_max, starts[g + 1] - starts[g])
    buf = np.empty((m_max, K))
    acc = np.empty((9, K))  # _reduce's scratch
    for g in range(ng):
        lo, up, i = starts[g], starts[g + 1], agent[g]
        for r in range(lo, up):
            sc, ox, oy, d0, d1, R = pf[r, 0], pf[r, 1], pf[r, 2], pf[r, 3], pf[r, 4], pf[r, 5]
            D2, cc, t2, gr, ih, tg = pf[r, 6], pf[r, 7], pf[r, 8], pf[r, 9], pf[r, 10], pf[r, 11]
            half, rm = pf[r, 12] > 0.0, pf[r, 13]
            aware = goal_aware and pb[r]
            row, hits = buf[r - lo], H[g]
            for k in range(K):
                wx = sc * cx[i, k] - ox
                wy = sc * cy[i, k] - oy
                a = max(wx * wx + wy * wy, 1e-12)
                b = wx * d0 + wy * d1
                ttc = _entry(a, b, cc, R, gr, growth_on)
                ttc = 0.0 if (cc < 0) & (b > 0) else ttc
                ttc = INF if aware & (ttc < INF) & (tg <= ttc * sp[i, k]) else ttc
                x = 1.0 / max(ttc, 1e-6) - ih
                row[k] = x if x > 0.0 else 0.0
                t = min(max(b / a, 0.0), dt)  # the step guard
                seen = (b > 0) & (D2 - 2 * t * b + t * t * a < t2)
                own = (cx[i, k] * d0 + cy[i, k] * d1) * dt > rm  # a partner: half the gap
                hits[k] |= guard & (own if half else seen)
        _reduce(buf, up - lo, use_sum, acc, S[g])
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
                   1.0 / q.horizon, q.to_goal, q.half.astype(float), q.room], axis=1)
    cx = np.ascontiguousarray(cand[..., 0])
    cy = np.ascontiguousarray(cand[..., 1])
    aware = bool(p["goal_aware"]) and bool(q.standing.any())  # else sp is never read
    sp = np.hypot(cx, cy) if aware else cx
    dt = float(inp.dt) if guard else 0.0
    S, H = _score(np.r_[starts, len(q.i)], q.i[starts], cx, cy, sp, pf,
                  np.ascontiguousarray(q.standing), growth > 0, aware, dt,
                  p["ttc_aggregate"] == "sum")
    return q.i[starts], S, (H if guard else None)
