"""Scalar reference of the force laws, one agent and one obstacle at a time, written to
read like the paper's equations (with the corrections of docs/paper.md). Slow on purpose: the
tests check the vectorised planners against it."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

Vec = tuple[float, float]


def f_att(q: Vec, q_g: Vec, k: float, d_att: float) -> Vec:
    """Eq. (5), far branch with the minus sign the paper drops."""
    ex, ey = q[0] - q_g[0], q[1] - q_g[1]
    dist = math.hypot(ex, ey)
    if dist <= d_att:
        return (-k * ex, -k * ey)
    return (-d_att * k * ex / dist, -d_att * k * ey / dist)


def f_rep(q: Vec, q_o: Vec, rho: float, eta: float, d_rep: float, eps: float,
          fallback: Vec = (1.0, 0.0)) -> Vec:
    """Eq. (4) for a given rho (centre distance or surface gap)."""
    if rho >= d_rep:
        return (0.0, 0.0)
    r = max(rho, eps)
    mag = eta * (1.0 / r - 1.0 / d_rep) * (1.0 / r**2)
    dx, dy = q[0] - q_o[0], q[1] - q_o[1]
    D = math.hypot(dx, dy)
    ux, uy = (dx / D, dy / D) if D > 1e-12 else fallback
    return (mag * ux, mag * uy)


def cone(q: Vec, q_o: Vec, w: Vec, R: float) -> tuple[str, Vec | None]:
    """Section 2.2 and eq. (6): ('inside', u), ('in', q_CC) or ('out', None)."""
    dx, dy = q_o[0] - q[0], q_o[1] - q[1]
    D = math.hypot(dx, dy)
    if D <= R:
        return "inside", None
    wn = math.hypot(*w)
    if wn == 0:
        return "out", None
    angle = math.acos(max(-1.0, min(1.0, (w[0] * dx + w[1] * dy) / (wn * D))))
    if not angle < math.asin(R / D):
        return "out", None
    beta = math.acos(R / D)
    ux, uy = -dx / D, -dy / D  # (q - q_o)/D
    # w to the left of the line of sight -> left tangent point (rotate u by -beta);
    # on the line or to its right -> right tangent point (rotate by +beta): keep right.
    side = -1.0 if (dx * w[1] - dy * w[0]) > 0 else 1.0
    b = side * beta
    tx = q_o[0] + R * (ux * math.cos(b) - uy * math.sin(b))
    ty = q_o[1] + R * (ux * math.sin(b) + uy * math.cos(b))
    return "in", (tx, ty)


def f_cc(q: Vec, q_o: Vec, w: Vec, R: float, mu: float) -> Vec:
    """Eq. (6), sign corrected: mu (q_CC - q_o)/|q_CC - q_o|; radial push when inside."""
    kind, q_cc = cone(q, q_o, w, R)
    if kind == "out":
        return (0.0, 0.0)
    if kind == "inside":
        dx, dy = q[0] - q_o[0], q[1] - q_o[1]
        if w[0] * -dx + w[1] * -dy <= 0:  # no longer closing in: no push
            return (0.0, 0.0)
        D = math.hypot(dx, dy)
        return (mu * dx / D, mu * dy / D) if D > 1e-12 else (mu, 0.0)
    nx, ny = q_cc[0] - q_o[0], q_cc[1] - q_o[1]
    n = math.hypot(nx, ny)
    return (mu * nx / n, mu * ny / n)


def _seen(q: Vec, radius: float, others, sensing: float):
    return [(q_o, v_o, r_o, math.dist(q, q_o)) for q_o, v_o, r_o in others
            if math.dist(q, q_o) - radius - r_o < sensing]


def _walls(q: Vec, radius: float, bounds, sensing: float, p: Mapping[str, Any]) -> Vec:
    """The four sides of the bounds, each repelling with eq. (4)."""
    r = radius if p["repulsion"] == "surface" else 0.0
    (x0, y0), (x1, y1) = bounds
    fx = fy = 0.0
    for gap, ex, ey in ((q[0] - x0 - r, 1, 0), (x1 - q[0] - r, -1, 0),
                        (q[1] - y0 - r, 0, 1), (y1 - q[1] - r, 0, -1)):
        if gap < sensing and gap < p["d_rep"]:
            g = max(gap, p["eps"])
            mag = p["eta"] * (1.0 / g - 1.0 / p["d_rep"]) / g**2
            fx += mag * ex
            fy += mag * ey
    return (fx, fy)


def _goal_fade(q: Vec, goal: Vec, fa: Vec, fr: list[float], fade: float) -> list[float]:
    dist = math.dist(q, goal)
    gx, gy = (goal[0] - q[0]) / max(dist, 1e-12), (goal[1] - q[1]) / max(dist, 1e-12)
    back = min(0.0, fr[0] * gx + fr[1] * gy)
    fr = [fr[0] - back * gx, fr[1] - back * gy]
    cap = math.hypot(*fa) / max(1.0 - dist / fade, 1e-12)
    mag = math.hypot(*fr)
    return [fr[0] * cap / mag, fr[1] * cap / mag] if mag > cap else fr


def apf_agent(q: Vec, goal: Vec, radius: float, seen, p: Mapping[str, Any],
              bounds=None) -> Vec:
    """Eq. (2): attraction plus the repulsion of every seen body (and the walls)."""
    fa = f_att(q, goal, p["k"], p["d_att"])
    fr = [0.0, 0.0]
    for q_o, _, r_o, D, *gate in seen:  # gate: rep_closing_only's weight, if given
        rho = D if p["repulsion"] == "center" else D - radius - r_o
        x, y = f_rep(q, q_o, rho, p["eta"], p["d_rep"], p["eps"])
        g = gate[0] if gate else 1.0
        fr[0] += g * x
        fr[1] += g * y
    if p.get("walls", True) and bounds is not None:
        wx, wy = _walls(q, radius, bounds, _sensing(p), p)
        fr = [fr[0] + wx, fr[1] + wy]
    if p.get("goal_fade") is not None and math.dist(q, goal) < p["goal_fade"]:
        fr = _goal_fade(q, goal, fa, fr, p["goal_fade"])
    return (fa[0] + fr[0], fa[1] + fr[1])


def _sensing(p: Mapping[str, Any]) -> float:
    return p["d_rep"] if p["sensing_range"] is None else p["sensing_range"]


def _cone_scale(q: Vec, goal: Vec, q_o: Vec, v_o: Vec, w: Vec, R: float, kind: str,
                p: Mapping[str, Any]) -> float | None:
    """The factor on mu of one cone (urgency, horizon fade, rim); None: the cone is dropped."""
    scale = 10.0 if (kind == "inside" and p.get("urgency") is not None) else 1.0
    if kind != "in":
        return scale
    # entry time onto the enlarged disc along w
    dx, dy = q_o[0] - q[0], q_o[1] - q[1]
    a = w[0] ** 2 + w[1] ** 2
    b = w[0] * dx + w[1] * dy
    t = (b - math.sqrt(max(0.0, b * b - a * (dx * dx + dy * dy - R * R)))) / a
    if p["ttc_horizon"] is not None and t > p["ttc_horizon"]:
        return None
    if p["goal_aware"] and math.hypot(*v_o) <= p["standing_speed"] and \
            math.dist(q, goal) <= t * math.sqrt(a):
        return None
    if p.get("urgency") is not None:
        scale = min(10.0, max(1.0, p["urgency"] / max(t, 1e-9)))
    if p["ttc_horizon"] is not None:
        h = p["ttc_horizon"]
        scale *= min(1.0, max(0.0, (h - t) / (0.25 * h)))
    if p.get("rim", 0) > 0:
        D = math.hypot(dx, dy)
        ang = math.acos(max(-1.0, min(1.0, b / (math.sqrt(a) * D))))
        scale *= min(1.0, max(0.0, (1.0 - ang / math.asin(R / D)) / p["rim"]))
    return scale


def apfcc_agent(q: Vec, v: Vec, goal: Vec, radius: float, max_speed: float,
                others: Sequence[tuple[Vec, Vec, float]], p: Mapping[str, Any],
                use_cones: bool = True, bounds=None) -> Vec:
    """Eq. (7) for one agent: others are (position, velocity, radius) of every body;
    bounds ((x0, y0), (x1, y1)) are walls that repel like bodies."""
    seen = _seen(q, radius, others, _sensing(p))
    F = apf_agent(q, goal, radius, seen, p, bounds)
    if not use_cones:
        return F
    speed = math.hypot(*F)
    s = min(1.0, max_speed / speed) if speed > 0 else 1.0
    v_pref = (F[0] * s, F[1] * s)
    if p["cone_velocity"] == "velocity" and math.hypot(*v) > 1e-9:
        v_pref = v
    fc = [0.0, 0.0]
    for q_o, v_o, r_o, _ in seen:
        w = (v_pref[0] - v_o[0], v_pref[1] - v_o[1])
        R = radius + r_o + p["margin"]
        if p["goal_aware"] and math.hypot(*v_o) <= p["standing_speed"]:
            R = min(R, max(radius + r_o, math.dist(goal, q_o)))
        kind, _ = cone(q, q_o, w, R)
        scale = _cone_scale(q, goal, q_o, v_o, w, R, kind, p)
        if scale is None:
            continue
        x, y = f_cc(q, q_o, w, R, p["mu"] * scale)
        fc[0] += x
        fc[1] += y
    return (F[0] + fc[0], F[1] + fc[1])


# ---- APF-CC with the union escape (planners/escape/), one agent, candidate by candidate --------

def heading_steps(h: int) -> list[int]:
    """0, -1, +1, -2, +2, ...: right before left, small turns first."""
    return [0] + [-(k + 1) // 2 if k % 2 else k // 2 for k in range(1, h)]


def entry_time(d: Vec, w: Vec, R: float, g: float) -> float:
    """First t >= 0 with |d - w t| <= R + g t (the enlarged disc growing by g per second)."""
    a = max(w[0] ** 2 + w[1] ** 2, 1e-12)
    b = w[0] * d[0] + w[1] * d[1]
    cc = d[0] ** 2 + d[1] ** 2 - R * R
    if cc < 0 and b > 0:
        return 0.0
    A, B = a - g * g, b + R * g
    disc = B * B - A * cc
    if abs(A) < 1e-9:
        t = cc / max(2 * B, 1e-12) if B > 0 else math.inf
    elif A > 0:
        t = (B - math.sqrt(disc)) / A if (B > 0 and disc > 0) else math.inf
    else:
        t = (B - math.sqrt(max(disc, 0.0))) / A
    return t if t >= 0 else math.inf


def _dead_end(t: float, c: Vec, q: Vec, radius: float, bounds, d: Vec, w: Vec, v_o: Vec,
              R: float, g: float) -> float:
    """The candidate c stops where it meets the bounds, at tw; if its collision t comes
    later, the body comes on: the earlier of t and tw + its entry into the stopped agent's
    disc, grown by then."""
    (x0, y0), (x1, y1) = bounds
    tw = math.inf
    for ax, lo, hi in ((0, x0, x1), (1, y0, y1)):
        if c[ax] > 0:
            tw = min(tw, ((hi - radius) - q[ax]) / c[ax])
        elif c[ax] < 0:
            tw = min(tw, ((lo + radius) - q[ax]) / c[ax])
    tw = max(tw, 0.0)
    if not (t > tw and math.isfinite(tw)):
        return t
    dw = (d[0] - w[0] * tw, d[1] - w[1] * tw)
    return min(t, tw + entry_time(dw, (-v_o[0], -v_o[1]), R + g * tw, g))


def _side_lean(d: Vec, w0: Vec, R: float, side: float, lead: float, keep: bool) -> float:
    """``partner_side``'s shift over |d| along d's left normal: side cos^2(w0, d)
    min(1, t / lead) / |d|, t the time to the disc R at the closing speed, times
    clip(1 + m / R, -1, 1) with ``keep``, m = (w0 x d) / |w0| the present course's miss on
    the lean's side; 0 not closing."""
    D = math.hypot(*d)
    b0 = d[0] * w0[0] + d[1] * w0[1]
    if b0 <= 0:
        return 0.0
    sa = math.hypot(*w0)
    cos = b0 / max(sa * D, 1e-12)
    kept = min(1.0, max(-1.0, 1.0 + (w0[0] * d[1] - w0[1] * d[0]) / max(sa, 1e-12) / R))
    return (side * min(1.0, max(D - R, 0.0) * D / b0 / lead) * cos * cos / max(D, 1e-12)
            * (kept if keep else 1.0))


