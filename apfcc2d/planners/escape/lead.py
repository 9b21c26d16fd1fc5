"""``lead`` and ``sweep``: what a body will occupy in the next moments, as discs for the
union escape.

A pedestrian (a moving body that does not plan) walks on whether or not the agent is in its
way; CrowdNav++'s intrusion time ratio counts the steps the robot stands within 0.6 m of
where a person will be in the next 1.25 s (docs/social-metrics.md). The union escape
scores candidates against discs, so the person's path ahead, the capsule from q_j to
q_j + v_j lead, is added as ``lead_discs`` discs of radius ``lead_radius`` along it, each
moving on with the person: a candidate that enters the path ahead costs urgency like one
that enters the person, and the step guard keeps the agent from stepping into it. Standing
people, other agents (they plan and share the avoidance) and shapes get none.

``sweep`` does the same for a turning shape's corners (``_corners_ahead``). Only the
escape sees these discs (not repulsion), and they are appended as bodies, so both
back ends (numpy and numba) score them unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape.common import body_plans


def lead_pairs(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
               p: Mapping[str, Any]
               ) -> tuple[PlannerInput, np.ndarray, np.ndarray, np.ndarray]:
    """``inp`` with the discs of ``lead`` (people's paths ahead) and ``sweep`` (turning
    shapes' corners ahead) appended as bodies, one per (agent, disc) pair, and the pairs
    (i, j, d) with those added after each agent's own (rows sorted by agent). Unchanged
    when both are off or nothing walks or turns."""
    parts = [x for x in (_people_ahead(inp, i, j, p), _corners_ahead(inp, p)) if x is not None]
    if not parts:
        return inp, i, j, d
    new_i = np.concatenate([x[0] for x in parts])
    new_q = np.concatenate([x[1] for x in parts])
    new_v = np.concatenate([x[2] for x in parts])
    new_r = np.concatenate([x[3] for x in parts])
    new_h = np.concatenate([x[4] for x in parts])
    m = len(inp.body_q)
    old_h = np.full(m, np.nan) if inp.body_horizon is None else inp.body_horizon
    plans = body_plans(inp)
    out = replace(inp, body_q=np.concatenate([inp.body_q, new_q]),
                  body_v=np.concatenate([inp.body_v, new_v]),
                  body_r=np.concatenate([inp.body_r, new_r]),
                  body_agent=np.concatenate([plans, np.zeros(len(new_q), bool)]),
                  body_horizon=np.concatenate([old_h, new_h]),
                  body_capsule=None if inp.body_capsule is None else np.concatenate(
                      [inp.body_capsule, np.full(len(new_q), -1, inp.body_capsule.dtype)]),
                  body_vspread=None if inp.body_vspread is None else np.concatenate(
                      [inp.body_vspread, np.zeros(len(new_q))]))
    all_i = np.concatenate([i, new_i])
    order = np.argsort(all_i, kind="stable")  # each agent's own pairs, then the new ones
    all_j = np.concatenate([j, m + np.arange(len(new_q))])[order]
    all_d = np.concatenate([d, new_q - inp.q[new_i]])[order]
    return out, all_i[order], all_j, all_d


# per new pair: agent, the disc's q, v, r, and how long its prediction holds (NaN: the
# planner's horizon)
Discs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _people_ahead(inp: PlannerInput, i: np.ndarray, j: np.ndarray, p: Mapping[str, Any]
                  ) -> Discs | None:
    """``lead``: per pair with a walking person, ``lead_discs`` discs of ``lead_radius``
    at q_j + v_j s, s = lead k / lead_discs, moving with the person."""
    lead = p.get("lead")
    if lead is None or len(i) == 0:
        return None
    v = inp.body_v[j]
    walking = ~body_plans(inp)[j] & (np.hypot(v[:, 0], v[:, 1]) > float(p["standing_speed"]))
    if inp.body_capsule is not None:
        walking &= inp.body_capsule[j] < 0
    if not walking.any():
        return None
    k = int(p["lead_discs"])
    s = float(lead) * np.arange(1, k + 1) / k  # (k,) seconds ahead
    pi, pj = i[walking], j[walking]
    q = inp.body_q[pj][:, None, :] + inp.body_v[pj][:, None, :] * s[None, :, None]
    return (np.repeat(pi, k), q.reshape(-1, 2), np.repeat(inp.body_v[pj], k, axis=0),
            np.full(len(pi) * k, float(p["lead_radius"])), np.full(len(pi) * k, np.nan))


def _corners_ahead(inp: PlannerInput, p: Mapping[str, Any]) -> Discs | None:
    """``sweep``: a turning shape's corners sweep faster than its centre moves and faster
    than the point now nearest the agent, which is all the virtual discs show. Per (agent,
    capsule) pair of a turning shape, each corner of the capsule (a, and b where it ends an
    outline) at ``sweep_discs`` times s = sweep k / sweep_discs ahead, turned about the
    instantaneous centre of rotation (exact for a shape turning in place, first order for
    one that also moves), as discs of the capsule's radius: where the corner will be is
    kept clear, each as a disc at the corner moving along the chord that brings it
    to its place at time s (constant velocity, as the escape predicts every body), whose
    prediction holds until s (``body_horizon``: past s the chord leaves the corner's
    circle), so a candidate that stands, or runs, where the corner will be at time s meets
    it then.
    Rigid body: va - vb = omega perp(a - b) gives omega, and the centre of rotation is
    where the velocity va + omega perp(x - a) vanishes."""
    caps = inp.caps
    if p.get("sweep") is None or len(caps.pair_i) == 0:
        return None
    if not np.count_nonzero(caps.va != caps.vb):  # no capsule turns (walls stand): omega 0
        return None
    i, k = caps.pair_i, caps.pair_c
    ab, dv = caps.a[k] - caps.b[k], caps.va[k] - caps.vb[k]
    L2 = np.einsum("pc,pc->p", ab, ab)
    omega = (ab[:, 0] * dv[:, 1] - ab[:, 1] * dv[:, 0]) / np.maximum(L2, 1e-300)
    turning = (np.abs(omega) > 1e-6) & (L2 > 0)
    if not turning.any():
        return None
    i, k, omega = i[turning], k[turning], omega[turning]
    va = caps.va[k]
    icr = caps.a[k] + np.stack([-va[:, 1], va[:, 0]], axis=1) / omega[:, None]
    ends = caps.own_b[k]
    corner = np.concatenate([caps.a[k], caps.b[k][ends]])
    who = np.concatenate([i, i[ends]])
    w = np.concatenate([omega, omega[ends]])
    c = np.concatenate([icr, icr[ends]])
    r = np.concatenate([caps.r[k], caps.r[k][ends]])
    n = int(p["sweep_discs"])
    s = float(p["sweep"]) * np.arange(1, n + 1) / n  # (n,) seconds ahead
    ang = w[:, None] * s[None, :]  # (c, n)
    rel = (corner - c)[:, None, :]
    cs, sn = np.cos(ang), np.sin(ang)
    ahead = c[:, None, :] + np.stack([rel[..., 0] * cs - rel[..., 1] * sn,
                                      rel[..., 0] * sn + rel[..., 1] * cs], axis=2)
    v = (ahead - corner[:, None, :]) / s[None, :, None]  # the chord: there at time s
    return (np.repeat(who, n), np.repeat(corner, n, axis=0), v.reshape(-1, 2),
            np.repeat(r, n), np.tile(s, len(who)))
