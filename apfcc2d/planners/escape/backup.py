"""Steered robots: a candidate is safe only if an escape stays open after it (``backup``).

A robot that turns at 0.24 rad/s and accelerates at 0.35 m/s^2 cannot leave a person's
way in the last second: what it can still change is when it is where along its arc, and,
slowly, which arc. Scoring each candidate's own trajectory over the horizon (``rollout``)
asks whether the robot may keep driving it; a sluggish robot rarely keeps any one
trajectory, but it must never enter a state from which no way out is left (an inevitable
collision state, Fraichard and Asama 2004). So each candidate realisation is followed for
``backup`` seconds (its commitment: the robot re-plans every period, but needs about that
long to change course), and from the state it reaches a small fixed set of manoeuvres is
tried for ``backup_horizon`` seconds more: each signed speed of {full ahead, stop, full
back (if it may ``reverse``)} at its acceleration limit, turning left, right or not at its
turn limit (path-velocity decomposition, Kant and Zucker 1986: on each arc the speed
profile chooses when the robot is where). Everything is checked against the people
predicted at constant velocity, their discs the radius sum plus ``backup_margin``, growing
by ``backup_growth`` per second ahead. A candidate is safe if its committed part is free
and one manoeuvre after it is free to the end; among safe candidates the rollout's own
cost decides, and the unsafe ones pay ``UNSAFE`` / the time they stay free (the longest
survival first, when nothing is safe).

(pairs x candidates x manoeuvres x samples) arrays, no Python loop over agents, pairs or
candidates.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from apfcc2d.planners.contract import Steering

#: the price of a candidate after which no escape is left, per 1 / seconds it stays free:
#: larger than any sum of the rollout's costs, so any safe candidate comes first
UNSAFE = 1e4
_TURN = np.array([-1.0, 0.0, 1.0])


def headings(st: Steering, delta: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(n, K, S + 1) the heading along ``rollout``'s trajectories: turning toward heading +
    delta at the turn limit (a bicycle's from its speed and steering limit)."""
    h = np.diff(t)
    bike = (st.steer_max > 0)[:, None, None]
    lim = np.where(bike, np.abs(s[:, :, 1:]) * np.tan(st.steer_max)[:, None, None]
                   / st.wheel_base[:, None, None], st.omega_max[:, None, None])
    turned = np.zeros(s.shape)
    np.cumsum(lim * h, axis=2, out=turned[:, :, 1:])
    return st.heading[:, None, None] + np.sign(delta)[:, :, None] * np.minimum(
        turned, np.abs(delta)[:, :, None])


def manoeuvres(st: Steering) -> tuple[np.ndarray, np.ndarray]:
    """(n, M) heading changes and signed target speeds of the escape manoeuvres: full
    ahead, stop and (if it may reverse) full back, each turning right, straight or left
    (a half turn at most)."""
    n = len(st.heading)
    speeds = np.stack([st.v_max, np.zeros(n), np.where(st.reverse, -st.v_max, 0.0)], axis=1)
    s_t = np.repeat(speeds, 3, axis=1)
    delta = np.tile(np.pi * _TURN, (n, 3))
    return delta, s_t


def survival(st: Steering, delta: np.ndarray, s_eff: np.ndarray, rollout, dt: float,
             rel0: np.ndarray, vb: np.ndarray, R0: np.ndarray, row: np.ndarray,
             commit: float, horizon: float, growth: float) -> np.ndarray:
    """(n, K) how long each candidate realisation stays free if the best manoeuvre follows
    its committed part (inf: free to the end). rel0 (p, 2) agent -> body, vb (p, 2) the
    body's velocity, R0 (p,) the disc radius, row (p,) the pair's agent (rows of st)."""
    n, K = delta.shape
    m = max(1, int(round(commit / dt)))
    t1 = dt * np.arange(m + 1)
    D1, _, s1 = rollout(st, delta, s_eff, t1)
    th1 = headings(st, delta, s1, t1)
    t2 = dt * np.arange(max(1, int(round(horizon / dt))) + 1)
    st2 = Steering(*(np.repeat(v, K) for v in st.__dict__.values()))
    st2 = replace(st2, heading=th1[:, :, -1].ravel(), speed=s1[:, :, -1].ravel())
    d_m, s_m = manoeuvres(st2)
    D2, _, _ = rollout(st2, d_m, s_m, t2)  # (n K, M, S2 + 1, 2)
    M = d_m.shape[1]
    D2 = D2.reshape(n, K, M, len(t2), 2) + D1[:, :, None, -1:, :]
    tt1, tt2 = t1, t1[-1] + t2
    hum1 = rel0[:, None, None, :] + vb[:, None, None, :] * tt1[None, None, :, None]
    hum2 = rel0[:, None, None, None, :] + vb[:, None, None, None, :] * tt2[:, None]
    R1 = (R0[:, None] + growth * tt1)[:, None, :]
    R2 = (R0[:, None] + growth * tt2)[:, None, None, :]
    f1 = _by_agent(hum1 - D1[row], R1, tt1, row, n, (K,))
    f2 = _by_agent(hum2 - D2[row], R2, tt2, row, n, (K, M))
    best2 = f2.max(axis=-1)
    return np.where(np.isfinite(f1), f1, best2)


def _by_agent(rel: np.ndarray, R: np.ndarray, t: np.ndarray, row: np.ndarray, n: int,
              shape: tuple[int, ...]) -> np.ndarray:
    """(n, *shape) the first time inside any of the agent's discs (inf: none)."""
    gap2 = rel[..., 0] ** 2 + rel[..., 1] ** 2 - R * R
    inside = gap2 < 0
    first = np.where(inside.any(axis=-1), t[np.argmax(inside, axis=-1)], np.inf)
    out = np.full((n, *shape), np.inf)
    if len(row):
        np.minimum.at(out, row, first)
    return out