def _pinned(d: Vec, w0: Vec, q_o: Vec, r_o: float, R: float, bounds, p) -> bool:
    """``partner_room``: the partner's room to the bounds along the way it avoids to (d's
    left normal, or its opposite for a course missing by more than R the other way; the
    side of the miss without a lean) is under partner_room * R."""
    D = max(math.hypot(*d), 1e-12)
    m = (d[1] * w0[0] - d[0] * w0[1]) / max(math.hypot(*w0), 1e-12)
    s = 1.0 if m > (-R if p.get("partner_side", 0.0) else 0.0) else -1.0
    n = (-d[1] * s / D, d[0] * s / D)
    room = math.inf
    for ax in (0, 1):
        if n[ax] > 0:
            room = min(room, (bounds[1][ax] - r_o - q_o[ax]) / n[ax])
        elif n[ax] < 0:
            room = min(room, (bounds[0][ax] + r_o - q_o[ax]) / n[ax])
    return max(room, 0.0) < p["partner_room"] * R


def _candidate_cost(c: Vec, q: Vec, v: Vec, goal: Vec, radius: float, v_apf: Vec, seen, p,
                    bounds, dt: float, u: Vec) -> tuple[float, bool, bool]:
    """|c - v_apf| (its part across u, v_apf's direction, weighted by ``lateral``) +
    commit (-(u x c) sin(u, v))+ +
    w_ttc * sum (1/ttc - 1/h)+ over bodies (a partner's at ``w_partner``) and walls, and
    the step guard's verdicts: any, and the walls' and still bodies'."""
    e = (c[0] - v_apf[0], c[1] - v_apf[1])
    along, across = e[0] * u[0] + e[1] * u[1], e[1] * u[0] - e[0] * u[1]
    cost, urg, bad = math.hypot(along, p["lateral"] * across), 0.0, False
    sv, gd = math.hypot(*v), math.dist(q, goal)
    g = ((goal[0] - q[0]) / gd, (goal[1] - q[1]) / gd) if gd > 0 else (0.0, 0.0)
    side = (v[1] * g[0] - v[0] * g[1]) / (sv if sv > 0 else 1.0)  # sin of v's angle from g
    side = side if abs(side) > 0.02 else 0.0  # along g: on no side yet
    cost += p["commit"] * max(0.0, -(e[1] * g[0] - e[0] * g[1]) * side)  # keep to v's side
    to_goal = math.dist(q, goal)
    add = (lambda a, b: a + b) if p["ttc_aggregate"] == "sum" else max
    pmax = p["ttc_aggregate"] == "sum" and p.get("ttc_aggregate_partner") == "max"
    most, wall_bad = 0.0, False
    for q_o, v_o, r_o, plans, keep in seen:
        d = (q_o[0] - q[0], q_o[1] - q[1])
        shares = plans and p["reciprocal"]
        if shares and bounds is not None and p.get("partner_room"):
            shares = not _pinned(d, (v[0] - v_o[0], v[1] - v_o[1]), q_o, r_o,
                                radius + r_o + p["margin"], bounds, p)
        off = (v_o[0] + v[0], v_o[1] + v[1]) if shares else v_o
        if shares and p.get("partner_side", 0.0):  # lean to the right
            lean = _side_lean(d, (v[0] - v_o[0], v[1] - v_o[1]), radius + r_o + p["margin"],
                              p["partner_side"], p["partner_side_time"],
                              p.get("partner_side_keep", False))
            off = (off[0] - lean * d[1], off[1] + lean * d[0])
        s = 2.0 if shares else 1.0
        w = (s * c[0] - off[0], s * c[1] - off[1])
        standing = math.hypot(*v_o) <= p["standing_speed"]
        parked = standing and not plans
        gp = p["margin_growth_partner"]
        gp = p["margin_growth"] if gp is None else gp
        g = 0.0 if parked else (gp if shares else p["margin_growth"])
        h = p["horizon_standing"] if (parked and p["horizon_standing"]) else p["horizon"]
        if shares and p.get("partner_growth_fade") and g > 0:
            # a partner passing clear on the present course: its disc grows less
            w0 = (v[0] - v_o[0], v[1] - v_o[1])
            b0, a0 = w0[0] * d[0] + w0[1] * d[1], w0[0] ** 2 + w0[1] ** 2
            if b0 > 0 and a0 > 0:  # closest approach miss at b0 / a0 against R + G then
                miss = abs(w0[0] * d[1] - w0[1] * d[0]) / math.sqrt(a0)
                R0, G = radius + r_o + p["margin"], g * min(b0 / a0, h)
                share = (R0 + G - miss) / G if G > 0 else float(miss <= R0)
                share = min(1.0, max(0.0, share))
            else:
                share = 0.0
            g *= 1.0 - keep * (1.0 - share)  # keep: how far the partner keeps its course
        t = entry_time(d, w, radius + r_o + p["margin"], g)
        if bounds is not None and not plans and not standing:  # it ends at the bounds
            t = _dead_end(t, c, q, radius, bounds, d, w, v_o, radius + r_o + p["margin"], g)
        if p["goal_aware"] and standing and math.isfinite(t) and to_goal <= t * math.hypot(*c):
            t = math.inf
        share = p["w_partner"] if (plans and p["reciprocal"]) else 1.0  # pinned too
        u_o = share * max(0.0, 1.0 / max(t, 1e-6) - 1.0 / h)
        if pmax and shares:  # partners: the most urgent one alone
            most = max(most, u_o)
        else:
            urg = add(urg, u_o)
        a = max(w[0] ** 2 + w[1] ** 2, 1e-12)
        b = w[0] * d[0] + w[1] * d[1]
        tt = min(max(b / a, 0.0), dt)
        gap2 = d[0] ** 2 + d[1] ** 2 - 2 * tt * b + tt * tt * a
        if shares and p["guard_reciprocal"] == "half_gap":  # half the gap
            D = math.hypot(*d)
            hit = (c[0] * d[0] + c[1] * d[1]) * dt > 0.5 * D * max(D - radius - r_o, 0.0)
        else:
            hit = b > 0 and gap2 < (radius + r_o) ** 2
        bad = bad or (dt > 0 and p["step_guard"] and hit)
        if parked and not shares and off[0] == 0.0 and off[1] == 0.0:  # stands, as walls do
            wall_bad = wall_bad or (dt > 0 and p["step_guard"] and hit)
    urg += most
    if bounds is not None and p["walls"]:
        (x0, y0), (x1, y1) = bounds
        for gap, toward in ((q[0] - x0 - radius, -c[0]), (x1 - q[0] - radius, c[0]),
                            (q[1] - y0 - radius, -c[1]), (y1 - q[1] - radius, c[1])):
            t = max(gap - p["margin"], 0.0) / max(toward, 1e-12) if toward > 0 else math.inf
            parked_here = to_goal <= 0.5 * radius
            if p["goal_aware"] and math.isfinite(t) and to_goal <= t * math.hypot(*c) \
                    and not parked_here:
                t = math.inf
            hs = p["horizon_walls"] or p["horizon_standing"] or p["horizon"]
            urg = add(urg, max(0.0, 1.0 / max(t, 1e-6) - 1.0 / hs))
            wall_bad = wall_bad or (dt > 0 and p["step_guard"] and toward * dt > gap)
    return cost + p["w_ttc"] * urg, bad or wall_bad, wall_bad


