"""APF and APF-CC (paper eq. 3-7), one vectorised call for every agent of a step.

Choices where the paper is wrong or silent (docs/paper.md), each a named function below:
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
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from apfcc2d import fastpath
from apfcc2d import npfast as npf
from apfcc2d.planners.apfcc_params import APF_PARAMS, APFCC_PARAMS
from apfcc2d.planners.cones import COINCIDENT, Cones, collision_cones
from apfcc2d.planners.contract import (
    PlannerInput,
    PlannerOutput,
    clip_norm,
    register_planner,
    sensing_range,
)
from apfcc2d.planners.escape import arrive_attraction, closing_pairs, union_escape
from apfcc2d.planners.escape.bounds import wall_gaps
from apfcc2d.planners.escape.common import body_plans
from apfcc2d.planners.escape.groups import detour
from apfcc2d.planners.escape.lead import lead_pairs
from apfcc2d.planners.fields import attraction, pair_distance, repulsion_magnitude, sum_by_agent

# pairs in a step from which the pair passes run as numba kernels, once numba pays (below,
# numpy's passes cost little; small worlds never reach it)
APF_PAIRS = 2048
# the floor once numba is in (another site loaded it, ``fastpath.loaded``): then only the
# kernels' own load is left to pay, and they take about half of numpy's time at any size
# (75 pairs: 32 against 63 us a step; 457: 43 against 106; Circle-250's pair passes 0.21
# -> 0.14 s CPU)
APF_LOADED_PAIRS = 64


@dataclass
class Pairs:
    """The pairs of one step that are within sensing range, and their shared geometry."""

    i: np.ndarray  # (p,) agent (index into this call's agents)
    j: np.ndarray  # (p,) body
    d: np.ndarray  # (p, 2) agent centre -> body centre
    u: np.ndarray  # (p, 2) unit push away from the body
    fallback: np.ndarray  # (p, 2) fixed, antisymmetric direction for coincident centres
    D: np.ndarray  # (p,) |d| (np.hypot), computed once for every user


@dataclass
class ApfTerms:
    f_att: np.ndarray  # (n, 2)
    f_rep: np.ndarray  # (n, 2)
    pairs: Pairs
    #: (n, 4) the agents' surface gaps to the bounds' sides (``wall_gaps``), where the walls'
    #: repulsion measured them (else None): the escape scores its candidates against them
    gaps: np.ndarray | None = None


@cache
def _kernels() -> tuple | None:
    """``apf_kernel``'s (seen, repulsion) where ``fastpath`` allows it, else None."""
    seen = fastpath.kernel("apfcc2d.planners.apf_kernel", "seen")
    return None if seen is None else (seen, fastpath.kernel("apfcc2d.planners.apf_kernel",
                                                            "repulsion"))


def _fused(inp: PlannerInput) -> tuple | None:
    """The kernels when numba pays for this step's pairs (site ``"apf"``; from
    ``APF_LOADED_PAIRS`` once numba is in)."""
    floor = APF_LOADED_PAIRS if fastpath.loaded() else APF_PAIRS
    return _kernels() if fastpath.pays(len(inp.pair_i), floor, "apf") else None


def seen_pairs(inp: PlannerInput, p: Mapping[str, Any], k: tuple | None = None) -> Pairs:
    """The pairs whose surface gap is within the sensing range, with their directions
    (``k``: ``_fused``'s kernels, when this step runs them)."""
    if k is not None:
        c = np.ascontiguousarray
        return Pairs(*k[0](inp.pair_i, inp.pair_j, c(inp.q, float), c(inp.body_q, float),
                             c(inp.radius, float), c(inp.body_r, float), inp.self_body,
                             sensing_range(p), COINCIDENT))
    if len(inp.pair_i) >= APF_PAIRS and fastpath.numba_allowed():
        return fastpath.timed(_seen_numpy, inp, p, site="apf")  # toward numba paying
    return _seen_numpy(inp, p)


