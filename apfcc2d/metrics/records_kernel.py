"""navground's per-step records (``RunMetrics.update_records``), the step of E and path
length (``RunMetrics.update``, numpy's arctan2 given) and the run's steps-left estimate
(``Simulation._steps_left``) as numba kernels, bit for bit the numpy path: each
value with numpy's operations in its order, without fast-math (einsum's two-term sum starts
at 0.0; np.maximum keeps its first argument when >= or NaN; np.max keeps a NaN), so the
records and metrics are the same (tests/test_records_kernel.py compares them). A step's
dozen numpy passes over the agents cost more than the arithmetic; the simulation runs these
once numba is in (``fastpath.loaded``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

STILL = 1e-9  # ``run_metrics._STILL``: speed below which a heading is undefined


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


@nb.njit(cache=True)
def motion_terms(prev_pos: np.ndarray, pos: np.ndarray, heading: np.ndarray, dt: float,
                 mass: np.ndarray, moving: np.ndarray, prev_speed: np.ndarray,
                 prev_heading: np.ndarray, has_heading: np.ndarray, e_acc: np.ndarray,
                 e_turn: np.ndarray, length: np.ndarray, total: np.ndarray) -> None:
    """``RunMetrics.update``'s step of E and path length (``run_metrics.force_terms`` per
    agent, ``heading`` numpy's arctan2 of the step's displacement), the sums updated in
    place for the agents ``moving``; ``total`` = e_acc + e_turn."""
    for a in range(len(pos)):
        d0, d1 = pos[a, 0] - prev_pos[a, 0], pos[a, 1] - prev_pos[a, 1]
        step = np.hypot(d0, d1)
        speed = step / dt
        turn = abs((heading[a] - prev_heading[a] + math.pi) % (2 * math.pi) - math.pi)
        acc = mass[a] * abs(speed - prev_speed[a])
        rot = mass[a] * 0.5 * (speed + prev_speed[a]) * turn \
            if (has_heading[a] and speed > STILL) else 0.0
        e_acc[a] = e_acc[a] + (acc if moving[a] else 0.0)
        e_turn[a] = e_turn[a] + (rot if moving[a] else 0.0)
        length[a] = length[a] + (step if moving[a] else 0.0)
        prev_speed[a] = speed
        has = speed > STILL
        prev_heading[a] = heading[a] if has else prev_heading[a]
        has_heading[a] = has
        total[a] = e_acc[a] + e_turn[a]


@nb.njit(cache=True)
def _min(a: float, b: float) -> float:
    """np.minimum of two floats (numpy's scalar_min: a if a <= b or a is NaN)."""
    return a if (a <= b or a != a) else b


@nb.njit(cache=True)
def progress_terms(t: float, goal_dist: np.ndarray, now: np.ndarray, arrived: np.ndarray,
                   arrival_time: np.ndarray, best_dist: np.ndarray,
                   last_progress: np.ndarray, stuck_progress: float, stuck_window: float,
                   clearance: np.ndarray, min_clearance: np.ndarray, n_cones: np.ndarray,
                   cone_steps: np.ndarray, n_inside: np.ndarray, inside_events: np.ndarray,
                   going: np.ndarray, stuck: np.ndarray) -> int:
    """``RunMetrics.update`` after E: arrivals (``now``) latched with their time, progress
    toward the goal, the unmasked sums (``_unmasked``), and this step's ``going`` and
    ``stuck``, in place; returns how many go."""
    count = 0
    for a in range(len(goal_dist)):
        if now[a] and not arrived[a]:
            arrival_time[a] = t
        arrived[a] = arrived[a] or now[a]
        if goal_dist[a] < best_dist[a] - stuck_progress:
            best_dist[a], last_progress[a] = goal_dist[a], t
        min_clearance[a] = _min(min_clearance[a], clearance[a])
        cone_steps[a] += n_cones[a] > 0
        inside_events[a] += n_inside[a]
        going[a] = not arrived[a] or arrival_time[a] == t
        stuck[a] = not arrived[a] and t - last_progress[a] >= stuck_window
        count += going[a]
    return count


@nb.njit(cache=True)
def turn_terms(pos: np.ndarray, omega: np.ndarray, going: np.ndarray, hist: np.ndarray,
               direction: np.ndarray, d: np.ndarray, dt3: float, max_turn_rate: np.ndarray,
               jerk_sq: np.ndarray, jerk_steps: np.ndarray, turn_total: np.ndarray) -> None:
    """``RunMetrics.update_turns`` once three positions are kept and a direction is known:
    ``d`` numpy's arctan2 of the step's displacement (pos - hist[2]); the sums, the
    direction and the history (oldest first) updated in place."""
    for a in range(len(pos)):
        if going[a]:
            max_turn_rate[a] = _max(max_turn_rate[a], abs(omega[a]))
        j0 = (pos[a, 0] - 3 * hist[2, a, 0] + 3 * hist[1, a, 0] - hist[0, a, 0]) / dt3
        j1 = (pos[a, 1] - 3 * hist[2, a, 1] + 3 * hist[1, a, 1] - hist[0, a, 1]) / dt3
        jerk_sq[a] = jerk_sq[a] + ((j0 * j0 + j1 * j1) if going[a] else 0.0)
        jerk_steps[a] += going[a]
        moving = np.hypot(pos[a, 0] - hist[2, a, 0], pos[a, 1] - hist[2, a, 1]) > STILL
        turn = abs((d[a] - direction[a] + math.pi) % (2 * math.pi) - math.pi)
        use = going[a] and moving and not np.isnan(direction[a])
        turn_total[a] = turn_total[a] + (turn if use else 0.0)
        direction[a] = d[a] if moving else direction[a]
        for k in range(2):
            hist[0, a, k], hist[1, a, k], hist[2, a, k] = hist[1, a, k], hist[2, a, k], pos[a, k]


@nb.njit(cache=True)
def social_terms(going: np.ndarray, goal_angle: np.ndarray, heading: np.ndarray,
                 vel: np.ndarray, omega: np.ndarray, stalled: np.ndarray, still_speed: float,
                 still_turn: float, steps: np.ndarray, irregularity: np.ndarray,
                 not_moving: np.ndarray, deadlock_steps: np.ndarray) -> None:
    """``SocialMetrics._count``'s sums but the zones, in place: ``goal_angle`` numpy's
    arctan2 of the ray to the goal."""
    for a in range(len(going)):
        g = 1 if going[a] else 0
        steps[a] += g
        ang = abs((goal_angle[a] - heading[a] + math.pi) % (2 * math.pi) - math.pi)
        irregularity[a] = irregularity[a] + (ang if going[a] else 0.0)
        speed = np.hypot(vel[a, 0], vel[a, 1])
        not_moving[a] += g * ((speed < still_speed) and (abs(omega[a]) < still_turn))
        deadlock_steps[a] += g * stalled[a]