def _closing_gate(q: Vec, v: Vec, q_o: Vec, v_o: Vec, plans: bool) -> float:
    """``rep_closing_only``: 0 when not closing in; else for a partner that plans the
    cosine between the relative velocity and the line to the body, for any other body 1."""
    w = (v[0] - v_o[0], v[1] - v_o[1])
    d = (q_o[0] - q[0], q_o[1] - q[1])
    dot = w[0] * d[0] + w[1] * d[1]
    if not plans:
        return 1.0 if dot > 0 else 0.0
    den = math.hypot(*w) * math.hypot(*d)
    return max(0.0, dot) / den if den > 0 else 0.0


def _commit_for(q: Vec, v: Vec, goal: Vec, radius: float, v_apf: Vec, seen, p, dt: float,
                u: Vec, bounds=None):
    """p with ``commit_person`` for ``commit`` if a walking body that does not plan (not a
    partner, not parked) threatens v_apf: its cone within the horizon (an urgency, ended
    at the bounds as ``_dead_end`` ends it), or a touch this step (the guard)."""
    cp = p.get("commit_person")
    if cp is None:
        return p
    person = _person(q, v, goal, radius, v_apf, seen, p, dt, u, bounds)
    return {**p, "commit": cp} if person else p


def _person(q: Vec, v: Vec, goal: Vec, radius: float, v_apf: Vec, seen, p, dt: float,
            u: Vec, bounds=None) -> bool:
    """Whether a walking body that does not plan (not a partner, not parked) threatens
    v_apf (``_commit_for``'s test; ``heading_warp``'s agents too)."""
    walkers = [s for s in seen if not (s[3] and p["reciprocal"])
               and not (math.hypot(*s[1]) <= p["standing_speed"] and not s[3])]
    alone = {**p, "commit": 0.0, "walls": False, "w_ttc": 1.0}
    urg, bad, _ = _candidate_cost(v_apf, q, v, goal, radius, v_apf, walkers, alone, bounds,
                                  dt, u)
    return bool(urg > 0 or bad)


