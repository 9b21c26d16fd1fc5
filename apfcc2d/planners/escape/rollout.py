"""Steered agents' candidates scored along the trajectories their kinematics allow
(``rollout_step``): the dynamic window approach (Fox, Burgard and Thrun 1997) with the union
escape's costs.

A holonomic agent reaches a candidate velocity c in one step, so the union scores c as a
straight line. A unicycle that turns at 0.24 rad/s and accelerates at 0.35 m/s^2 does not:
the straight line is not where it will be, and a faster blind person reaches it before it
has turned or braked. Here each candidate c of the union's set (``common.candidates``) is
realised as the robot can: turn toward c's direction at the largest rate it may
(``max_angular_speed``; a bicycle's s tan(steering) / wheel_base) until facing it, while
the forward speed ramps toward |c| at ``max_acceleration``; a robot that may ``reverse``
also has each c realised backwards (its back turned toward c, speed ramping to -|c|). Every
realisation is rolled out over ``horizon`` seconds, sampled after one planner period and
then every ``rollout_step`` seconds (the engine's chord rule: the body moves along the
mean heading of each segment), and scored as the union scores a candidate:

    cost = |c - v_apf|_lateral + commitment(c)                 the union's own terms
         + w_ttc * sum_pairs (1/ttc - 1/horizon)+              ttc along the rollout
         + inf if the first period touches a body              the step guard

(with ``backup``, also + ``backup.UNSAFE`` / the time a realisation stays free when no
escape manoeuvre is left after its first ``backup`` seconds: ``backup.survival``)
with the others predicted at constant velocity (``common.predict``: the same reciprocity,
horizons, growing discs, lead discs). ttc is the first time the rolled-out relative
position (linear within each segment) enters the pair's enlarged disc. An agent whose
command v_apf, so realised, has no urgency and passes the guard is not threatened and keeps
v_apf (mapped by ``sim.kinematics.drive`` as before); a threatened one commands the first
step of the best realisation: a velocity u that ``drive`` maps to exactly that step's turn
rate and speed.

No Python loop over agents, candidates or rollout samples: (agents x realisations x
samples) arrays, and (pairs x realisations x samples) in memory blocks of whole agents.
Numpy only: the numba back end (``numba_path``) scores holonomic agents; this runs after
either, on the steered rows alone, so both back ends give the same bits.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.contract import PlannerInput, Steering
from apfcc2d.planners.escape.backup import UNSAFE, headings, survival
from apfcc2d.planners.escape.bounds import guarded, wall_gaps, wall_horizon
from apfcc2d.planners.escape.common import Prediction, candidates, hot_input, predict
from apfcc2d.planners.escape.numpy_path import (
    _blocks,
    _entry_time,
    _inside_rate,
    _starts,
    aggregate,
    commit_rates,
    deviation,
    first_best,
    threatened,
    urgency,
    with_commitment,
)

_STILL = 1e-9


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def sample_times(dt: float, horizon: float, step: float) -> np.ndarray:
    """(S + 1,) 0, one planner period, then every ``step`` (at least dt) up to horizon."""
    step = max(float(step), dt)
    rest = max(0, int(np.ceil((horizon - dt) / step - 1e-9)))
    return np.r_[0.0, dt + step * np.arange(rest + 1)]


def realisations(st: Steering, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, K') heading change, signed target speed and whether the robot may drive it: each
    candidate forward (facing c), then, if any agent may reverse, backwards (back to c)."""
    sp = np.sqrt(cand[..., 0] ** 2 + cand[..., 1] ** 2)
    phi = np.arctan2(cand[..., 1], cand[..., 0])
    th = st.heading[:, None]
    still = sp <= _STILL
    fwd = np.where(still, 0.0, wrap(phi - th))
    ok = np.ones(sp.shape, bool)
    if not st.reverse.any():
        return fwd, sp, ok
    bwd = np.where(still, 0.0, wrap(phi + np.pi - th))
    back_ok = st.reverse[:, None] & ~still  # standing still needs no backward copy
    return (np.concatenate([fwd, bwd], axis=1), np.concatenate([sp, -sp], axis=1),
            np.concatenate([ok, back_ok], axis=1))