def _seen_numpy(inp: PlannerInput, p: Mapping[str, Any]) -> Pairs:
    """``seen_pairs`` in numpy."""
    i, j = inp.pair_i, inp.pair_j
    d = inp.body_q[j] - inp.q[i]
    D = np.hypot(d[:, 0], d[:, 1])
    seen = D - inp.radius[i] - inp.body_r[j] < sensing_range(p)
    # mostly all: the neighbour search's reach is the range and radii
    if npf.count_nonzero(seen) < len(seen):
        i, j, d, D = i[seen], j[seen], d[seen], D[seen]
    # Unit push away from the body; coincident centres get a fixed, antisymmetric direction.
    sign = npf.where(inp.self_body[i] < j, 1.0, -1.0)
    fallback = np.zeros((len(sign), 2))
    fallback[:, 0] = sign
    apart = D > COINCIDENT
    # mostly: what the np.where below gives, without its two passes
    if npf.count_nonzero(apart) == len(apart):
        u = -d / D[:, None]
    else:
        safeD = npf.where(apart, D, 1.0)
        u = npf.where(apart[:, None], -d / safeD[:, None], fallback)
    return Pairs(i, j, d, u, fallback, D)


def pair_repulsion(inp: PlannerInput, pairs: Pairs, p: Mapping[str, Any],
                   only: np.ndarray | None = None) -> np.ndarray:
    """Eq. (4) summed over each agent's pairs (each weighted by ``only``, if given), rho
    read as ``repulsion`` says."""
    mag = _pair_magnitude(inp, pairs, p)
    if only is not None:
        mag = mag * only
    return sum_by_agent(inp.n, pairs.i, pairs.u * mag[:, None])


def _pair_magnitude(inp: PlannerInput, pairs: Pairs, p: Mapping[str, Any]) -> np.ndarray:
    """Eq. (4)'s magnitude of each pair (rho as ``repulsion`` reads it)."""
    rho = pair_distance(pairs.D, inp.radius[pairs.i], inp.body_r[pairs.j], str(p["repulsion"]))
    return repulsion_magnitude(rho, float(p["eta"]), float(p["d_rep"]), float(p["eps"]))


def wall_repulsion(inp: PlannerInput, p: Mapping[str, Any], gaps: np.ndarray | None = None
                   ) -> np.ndarray:
    """``walls``: the four sides of the bounds repel with eq. (4), from the agent's surface
    (or centre), pushing inward. Agents pressed into the bounds by a crowd need it.
    ``gaps``: the (n, 4) gaps rho is read from, if the caller has them (``wall_rho``)."""
    if gaps is None:
        gaps = wall_rho(inp, p)
    mag = repulsion_magnitude(gaps, float(p["eta"]), float(p["d_rep"]), float(p["eps"]))
    if not npf.count_nonzero(mag):  # no side within d_rep: 0.0 - 0.0 on both axes
        return np.zeros((inp.n, 2))
    if sensing_range(p) < float(p["d_rep"]):  # else a side out of sight has mag 0 already
        mag = npf.where(gaps < sensing_range(p), mag, 0.0)
    out = np.empty((inp.n, 2))
    np.subtract(mag[:, 0], mag[:, 1], out=out[:, 0])
    np.subtract(mag[:, 2], mag[:, 3], out=out[:, 1])
    return out


def wall_rho(inp: PlannerInput, p: Mapping[str, Any]) -> np.ndarray:
    """(n, 4) rho of the walls' repulsion: each side's gap from the agent's surface
    (``repulsion`` surface: the union escape's own gaps) or centre."""
    return wall_gaps(inp, None if p["repulsion"] == "surface" else np.zeros(inp.n))[0]