def heading_angle(k: int, h: int, warp: float) -> float:
    """Heading step k of h: 2 pi k / h, but (pi / 2) (|k| / (h / 4)) ** warp on k's side
    within the front quarter (|k| < h / 4)."""
    if warp == 1.0 or abs(k) >= h / 4:
        return 2 * math.pi * k / h
    return math.copysign(0.5 * math.pi * (abs(k) / (h / 4)) ** warp, k)


def union_agent(q: Vec, v: Vec, goal: Vec, radius: float, max_speed: float, others,
                p: Mapping[str, Any], bounds=None, dt: float = 0.0) -> Vec:
    """The union escape's command for one agent; others are (position, velocity, radius,
    plans) of every body. F_att is ``arrive``'s profile, F_rep eq. (4) from closing bodies;
    keep, how far ``partner_growth_fade`` trusts a partner's course, its speed over the
    agent's top speed (at most 1)."""
    seen = [(q_o, v_o, r_o, pl, min(1.0, math.hypot(*v_o) / max_speed))
            for q_o, v_o, r_o, pl in others if math.dist(q, q_o) - radius - r_o < _sensing(p)]
    closing = [(q_o, v_o, r_o, math.dist(q, q_o),
                _closing_gate(q, v, q_o, v_o, pl) if p["rep_closing_only"] else 1.0)
               for q_o, v_o, r_o, pl, _ in seen]
    F = apf_agent(q, goal, radius, closing, p, bounds)
    fa = f_att(q, goal, p["k"], p["d_att"])
    if p["arrive"] is not None:
        e = (goal[0] - q[0], goal[1] - q[1])
        dist = math.hypot(*e)
        s = max_speed * min(1.0, dist / p["arrive"]) / max(dist, 1e-12)
        F = (F[0] - fa[0] + e[0] * s, F[1] - fa[1] + e[1] * s)
    sp = math.hypot(*F)
    k = min(1.0, max_speed / sp) if sp > 0 else 1.0
    v_apf = (F[0] * k, F[1] * k)
    base = v_apf if math.hypot(*v_apf) > 1e-9 else (goal[0] - q[0], goal[1] - q[1])
    a0 = math.atan2(base[1], base[0])
    H, L = p["headings"], p["speeds"]
    u = (math.cos(a0), math.sin(a0))
    warp = (p["heading_warp"] if _person(q, v, goal, radius, v_apf, seen, p, dt, u, bounds)
            else 1.0)
    cands = [v_apf, (0.0, 0.0)] + [
        (math.cos(a0 + heading_angle(k, H, warp)) * max_speed * lv / L,
         math.sin(a0 + heading_angle(k, H, warp)) * max_speed * lv / L)
        for k in heading_steps(H) for lv in range(1, L + 1)]
    p = _commit_for(q, v, goal, radius, v_apf, seen, p, dt, u, bounds)
    scored = [_candidate_cost(c, q, v, goal, radius, v_apf, seen, p, bounds, dt, u)
              for c in cands]
    # the guard excludes, unless it excludes all; then the walls' still, unless they do
    strict = not all(bad for _, bad, _ in scored)
    walls = not all(wall for _, _, wall in scored)
    costs = [math.inf if ((bad and strict) or (wall and walls)) else cost
             for cost, bad, wall in scored]
    best = next(n for n, c in enumerate(costs) if c <= min(costs) + 1e-9)
    return cands[best]
