"""HRVO, the hybrid reciprocal velocity obstacle (Snape, van den Berg, Guy & Manocha 2011,
IEEE T-RO 27(4) 696-706), as the HRVO library's ``Agent::computeNewVelocity`` does it
(the code navground wraps as its HRVO behaviour), vectorised over agents.

Each agent sees its ``max_neighbors`` nearest bodies within ``neighbor_dist`` (centre to
centre; a wall: to its nearest point). A body that plans (another agent) gives a hybrid
reciprocal VO: the VO's apex moved half-way toward the agent's velocity on the side it
should pass on; a body that does not (pedestrians, obstacles) gives a plain VO, apex at its
velocity (``reciprocal: "all"``: every body reciprocal, as navground feeds the library).
Overlapping bodies give the library's half-plane. The candidates are the library's: the
preferred velocity, its projections on every VO side, the sides' crossings with the
max-speed circle and with each other; the nearest to the preferred velocity outside every
VO wins, else the one whose first violated VO (nearest first) is farthest down the list.

Walls, polygons and polylines (the library leaves obstacles as a TODO; navground passes
none): each capsule is a VO whose sides are its cone's (``capsule_cones``), truncated at
``time_horizon_obst`` (a velocity is inside when it reaches the capsule sooner,
``capsule_ttc``), so a closed room does not forbid every velocity; for each wall one more
candidate, the preferred velocity slowed to reach it at the horizon, and the zero velocity
are added. The world's bounds are four such walls. The output is a velocity command, so
every kinematics and control mode takes it as it takes ORCA's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from apfcc2d.planners.capsules import capsule_cones, capsule_ttc, closest_points
from apfcc2d.planners.contract import Param, PlannerInput, PlannerOutput, register_planner

HRVO_PARAMS: dict[str, Param] = {
    "neighbor_dist": Param(10.0, {"type": "number", "exclusiveMinimum": 0, "maximum": 1e3},
                           "how far HRVO looks for neighbours, centre to centre (m; navground:"
                           " 2 x its horizon of 5 m; bodies beyond the sensing range of 10 m "
                           "surface gap are never seen)"),
    "max_neighbors": Param(10, {"type": "integer", "minimum": 1, "maximum": 100},
                           "how many neighbours HRVO considers, nearest first (the HRVO "
                           "library's examples: 10; walls count)"),
    "uncertainty_offset": Param(0.0, {"type": "number", "minimum": 0, "maximum": 1e3},
                                "the library's uncertaintyOffset (m/s): every VO's apex moves "
                                "toward the agent by this, scaled by distance over radii "
                                "(navground's default 0)"),
    "safety_margin": Param(0.0, {"type": "number", "minimum": 0, "maximum": 1e3},
                           "extra clearance (m) added to every neighbour's radius "
                           "(navground's safety_margin, default 0)"),
    "time_horizon_obst": Param(2.0, {"type": "number", "exclusiveMinimum": 0, "maximum": 1e3},
                               "a velocity is inside a wall's VO when it reaches the wall "
                               "sooner than this (s): the walls' truncation"),
    "reciprocal": Param("agents", {"enum": ["agents", "all"]},
                        "which bodies get the hybrid reciprocal VO: other agents (the paper: "
                        "plain VOs for non-cooperating obstacles) or all (navground)"),
    "pref_speed": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                        "preferred speed toward the goal (m/s; null: the agent's max_speed), "
                        "slowed to reach the goal in one step as the library does"),
}


@dataclass
class VOs:
    """Each agent's velocity obstacles, nearest first, padded to k columns."""

    ok: np.ndarray  # (n, k) a VO is there
    apex: np.ndarray  # (n, k, 2)
    side1: np.ndarray  # (n, k, 2) right side (clockwise)
    side2: np.ndarray  # (n, k, 2) left side
    wall: np.ndarray  # (n, k) a truncated capsule VO, tested by time to contact
    a: np.ndarray  # (n, k, 2) the capsule's segment (walls)
    b: np.ndarray  # (n, k, 2)
    R: np.ndarray  # (n, k) agent + capsule radius + margin (walls)


