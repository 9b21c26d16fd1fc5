"""APF and APF-CC (paper eq. 3-7), one vectorised call for every agent of a step.

Choices where the paper is wrong or silent (PAPER.md):
- attraction far branch sign corrected (see ``fields``);
- cone force is the outward normal at the tangent point, mu (q_CC - q_o)/|q_CC - q_o|:
  the paper's mu (q_o - q_CC)/|.| turns w deeper into the cone;
- the velocity tested against the cones is, by default, the APF command clipped to the
  agent's max speed (``cone_velocity: "apf"``), not the raw previous velocity, which makes
  F_CC switch on and off at the rim every step;
- only bodies within ``sensing_range`` (surface gap, default d_rep) are seen at all, and an
  optional ``ttc_horizon`` drops cones whose collision lies further ahead;
- ``goal_aware``: a cone of a standing body is ignored when the agent reaches its goal
  before it would reach the enlarged disc (an obstacle just beyond the goal);
- ``goal_fade``: near its own goal, repulsion loses the part that points away from the goal,
  and the rest is capped at |F_att| / (1 - d/goal_fade) (the attraction itself at the goal):
  the cure for goals that repulsion makes unreachable ("goal non-reachable with obstacles
  nearby"), which also keeps parked neighbours from shoving each other;
- ``walls``: the world's bounds repel with the same law as bodies (no cone: walls stand);
- exactly on the line of sight the agent keeps right; inside the enlarged disc the force is a
  radial push of size mu while the two still close in (none once they part or stand: two
  parked neighbours must not shove each other); coincident centres use a fixed direction;
  all forces are finite.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Param, PlannerInput, PlannerOutput, clip_norm, register_planner
from .fields import attraction, pair_distance, repulsion_magnitude, sum_by_agent
from .geometry import COINCIDENT, collision_cones

_NUM = {"type": "number"}
_POS = {"type": "number", "exclusiveMinimum": 0}
_NONNEG = {"type": "number", "minimum": 0}

APF_PARAMS: dict[str, Param] = {
    "k": Param(0.5, _NONNEG, "attraction gain (eq. 3, 5)"),
    "eta": Param(1.0, _NONNEG, "repulsion gain (eq. 4)"),
    "d_att": Param(10.0, _POS, "distance to the goal beyond which attraction stops growing"),
    "d_rep": Param(10.0, _POS, "repulsion threshold: no push from bodies farther than this"),
    "repulsion": Param(
        "surface",
        {"enum": ["center", "surface"]},
        "rho measured from the obstacle centre (the paper's literal reading) or between surfaces",
    ),
    "sensing_range": Param(
        None,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "surface gap within which other bodies are seen at all (null: d_rep)",
    ),
    "eps": Param(1e-3, _POS, "floor of rho, so that eq. (4) stays finite at contact"),
    "max_neighbors": Param(
        None,
        {"type": ["integer", "null"], "minimum": 1},
        "see at most this many nearest bodies (as ORCA's max_neighbors; null: all within "
        "sensing range)",
    ),
    "goal_fade": Param(
        2.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "within this distance d_f of its own goal, repulsion loses its part that points away "
        "from the goal and the rest is capped at |F_att| / (1 - d/d_f), so a goal beside "
        "parked neighbours stays reachable and stable (null: off)",
    ),
    "walls": Param(True, {"type": "boolean"}, "the world's bounds repel like bodies do"),
}

APFCC_PARAMS: dict[str, Param] = {
    **APF_PARAMS,
    "mu": Param(1.0, _NONNEG, "cone force gain (eq. 6)"),
    "margin": Param(0.5, _NONNEG, "added to agent + obstacle radius to make the cone radius R"),
    "ttc_horizon": Param(
        4.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "ignore cones whose collision is further ahead than this many seconds; the force fades "
        "in over the last quarter of it (null: no limit)",
    ),
    "cone_velocity": Param(
        "apf",
        {"enum": ["apf", "velocity"]},
        "velocity tested against the cones: the APF command clipped to max speed, or the "
        "agent's own velocity (the APF command while it is at rest)",
    ),
    "goal_aware": Param(
        True,
        {"type": "boolean"},
        "ignore a standing body's cone when the goal comes before the collision",
    ),
    "urgency": Param(
        2.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "seconds: a cone whose collision is closer than this pushes harder, mu * urgency / "
        "ttc (at most 10 mu); null: the paper's constant mu",
    ),
    "rim": Param(
        0.25,
        {"type": "number", "minimum": 0, "maximum": 1},
        "the cone force grows from 0 at the cone's rim to full over this fraction of the "
        "half-angle, so it does not flick on and off at the rim (0: the paper's hard rim)",
    ),
    "standing_speed": Param(
        0.2,
        _NONNEG,
        "a body slower than this counts as standing (a parked agent jiggles under force "
        "control)",
    ),
}


def _apf_terms(inp: PlannerInput, p: Mapping[str, Any]):
    """Attraction per agent, and the pair geometry both planners share."""
    n = inp.n
    i, j = inp.pair_i, inp.pair_j
    f_att = attraction(inp.q, inp.goal, float(p["k"]), float(p["d_att"]))
    d = inp.body_q[j] - inp.q[i]
    D = np.hypot(d[:, 0], d[:, 1])
    gap = D - inp.radius[i] - inp.body_r[j]
    sensing = p["d_rep"] if p["sensing_range"] is None else p["sensing_range"]
    seen = gap < float(sensing)
    i, j, d, D = i[seen], j[seen], d[seen], D[seen]
    # Unit push away from the body; coincident centres get a fixed, antisymmetric direction.
    sign = np.where(inp.self_body[i] < j, 1.0, -1.0)
    fallback = np.stack([sign, np.zeros_like(sign)], axis=1)
    apart = D > COINCIDENT
    safeD = np.where(apart, D, 1.0)
    u = np.where(apart[:, None], -d / safeD[:, None], fallback)
    mode, eta, d_rep, eps = str(p["repulsion"]), float(p["eta"]), float(p["d_rep"]), float(p["eps"])
    rho = pair_distance(D, inp.radius[i], inp.body_r[j], mode)
    mag = repulsion_magnitude(rho, eta, d_rep, eps)
    f_rep = sum_by_agent(n, i, u * mag[:, None])
    if p["walls"] and inp.bounds is not None:
        # four walls: gap from the agent's surface (or centre) to each, pushing inward
        lo, hi = inp.bounds
        r = inp.radius if mode == "surface" else np.zeros(n)
        gaps = np.stack([inp.q[:, 0] - lo[0], hi[0] - inp.q[:, 0],
                         inp.q[:, 1] - lo[1], hi[1] - inp.q[:, 1]], axis=1) - r[:, None]
        wmag = np.where(gaps < float(sensing), repulsion_magnitude(gaps, eta, d_rep, eps), 0.0)
        f_rep = f_rep + np.stack([wmag[:, 0] - wmag[:, 1], wmag[:, 2] - wmag[:, 3]], axis=1)
    if p["goal_fade"] is not None:
        # Near its goal (d < goal_fade) repulsion may not hold an agent off the goal: its
        # part pointing away from the goal is dropped, and what is left (sideways) is capped
        # at |F_att| / (1 - d/goal_fade), the attraction itself at the goal, so parked
        # neighbours do not shove each other; the cap is unlimited at goal_fade (continuous).
        e = inp.goal - inp.q
        to_goal = np.hypot(e[:, 0], e[:, 1])
        near = to_goal < float(p["goal_fade"])
        g = e / np.maximum(to_goal, 1e-12)[:, None]
        back = np.minimum(0.0, np.einsum("ij,ij->i", f_rep, g))
        side = f_rep - back[:, None] * g
        cap = np.hypot(f_att[:, 0], f_att[:, 1]) / np.maximum(
            1.0 - to_goal / float(p["goal_fade"]), 1e-12)
        mag = np.hypot(side[:, 0], side[:, 1])
        side = side * np.minimum(1.0, cap / np.maximum(mag, 1e-12))[:, None]
        f_rep = np.where(near[:, None], side, f_rep)
    return f_att, f_rep, i, j, d, fallback


def apf(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """Plain APF: F = F_att + sum F_rep (paper eq. 2, 4, 5)."""
    f_att, f_rep, *_ = _apf_terms(inp, p)
    out = PlannerOutput.zeros(inp.n)
    out.f_att, out.f_rep, out.command = f_att, f_rep, f_att + f_rep
    return out


def apfcc(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """APF-CC: F = F_att + sum F_rep + sum F_CC (paper eq. 7) with the cone sign corrected."""
    n = inp.n
    f_att, f_rep, i, j, d, fallback = _apf_terms(inp, p)
    apf_cmd = clip_norm(f_att + f_rep, inp.max_speed)
    if p["cone_velocity"] == "velocity":
        moving = np.hypot(inp.v[:, 0], inp.v[:, 1]) > 1e-9
        v_test = np.where(moving[:, None], inp.v, apf_cmd)
    else:
        v_test = apf_cmd
    w = v_test[i] - inp.body_v[j]
    touch = inp.radius[i] + inp.body_r[j]
    R = touch + float(p["margin"])
    standing = np.hypot(inp.body_v[j, 0], inp.body_v[j, 1]) <= float(p["standing_speed"])
    if p["goal_aware"]:
        # A goal within a standing body's margin (a parked neighbour's) must stay reachable:
        # that body's cone shrinks to pass through the goal, never below the radius sum.
        goal_gap = np.hypot(*(inp.goal[i] - inp.body_q[j]).T)
        R = np.where(standing, np.minimum(R, np.maximum(touch, goal_gap)), R)
    D = np.hypot(d[:, 0], d[:, 1])
    n_inside = np.bincount(i[D <= R], minlength=n)
    # Only pairs that close in (w . d > 0) and can reach the enlarged disc within the
    # horizon can push: the cone geometry runs on those alone (the same result, less work).
    cand = np.einsum("ij,ij->i", w, d) > 0.0
    if p["ttc_horizon"] is not None:
        cand &= D - R <= np.hypot(w[:, 0], w[:, 1]) * float(p["ttc_horizon"])
    i, j, d, w, R = i[cand], j[cand], d[cand], w[cand], R[cand]
    standing, fallback = standing[cand], fallback[cand]
    cones = collision_cones(d, w, R, fallback)
    active = cones.in_cone
    if p["ttc_horizon"] is not None:
        active &= cones.ttc <= float(p["ttc_horizon"])
    if p["goal_aware"]:
        to_goal = np.hypot(*(inp.goal[i] - inp.q[i]).T)
        ttc = np.where(cones.in_cone, cones.ttc, 0.0)  # inf only outside cones
        entry = np.where(cones.in_cone, ttc * np.hypot(w[:, 0], w[:, 1]), np.inf)
        active &= ~(standing & (to_goal <= entry))
    push = active | (cones.inside & cones.closing)  # inside the disc: push only while closing
    mu = np.full(push.sum(), float(p["mu"]))
    ttc = cones.ttc[push]
    if p["urgency"] is not None:
        mu *= np.clip(float(p["urgency"]) / np.maximum(ttc, 1e-9), 1.0, 10.0)
    if float(p["rim"]) > 0:
        inner = ~cones.inside[push]
        mu *= np.where(inner, np.clip(cones.depth[push] / float(p["rim"]), 0.0, 1.0), 1.0)
    if p["ttc_horizon"] is not None:
        # fade in over the last quarter of the horizon: no jump (and no chatter) at its edge
        h = float(p["ttc_horizon"])
        mu *= np.clip((h - ttc) / (0.25 * h), 0.0, 1.0)
    f_cc = sum_by_agent(n, i[push], mu[:, None] * cones.normal[push])
    out = PlannerOutput(
        command=f_att + f_rep + f_cc,
        f_att=f_att,
        f_rep=f_rep,
        f_cc=f_cc,
        n_cones=np.bincount(i[active], minlength=n),
        n_inside=n_inside,
    )
    ci, cj = i[active], j[active]
    Rc = R[active][:, None]
    out.cone_i = ci
    out.cone_a = inp.body_q[cj] + Rc * cones.right[active]
    out.cone_b = inp.body_q[cj] + Rc * cones.left[active]
    return out


register_planner("apf", apf, APF_PARAMS, "artificial potential field (paper eq. 3-5)")
register_planner("apfcc", apfcc, APFCC_PARAMS, "APF fused with collision cones (paper eq. 3-7)")