def goal_fade(inp: PlannerInput, f_att: np.ndarray, f_rep: np.ndarray,
              fade: float) -> np.ndarray:
    """``goal_fade``: within ``fade`` of its goal, repulsion may not hold an agent off it.
    Its part pointing away from the goal is dropped, and what is left (sideways) is capped
    at |F_att| / (1 - d/fade), the attraction itself at the goal, so parked neighbours do
    not shove each other; the cap is unlimited at ``fade`` (continuous)."""
    if f_rep.tobytes() == bytes(f_rep.nbytes):  # all +0.0: each row's side is +0.0 too
        return f_rep
    e = inp.goal - inp.q
    to_goal = np.hypot(e[:, 0], e[:, 1])
    near = to_goal < fade
    if not npf.count_nonzero(near):  # nobody near its goal: f_rep as it is (np.where's)
        return f_rep
    g = e / np.maximum(to_goal, 1e-12)[:, None]
    back = np.minimum(0.0, np.einsum("ij,ij->i", f_rep, g))
    side = f_rep - back[:, None] * g
    cap = np.hypot(f_att[:, 0], f_att[:, 1]) / np.maximum(1.0 - to_goal / fade, 1e-12)
    mag = np.hypot(side[:, 0], side[:, 1])
    side = side * np.minimum(1.0, cap / np.maximum(mag, 1e-12))[:, None]
    return npf.where(near[:, None], side, f_rep)


def apf_terms(inp: PlannerInput, p: Mapping[str, Any], closing_only: bool = False
              ) -> ApfTerms:
    """Attraction and repulsion per agent, and the pair geometry both planners share.
    ``closing_only``: repulsion from the bodies the agent closes in on (``closing_pairs``)."""
    f_att = attraction(inp.q, inp.goal, float(p["k"]), float(p["d_att"]))
    k = _fused(inp)  # once a step: the pairs' kernel and the sums' alike
    pairs = seen_pairs(inp, p, k)
    if k is not None and p["repulsion"] in ("surface", "center"):  # weights and sums
        c = np.ascontiguousarray
        f_rep = k[1](inp.n, pairs.i, pairs.j, pairs.d, pairs.D, pairs.u, c(inp.radius, float),
                     c(inp.body_r, float), p["repulsion"] == "surface", float(p["eta"]),
                     float(p["d_rep"]), float(p["eps"]), closing_only, c(inp.v, float),
                     c(inp.body_v, float), body_plans(inp))
    else:
        f_rep = _numpy_repulsion(inp, pairs, p, closing_only)
    gaps = None
    if p["walls"] and inp.bounds is not None:
        rho = wall_rho(inp, p)
        f_rep = f_rep + wall_repulsion(inp, p, rho)
        gaps = rho if p["repulsion"] == "surface" else None
    if p["goal_fade"] is not None:
        f_rep = goal_fade(inp, f_att, f_rep, float(p["goal_fade"]))
    return ApfTerms(f_att, f_rep, pairs, gaps)


def _numpy_repulsion(inp: PlannerInput, pairs: Pairs, p: Mapping[str, Any],
                     closing_only: bool) -> np.ndarray:
    """``pair_repulsion`` (weighted by ``closing_pairs`` with ``closing_only``); with no
    pair within d_rep (most steps) the zeros it sums to (bincount's sums start at +0.0, so
    a sum of zeros is +0.0 bit for bit), without the weights."""
    mag = _pair_magnitude(inp, pairs, p)
    if not npf.count_nonzero(mag):
        return np.zeros((inp.n, 2))
    if closing_only:
        mag = mag * closing_pairs(inp, pairs.i, pairs.j, pairs.d, pairs.D)
    return sum_by_agent(inp.n, pairs.i, pairs.u * mag[:, None])