def _det(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.hypot(x[..., 0], x[..., 1]), 1e-12)[..., None]


def preferred(inp: PlannerInput, p: Mapping[str, Any]) -> np.ndarray:
    """Toward the goal at the preferred speed, or what reaches it in one step."""
    speed = inp.max_speed if p["pref_speed"] is None else np.minimum(
        float(p["pref_speed"]), inp.max_speed)
    to = inp.goal - inp.q
    dist = np.hypot(to[:, 0], to[:, 1])
    dt = float(inp.dt or 0.1)
    return to * (np.minimum(speed, dist / dt) / np.maximum(dist, 1e-12))[:, None]


def _disc_vos(inp: PlannerInput, p: Mapping[str, Any], pref: np.ndarray, i: np.ndarray,
              j: np.ndarray) -> tuple[np.ndarray, ...]:
    """(apex, side1, side2) of each (agent i, disc body j) pair: HRVO, VO or half-plane."""
    d = inp.body_q[j] - inp.q[i]
    D = np.hypot(d[:, 0], d[:, 1])
    R = inp.radius[i] + inp.body_r[j] + float(p["safety_margin"])
    vo, v = inp.body_v[j], inp.v[i]
    angle = np.arctan2(d[:, 1], d[:, 0])
    opening = np.arcsin(np.clip(R / np.maximum(D, 1e-12), 0.0, 1.0))
    s1 = np.stack([np.cos(angle - opening), np.sin(angle - opening)], axis=1)
    s2 = np.stack([np.cos(angle + opening), np.sin(angle + opening)], axis=1)
    left = _det(d, pref[i] - vo) > 0  # the library: leftOf(0, p_o - p, v_pref - v_pref_o)
    den = np.maximum(2 * np.sin(opening) * np.cos(opening), 1e-12)
    s = np.where(left, _det(0.5 * (v - vo), s2), _det(0.5 * (v - vo), s1)) / den
    unc = (float(p["uncertainty_offset"]) * D / R)[:, None] * _unit(d)
    hybrid = vo + s[:, None] * np.where(left[:, None], s1, s2) - unc
    if p["reciprocal"] == "all":
        recip = np.ones(len(j), bool)
    elif inp.body_agent is None:
        recip = np.isin(j, inp.self_body)
    else:
        recip = inp.body_agent[j]
    apex = np.where(recip[:, None], hybrid, vo - unc)
    over = D <= R  # the library's colliding case: a half-plane, push out within one step
    dt = float(inp.dt or 0.1)
    push = (float(p["uncertainty_offset"]) + (R - D) / (2 * dt))[:, None] * _unit(d)
    apex = np.where(over[:, None], 0.5 * (vo + v) - push, apex)
    nrm = _unit(np.stack([d[:, 1], -d[:, 0]], axis=1))
    return apex, np.where(over[:, None], nrm, s1), np.where(over[:, None], -nrm, s2)


def _wall_rows(inp: PlannerInput) -> tuple[np.ndarray, ...]:
    """Every (agent, wall) pair: agent, segment a-b, radius, velocity of the nearest point.
    The capsules come as the virtual discs of the input, the bounds as four segments."""
    rows_i, rows_a, rows_b, rows_r, rows_v = [], [], [], [], []
    if inp.body_capsule is not None:
        sel = inp.body_capsule[inp.pair_j] >= 0
        i, j = inp.pair_i[sel], inp.pair_j[sel]
        c = inp.body_capsule[j]
        rows_i.append(i)
        rows_a.append(inp.caps.a[c])
        rows_b.append(inp.caps.b[c])
        rows_r.append(inp.caps.r[c])
        rows_v.append(inp.body_v[j])
    if inp.bounds is not None:
        (x0, y0), (x1, y1) = inp.bounds
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
        n = inp.n
        rows_i.append(np.repeat(np.arange(n), 4))
        rows_a.append(np.tile(corners, (n, 1)))
        rows_b.append(np.tile(np.roll(corners, -1, axis=0), (n, 1)))
        rows_r.append(np.zeros(4 * n))
        rows_v.append(np.zeros((4 * n, 2)))
    if not rows_i:
        z = np.zeros((0, 2))
        return np.zeros(0, np.intp), z, z, np.zeros(0), z
    return tuple(np.concatenate(x) for x in (rows_i, rows_a, rows_b, rows_r, rows_v))