def first_step(st: Steering, delta: np.ndarray, s_target: np.ndarray, dt: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, K') the first period's turn rate, the target speed the drive can hold while
    turning so (``drive`` drives |u| cos e), and the heading error e of the command u
    that makes ``drive`` turn at exactly that rate."""
    col = {k: v[:, None] for k, v in st.__dict__.items()}
    s1 = np.clip(s_target, col["speed"] - col["a_max"] * dt, col["speed"] + col["a_max"] * dt)
    bike = col["steer_max"] > 0
    lim = np.where(bike, np.abs(s1) * np.tan(col["steer_max"]) / col["wheel_base"],
                   col["omega_max"])
    w1 = np.sign(delta) * np.minimum(lim, np.abs(delta) / dt)
    e = w1 * np.maximum(1.0 / col["gain"], dt)  # gain |e| or |e| / dt is |w1|, the other more
    cap = np.minimum(col["v_max"] * np.cos(e),
                     np.maximum(col["wheel_max"] - 0.5 * np.abs(w1) * col["wheel_base"], 0.0))
    return w1, np.sign(s_target) * np.minimum(np.abs(s_target), cap), e


def rollout(st: Steering, delta: np.ndarray, s_target: np.ndarray, t: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, K', S + 1, 2) displacement, (n, K', S + 1) path length and signed speed at the
    sample times t: speed ramping to s_target at a_max, heading turning toward
    heading + delta at the turn limit, the body along each segment's mean heading."""
    a = st.a_max[:, None, None]
    s0 = st.speed[:, None, None]
    tgt = s_target[:, :, None]
    s = np.clip(tgt, s0 - a * t, s0 + a * t)
    theta = headings(st, delta, s, t)
    mid = 0.5 * (theta[:, :, :-1] + theta[:, :, 1:])
    step = s[:, :, 1:] * np.diff(t)
    D = np.zeros((*s.shape, 2))
    np.cumsum(step * np.cos(mid), axis=2, out=D[:, :, 1:, 0])
    np.cumsum(step * np.sin(mid), axis=2, out=D[:, :, 1:, 1])
    path = np.zeros(s.shape)
    np.cumsum(np.abs(step), axis=2, out=path[:, :, 1:])
    return D, path, s


def at_entry(entry: np.ndarray, tau: np.ndarray, path: np.ndarray, h: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The first entry time over the segments (last axis) and the path length travelled by
    then (inf: none)."""
    k = np.argmin(entry, axis=-1)[..., None]
    ttc = np.take_along_axis(entry, k, -1)[..., 0]
    p0 = np.take_along_axis(path[..., :-1], k, -1)[..., 0]
    p1 = np.take_along_axis(path[..., 1:], k, -1)[..., 0]
    frac = np.take_along_axis(np.where(np.isfinite(tau), tau, 0.0) / h, k, -1)[..., 0]
    return ttc, np.where(np.isfinite(ttc), p0 + (p1 - p0) * frac, np.inf)


def pair_rates(D: np.ndarray, path: np.ndarray, t: np.ndarray, q: Prediction,
               p: Mapping[str, Any], dt: float) -> tuple[np.ndarray, np.ndarray | None]:
    """(pairs, K') 1 / the time each rollout enters the pair's enlarged disc (0: never,
    inf: inside and closing), and, if dt > 0, whether its first period touches the body
    (``collision_rate``'s step guard, on the first segment)."""
    Dq = D[q.i]
    sc = q.scale[:, None, None]
    rx = q.d[:, 0, None, None] - sc * Dq[..., 0] + q.offset[:, 0, None, None] * t
    ry = q.d[:, 1, None, None] - sc * Dq[..., 1] + q.offset[:, 1, None, None] * t
    g = q.growth[:, None, None]
    Rk = q.R[:, None, None] + g * t[:-1]
    h = np.diff(t)
    x0, y0 = rx[..., :-1], ry[..., :-1]
    wx, wy = (x0 - rx[..., 1:]) / h, (y0 - ry[..., 1:]) / h  # r(tau) = r0 - w tau
    a = np.maximum(wx * wx + wy * wy, 1e-12)
    b = wx * x0 + wy * y0
    cc = x0 * x0 + y0 * y0 - Rk * Rk
    tau = _entry_time(a, b, cc, Rk, g)
    tau = np.where((cc > 0) & (tau <= h), tau, np.inf)
    ttc, travel = at_entry(t[:-1] + tau, tau, path[q.i], h)
    rate = np.where(np.isfinite(ttc), 1.0 / np.maximum(ttc, 1e-12), 0.0)
    inside = cc[:, :, 0] <= 0
    if inside.any():
        f = (slice(None), slice(None), 0)
        rate = np.where(inside, _inside_rate(a[f], b[f], cc[f], Rk[f], g[..., 0]), rate)
    if p["goal_aware"] and q.standing.any():  # the goal comes first: that cone is moot
        moot = (rate > 0) & (q.to_goal[:, None] <= travel)
        rate = np.where(q.standing[:, None] & moot, 0.0, rate)
    if dt <= 0:
        return rate, None
    f = (slice(None), slice(None), 0)
    a0, b0, D2, t2 = a[f], b[f], q.D2[:, None], (q.touch ** 2)[:, None]
    end = D2 - 2 * dt * b0 + dt * dt * a0 < t2
    hit = (b0 > 0) & np.where(b0 >= a0 * dt, end, (D2 - t2) * a0 < b0 * b0)
    if q.half.any():  # ``guard_reciprocal``: the agent keeps to its half of the gap
        own = Dq[:, :, 1, 0] * q.d[:, 0:1] + Dq[:, :, 1, 1] * q.d[:, 1:2] > q.room[:, None]
        hit = np.where(q.half[:, None], own, hit)
    return rate, hit


def pair_costs(D: np.ndarray, path: np.ndarray, t: np.ndarray, q: Prediction,
               p: Mapping[str, Any], dt: float, n: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """(n, K') urgency summed (or the max) over each agent's pairs, and the step-guard hits,
    block by block of whole agents (``block`` / samples pairs each)."""
    K = D.shape[1]
    urg, bad = np.zeros((n, K)), np.zeros((n, K), bool)
    if not len(q.i):
        return urg, bad
    block = None if p["block"] is None else max(1, int(p["block"]) // len(t))
    cuts = _blocks(q.i, block)
    for lo, up in zip(cuts[:-1], cuts[1:], strict=True):  # memory blocks, not agents
        sub = q.rows(slice(lo, up))
        rate, hit = pair_rates(D, path, t, sub, p, dt)
        u = urgency(rate, sub.horizon)
        if float(p["w_partner"]) != 1.0:
            u = u * np.where(sub.partner, float(p["w_partner"]), 1.0)[:, None]
        st = _starts(sub.i)
        rows = sub.i[st]
        urg[rows] = aggregate(u, st, sub.scale, p)
        if hit is not None:
            bad[rows] = np.logical_or.reduceat(hit, st, axis=0)
    return urg, bad


def wall_costs(inp: PlannerInput, D: np.ndarray, path: np.ndarray, t: np.ndarray,
               p: Mapping[str, Any], guard: bool) -> tuple[np.ndarray, np.ndarray]:
    """(n, K') urgency and first-period hits against the bounds, along the rollouts (the
    union's ``bounds.wall_costs``, with ttc the first sample gap's crossing)."""
    shape = D.shape[:2]
    if inp.bounds is None or not p["walls"]:
        return np.zeros(shape), np.zeros(shape, bool)
    g0 = wall_gaps(inp)[0][:, None, None, :]  # (n, 1, 1, 4) from the surface
    dx, dy = D[..., 0:1], D[..., 1:2]
    gaps = g0 + np.concatenate([-dx, dx, -dy, dy], axis=-1)  # (n, K', S + 1, 4)
    room = np.moveaxis(gaps - float(p["margin"]), -1, 2)  # (n, K', 4, S + 1)
    r0, r1 = room[..., :-1], room[..., 1:]
    h = np.diff(t)
    enter = (r1 < 0) & (r1 < r0)
    tau = np.where(enter, np.maximum(r0, 0.0) / np.where(enter, r0 - r1, 1.0) * h, np.inf)
    ttc, travel = at_entry(t[:-1] + tau, tau, np.broadcast_to(path[:, :, None, :],
                                                               room.shape), h)
    if p["goal_aware"]:  # a goal near a wall comes first: on the way there the wall is moot
        e = inp.goal - inp.q
        to_goal = np.hypot(e[:, 0], e[:, 1])[:, None, None]
        parked = to_goal <= 0.5 * inp.radius[:, None, None]
        ttc = np.where((to_goal <= travel) & ~parked, np.inf, ttc)
    u = np.maximum(0.0, 1.0 / np.maximum(ttc, 1e-6) - 1.0 / wall_horizon(p))
    urg = u.sum(axis=2) if p["ttc_aggregate"] == "sum" else u.max(axis=2)
    hit = ((gaps[:, :, 1] < 0) & (gaps[:, :, 1] < gaps[:, :, 0])).any(axis=-1) if guard \
        else np.zeros(shape, bool)
    return urg, hit


def command(st: Steering, w1: np.ndarray, s_eff: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(n, 2) the velocity u that ``drive`` maps to turn rate w1 and target speed s_eff:
    at heading error e (from the back when s_eff < 0), |u| cos e = |s_eff| (a tiny |u| to
    brake while turning)."""
    ang = st.heading + e + np.where(s_eff < 0, np.pi, 0.0)
    mag = np.maximum(np.abs(s_eff) / np.cos(e), 1e-6)
    return np.stack([mag * np.cos(ang), mag * np.sin(ang)], axis=1)


def escape_time(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
                p: Mapping[str, Any], st: Steering, delta: np.ndarray, s_eff: np.ndarray
                ) -> np.ndarray:
    """(k, K') ``backup.survival`` of each steered agent's realisations (inf: safe)."""
    local = np.cumsum(inp.steer.steered) - 1
    keep = inp.steer.steered[i]
    ii, jj = i[keep], j[keep]
    R0 = inp.radius[ii] + inp.body_r[jj] + float(p["backup_margin"])
    return survival(st, delta, s_eff, rollout, inp.dt, d[keep], inp.body_v[jj], R0,
                    local[ii], float(p["backup"]), float(p["backup_horizon"]),
                    float(p["backup_growth"]))


def _commits(sub: PlannerInput, v_apf: np.ndarray, qh: Prediction, p: Mapping[str, Any],
             guard: bool) -> np.ndarray | None:
    """The steered agents' ``commit_rates``: as the union's, by the bodies whose cone
    v_apf itself enters (or touches this step), held straight (None: one for all)."""
    if not len(qh.i) or p.get("commit_person") in (None, p["commit"]):
        return None
    threat = threatened(sub, v_apf, qh, p, guard)[0]
    return commit_rates(sub.n, qh.i, ~qh.partner & ~qh.parked, threat, p)


def steer_choice(inp: PlannerInput, v_apf: np.ndarray, i: np.ndarray, j: np.ndarray,
                 d: np.ndarray, p: Mapping[str, Any], guard: bool
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The steered agents that their rolled-out v_apf threatens, and the command u (their
    rows, (k, 2)) of each one's best realisation."""
    st = inp.steer
    h = np.flatnonzero(st.steered)
    sub = hot_input(inp, h)
    q = predict(inp, i, j, d, p, v_apf)
    keep = st.steered[q.i]
    qh = q.rows(keep)
    qh.i = (np.cumsum(st.steered) - 1)[qh.i]
    cand = candidates(sub, v_apf[h], int(p["headings"]), int(p["speeds"]))
    delta, s_t, ok = realisations(sub.steer, cand)
    w1, s_eff, e = first_step(sub.steer, delta, s_t, inp.dt)
    t = sample_times(inp.dt, float(p["horizon"]), float(p["rollout_step"]))
    D, path, _ = rollout(sub.steer, delta, s_eff, t)
    urg, wall_bad = wall_costs(sub, D, path, t, p, guard)
    u_p, b_p = pair_costs(D, path, t, qh, p, inp.dt if guard else 0.0, len(h))
    urg, bad = urg + u_p, wall_bad | b_p
    hot = (urg[:, 0] > 0) | bad[:, 0] | (not p["threat_only"])
    base = with_commitment(sub, cand, v_apf[h], p, deviation(sub, cand, v_apf[h], p),
                           _commits(sub, v_apf[h], qh, p, guard))
    reps = delta.shape[1] // cand.shape[1]
    cost = np.tile(base, (1, reps)) + float(p["w_ttc"]) * urg
    if p["backup"] is not None:
        cost = cost + UNSAFE / np.maximum(
            escape_time(inp, i, j, d, p, sub.steer, delta, s_eff), 1e-3)
    bad &= ok
    cost = np.where(guarded(bad | ~ok, (wall_bad & ok) | ~ok) | ~ok, np.inf, cost)
    best = first_best(cost)[hot]
    hh = np.flatnonzero(hot)
    u = command(sub.steer.rows(hot), w1[hh, best], s_eff[hh, best], e[hh, best])
    return h[hot], u
