"""The step's surface gaps per agent in one numba pass, bit for bit the simulation's numpy:
the least gap over its pairs now (``Simulation.observe``'s clearance) and CrowdNav's swept
gap over the step that led here (``Simulation._swept``, ``run_metrics.swept_gap``), each
pair's values computed with numpy's operations in its order, without fast-math: einsum's
two-term sums start at 0.0, np.clip and np.maximum keep a NaN, np.minimum.at takes the
pairs in order and keeps the first NaN (tests/test_gap_kernel.py compares them). In a
crowd the dozen numpy passes over the pairs (gathers, masks, temporaries) cost more than
the arithmetic; the simulation runs this once numba is in (``fastpath.loaded``).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _min(a: float, b: float) -> float:
    """np.minimum of two floats (numpy's scalar_min: a if a <= b or a is NaN): a NaN in
    either wins."""
    return a if (a <= b or a != a) else b


@nb.njit(cache=True)
def _swept_gap(p0: float, p1: float, n0: float, n1: float, touch: float) -> float:
    """``run_metrics.swept_gap`` for one pair: d_prev (p0, p1), d_now (n0, n1)."""
    s0, s1 = n0 - p0, n1 - p1
    L2 = (0.0 + s0 * s0) + s1 * s1
    dot = (0.0 + p0 * s0) + p1 * s1
    den = L2 if (L2 > 1e-300 or L2 != L2) else 1e-300
    t = -dot / den
    t = t if (t != t or t > 0.0) else 0.0  # np.clip(t, 0, 1): max, then min, NaN kept
    t = t if (t != t or t < 1.0) else 1.0
    return np.hypot(p0 + t * s0, p1 + t * s1) - touch


@nb.njit(cache=True)
def _largest_step(prev: np.ndarray, now: np.ndarray) -> float:
    """np.hypot(now - prev).max(): the most any body moved (a NaN wins; 0 for none)."""
    if len(prev) == 0:
        return 0.0
    top = np.hypot(now[0, 0] - prev[0, 0], now[0, 1] - prev[0, 1])
    for b in range(1, len(prev)):
        h = np.hypot(now[b, 0] - prev[b, 0], now[b, 1] - prev[b, 1])
        top = top if (top >= h or top != top) else h
    return top


@nb.njit(cache=True)
def pair_gaps(n: int, pi: np.ndarray, pj: np.ndarray, dist: np.ndarray, radius: np.ndarray,
              body_r: np.ndarray, prev: np.ndarray, now: np.ndarray, swept_on: bool
              ) -> tuple[np.ndarray, np.ndarray]:
    """(clearance, swept) per agent: the least dist - touch over its pairs, and (with
    ``swept_on``) the least swept gap of the pairs that could have met over the step
    (gap now < twice the largest move), bodies at ``prev`` then ``now``; inf without."""
    clearance, swept = np.full(n, np.inf), np.full(n, np.inf)
    reach = 2.0 * _largest_step(prev, now) if swept_on else 0.0
    for k in range(len(pi)):
        i, j = pi[k], pj[k]
        touch = radius[i] + body_r[j]
        gap = dist[k] - touch
        clearance[i] = _min(clearance[i], gap)
        if swept_on and gap < reach:
            g = _swept_gap(prev[j, 0] - prev[i, 0], prev[j, 1] - prev[i, 1],
                           now[j, 0] - now[i, 0], now[j, 1] - now[i, 1], touch)
            swept[i] = _min(swept[i], g)
    return clearance, swept