def _disc_rows(inp: PlannerInput) -> tuple[np.ndarray, np.ndarray]:
    """The (agent, body) pairs of real discs (shapes are seen through their capsules)."""
    i, j = inp.pair_i, inp.pair_j
    keep = np.ones(len(i), bool)
    if inp.body_capsule is not None:
        keep &= inp.body_capsule[j] < 0
    if inp.body_is_shape is not None:
        shape = np.zeros(len(inp.body_q), bool)
        shape[: len(inp.body_is_shape)] = inp.body_is_shape
        keep &= ~shape[j]
    return i[keep], j[keep]


def velocity_obstacles(inp: PlannerInput, p: Mapping[str, Any], pref: np.ndarray) -> VOs:
    """Each agent's VOs, nearest ``max_neighbors`` within ``neighbor_dist``; when it
    overlaps any, only those (the library's isColliding)."""
    n, margin = inp.n, float(p["safety_margin"])
    di, dj = _disc_rows(inp)
    apex_d, s1_d, s2_d = _disc_vos(inp, p, pref, di, dj)
    dd = inp.body_q[dj] - inp.q[di]
    dist_d = np.hypot(dd[:, 0], dd[:, 1])
    over_d = dist_d <= inp.radius[di] + inp.body_r[dj] + margin
    wi, wa, wb, wr, wv = _wall_rows(inp)
    near, _, dist_w = closest_points(inp.q[wi], wa, wb)
    Rw = inp.radius[wi] + wr + margin
    cones = capsule_cones(inp.q[wi], wa, wb, Rw)
    over_w = dist_w <= Rw
    nrm = _unit(np.stack([(near - inp.q[wi])[:, 1], -(near - inp.q[wi])[:, 0]], axis=1))
    push = ((Rw - dist_w) / float(inp.dt or 0.1))[:, None] * _unit(near - inp.q[wi])
    apex_w = np.where(over_w[:, None], wv - push, wv)
    s1_w = np.where(over_w[:, None], nrm, cones.right)
    s2_w = np.where(over_w[:, None], -nrm, cones.left)
    i = np.concatenate([di, wi]).astype(np.intp)
    dist = np.concatenate([dist_d, dist_w])
    over = np.concatenate([over_d, over_w])
    wall = np.concatenate([np.zeros(len(di), bool), ~over_w])
    keep = dist < float(p["neighbor_dist"])
    colliding = np.zeros(n, bool)
    colliding[i[over & keep]] = True
    keep &= over | ~colliding[i]
    order = np.lexsort((np.arange(len(i)), dist, i))
    order = order[keep[order]]
    first = np.searchsorted(i[order], np.arange(n))
    rank = np.arange(len(order)) - first[i[order]]
    order, rank = order[rank < int(p["max_neighbors"])], rank[rank < int(p["max_neighbors"])]
    k = int(rank.max()) + 1 if len(rank) else 0
    ok = np.zeros((n, k), bool)
    rows = i[order]
    ok[rows, rank] = True

    def pad(x: np.ndarray, fill: float = 0.0) -> np.ndarray:
        out = np.full((n, k, *x.shape[1:]), fill, float if x.dtype != bool else bool)
        out[rows, rank] = x[order]
        return out

    z2 = np.zeros((len(di), 2))
    return VOs(ok, pad(np.concatenate([apex_d, apex_w])), pad(np.concatenate([s1_d, s1_w])),
               pad(np.concatenate([s2_d, s2_w])), pad(wall),
               pad(np.concatenate([z2, wa])), pad(np.concatenate([z2, wb])),
               pad(np.concatenate([np.zeros(len(di)), Rw]), 1.0))


@dataclass
class Candidates:
    v: np.ndarray  # (n, c, 2)
    ok: np.ndarray  # (n, c) the candidate exists
    vo1: np.ndarray  # (n, c) the VOs it lies on (not tested against them), -1: none
    vo2: np.ndarray  # (n, c)


