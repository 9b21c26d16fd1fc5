"""navground's per-step records (``RunMetrics.update_records``) and the run's steps-left
estimate (``Simulation._steps_left``) as numba kernels, bit for bit the numpy path: each
value with numpy's operations in its order, without fast-math (einsum's two-term sum starts
at 0.0; np.maximum keeps its first argument when >= or NaN; np.max keeps a NaN), so the
records and metrics are the same (tests/test_records_kernel.py compares them). A step's
dozen numpy passes over the agents cost more than the arithmetic; the simulation runs these
once numba is in (``fastpath.loaded``).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _max(a: float, b: float) -> float:
    """np.maximum of two floats (numpy's scalar_max: a if a >= b or a is NaN)."""
    return a if (a >= b or a != a) else b


@nb.njit(cache=True)
def records(vel: np.ndarray, e: np.ndarray, max_speed: np.ndarray, clearance: np.ndarray,
            margin: np.ndarray, going: np.ndarray, eff_sum: np.ndarray,
            viol_steps: np.ndarray, max_viol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(efficacy, safety violation) of each agent this step, ``e`` its vector to its
    target (not yet a unit); the sums up to arrival (``eff_sum``, ``viol_steps``,
    ``max_viol``) updated in place for the agents ``going``."""
    n = len(e)
    eff, viol = np.empty(n), np.empty(n)
    for a in range(n):
        d = np.hypot(e[a, 0], e[a, 1])
        dd = d if d > 0 else 1.0
        t0, t1 = e[a, 0] / dd, e[a, 1] / dd
        viol[a] = _max(0.0, margin[a] - clearance[a]) if margin[a] > 0 else 0.0
        eff[a] = ((0.0 + vel[a, 0] * t0) + vel[a, 1] * t1) / max_speed[a] if going[a] \
            else 0.0
        eff_sum[a] = eff_sum[a] + (eff[a] if going[a] else 0.0)
        if going[a]:
            viol_steps[a] += viol[a] > 0
            max_viol[a] = _max(max_viol[a], viol[a])
    return eff, viol


@nb.njit(cache=True)
def slowest_eta(goal_dist: np.ndarray, max_speed: np.ndarray, arrived: np.ndarray) -> float:
    """The largest goal_dist / max(max_speed, 1e-9) of the agents not arrived (a NaN
    wins); -1 when all have arrived."""
    top, seen = 0.0, False
    for a in range(len(goal_dist)):
        if arrived[a]:
            continue
        x = goal_dist[a] / _max(max_speed[a], 1e-9)
        top = x if not seen else _max(top, x)
        seen = True
    return top if seen else -1.0
