"""numpy's summation order in numba, so that a kernel's sums equal numpy's bit for bit.

``np.add.reduceat`` over the rows of a (pairs x candidates) block adds the first row to
numpy's pairwise sum of the rest: blocks of up to 128 rows with 8 accumulators, larger ones
halved (to a multiple of 8) and the halves' sums added. These functions repeat that, in the
same order (tests/test_escape_speed.py checks them against numpy).
"""

from __future__ import annotations

import numba as nb
import numpy as np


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