def _projections(vo: VOs, pref: np.ndarray, vmax2: np.ndarray) -> Candidates:
    """The preferred velocity projected on each VO side it lies beyond (the library's first
    loop): per VO, on side1 if it is left of it, on side2 if right of it."""
    x = pref[:, None, :] - vo.apex
    out_v, out_ok = [], []
    for side, sign in ((vo.side1, 1.0), (vo.side2, -1.0)):  # two sides, not a loop over VOs
        dp = _dot(x, side)
        v = vo.apex + dp[..., None] * side
        out_v.append(v)
        out_ok.append(vo.ok & (dp > 0) & (sign * _det(side, x) > 0) & (_dot(v, v) < vmax2))
    k = vo.ok.shape[1]
    idx = np.broadcast_to(np.tile(np.arange(k), 2), (len(pref), 2 * k))
    return Candidates(np.concatenate(out_v, axis=1), np.concatenate(out_ok, axis=1), idx, idx)


def _circle(vo: VOs, vmax2: np.ndarray) -> Candidates:
    """Where each VO side crosses the max-speed circle (t >= 0 along the side)."""
    out_v, out_ok = [], []
    for side in (vo.side1, vo.side2):
        disc = vmax2 - _det(vo.apex, side) ** 2
        root = np.sqrt(np.maximum(disc, 0.0))
        b = -_dot(vo.apex, side)
        for t in (b + root, b - root):
            out_v.append(vo.apex + t[..., None] * side)
            out_ok.append(vo.ok & (disc > 0) & (t >= 0))
    n, k = vo.ok.shape
    idx = np.broadcast_to(np.tile(np.arange(k), 4), (n, 4 * k))
    return Candidates(np.concatenate(out_v, axis=1), np.concatenate(out_ok, axis=1),
                      np.full((n, 4 * k), -1), idx)


def _crossings(vo: VOs, vmax2: np.ndarray) -> Candidates:
    """Where the sides of every two VOs i < j cross (both rays forward), inside the
    max-speed circle."""
    n, k = vo.ok.shape
    a, b = np.triu_indices(k, 1)
    out_v, out_ok = [], []
    for si in (vo.side1, vo.side2):
        for sj in (vo.side1, vo.side2):
            ui, uj = si[:, a], sj[:, b]
            d = _det(ui, uj)
            gap = vo.apex[:, b] - vo.apex[:, a]
            safe = np.where(d != 0, d, 1.0)
            s, t = _det(gap, uj) / safe, _det(gap, ui) / safe
            v = vo.apex[:, a] + s[..., None] * ui
            out_v.append(v)
            out_ok.append(vo.ok[:, a] & vo.ok[:, b] & (d != 0) & (s >= 0) & (t >= 0)
                          & (_dot(v, v) < vmax2))
    ia = np.broadcast_to(np.tile(a, 4), (n, 4 * len(a)))
    ib = np.broadcast_to(np.tile(b, 4), (n, 4 * len(a)))
    return Candidates(np.concatenate(out_v, axis=1), np.concatenate(out_ok, axis=1), ia, ib)


def _slowed(inp: PlannerInput, vo: VOs, pref: np.ndarray, p: Mapping[str, Any]
            ) -> Candidates:
    """For each wall VO: the preferred velocity slowed to reach the wall at the horizon
    (just outside its truncated VO), and the zero velocity."""
    n, k = vo.ok.shape
    tau = float(p["time_horizon_obst"])
    w = np.broadcast_to(pref[:, None, :], (n, k, 2)) - vo.apex
    ttc = _ttc(inp.q, w, vo)
    scale = np.minimum(1.0, 0.999 * ttc / tau)
    v = vo.apex + scale[..., None] * w
    v = np.concatenate([v, np.zeros((n, 1, 2))], axis=1)
    ok = np.concatenate([vo.ok & vo.wall & np.isfinite(ttc), np.ones((n, 1), bool)], axis=1)
    none = np.full((n, k + 1), -1)
    return Candidates(v, ok, none, none)