def apf(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """Plain APF: F = F_att + sum F_rep (paper eq. 2, 4, 5)."""
    t = apf_terms(inp, p)
    out = PlannerOutput.zeros(inp.n)
    out.f_att, out.f_rep, out.command = t.f_att, t.f_rep, t.f_att + t.f_rep
    return out


def cone_test_velocity(inp: PlannerInput, apf_cmd: np.ndarray, mode: str) -> np.ndarray:
    """``cone_velocity``: the velocity tested against the cones. The APF command clipped to
    max speed by default; the agent's own velocity flicks F_CC on and off at the rim."""
    if mode != "velocity":
        return apf_cmd
    moving = np.hypot(inp.v[:, 0], inp.v[:, 1]) > 1e-9
    return npf.where(moving[:, None], inp.v, apf_cmd)


def goal_aware_radius(inp: PlannerInput, i: np.ndarray, j: np.ndarray, R: np.ndarray,
                      touch: np.ndarray, standing: np.ndarray) -> np.ndarray:
    """``goal_aware``: a goal within a standing body's margin (a parked neighbour's) must
    stay reachable, so that body's cone shrinks to pass through the goal, never below the
    radius sum."""
    goal_gap = np.hypot(*(inp.goal[i] - inp.body_q[j]).T)
    return npf.where(standing, np.minimum(R, np.maximum(touch, goal_gap)), R)


def goal_before_collision(inp: PlannerInput, i: np.ndarray, w: np.ndarray,
                          cones: Cones) -> np.ndarray:
    """``goal_aware``: pairs whose collision lies beyond the agent's goal (an obstacle just
    past the goal would otherwise keep the agent circling it)."""
    to_goal = np.hypot(*(inp.goal[i] - inp.q[i]).T)
    ttc = npf.where(cones.in_cone, cones.ttc, 0.0)  # inf only outside cones
    entry = npf.where(cones.in_cone, ttc * np.hypot(w[:, 0], w[:, 1]), np.inf)
    return to_goal <= entry


def urgency_gain(ttc: np.ndarray, urgency: float) -> np.ndarray:
    """``urgency``: a collision closer than ``urgency`` seconds pushes harder, up to 10x."""
    return np.clip(urgency / np.maximum(ttc, 1e-9), 1.0, 10.0)


def rim_gain(depth: np.ndarray, inside: np.ndarray, rim: float) -> np.ndarray:
    """``rim``: the force grows from 0 at the cone's rim to full over ``rim`` of the
    half-angle, so it does not flick on and off there (no effect inside the disc)."""
    return npf.where(~inside, np.clip(depth / rim, 0.0, 1.0), 1.0)


def horizon_fade(ttc: np.ndarray, horizon: float) -> np.ndarray:
    """Fade in over the last quarter of ``ttc_horizon``: no jump (and no chatter) there."""
    return np.clip((horizon - ttc) / (0.25 * horizon), 0.0, 1.0)


@dataclass
class ConePairs:
    """The pairs that may push (closing, and within the horizon), with their cones."""

    i: np.ndarray
    j: np.ndarray
    w: np.ndarray  # (p, 2) tested relative velocity
    R: np.ndarray  # (p,) enlarged radius
    standing: np.ndarray  # (p,) the body stands
    cones: Cones


def cone_pairs(inp: PlannerInput, pairs: Pairs, v_test: np.ndarray, p: Mapping[str, Any]
               ) -> tuple[ConePairs, np.ndarray]:
    """Cone geometry for the pairs that can push, and each agent's inside count. Only
    pairs that close in (w . d > 0) and can reach the enlarged disc within the horizon can
    push: the cone geometry runs on those alone (the same result, less work)."""
    i, j, d = pairs.i, pairs.j, pairs.d
    w = v_test[i] - inp.body_v[j]
    touch = inp.radius[i] + inp.body_r[j]
    R = touch + float(p["margin"])
    standing = np.hypot(inp.body_v[j, 0], inp.body_v[j, 1]) <= float(p["standing_speed"])
    if p["goal_aware"]:
        R = goal_aware_radius(inp, i, j, R, touch, standing)
    D = np.hypot(d[:, 0], d[:, 1])
    n_inside = np.bincount(i[D <= R], minlength=inp.n)
    cand = np.einsum("ij,ij->i", w, d) > 0.0
    if p["ttc_horizon"] is not None:
        cand &= D - R <= np.hypot(w[:, 0], w[:, 1]) * float(p["ttc_horizon"])
    cones = collision_cones(d[cand], w[cand], R[cand], pairs.fallback[cand])
    return ConePairs(i[cand], j[cand], w[cand], R[cand], standing[cand], cones), n_inside


def active_cones(inp: PlannerInput, c: ConePairs, p: Mapping[str, Any]) -> np.ndarray:
    """Cones that contain the tested velocity and count: within the horizon, and (with
    ``goal_aware``) not a standing body's whose collision lies past the goal."""
    active = c.cones.in_cone.copy()
    if p["ttc_horizon"] is not None:
        active &= c.cones.ttc <= float(p["ttc_horizon"])
    if p["goal_aware"]:
        active &= ~(c.standing & goal_before_collision(inp, c.i, c.w, c.cones))
    return active


def cone_gain(c: ConePairs, push: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """mu of each pushing pair, with the urgency, rim and horizon heuristics applied."""
    mu = np.full(push.sum(), float(p["mu"]))
    ttc = c.cones.ttc[push]
    if p["urgency"] is not None:
        mu *= urgency_gain(ttc, float(p["urgency"]))
    if float(p["rim"]) > 0:
        mu *= rim_gain(c.cones.depth[push], c.cones.inside[push], float(p["rim"]))
    if p["ttc_horizon"] is not None:
        mu *= horizon_fade(ttc, float(p["ttc_horizon"]))
    return mu


def apfcc(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """APF-CC: F = F_att + sum F_rep + sum F_CC (paper eq. 7) with the cone sign corrected;
    F_CC per cone (the paper's) or against the union of the cones (``escape``)."""
    if p["escape"] == "union":
        return apfcc_union(inp, p)
    t = apf_terms(inp, p)
    apf_cmd = clip_norm(t.f_att + t.f_rep, inp.max_speed)
    v_test = cone_test_velocity(inp, apf_cmd, str(p["cone_velocity"]))
    c, n_inside = cone_pairs(inp, t.pairs, v_test, p)
    active = active_cones(inp, c, p)
    push = active | (c.cones.inside & c.cones.closing)  # inside: push only while closing
    mu = cone_gain(c, push, p)
    f_cc = sum_by_agent(inp.n, c.i[push], mu[:, None] * c.cones.normal[push])
    out = PlannerOutput(command=t.f_att + t.f_rep + f_cc, f_att=t.f_att, f_rep=t.f_rep,
                        f_cc=f_cc, n_cones=np.bincount(c.i[active], minlength=inp.n),
                        n_inside=n_inside)
    Rc = c.R[active][:, None]
    out.cone_i = c.i[active]
    out.cone_a = inp.body_q[c.j[active]] + Rc * c.cones.right[active]
    out.cone_b = inp.body_q[c.j[active]] + Rc * c.cones.left[active]
    return out


def apfcc_union(inp: PlannerInput, p: Mapping[str, Any]) -> PlannerOutput:
    """``escape: "union"``: the same attraction and repulsion (with ``arrive`` and
    ``rep_closing_only``), F_CC from ``escape.union_escape``, which also sees the people's
    paths ahead (``lead``)."""
    t = apf_terms(inp, p, closing_only=bool(p["rep_closing_only"]))
    inp = detour(inp, t.pairs.i, t.pairs.j, p)  # round groups of people standing together
    f_att = t.f_att if p["arrive"] is None else arrive_attraction(inp, float(p["arrive"]))
    inp_e, i, j, d = lead_pairs(inp, t.pairs.i, t.pairs.j, t.pairs.d, p)  # the same agents
    return union_escape(inp_e, f_att, t.f_rep, i, j, d, p, t.gaps)


def _apfcc_output(p: Mapping[str, Any]) -> str:
    """The union escape commands a velocity (the chosen candidate); the paper's per-cone
    law a force-like vector."""
    return "velocity" if p.get("escape") == "union" else "force"


register_planner("apf", apf, APF_PARAMS, "artificial potential field (paper eq. 3-5)")
register_planner("apfcc", apfcc, APFCC_PARAMS, "APF fused with collision cones (paper eq. 3-7)",
                 output=_apfcc_output)