def _ttc(q: np.ndarray, w: np.ndarray, vo: VOs) -> np.ndarray:
    """(n, ...) the time each relative velocity w (n, ..., k, 2) reaches each wall VO's
    capsule (inf for disc VOs)."""
    shape = w.shape[:-1]
    a = np.broadcast_to(vo.a.reshape(vo.a.shape[0], *([1] * (w.ndim - 3)), *vo.a.shape[1:]),
                        (*shape, 2))
    b = np.broadcast_to(vo.b.reshape(a.shape[0], *([1] * (w.ndim - 3)), *vo.b.shape[1:]),
                        (*shape, 2))
    R = np.broadcast_to(vo.R.reshape(a.shape[0], *([1] * (w.ndim - 3)), vo.R.shape[1]), shape)
    wall = np.broadcast_to(vo.wall.reshape(R.shape[0], *([1] * (w.ndim - 3)),
                                           vo.wall.shape[1]), shape)
    qq = np.broadcast_to(q.reshape(len(q), *([1] * (w.ndim - 2)), 2), (*shape, 2))
    t = np.full(shape, np.inf)
    sel = wall
    if sel.any():
        t[sel] = capsule_ttc(qq[sel], w[sel], a[sel], b[sel], R[sel])
    return t


def _inside(inp: PlannerInput, vo: VOs, cand: Candidates, tau: float) -> np.ndarray:
    """(n, c, k) candidate c lies inside VO k (the library's test; walls: reached sooner
    than the horizon). A candidate is never tested against the VOs it lies on."""
    x = cand.v[:, :, None, :] - vo.apex[:, None, :, :]
    cone = (_det(vo.side2[:, None], x) < 0) & (_det(vo.side1[:, None], x) > 0)
    ttc = _ttc(inp.q, x, vo)
    hit = np.where(vo.wall[:, None], ttc < tau, cone)
    k = vo.ok.shape[1]
    own = (np.arange(k) == cand.vo1[..., None]) | (np.arange(k) == cand.vo2[..., None])
    return hit & vo.ok[:, None] & ~own


def choose(inp: PlannerInput, vo: VOs, cand: Candidates, pref: np.ndarray,
           tau: float) -> np.ndarray:
    """The candidate nearest the preferred velocity that is inside no VO; if none is, the
    one whose first violated VO comes latest (ties: the nearest), as the library."""
    n, k = vo.ok.shape
    inside = _inside(inp, vo, cand, tau)
    first = np.where(inside.any(axis=2), np.argmax(inside, axis=2), k)
    e = cand.v - pref[:, None, :]
    dist = _dot(e, e)
    c = cand.v.shape[1]
    key = np.where(cand.ok, first, -1)
    order = np.lexsort((np.broadcast_to(np.arange(c), (n, c)), dist, -key), axis=1)
    return cand.v[np.arange(n), order[:, 0]]


def _join(parts: list[Candidates]) -> Candidates:
    return Candidates(*(np.concatenate([getattr(c, f) for c in parts], axis=1)
                        for f in ("v", "ok", "vo1", "vo2")))


def hrvo(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """HRVO: every agent's new velocity from its velocity obstacles (one vectorised call)."""
    n = inp.n
    pref = preferred(inp, p)
    vmax2 = (inp.max_speed ** 2)[:, None]
    vo = velocity_obstacles(inp, p, pref)
    speed = np.hypot(pref[:, 0], pref[:, 1])
    own = pref * np.minimum(1.0, inp.max_speed / np.maximum(speed, 1e-12))[:, None]
    none = np.full((n, 1), -1)
    first = Candidates(own[:, None, :], np.ones((n, 1), bool), none, none)
    cand = _join([first, _projections(vo, pref, vmax2), _circle(vo, vmax2),
                  _crossings(vo, vmax2), _slowed(inp, vo, pref, p)])
    out = PlannerOutput.zeros(n)
    out.command = choose(inp, vo, cand, pref, float(p["time_horizon_obst"]))
    out.f_att = pref
    out.n_cones = np.count_nonzero(vo.ok, axis=1)
    return out


register_planner("hrvo", hrvo, HRVO_PARAMS,
                 "HRVO (Snape et al. 2011) as the HRVO library computes it, walls as "
                 "truncated VOs, as a velocity command", output="velocity")
